// rcnav/exp/map_quality.h — maps from distance readings and how well they match the true walls;
// how well a dreamed path follows the real one.
//
// A map (Antonelo et al. 2008, section 5, Fig. 9-12) is the cloud of points where the distance
// sensors hit something, drawn in world coordinates: for a pose (x, y, h) and the reading d_i of
// sensor i (d / range, dataset.h), the point is
//
//   p = (x, y) + (radius + d_i * range) * (cos(h + theta_i), sin(h + theta_i)),
//   theta_i = -90° + 11.25° * i,
//
// the same geometry the simulator senses with (rays from the body perimeter). Readings at range
// (d >= max_reading, "nothing seen") are not points. Real maps use the recorded readings, generated
// maps the reservoir's predictions (from the true pose in Setup (c), from the predicted pose when
// dreaming in Setup (d)).
//
// Quality of a map: for every point, its Euclidean distance to the nearest true obstacle boundary
// (wall segment, or the outline of a sensed object: circle or box), and over the points
//   mean, median, p90 (90th percentile, nearest-rank), within = share of points closer than the
//   tolerance, and coverage = share of the wall outline (sampled every coverage_step d.u.) that has
//   a map point within the tolerance whose nearest obstacle is that wall. A map with shifted walls
//   has a large mean/p90 and a small within-share; a map that predicts "nothing in range" has few
//   points and a low coverage. The same numbers are computed for real and generated maps.
//
// Layout: points are two arrays x[k], y[k] (world d.u.); readings T x 17 row-major as in dataset.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "rcnav/core/json_read.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/exp/plot.h"
#include "rcnav/sim/geometry.h"
#include "rcnav/sim/world.h"

namespace rcnav::exp {

// The true obstacle boundaries a map is measured against.
struct MapGeometry {
  struct Segment {
    sim::Vec2 a, b;
  };
  struct Circle {
    sim::Vec2 c;
    double r = 0.0;
  };
  struct Box {
    sim::Vec2 lo, hi;
  };
  std::vector<Segment> segments;  // walls
  std::vector<Circle> circles;    // sensed circular objects
  std::vector<Box> boxes;         // sensed boxes

  // walls of the world, plus the objects the distance sensors can see (sensed == true), whether
  // currently shown or not (blinking blocks count as obstacles)
  static MapGeometry from_world(const sim::World& world);
  std::size_t size() const { return segments.size() + circles.size() + boxes.size(); }
};

// Distance from p to the nearest boundary of the geometry (+inf when it is empty). Points inside a
// circle or box count by their distance to its outline. `nearest` (optional) receives the index of
// the nearest element: segments first, then circles, then boxes.
double distance_to_geometry(const MapGeometry& g, sim::Vec2 p, int* nearest = nullptr);

struct ProjectionOptions {
  double radius = 15.0;       // robot body radius, d.u. (rays start at the perimeter)
  double range = 300.0;       // distance sensor range R, d.u.
  double max_reading = 0.9;   // readings d >= this are "nothing in range" and give no point
  double min_reading = -0.5;  // readings d < this are discarded as nonsense (predictions only)
  int every = 1;              // use one row out of `every`
  bool operator==(const ProjectionOptions&) const = default;
};

struct MapPoints {
  std::vector<double> x, y;  // world d.u.
  std::size_t size() const { return x.size(); }
};

// Projects rows t = 0..rows-1 (every `every`-th) of readings (rows x 17, row-major) taken at poses
// (px[t], py[t], ph[t]) (d.u., radians) into world points; readings outside
// [min_reading, max_reading) and non-finite values are skipped. Readings below 0 (a prediction can
// undershoot) are clamped to 0. Inner kernel: unchecked.
MapPoints project_readings(const double* readings, const double* px, const double* py, const double* ph,
                           std::size_t rows, const ProjectionOptions& options);

struct MapQualityOptions {
  double tolerance = 10.0;     // d.u.: a point closer than this to a wall is "on the wall"
  double coverage_step = 10.0; // d.u.: spacing of the wall samples of the coverage figure
                               // (the "map" reader: [kMinCoverageStep, 10000]; below: Error(kLimit))
  bool operator==(const MapQualityOptions&) const = default;
};

inline constexpr double kMinCoverageStep = 0.01;  // d.u.: bounds the number of wall samples

// Reads an experiment's optional "map" block {"tolerance", "coverage_step", "max_reading"} into
// the options (absent block: keeps them); errors name field + ".key".
void read_map_options(const Json* map, const std::string& field, ProjectionOptions* projection,
                      MapQualityOptions* quality);
// The "map" block of the options, every key: {"tolerance", "coverage_step", "max_reading"}.
Json map_options_to_json(const ProjectionOptions& projection, const MapQualityOptions& quality);

struct MapQuality {
  std::size_t points = 0;  // map points measured
  double mean = 0.0;       // mean distance to the nearest obstacle, d.u. (NaN without points)
  double median = 0.0;     // d.u.
  double p90 = 0.0;        // 90th percentile (nearest rank), d.u.
  double within = 0.0;     // share of points with distance < tolerance, [0, 1]
  double coverage = 0.0;   // share of the wall samples with a point within tolerance, [0, 1]
  Json to_json() const;
};

// Validates the options (Error naming "map.<field>"), then measures.
MapQuality map_quality(const MapGeometry& g, const MapPoints& points, const MapQualityOptions& options = {});

// Nearest-rank percentile q in [0, 100] of values (copied, partially sorted); NaN when empty.
double percentile(std::vector<double> values, double q);

}  // namespace rcnav::exp

