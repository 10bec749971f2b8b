// The T-maze's data: one robot records the episodes as one stream, the stream is preprocessed
// as a whole (noise, resampling) and cut into episodes (rcnav/exp/tmaze.h).
#include <algorithm>
#include <cmath>
#include <string>

#include "rcnav/core/error.h"
#include "rcnav/exp/tmaze.h"

namespace rcnav::exp::tmaze {

double stem_length(const sim::Environment& env, const MazeFrame& f) {
  return cast_walls(env.world, f.origin, {-f.forward.x, -f.forward.y}) + 0.5 * (f.floor[0] + f.floor[1]);
}

Data prepare_episodes(sim::Environment env, const SimulationConfig& simulation, const PreprocessConfig& pp,
                      std::uint64_t seed, int min_episodes, ExecutionContext& ctx) {
  Data d;
  d.frame = maze_frame(env);
  d.env = std::move(env);
  d.stem_length = stem_length(d.env, d.frame);
  data::Dataset raw = simulate_datasets(d.env, simulation, seed, 1, ctx)[0];
  data::Dataset ds = preprocess(raw, pp, seed, ctx);
  d.period = ds.sample_period;
  std::map<int, data::RowRange> raw_ranges;
  for (const data::RowRange& rr : data::episode_ranges(raw)) raw_ranges[rr.episode] = rr;
  const auto& sides = d.env.protocol.sides;
  for (const data::RowRange& rr : data::episode_ranges(ds)) {
    auto it = raw_ranges.find(rr.episode);
    if (it == raw_ranges.end() || rr.end - rr.begin < 3) continue;  // a sliver at a boundary
    if (d.index.count(rr.episode))
      throw Error("preprocessing", "episode " + std::to_string(rr.episode) + " is split in the resampled stream");
    const data::RowRange& raw_rr = it->second;
    Episode e;
    e.id = rr.episode;
    e.rows = static_cast<int>(rr.end - rr.begin);
    e.raw_steps = static_cast<std::int64_t>(raw_rr.end - raw_rr.begin);
    e.u = data::channel_matrix(ds, {"distance", "colour"}, {}, rr.begin, rr.end).data;
    e.y = data::channel_matrix(ds, {"actuator"}, {}, rr.begin, rr.end).data;
    // the raw row at the centre of the episode's first sample, inside the episode
    auto row = static_cast<std::size_t>(std::llround(static_cast<double>(rr.begin) * ds.sample_period));
    row = std::clamp(row, raw_rr.begin, raw_rr.end - 1);
    e.start = {raw.x[row], raw.y[row], raw.heading[row]};
    const int cross = raw.target[raw_rr.begin];
    e.side = cross == sides[0].cross ? 0 : cross == sides[1].cross ? 1 : -1;
    if (e.side < 0) throw Error("environment.protocol", "cannot tell the sign side of episode " + std::to_string(e.id));
    d.index[e.id] = static_cast<int>(d.episodes.size());
    d.episodes.push_back(std::move(e));
  }
  if (static_cast<int>(d.episodes.size()) < min_episodes)
    throw Error("simulation.episodes", "too few usable episodes after preprocessing");
  for (const Episode& e : d.episodes) {
    d.mean_raw_steps += static_cast<double>(e.raw_steps);
    d.mean_rows += e.rows;
  }
  d.mean_raw_steps /= static_cast<double>(d.episodes.size());
  d.mean_rows /= static_cast<double>(d.episodes.size());
  return d;
}

// ---- variants --------------------------------------------------------------------------------------

namespace {

sim::Environment rebuilt(const sim::Environment& env, std::vector<sim::Wall> walls, std::vector<sim::Object> objects,
                         std::vector<sim::Location> locations, const std::string& suffix) {
  sim::Vec2 lo{sim::kInf, sim::kInf}, hi{-sim::kInf, -sim::kInf};
  for (const sim::Wall& w : walls)
    for (const sim::Vec2& p : {w.a, w.b}) {
      lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
      hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
    }
  sim::Environment out = env;
  out.name = env.name + " " + suffix;
  out.world = sim::World(std::move(walls), std::move(objects), std::move(locations), lo, hi);
  return out;
}

// along-the-start-heading extent of the sign of side 0 and the arms' floor
struct SignSpan {
  double begin, end, floor;
};
SignSpan sign_span(const sim::Environment& env, const MazeFrame& f) {
  const sim::Object& s = env.world.objects()[env.protocol.sides[0].sign];
  const double a = f.along(s.shape == sim::Shape::kBox ? s.lo : s.centre);
  const double b = f.along(s.shape == sim::Shape::kBox ? s.hi : s.centre);
  return {std::min(a, b), std::max(a, b), std::min(f.floor[0], f.floor[1])};
}

// the frame's forward with the rounding of cos(90°) removed, so axis-aligned mazes stay exact
sim::Vec2 exact_forward(const MazeFrame& f) {
  auto snap = [](double v) { return std::abs(v) < 1e-12 ? 0.0 : std::abs(std::abs(v) - 1.0) < 1e-12 ? std::copysign(1.0, v) : v; };
  return {snap(f.forward.x), snap(f.forward.y)};
}

sim::Vec2 moved(sim::Vec2 p, const MazeFrame& f, double cut, double delta) {
  return f.along(p) >= cut ? p + delta * exact_forward(f) : p;
}

}  // namespace

double sign_length(const sim::Environment& env) {
  const SignSpan s = sign_span(env, maze_frame(env));
  return s.end - s.begin;
}

sim::Environment without_sign(const sim::Environment& env) {
  maze_frame(env);
  std::vector<sim::Object> objects = env.world.objects();
  for (const sim::TMazeSide& t : env.protocol.sides) objects[t.sign].sensed = false;
  return rebuilt(env, env.world.walls(), std::move(objects), env.world.locations(), "sign removed");
}

sim::Environment with_stem_length(const sim::Environment& env, double length, const std::string& field) {
  const MazeFrame f = maze_frame(env);
  const double now = stem_length(env, f);
  const SignSpan s = sign_span(env, f);
  const double delta = length - now;
  if (!std::isfinite(length) || s.floor + delta < s.end + 150.0)
    throw Error(field, "the stem must reach 150 d.u. past the sign's end (at least " +
                           std::to_string(static_cast<long>(std::ceil(now - s.floor + s.end + 150.0))) + ")");
  const double cut = s.floor - 1e-9;  // the arms' floor and everything beyond it move
  std::vector<sim::Wall> walls = env.world.walls();
  for (sim::Wall& w : walls) w.a = moved(w.a, f, cut, delta), w.b = moved(w.b, f, cut, delta);
  std::vector<sim::Object> objects = env.world.objects();
  for (sim::Object& o : objects) {
    if (f.along(o.centre) < cut) continue;
    o.centre = o.centre + delta * exact_forward(f);
    o.lo = o.lo + delta * exact_forward(f);
    o.hi = o.hi + delta * exact_forward(f);
  }
  std::vector<sim::Location> locations;
  for (sim::Location l : env.world.locations()) {
    if (f.along(l.p) >= cut) l.p = l.p + delta * exact_forward(f);
    else if (f.along(l.p) > s.floor + delta) continue;  // a stem location past the new stem
    locations.push_back(l);
  }
  return rebuilt(env, std::move(walls), std::move(objects), std::move(locations),
                 "stem " + std::to_string(static_cast<long>(std::lround(length))));
}

sim::Environment with_sign_length(const sim::Environment& env, double length, const std::string& field) {
  const MazeFrame f = maze_frame(env);
  const SignSpan s = sign_span(env, f);
  if (!(length > 0.0) || s.begin + length > s.floor - 150.0)
    throw Error(field, "must be > 0 and end 150 d.u. before the arms' floor (at most " +
                           std::to_string(static_cast<long>(s.floor - 150.0 - s.begin)) + ")");
  std::vector<sim::Object> objects = env.world.objects();
  for (const sim::TMazeSide& t : env.protocol.sides) {
    sim::Object& o = objects[t.sign];
    if (o.shape != sim::Shape::kBox) throw Error(field, "the sign '" + o.name + "' is not a box");
    // the box's far end along the start heading moves (axis-aligned frames only: the T-mazes')
    const sim::Vec2 grow = (s.begin + length - s.end) * exact_forward(f);
    if (f.forward.x + f.forward.y > 0) o.hi = o.hi + grow;
    else o.lo = o.lo + grow;
    o.centre = 0.5 * (o.lo + o.hi);
  }
  return rebuilt(env, env.world.walls(), std::move(objects), env.world.locations(),
                 "sign " + std::to_string(static_cast<long>(std::lround(length))));
}

}  // namespace rcnav::exp::tmaze
