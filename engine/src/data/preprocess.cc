// preprocess.cc — noise, resampling, decimation, pose normalisation, splits and matrices.
#include "rcnav/data/preprocess.h"

#include <algorithm>
#include <charconv>
#include <map>
#include <numeric>

#include "rcnav/core/context.h"
#include "rcnav/core/error.h"
#include "rcnav/core/size_check.h"
#include "rcnav/core/text.h"
#include "rcnav/core/rng.h"
#include "rcnav/data/channels.h"
#include "rcnav/data/dataset_io.h"

namespace rcnav::data {

namespace {

constexpr double kPi = 3.14159265358979323846;

// runs fn(begin, end) over row blocks, on the context when there is one
template <class Fn>
void for_row_blocks(std::size_t rows, ExecutionContext* ctx, Fn&& fn) {
  constexpr std::size_t kBlock = 1024;
  if (ctx == nullptr || ctx->threads() <= 1 || rows <= kBlock) {
    fn(std::size_t{0}, rows);
    return;
  }
  const std::size_t blocks = (rows + kBlock - 1) / kBlock;
  ctx->parallel_for(blocks, [&](std::size_t b) { fn(b * kBlock, std::min(rows, (b + 1) * kBlock)); });
}

void copy_meta(const Dataset& from, Dataset& to) {
  to.environment = from.environment;
  to.seed = from.seed;
  to.robot = from.robot;
  to.sample_period = from.sample_period;
}

void reserve_rows(Dataset& d, std::size_t n) {
  d.distance.reserve(n * kSensors);
  d.colour.reserve(n * kSensors);
  d.contact.reserve(n * kSensors);
  for (auto* v : {&d.actuator, &d.x, &d.y, &d.heading}) v->reserve(n);
  for (auto* v : {&d.location, &d.target, &d.episode}) v->reserve(n);
}

// appends rows [b, e) of src to dst
void append_rows(const Dataset& src, std::size_t b, std::size_t e, Dataset& dst) {
  auto app = [&](const auto& s, auto& d, std::size_t w) {
    d.insert(d.end(), s.begin() + static_cast<std::ptrdiff_t>(b * w), s.begin() + static_cast<std::ptrdiff_t>(e * w));
  };
  app(src.distance, dst.distance, kSensors);
  app(src.colour, dst.colour, kSensors);
  app(src.contact, dst.contact, kSensors);
  app(src.actuator, dst.actuator, 1);
  app(src.x, dst.x, 1);
  app(src.y, dst.y, 1);
  app(src.heading, dst.heading, 1);
  app(src.location, dst.location, 1);
  app(src.target, dst.target, 1);
  app(src.episode, dst.episode, 1);
}

void check_factor(const std::string& field, int v) {
  if (v < 1) throw Error(field, "must be an integer >= 1");
}

}  // namespace

double wrap_angle(double a) {
  if (a > -kPi && a <= kPi) return a;
  double r = std::fmod(a + kPi, 2.0 * kPi);
  if (r <= 0.0) r += 2.0 * kPi;
  return r - kPi;
}

// ---- sensor noise ------------------------------------------------------------------------------

SensorNoiseOptions sensor_noise_options_from_json(const Json& j, const std::string& path) {
  SensorNoiseOptions o;
  JsonReader r(j, path);
  r.get("distance_sigma", o.distance_sigma);
  r.get("colour_sigma", o.colour_sigma);
  r.get("contact_sigma", o.contact_sigma);
  r.get("clip", o.clip);
  std::uint64_t seed = 0;
  if (r.get("seed", seed)) o.seed = seed;
  r.get("first_step", o.first_step);
  r.finish();
  check_nonnegative(r.field("distance_sigma"), o.distance_sigma);
  check_nonnegative(r.field("colour_sigma"), o.colour_sigma);
  check_nonnegative(r.field("contact_sigma"), o.contact_sigma);
  return o;
}

void add_sensor_noise(Dataset& ds, const SensorNoiseOptions& o, ExecutionContext* ctx) {
  validate_dataset(ds);
  for (auto [name, v] : {std::pair{"distance_sigma", o.distance_sigma}, {"colour_sigma", o.colour_sigma},
                         {"contact_sigma", o.contact_sigma}}) {
    check_finite(name, v);
    check_nonnegative(name, v);
  }
  const std::uint64_t seed = o.seed.value_or(ds.seed);
  const auto robot = static_cast<std::uint64_t>(ds.robot);
  struct Group {
    std::vector<double>* values;
    double sigma;
    std::uint64_t stream;
  };
  const Group groups[] = {{&ds.distance, o.distance_sigma, kStreamDistanceNoise},
                          {&ds.colour, o.colour_sigma, kStreamColourNoise},
                          {&ds.contact, o.contact_sigma, kStreamContactNoise}};
  for (const Group& g : groups) {
    if (g.sigma == 0.0 && !o.clip) continue;
    double* v = g.values->data();
    for_row_blocks(ds.steps(), ctx, [&](std::size_t b, std::size_t e) {
      for (std::size_t t = b; t < e; ++t) {
        double* row = v + t * kSensors;
        if (g.sigma != 0.0) {
          RngStream rng(make_key(seed, g.stream, robot, o.first_step + t));
          for (int j = 0; j < kSensors; ++j) row[j] += g.sigma * rng.normal();
        }
        if (o.clip)
          for (int j = 0; j < kSensors; ++j) row[j] = std::clamp(row[j], 0.0, 1.0);
      }
    });
  }
}

// ---- resampling and decimation -----------------------------------------------------------------

DatasetResampleOptions resample_options_from_json(const Json& j, const std::string& path) {
  DatasetResampleOptions o;
  JsonReader r(j, path);
  r.get("p", o.p);
  r.get("q", o.q);
  r.get("per_episode", o.per_episode);
  r.get("unwrap_heading", o.unwrap_heading);
  r.get("half_length_factor", o.filter.half_length_factor);
  r.get("kaiser_beta", o.filter.kaiser_beta);
  std::string filter = "matlab";
  r.get("filter", filter);
  r.finish();
  if (filter == "causal") o.causal = true;
  else if (filter != "matlab") throw Error(r.field("filter"), "must be \"matlab\" or \"causal\", got \"" + printable(filter) + "\"");
  if (o.causal && o.p != 1) throw Error(r.field("p"), "the causal filter only downsamples (p = 1)");
  check_factor(r.field("p"), o.p);
  check_factor(r.field("q"), o.q);
  check_factor(r.field("half_length_factor"), o.filter.half_length_factor);
  check_cap(r.field("p"), o.p, DatasetResampleOptions::kMaxResampleFactor);
  check_cap(r.field("q"), o.q, DatasetResampleOptions::kMaxResampleFactor);
  check_cap(r.field("half_length_factor"), o.filter.half_length_factor, DatasetResampleOptions::kMaxHalfLengthFactor);
  // the filter itself (resample.h: 2·n·max(p, q)/gcd + 1 taps), before anything designs it
  const long long m = std::max(o.p, o.q) / std::gcd(o.p, o.q);
  if (static_cast<long long>(o.filter.half_length_factor) * m > DatasetResampleOptions::kMaxResampleHalfTaps)
    throw Error(ErrorCode::kLimit, r.field(o.q >= o.p ? "q" : "p"),
                "the filter would have more than 2^25 taps (half_length_factor x max(p, q) / gcd(p, q) > 2^24)");
  check_finite(r.field("kaiser_beta"), o.filter.kaiser_beta);
  check_nonnegative(r.field("kaiser_beta"), o.filter.kaiser_beta);
  return o;
}

namespace {
// out[j] = mean of the q rows of x ending at row q·j (fewer at the start), column by column
void causal_mean(const double* x, std::size_t rows, std::size_t cols, std::size_t q, double* out) {
  for (std::size_t j = 0, m = resample_length(rows, 1, static_cast<int>(q)); j < m; ++j) {
    const std::size_t end = j * q + 1, begin = end >= q ? end - q : 0;
    for (std::size_t c = 0; c < cols; ++c) {
      double s = 0.0;
      for (std::size_t t = begin; t < end; ++t) s += x[t * cols + c];
      out[j * cols + c] = s / static_cast<double>(end - begin);
    }
  }
}
}  // namespace

Dataset resample_dataset(const Dataset& ds, const DatasetResampleOptions& o, ExecutionContext* ctx) {
  validate_dataset(ds);
  check_factor("p", o.p);
  check_factor("q", o.q);
  if (o.causal && o.p != 1) throw Error("p", "the causal filter only downsamples (p = 1)");
  const Resampler rs(o.p, o.q, o.causal ? ResampleOptions{1, 0.0} : o.filter);
  // one channel block through the chosen filter
  auto filter = [&](const double* x, std::size_t rows, std::size_t cols, double* y) {
    if (o.causal) causal_mean(x, rows, cols, static_cast<std::size_t>(rs.q()), y);
    else rs.apply(x, rows, cols, y, ctx);
  };

  std::vector<RowRange> ranges;
  if (o.per_episode) {
    ranges = episode_ranges(ds);
  } else {
    ranges.push_back({0, ds.steps(), -1});
  }
  std::size_t n_out = 0;
  for (const RowRange& r : ranges) n_out += rs.output_length(r.end - r.begin);

  Dataset out;
  copy_meta(ds, out);
  out.sample_period = ds.sample_period * rs.q() / rs.p();
  out.distance.resize(n_out * kSensors);
  out.colour.resize(n_out * kSensors);
  out.contact.resize(n_out * kSensors);
  for (auto* v : {&out.actuator, &out.x, &out.y, &out.heading}) v->resize(n_out);
  for (auto* v : {&out.location, &out.target, &out.episode}) v->resize(n_out);

  std::vector<double> unwrapped;
  std::size_t o0 = 0;  // first output row of the current range
  for (const RowRange& r : ranges) {
    const std::size_t len = r.end - r.begin, m = rs.output_length(len);
    filter(ds.distance.data() + r.begin * kSensors, len, kSensors, out.distance.data() + o0 * kSensors);
    filter(ds.colour.data() + r.begin * kSensors, len, kSensors, out.colour.data() + o0 * kSensors);
    filter(ds.contact.data() + r.begin * kSensors, len, kSensors, out.contact.data() + o0 * kSensors);
    filter(ds.actuator.data() + r.begin, len, 1, out.actuator.data() + o0);
    filter(ds.x.data() + r.begin, len, 1, out.x.data() + o0);
    filter(ds.y.data() + r.begin, len, 1, out.y.data() + o0);
    if (o.unwrap_heading) {
      unwrapped.resize(len);
      if (len) unwrapped[0] = ds.heading[r.begin];
      for (std::size_t t = 1; t < len; ++t)
        unwrapped[t] = unwrapped[t - 1] + wrap_angle(ds.heading[r.begin + t] - ds.heading[r.begin + t - 1]);
      filter(unwrapped.data(), len, 1, out.heading.data() + o0);
      for (std::size_t j = 0; j < m; ++j) out.heading[o0 + j] = wrap_angle(out.heading[o0 + j]);
    } else {
      filter(ds.heading.data() + r.begin, len, 1, out.heading.data() + o0);
    }
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t i = r.begin + rs.centre_index(j);
      out.location[o0 + j] = ds.location[i];
      out.target[o0 + j] = ds.target[i];
      out.episode[o0 + j] = ds.episode[i];
    }
    o0 += m;
  }
  return out;
}

