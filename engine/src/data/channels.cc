#include "rcnav/data/channels.h"

#include <charconv>

#include "rcnav/data/dataset.h"

namespace rcnav::data {

const std::vector<Channel>& channels() {
  using C = ChannelId;
  static const std::vector<Channel> table = {
      {C::kDistance, "distance", kSensors, "1 (distance / range)", "as stored, in [0, 1]; 1 = nothing in range", true, false, true},
      {C::kColour, "colour", kSensors, "1 (hue / 360)", "as stored, in [0, 1); 0 = nothing in range", true, false, true},
      {C::kContact, "contact", kSensors, "1 (0/1)", "as stored", true, false, true},
      {C::kActuator, "actuator", 1, "degrees per raw step", "as stored, in [-15, 15]", false, false, false},
      {C::kX, "x", 1, "d.u.", "as stored", false, false, false},
      {C::kY, "y", 1, "d.u.", "as stored", false, false, false},
      {C::kHeading, "heading", 1, "rad", "as stored, in (-pi, pi]", false, false, false},
      {C::kXNorm, "x_norm", 1, "1", "(x - x_min) / (x_max - x_min) over the pose box", true, true, false},
      {C::kYNorm, "y_norm", 1, "1", "(y - y_min) / (y_max - y_min) over the pose box", true, true, false},
      {C::kHeadingNorm, "heading_norm", 1, "1", "(heading + pi) / (2 pi), in (0, 1]", true, false, false},
      {C::kPoseNorm, "pose_norm", 3, "1", "x_norm, y_norm, heading_norm", true, true, false},
      {C::kHeadingSin, "heading_sin", 1, "1", "sin(heading), in [-1, 1]", true, false, false},
      {C::kHeadingCos, "heading_cos", 1, "1", "cos(heading), in [-1, 1]", true, false, false},
      {C::kLocation, "location", 1, "label", "nearest labelled location as a number, -1 = none", false, false, false},
      {C::kTarget, "target", 1, "label", "active target object as a number, -1 = none", false, false, false},
      {C::kEpisode, "episode", 1, "label", "episode id as a number", false, false, false},
      {C::kLocationOneHot, "location_onehot", 0, "1 (0/1)", "one column per location label, -1 = all zeros", true, false, false},
      {C::kTargetOneHot, "target_onehot", 0, "1 (0/1)", "one column per target object, -1 = all zeros", true, false, false},
  };
  return table;
}

const Channel* find_channel(std::string_view name, int* sensor) {
  if (sensor) *sensor = -1;
  for (const Channel& c : channels()) {
    const std::string_view n = c.name;
    if (name == n) return &c;
    if (!c.per_sensor || name.size() <= n.size() + 1 || name.substr(0, n.size()) != n || name[n.size()] != '_')
      continue;
    const char* s = name.data() + n.size() + 1;
    const char* e = name.data() + name.size();
    int j = -1;
    auto r = std::from_chars(s, e, j);
    if (r.ec != std::errc() || r.ptr != e || j < 0 || j >= kSensors) return nullptr;
    if (sensor) *sensor = j;
    return &c;
  }
  return nullptr;
}

std::string channel_list() {
  std::string s;
  for (const Channel& c : channels()) s += (s.empty() ? "" : ", ") + std::string(c.name);
  return s;
}

}  // namespace rcnav::data
