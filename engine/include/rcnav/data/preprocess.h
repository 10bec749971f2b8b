// rcnav/data/preprocess.h — turning a recorded Dataset into the engine's input/target matrices.
//
// The paper's pipeline, one composable step per function (each validates its arguments and
// throws rcnav::Error naming the offending field; none changes the units documented in
// dataset.h — normalisation happens when matrices are built):
//
//   Dataset ds = simulate(...);                      // raw steps
//   add_sensor_noise(ds, {});                        // distance N(0, 0.2), colour N(0, 0.1), before resampling
//   Dataset r = resample_dataset(ds, {.q = 100});    // Matlab resample of the whole stream
//   auto folds = kfold_by_episode(episode_ids(r), 3);            // T-maze: 40 / 20 episodes
//   Dataset train = select_episodes(r, folds[0].train);
//   ChannelMatrix u = channel_matrix(train, {"distance", "colour"});   // T x 34 inputs
//   ChannelMatrix y = channel_matrix(train, {"actuator"});             // T x 1 targets
//
// Channel names for channel_matrix (columns in the order given; real values, row-major):
//   distance, colour, contact         17 columns each (sensor 0..16), as stored
//   distance_<j>, colour_<j>, contact_<j>   one sensor, j in 0..16
//   actuator                          degrees
//   x, y, heading                     world units (d.u., radians), as stored
//   x_norm, y_norm                    through the PoseTransform (needs options.pose)
//   heading_norm                      (h + pi) / (2 pi) in (0, 1]
//   pose_norm                         x_norm, y_norm, heading_norm
//   heading_sin, heading_cos          sin / cos of the heading, in [-1, 1] (no wrap-around jump)
//   location, target, episode         the integer labels as doubles
//   location_onehot, target_onehot    one column per label (-1 = all zeros); width from options
// An unknown name throws Error("channels[i]", ...).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "rcnav/core/json_read.h"
#include "rcnav/data/dataset.h"
#include "rcnav/data/resample.h"

namespace rcnav {
class ExecutionContext;
}