Dataset decimate(const Dataset& ds, const DecimateOptions& o) {
  validate_dataset(ds);
  check_factor("factor", o.factor);
  if (o.phase < 0 || o.phase >= o.factor) throw Error("phase", "must be in [0, factor)");
  Dataset out;
  copy_meta(ds, out);
  out.sample_period = ds.sample_period * o.factor;
  const std::size_t n = ds.steps();
  const std::size_t f = static_cast<std::size_t>(o.factor), ph = static_cast<std::size_t>(o.phase);
  reserve_rows(out, n > ph ? (n - ph + f - 1) / f : 0);
  for (std::size_t t = ph; t < n; t += f) append_rows(ds, t, t + 1, out);
  return out;
}

// ---- pose normalisation ------------------------------------------------------------------------

PoseTransform PoseTransform::from_box(double x_min, double x_max, double y_min, double y_max) {
  for (auto [name, v] : {std::pair{"x_min", x_min}, {"x_max", x_max}, {"y_min", y_min}, {"y_max", y_max}})
    check_finite(name, v);
  if (!(x_max > x_min)) throw Error("x_max", "must be greater than x_min");
  if (!(y_max > y_min)) throw Error("y_max", "must be greater than y_min");
  PoseTransform t;
  t.x_min = x_min;
  t.x_max = x_max;
  t.y_min = y_min;
  t.y_max = y_max;
  return t;
}

