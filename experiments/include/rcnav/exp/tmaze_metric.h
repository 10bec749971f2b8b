// rcnav/exp/tmaze_metric.h — the T-maze's effective-trajectory metric (kind "tmaze").
//
// The experiment (experiments/src/tmaze*.cc, presets experiments/tmaze_e{1,2,3}.json) trains a
// reservoir to output the actuator from 17 distance + 17 colour sensors, and judges a prediction
// the way the paper does: both the desired and the predicted actuator sequences are integrated
// into X/Y tracks by constant-speed dead reckoning from the episode's start pose, and a track is
// "effective" when it ends in the correct arm of the T.
//
// Geometry, in the maze frame (origin = the protocol's nominal start position, `forward` = the
// nominal start heading, `left` = forward turned +90°). From the environment's walls:
//   stem_half_width[s]  lateral distance from the origin to the stem wall on side s (ray cast),
//   floor[s], ceiling[s]  forward distance of the floor / ceiling wall of arm s (rays cast from
//                       the arm's goal backwards / forwards along `forward`).
// A point (lateral l, forward f; l > 0 = left) lies in arm s (s = 0 left, 1 right) when
//   sign_s * l > stem_half_width[s]                    (outside the stem, on side s), and
//   floor[s] - tol <= f <= ceiling[s] + tol             (within the arm's band, widened by tol)
// with sign_0 = +1, sign_1 = -1 and tol = ArmOptions::tolerance. A dead-reckoned track ignores
// walls, so a track that turns late or drifts may end outside every arm (end_arm = -1).
//
// Dead reckoning: sample i of an episode carries the actuator a_i (degrees per raw step, the
// resampled channel) and stands for `sample_period` raw steps; it is applied in sub-steps of one
// raw step (heading += a_i, then move `speed` along the heading), so a track of n samples has
// n + 1 points: the start and the pose after each sample.
#pragma once

#include <cstddef>
#include <vector>

#include "rcnav/sim/environment.h"

namespace rcnav::exp::tmaze {

struct MazeFrame {
  sim::Vec2 origin;                 // nominal start position
  sim::Vec2 forward{0.0, 1.0};      // unit vector along the nominal start heading
  sim::Vec2 left{-1.0, 0.0};        // forward turned +90° (counter-clockwise)
  double stem_half_width[2] = {0, 0};  // left [0], right [1]
  double floor[2] = {0, 0};         // forward distance of arm s's floor wall
  double ceiling[2] = {0, 0};       // forward distance of arm s's ceiling wall

  double lateral(sim::Vec2 p) const { return sim::dot(p - origin, left); }
  double along(sim::Vec2 p) const { return sim::dot(p - origin, forward); }
};

// Distance from o along the unit direction d to the first wall of w (kInf when none).
double cast_walls(const sim::World& w, sim::Vec2 o, sim::Vec2 d);

// The frame of a tmaze environment. Error("environment.protocol", ...) when the environment is
// not a two-sided tmaze or a ray finds no wall.
MazeFrame maze_frame(const sim::Environment& env);

struct ArmOptions {
  double tolerance = 75.0;  // d.u. the arm band is widened by, along `forward`, on both sides
  bool operator==(const ArmOptions&) const = default;
};

// 0 = left arm, 1 = right arm, -1 = neither.
int end_arm(const MazeFrame& f, sim::Vec2 p, const ArmOptions& o = {});

struct Track {
  std::vector<double> x, y;  // n + 1 points (the start, then after each sample)
  sim::Vec2 end() const { return {x.back(), y.back()}; }
};

// Integrates n actuator samples (degrees per raw step) from `start`; see the header comment.
Track dead_reckon(const sim::Pose& start, const double* actuator_deg, std::size_t n, double sample_period,
                  double speed);

// A track is effective when it ends in the arm of its episode's side (0 left, 1 right).
inline bool effective(const MazeFrame& f, const Track& t, int side, const ArmOptions& o = {}) {
  return end_arm(f, t.end(), o) == side;
}

}  // namespace rcnav::exp::tmaze