// ---- shared by the map and path kinds: map arrays for result documents and figures -------------
namespace rcnav::exp {

// {"x": [...], "y": [...]} of at most max_points points (every k-th point), compacted
Json points_json(const MapPoints& points, std::size_t max_points = 3000);
// the geometry's outlines as one NaN-separated polyline {"x": [...], "y": [...]} (circles as
// 24-gons), for plots
Json geometry_json(const MapGeometry& g);
// reads {"x": [...], "y": [...]} (nulls become NaN) back into two vectors
void xy_from_json(const Json& j, std::vector<double>* x, std::vector<double>* y);

// Figure pieces of the map and path kinds: the walls (grey outline of geometry_json), a cloud of
// projected sensor readings (small translucent dots) from {"x", "y"}, and the plot options of a
// world map (equal aspect, 560 x 560, x/y in distance units).
Series map_walls_series(const Json& geometry);
Series map_points_series(const Json& xy, const std::string& label, const std::string& colour);
PlotOptions map_plot_options(const std::string& title);

// The first `train` samples of one sequence cut into `folds` contiguous training runs (fold f =
// run f, run_id f), each from a zero state with its own washout.
std::vector<esn::TrainingRun> training_segments(const esn::SequenceView& seq, int train, int washout, int folds);
// Trains the readouts teacher-forced on the first `train` samples of seq (training_segments, one
// per CV fold of the readout, 1 without a λ grid), keeping each run's final training state: the
// map test and the dream continue from x(train). Polls rc.cancel.
std::vector<esn::TrainedReadout> train_from_start(const esn::TrainOptions& readout, const esn::SequenceView& seq,
                                                  int train, int washout, const std::vector<esn::Reservoir>& res,
                                                  const RunContext& rc);
// summary() (experiment.h) of the finite values, plus "non_finite": how many were dropped
Json summary_finite(const std::vector<double>& v);
// index of the median of v (non-finite values sort last; lower median; stable), 0 when empty
std::size_t median_index(const std::vector<double>& v);
// v, or null when it is not finite (a per-run entry of a result document)
Json finite_or_null(double v);
// value(k) for k = 0 .. runs - 1
template <class F>
std::vector<double> per_run_values(std::size_t runs, F value) {
  std::vector<double> v(runs);
  for (std::size_t k = 0; k < runs; ++k) v[k] = value(k);
  return v;
}

}  // namespace rcnav::exp

// ---- path metrics (the path kind) --------------------------------------------------------------
namespace rcnav::exp {

// Visits of a path to targets: a visit is a step within `radius` of a target (the first target in
// the list that is close enough); consecutive visits to the same target are merged.
struct VisitStats {
  std::vector<int> sequence;  // visited target indices, in order
  int distinct = 0;           // how many different targets occur
  int period = 0;             // smallest p in [2, max_period] with sequence[i] == sequence[i + p]
                              // for every i and at least 2p visits; 0 when none
};
// x, y: n positions (d.u.; non-finite positions are skipped); max_period 0 = targets.size()
// (a cycle that revisits a target, e.g. left, stem, right, stem, needs a longer period)
VisitStats target_visits(const double* x, const double* y, std::size_t n, const std::vector<sim::Vec2>& targets,
                         double radius, std::size_t max_period = 0);
// first index i with err[i] > threshold or err[i] not finite; n when there is none
std::size_t first_exceed(const double* err, std::size_t n, double threshold);

}  // namespace rcnav::exp