PoseTransform PoseTransform::from_data(const Dataset& ds) {
  validate_dataset(ds);
  if (ds.steps() == 0) throw Error("dataset.x", "is empty: no bounds to normalise by");
  auto [xa, xb] = std::minmax_element(ds.x.begin(), ds.x.end());
  auto [ya, yb] = std::minmax_element(ds.y.begin(), ds.y.end());
  if (!(*xb > *xa)) throw Error("dataset.x", "is constant: no range to normalise by");
  if (!(*yb > *ya)) throw Error("dataset.y", "is constant: no range to normalise by");
  return from_box(*xa, *xb, *ya, *yb);
}

double PoseTransform::norm_heading(double h) { return (wrap_angle(h) + kPi) / (2.0 * kPi); }
double PoseTransform::world_heading(double hn) { return wrap_angle(hn * 2.0 * kPi - kPi); }

PoseTransform pose_transform_from_json(const Json& j, const std::string& path) {
  JsonReader r(j, path);
  double x0 = r.required<double>("x_min"), x1 = r.required<double>("x_max");
  double y0 = r.required<double>("y_min"), y1 = r.required<double>("y_max");
  r.finish();
  try {
    return PoseTransform::from_box(x0, x1, y0, y1);
  } catch (const Error& e) {
    throw Error(r.field(e.field()), e.message());
  }
}

