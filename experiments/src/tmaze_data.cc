// The T-maze's data: one robot records the episodes as one stream, the stream is preprocessed
// as a whole (noise, resampling) and cut into episodes (rcnav/exp/tmaze.h).
#include <algorithm>
#include <cmath>
#include <string>

#include "rcnav/core/error.h"
#include "rcnav/exp/tmaze.h"

namespace rcnav::exp::tmaze {

Data prepare_episodes(sim::Environment env, const SimulationConfig& simulation, const PreprocessConfig& pp,
                      std::uint64_t seed, int min_episodes, ExecutionContext& ctx) {
  Data d;
  d.frame = maze_frame(env);
  d.env = std::move(env);
  d.stem_length = cast_walls(d.env.world, d.frame.origin, {-d.frame.forward.x, -d.frame.forward.y}) +
                  0.5 * (d.frame.floor[0] + d.frame.floor[1]);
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

}  // namespace rcnav::exp::tmaze