namespace rcnav::data {

// RNG stream ids of the sensor noise: key = make_key(seed, stream, robot, row)
inline constexpr std::uint64_t kStreamDistanceNoise = 0xD15A0001;
inline constexpr std::uint64_t kStreamColourNoise = 0xD15A0002;
inline constexpr std::uint64_t kStreamContactNoise = 0xD15A0003;
inline constexpr std::uint64_t kStreamBrokenSensors = 0xD15A0004;
inline constexpr std::uint64_t kStreamFoldShuffle = 0xD15A0005;

inline constexpr std::size_t kAllRows = std::numeric_limits<std::size_t>::max();

// ---- sensor noise ------------------------------------------------------------------------------

struct SensorNoiseOptions {
  double distance_sigma = 0.2;  // std. dev. of the additive Gaussian noise on distance (paper: 0.2)
  double colour_sigma = 0.1;    // ... on colour (paper: 0.1)
  double contact_sigma = 0.0;   // ... on contact (paper: none)
  bool clip = false;            // clip noisy values to [0, 1] (the paper does not clip)
  std::optional<std::uint64_t> seed;  // noise seed; default: the dataset's own seed
  std::uint64_t first_step = 0;       // step number of row 0 (non-zero for a slice of a longer run)
  bool operator==(const SensorNoiseOptions&) const = default;
};
// {"distance_sigma", "colour_sigma", "contact_sigma", "clip", "seed", "first_step"}, all optional
SensorNoiseOptions sensor_noise_options_from_json(const Json& j, const std::string& path);

// Adds N(0, sigma²) to every sensor value of every row, in place. Row t, group g draws its 17
// normals from RngStream(make_key(seed, kStream<g>Noise, ds.robot, first_step + t)), so each
// number depends only on (seed, group, robot, step) — not on threads, other groups or robots,
// nor on whether the run is processed whole or in slices.
void add_sensor_noise(Dataset& ds, const SensorNoiseOptions& options, ExecutionContext* ctx = nullptr);

// ---- resampling and decimation -----------------------------------------------------------------

struct DatasetResampleOptions {
  // hard caps of the reader (Error(kLimit) above them): p and q, half_length_factor, and the
  // filter's half length half_length_factor x max(p, q) / gcd(p, q) (2^24: 2^25 taps, 256 MiB)
  static constexpr int kMaxResampleFactor = 100000;
  static constexpr int kMaxHalfLengthFactor = 1000;
  static constexpr long long kMaxResampleHalfTaps = 1LL << 24;
  int p = 1;                    // upsampling factor (the paper: 1; 1 ... kMaxResampleFactor)
  int q = 1;                    // downsampling factor (the paper: 100, 30, 50; 1 ... kMaxResampleFactor)
  bool per_episode = false;     // resample each episode on its own (edge effects at both ends);
                                // default: the whole recorded stream, episodes split afterwards
  bool unwrap_heading = true;   // filter the unwrapped heading and wrap the result to (-pi, pi]
  ResampleOptions filter;       // filter design (Matlab's n = 10, beta = 5)
  // causal: instead of Matlab's filter, which is centred on input q·j and so reaches ~10 output
  // samples into the future, output j is the mean of the q inputs ending at q·j (a moving
  // average over the last period, the anti-aliasing of a robot that averages its sensors; it
  // uses no future input). p must be 1; the filter fields are then unused.
  bool causal = false;
  bool operator==(const DatasetResampleOptions&) const = default;
};
// {"p", "q", "per_episode", "unwrap_heading", "half_length_factor", "kaiser_beta", "filter"}
// ("filter": "matlab", the default, or "causal"); the caps above are checked here, before any
// filter is designed
DatasetResampleOptions resample_options_from_json(const Json& j, const std::string& path);

// Resamples every real channel (distance, colour, contact, actuator, x, y, heading) by p/q with
// the Matlab filter (or the causal mean, options.causal); the integer channels (location, target, episode) take the value at the
// centre input index of each output row. sample_period becomes sample_period * q / p.
Dataset resample_dataset(const Dataset& ds, const DatasetResampleOptions& options,
                         ExecutionContext* ctx = nullptr);

struct DecimateOptions {
  int factor = 1;  // keep one row every `factor` (the paper's Setup (c))
  int phase = 0;   // index of the first kept row, in [0, factor)
  bool operator==(const DecimateOptions&) const = default;
};
// Rows phase, phase + factor, ...; sample_period becomes sample_period * factor.
Dataset decimate(const Dataset& ds, const DecimateOptions& options);

// ---- pose normalisation ------------------------------------------------------------------------

// x_norm = (x - x_min) / (x_max - x_min), the same for y; heading_norm = (h + pi) / (2 pi), which
// maps (-pi, pi] to (0, 1]. The inverse maps a predicted normalised pose back to the world
// (heading re-wrapped to (-pi, pi]).
struct PoseTransform {
  double x_min = 0.0, x_max = 1.0;  // world box mapped to x_norm in [0, 1]
  double y_min = 0.0, y_max = 1.0;  // ... y_norm in [0, 1]

  // the environment's bounding box given by the caller; Error("x_max"/"y_max") if empty
  static PoseTransform from_box(double x_min, double x_max, double y_min, double y_max);
  // min / max of the dataset's x and y (Error("dataset.x") when empty or degenerate)
  static PoseTransform from_data(const Dataset& ds);