// ---- splits ------------------------------------------------------------------------------------

std::vector<int> episode_ids(const Dataset& ds) {
  std::vector<int> ids;
  std::vector<int> seen;  // sorted
  for (std::int32_t e : ds.episode) {
    if (!ids.empty() && ids.back() == e) continue;
    auto it = std::lower_bound(seen.begin(), seen.end(), e);
    if (it != seen.end() && *it == e) continue;
    seen.insert(it, e);
    ids.push_back(e);
  }
  return ids;
}

std::vector<RowRange> episode_ranges(const Dataset& ds) {
  std::vector<RowRange> r;
  const std::size_t n = ds.episode.size();
  for (std::size_t t = 0; t < n;) {
    std::size_t e = t + 1;
    while (e < n && ds.episode[e] == ds.episode[t]) ++e;
    r.push_back({t, e, ds.episode[t]});
    t = e;
  }
  return r;
}

std::vector<EpisodeSplit> kfold_by_episode(const std::vector<int>& episodes, int k, bool shuffle,
                                           std::uint64_t seed) {
  if (k < 2) throw Error("folds", "must be >= 2");
  if (static_cast<std::size_t>(k) > episodes.size())
    throw Error("folds", "is larger than the number of episodes (" + std::to_string(episodes.size()) + ")");
  {
    std::vector<int> s = episodes;
    std::sort(s.begin(), s.end());
    if (std::adjacent_find(s.begin(), s.end()) != s.end()) throw Error("episodes", "contains duplicates");
  }
  std::vector<int> order = episodes;
  if (shuffle) {
    RngStream rng(make_key(seed, kStreamFoldShuffle));
    for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.below(i)]);
  }
  const std::size_t n = order.size(), kk = static_cast<std::size_t>(k);
  std::vector<EpisodeSplit> folds(kk);
  for (std::size_t f = 0; f < kk; ++f) {
    const std::size_t b = f * n / kk, e = (f + 1) * n / kk;
    for (std::size_t i = 0; i < n; ++i) (i >= b && i < e ? folds[f].test : folds[f].train).push_back(order[i]);
  }
  return folds;
}

