// The T-maze's effective-trajectory metric: the maze frame from the walls, the arm a point lies
// in, and dead reckoning of an actuator sequence (definitions in rcnav/exp/tmaze_metric.h).
#include "rcnav/exp/tmaze_metric.h"

#include <algorithm>
#include <cmath>

#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/sim/geometry.h"

namespace rcnav::exp::tmaze {

double cast_walls(const sim::World& w, sim::Vec2 o, sim::Vec2 d) {
  double best = sim::kInf;
  for (const sim::Wall& wall : w.walls()) best = std::min(best, sim::ray_segment(o, d, wall.a, wall.b));
  return best;
}

MazeFrame maze_frame(const sim::Environment& env) {
  const sim::ProtocolParams& p = env.protocol;
  if (p.kind != sim::ProtocolKind::kTMaze || p.sides.size() != 2)
    throw Error("environment.protocol", "the tmaze experiment needs a tmaze environment with two sides");
  MazeFrame f;
  f.origin = {p.start.x, p.start.y};
  f.forward = sim::unit(p.start.heading);
  f.left = {-f.forward.y, f.forward.x};
  const sim::Vec2 right{-f.left.x, -f.left.y}, back{-f.forward.x, -f.forward.y};
  f.stem_half_width[0] = cast_walls(env.world, f.origin, f.left);
  f.stem_half_width[1] = cast_walls(env.world, f.origin, right);
  const auto& objects = env.world.objects();
  for (int s = 0; s < 2; ++s) {
    const int g = p.sides[s].goal;
    if (g < 0 || g >= static_cast<int>(objects.size()))
      throw Error(index_field("environment.protocol.sides", s) + ".goal", "no goal object");
    const sim::Vec2 c = objects[g].centre;
    f.floor[s] = f.along(c) - cast_walls(env.world, c, back);
    f.ceiling[s] = f.along(c) + cast_walls(env.world, c, f.forward);
  }
  for (double v : {f.stem_half_width[0], f.stem_half_width[1], f.floor[0], f.floor[1], f.ceiling[0], f.ceiling[1]})
    if (!std::isfinite(v))
      throw Error("environment.walls", "the T-maze geometry is open: a ray from the start or a goal hits no wall");
  return f;
}

int end_arm(const MazeFrame& f, sim::Vec2 p, const ArmOptions& o) {
  const double l = f.lateral(p), a = f.along(p);
  for (int s = 0; s < 2; ++s) {
    const double sg = s == 0 ? 1.0 : -1.0;
    if (sg * l > f.stem_half_width[s] && a >= f.floor[s] - o.tolerance && a <= f.ceiling[s] + o.tolerance) return s;
  }
  return -1;
}

Track dead_reckon(const sim::Pose& start, const double* a, std::size_t n, double sample_period, double speed) {
  Track t;
  t.x.reserve(n + 1);
  t.y.reserve(n + 1);
  double x = start.x, y = start.y, h = start.heading;
  t.x.push_back(x);
  t.y.push_back(y);
  const long sub = std::max(1L, std::lround(sample_period));
  const double scale = sample_period / static_cast<double>(sub);  // raw steps per sub-step
  const double step = speed * scale;
  for (std::size_t i = 0; i < n; ++i) {
    const double turn = sim::deg2rad(a[i]) * scale;
    for (long k = 0; k < sub; ++k) {
      h += turn;
      x += step * std::cos(h);
      y += step * std::sin(h);
    }
    t.x.push_back(x);
    t.y.push_back(y);
  }
  return t;
}

}  // namespace rcnav::exp::tmaze
