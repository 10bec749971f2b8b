// rcnav/data/dataset.h — a recorded run of one robot, and the shape of every dataset in rcnav.
//
// Layout: T rows (time steps), one per sample. Per-sensor channels are row-major T x 17:
// sensor j of row t is distance[t * kSensors + j]. Sensor j sits at angle
// theta_j = -90° + 11.25° * j relative to the heading (j = 0 rightmost, 8 straight ahead,
// 16 leftmost; angles counter-clockwise positive, so + is left).
//
// Units: positions in distance units (d.u.); heading in radians, wrapped to (-pi, pi],
// 0 = +x axis, counter-clockwise positive; actuator = heading change applied at that step, in
// degrees within [-15, 15] (+ = left). distance in [0, 1] (d / range, 1 = nothing in range),
// colour = hue / 360 in [0, 1) of the first object hit (0 when nothing is in range), contact 0/1.
// Integer channels are -1 where undefined (no labelled location, no active target).
//
// After preprocessing (resample, decimate) the rows are samples of the stream every
// `sample_period` raw steps, and channels hold real values (a resampled contact is not 0/1).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rcnav::data {

inline constexpr int kSensors = 17;

struct Dataset {
  std::string environment;       // environment name
  std::uint64_t seed = 0;        // simulation seed
  int robot = 0;                 // robot index within its simulation batch
  double sample_period = 1.0;    // raw simulator steps per row

  std::vector<double> distance;  // T x 17
  std::vector<double> colour;    // T x 17
  std::vector<double> contact;   // T x 17
  std::vector<double> actuator;  // T, degrees
  std::vector<double> x, y;      // T, d.u.
  std::vector<double> heading;   // T, radians
  std::vector<std::int32_t> location;  // T, nearest labelled location, -1 if none
  std::vector<std::int32_t> target;    // T, active target object index, -1 if none
  std::vector<std::int32_t> episode;   // T, episode id (0, 1, ...) within the run

  std::size_t steps() const { return x.size(); }
};

// Bytes of one row of a Dataset (17 x 3 sensor doubles, actuator, x, y, heading, three int32
// labels): what memory estimates charge per recorded or stored row.
inline constexpr double kDatasetBytesPerRow = 3 * kSensors * 8.0 + 4 * 8.0 + 3 * 4.0;

}  // namespace rcnav::data