Dataset slice_rows(const Dataset& ds, std::size_t begin, std::size_t end) {
  validate_dataset(ds);
  if (end == kAllRows) end = ds.steps();
  if (end > ds.steps()) throw Error("end", "is past the last row (" + std::to_string(ds.steps()) + ")");
  if (begin > end) throw Error("begin", "is after end");
  Dataset out;
  copy_meta(ds, out);
  reserve_rows(out, end - begin);
  append_rows(ds, begin, end, out);
  return out;
}

Dataset select_episodes(const Dataset& ds, const std::vector<int>& episodes) {
  validate_dataset(ds);
  std::map<int, std::vector<RowRange>> by_id;
  for (const RowRange& r : episode_ranges(ds)) by_id[r.episode].push_back(r);
  Dataset out;
  copy_meta(ds, out);
  std::size_t n = 0;
  for (std::size_t i = 0; i < episodes.size(); ++i) {
    auto it = by_id.find(episodes[i]);
    if (it == by_id.end())
      throw Error(index_field("episodes", i), "episode " + std::to_string(episodes[i]) + " is not in the dataset");
    for (const RowRange& r : it->second) n += r.end - r.begin;
  }
  reserve_rows(out, n);
  for (int id : episodes)
    for (const RowRange& r : by_id[id]) append_rows(ds, r.begin, r.end, out);
  return out;
}

StepSplit split_steps(const Dataset& ds, std::size_t n_train, std::size_t n_test, std::size_t offset) {
  if (n_train == 0) throw Error("train_steps", "must be >= 1");
  if (offset + n_train + n_test > ds.steps())
    throw Error("test_steps", "offset + train_steps + test_steps = " + std::to_string(offset + n_train + n_test) +
                                  " exceeds the dataset's " + std::to_string(ds.steps()) + " rows");
  StepSplit s;
  s.train = {offset, offset + n_train, -1};
  s.test = {offset + n_train, offset + n_train + n_test, -1};
  return s;
}

// ---- faulty sensors ----------------------------------------------------------------------------

std::vector<int> choose_broken_sensors(int k, std::uint64_t seed, std::uint64_t run) {
  if (k < 0 || k > kSensors) throw Error("broken_sensors", "must be in [0, 17]");
  std::vector<int> all(kSensors);
  std::iota(all.begin(), all.end(), 0);
  RngStream rng(make_key(seed, kStreamBrokenSensors, run));
  // partial Fisher–Yates: the first k entries are a uniform k-subset
  for (int i = 0; i < k; ++i) std::swap(all[i], all[i + rng.below(kSensors - i)]);
  std::vector<int> pick(all.begin(), all.begin() + k);
  std::sort(pick.begin(), pick.end());
  return pick;
}

