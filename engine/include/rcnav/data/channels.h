// rcnav/data/channels.h — the one list of dataset channels: names, widths, units, normalisation.
//
// Every place that names a channel (channel_matrix, the experiment kinds' input lists, the
// server's train / evaluate / dream requests, model files) looks it up here. A channel is one
// of the listed names, or, for a per-sensor group (distance, colour, contact), one sensor of it
// as "<group>_<j>" with j in 0..16 (rcnav/data/dataset.h gives the sensor angles).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace rcnav::data {

enum class ChannelId {
  kDistance, kColour, kContact, kActuator, kX, kY, kHeading, kXNorm, kYNorm, kHeadingNorm, kPoseNorm,
  kHeadingSin, kHeadingCos, kLocation, kTarget, kEpisode, kLocationOneHot, kTargetOneHot
};

struct Channel {
  ChannelId id;
  const char* name;
  int width;                  // columns: 17 (a sensor group), 1, 3 (pose_norm), 0 = one per label
  const char* unit;           // unit of the values as channel_matrix returns them
  const char* normalisation;  // how the values are derived from the stored ones
  bool normalised;            // values lie in [0, 1] or [-1, 1]: usable as reservoir inputs as they are
  bool needs_pose;            // needs ChannelMatrixOptions::pose (the environment's box)
  bool per_sensor;            // also addressable one sensor at a time, "<name>_<j>"
};

// every channel, in the order of the table in docs/datasets.md
const std::vector<Channel>& channels();

// The channel `name` refers to (a listed name or a per-sensor form; *sensor receives j, or -1
// for a whole channel), or nullptr when there is none.
const Channel* find_channel(std::string_view name, int* sensor = nullptr);

// "distance, colour, contact, ..." (the listed names, for error messages and --help)
std::string channel_list();

}  // namespace rcnav::data