  double norm_x(double x) const { return (x - x_min) / (x_max - x_min); }
  double norm_y(double y) const { return (y - y_min) / (y_max - y_min); }
  static double norm_heading(double h);
  double world_x(double xn) const { return x_min + xn * (x_max - x_min); }
  double world_y(double yn) const { return y_min + yn * (y_max - y_min); }
  static double world_heading(double hn);  // wrapped to (-pi, pi]
};
// {"x_min", "x_max", "y_min", "y_max"}, all required
PoseTransform pose_transform_from_json(const Json& j, const std::string& path);

// wraps an angle to (-pi, pi]
double wrap_angle(double a);
// heading from its sin/cos encoding (atan2, in (-pi, pi])
inline double heading_from_sincos(double s, double c) { return wrap_angle(std::atan2(s, c)); }

// ---- splits ------------------------------------------------------------------------------------

// distinct episode ids in order of first appearance
std::vector<int> episode_ids(const Dataset& ds);
// [begin, end) row ranges of the contiguous runs of equal episode id, in row order
struct RowRange {
  std::size_t begin = 0, end = 0;
  int episode = -1;
};
std::vector<RowRange> episode_ranges(const Dataset& ds);

struct EpisodeSplit {
  std::vector<int> train, test;  // episode ids
};
// k folds by episode: the (optionally shuffled) list is cut into k contiguous blocks whose sizes
// differ by at most one; fold f tests on block f and trains on the rest, keeping list order.
// Every episode is tested exactly once. The T-maze: 60 episodes, k = 3 -> 40 train / 20 test.
// Shuffling is a Fisher–Yates with RngStream(make_key(seed, kStreamFoldShuffle)).
std::vector<EpisodeSplit> kfold_by_episode(const std::vector<int>& episodes, int k, bool shuffle = false,
                                           std::uint64_t seed = 0);

// rows [begin, end) of every channel (sample_period and metadata kept)
Dataset slice_rows(const Dataset& ds, std::size_t begin, std::size_t end);
// rows of the listed episodes, in the order of the list (Error if an id does not occur)
Dataset select_episodes(const Dataset& ds, const std::vector<int>& episodes);

struct StepSplit {
  RowRange train, test;  // episode = -1
};
// E4: first n_train rows train, the next n_test rows test (after `offset` rows)
StepSplit split_steps(const Dataset& ds, std::size_t n_train, std::size_t n_test, std::size_t offset = 0);

// ---- faulty sensors ----------------------------------------------------------------------------

// k distinct distance sensors out of 17, drawn by RngStream(make_key(seed, kStreamBrokenSensors,
// run)); sorted ascending
std::vector<int> choose_broken_sensors(int k, std::uint64_t seed, std::uint64_t run);
// sets the given distance sensors to `value` (the paper: 0) in rows [begin, end)
void mask_sensors(Dataset& ds, const std::vector<int>& sensors, std::size_t begin = 0,
                  std::size_t end = kAllRows, double value = 0.0);

// ---- matrices for the engine -------------------------------------------------------------------

struct ChannelMatrixOptions {
  std::optional<PoseTransform> pose;  // needed by x_norm, y_norm and pose_norm
  int num_locations = 0;  // width of location_onehot; 0: 1 + max label in the whole dataset
  int num_targets = 0;    // width of target_onehot; 0: 1 + max label in the whole dataset
};

struct ChannelMatrix {
  std::size_t rows = 0, cols = 0;
  std::vector<double> data;                // rows x cols, row-major
  std::vector<std::string> column_names;   // e.g. "distance_3", "x_norm", "location_onehot_5"

  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<const RowMajor> eigen() const {
    return Eigen::Map<const RowMajor>(data.data(), static_cast<Eigen::Index>(rows),
                                      static_cast<Eigen::Index>(cols));
  }
};

// Names of the columns the channels give (see the channel list at the top), without data: a
// name check for configs. One-hot channels need their width in the options (0 is an error here).
// Throws Error("channels[i]", ...) for an unknown name, as channel_matrix does.
std::vector<std::string> channel_columns(const std::vector<std::string>& channels,
                                         const ChannelMatrixOptions& options = {});

// Columns of the named channels for rows [begin, end) (see the channel list at the top).
ChannelMatrix channel_matrix(const Dataset& ds, const std::vector<std::string>& channels,
                             const ChannelMatrixOptions& options = {}, std::size_t begin = 0,
                             std::size_t end = kAllRows);

}  // namespace rcnav::data