void mask_sensors(Dataset& ds, const std::vector<int>& sensors, std::size_t begin, std::size_t end, double value) {
  validate_dataset(ds);
  if (end == kAllRows) end = ds.steps();
  if (end > ds.steps()) throw Error("end", "is past the last row (" + std::to_string(ds.steps()) + ")");
  if (begin > end) throw Error("begin", "is after end");
  for (std::size_t i = 0; i < sensors.size(); ++i)
    if (sensors[i] < 0 || sensors[i] >= kSensors) throw Error(index_field("sensors", i), "must be in [0, 16]");
  for (std::size_t t = begin; t < end; ++t)
    for (int s : sensors) ds.distance[t * kSensors + s] = value;
}

// ---- matrices ----------------------------------------------------------------------------------

namespace {

enum class Kind {
  kSensor, kActuator, kX, kY, kHeading, kXn, kYn, kHn, kSin, kCos,
  kLocation, kTarget, kEpisode, kLocationOneHot, kTargetOneHot
};

struct Column {
  Kind kind;
  int group = 0;  // kSensor: 0 distance, 1 colour, 2 contact
  int index = 0;  // sensor or one-hot label
};

int max_label(const std::vector<std::int32_t>& v) {
  int m = -1;
  for (std::int32_t x : v) m = std::max(m, static_cast<int>(x));
  return m;
}

// The columns of the named channels and their names. One-hot widths come from the options, or
// (when 0) from the labels of `ds`; without a dataset a width of 0 is an error.
std::vector<Column> resolve_channels(const std::vector<std::string>& channels, const ChannelMatrixOptions& o,
                                     const Dataset* ds, std::vector<std::string>& names) {
  if (o.num_locations < 0) throw Error("num_locations", "must be >= 0");
  if (o.num_targets < 0) throw Error("num_targets", "must be >= 0");
  std::vector<Column> cols;
  auto add = [&](Column c, std::string name) {
    cols.push_back(c);
    names.push_back(std::move(name));
  };
  for (std::size_t ci = 0; ci < channels.size(); ++ci) {
    const std::string& c = channels[ci];
    const std::string field = index_field("channels", ci);
    int sensor = -1;
    const Channel* ch = find_channel(c, &sensor);  // the registry, rcnav/data/channels.h
    if (!ch) {
      bool per_sensor = false;  // a per-sensor form with a bad index ("colour_17")
      for (const Channel& g : data::channels())
        per_sensor = per_sensor || (g.per_sensor && c.rfind(std::string(g.name) + "_", 0) == 0);
      throw Error(field, "unknown channel '" + c + "'" +
                             (per_sensor ? " (sensor index must be 0..16)" : " (known: " + channel_list() + ")"));
    }
    if (ch->needs_pose && !o.pose) throw Error(field, "'" + c + "' needs a pose normalisation (options.pose)");
    switch (ch->id) {
      case ChannelId::kDistance:
      case ChannelId::kColour:
      case ChannelId::kContact: {
        const int g = static_cast<int>(ch->id) - static_cast<int>(ChannelId::kDistance);
        if (sensor >= 0) add({Kind::kSensor, g, sensor}, c);
        else
          for (int j = 0; j < kSensors; ++j) add({Kind::kSensor, g, j}, c + "_" + std::to_string(j));
        break;
      }
      case ChannelId::kActuator: add({Kind::kActuator}, c); break;
      case ChannelId::kX: add({Kind::kX}, c); break;
      case ChannelId::kY: add({Kind::kY}, c); break;
      case ChannelId::kHeading: add({Kind::kHeading}, c); break;
      case ChannelId::kXNorm: add({Kind::kXn}, c); break;
      case ChannelId::kYNorm: add({Kind::kYn}, c); break;
      case ChannelId::kHeadingNorm: add({Kind::kHn}, c); break;
      case ChannelId::kPoseNorm:
        add({Kind::kXn}, "x_norm");
        add({Kind::kYn}, "y_norm");
        add({Kind::kHn}, "heading_norm");
        break;
      case ChannelId::kHeadingSin: add({Kind::kSin}, c); break;
      case ChannelId::kHeadingCos: add({Kind::kCos}, c); break;
      case ChannelId::kLocation: add({Kind::kLocation}, c); break;
      case ChannelId::kTarget: add({Kind::kTarget}, c); break;
      case ChannelId::kEpisode: add({Kind::kEpisode}, c); break;
      case ChannelId::kLocationOneHot:
      case ChannelId::kTargetOneHot: {
        const bool loc = ch->id == ChannelId::kLocationOneHot;
        int width = loc ? o.num_locations : o.num_targets;
        if (ds) {
          int mx = max_label(loc ? ds->location : ds->target);
          if (width == 0) width = mx + 1;
          else if (mx >= width)
            throw Error(loc ? "num_locations" : "num_targets",
                        "is " + std::to_string(width) + " but the data holds label " + std::to_string(mx));
        }
        if (width == 0)
          throw Error(field, "'" + c + "': " + (ds ? "the data holds no labels" : "no data") + " and no width was given");
        for (int k = 0; k < width; ++k)
          add({loc ? Kind::kLocationOneHot : Kind::kTargetOneHot, 0, k}, c + "_" + std::to_string(k));
        break;
      }
    }
  }
  return cols;
}

}  // namespace

std::vector<std::string> channel_columns(const std::vector<std::string>& channels, const ChannelMatrixOptions& options) {
  std::vector<std::string> names;
  resolve_channels(channels, options, nullptr, names);
  return names;
}

ChannelMatrix channel_matrix(const Dataset& ds, const std::vector<std::string>& channels,
                             const ChannelMatrixOptions& o, std::size_t begin, std::size_t end) {
  validate_dataset(ds);
  if (end == kAllRows) end = ds.steps();
  if (end > ds.steps()) throw Error("end", "is past the last row (" + std::to_string(ds.steps()) + ")");
  if (begin > end) throw Error("begin", "is after end");

  ChannelMatrix m;
  const std::vector<Column> cols = resolve_channels(channels, o, &ds, m.column_names);
  const std::vector<double>* const groups[] = {&ds.distance, &ds.colour, &ds.contact};
  m.rows = end - begin;
  m.cols = cols.size();
  m.data.assign(m.rows * m.cols, 0.0);
  const PoseTransform pose = o.pose.value_or(PoseTransform{});
  for (std::size_t t = begin; t < end; ++t) {
    double* row = m.data.data() + (t - begin) * m.cols;
    for (std::size_t k = 0; k < m.cols; ++k) {
      const Column& col = cols[k];
      double v = 0.0;
      switch (col.kind) {
        case Kind::kSensor: v = (*groups[col.group])[t * kSensors + col.index]; break;
        case Kind::kActuator: v = ds.actuator[t]; break;
        case Kind::kX: v = ds.x[t]; break;
        case Kind::kY: v = ds.y[t]; break;
        case Kind::kHeading: v = ds.heading[t]; break;
        case Kind::kXn: v = pose.norm_x(ds.x[t]); break;
        case Kind::kYn: v = pose.norm_y(ds.y[t]); break;
        case Kind::kHn: v = PoseTransform::norm_heading(ds.heading[t]); break;
        case Kind::kSin: v = std::sin(ds.heading[t]); break;
        case Kind::kCos: v = std::cos(ds.heading[t]); break;
        case Kind::kLocation: v = ds.location[t]; break;
        case Kind::kTarget: v = ds.target[t]; break;
        case Kind::kEpisode: v = ds.episode[t]; break;
        case Kind::kLocationOneHot: v = ds.location[t] == col.index ? 1.0 : 0.0; break;
        case Kind::kTargetOneHot: v = ds.target[t] == col.index ? 1.0 : 0.0; break;
      }
      row[k] = v;
    }
  }
  return m;
}

}  // namespace rcnav::data
