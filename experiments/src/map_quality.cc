#include "rcnav/exp/map_quality.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rcnav/core/error.h"
#include "rcnav/exp/common.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/sim/robot.h"

namespace rcnav::exp {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// foot of p on segment [a, b]: parameter s in [0, |b - a|] and the distance
inline double segment_foot(sim::Vec2 p, sim::Vec2 a, sim::Vec2 b, double* s) {
  sim::Vec2 e = b - a;
  double len2 = sim::dot(e, e);
  double u = len2 > 0 ? std::clamp(sim::dot(p - a, e) / len2, 0.0, 1.0) : 0.0;
  sim::Vec2 q = a + u * e;
  *s = u * std::sqrt(len2);
  return sim::norm(p - q);
}

// the four sides of a box, counter-clockwise from lo
inline void box_sides(const MapGeometry::Box& b, sim::Vec2 out[5]) {
  out[0] = b.lo;
  out[1] = {b.hi.x, b.lo.y};
  out[2] = b.hi;
  out[3] = {b.lo.x, b.hi.y};
  out[4] = b.lo;
}

// distance to the outline of element k and the arc-length position of the foot on it
double element_distance(const MapGeometry& g, std::size_t k, sim::Vec2 p, double* s) {
  if (k < g.segments.size()) return segment_foot(p, g.segments[k].a, g.segments[k].b, s);
  k -= g.segments.size();
  if (k < g.circles.size()) {
    const auto& c = g.circles[k];
    sim::Vec2 d = p - c.c;
    double ang = std::atan2(d.y, d.x);
    if (ang < 0) ang += 2.0 * sim::kPi;
    *s = ang * c.r;
    return std::abs(sim::norm(d) - c.r);
  }
  k -= g.circles.size();
  sim::Vec2 v[5];
  box_sides(g.boxes[k], v);
  double best = std::numeric_limits<double>::infinity(), offset = 0.0;
  for (int i = 0; i < 4; ++i) {
    double si = 0;
    double di = segment_foot(p, v[i], v[i + 1], &si);
    if (di < best) {
      best = di;
      *s = offset + si;
    }
    offset += sim::norm(v[i + 1] - v[i]);
  }
  return best;
}

double element_length(const MapGeometry& g, std::size_t k) {
  if (k < g.segments.size()) return sim::norm(g.segments[k].b - g.segments[k].a);
  k -= g.segments.size();
  if (k < g.circles.size()) return 2.0 * sim::kPi * g.circles[k].r;
  k -= g.circles.size();
  const auto& b = g.boxes[k];
  return 2.0 * ((b.hi.x - b.lo.x) + (b.hi.y - b.lo.y));
}
}  // namespace

MapGeometry MapGeometry::from_world(const sim::World& world) {
  MapGeometry g;
  for (const auto& w : world.walls()) g.segments.push_back({w.a, w.b});
  for (const auto& o : world.objects()) {
    if (!o.sensed) continue;
    if (o.shape == sim::Shape::kCircle) g.circles.push_back({o.centre, o.radius});
    else g.boxes.push_back({o.lo, o.hi});
  }
  return g;
}

double distance_to_geometry(const MapGeometry& g, sim::Vec2 p, int* nearest) {
  double best = std::numeric_limits<double>::infinity();
  int arg = -1;
  const std::size_t n = g.size();
  for (std::size_t k = 0; k < n; ++k) {
    double s = 0;
    double d = element_distance(g, k, p, &s);
    if (d < best) {
      best = d;
      arg = static_cast<int>(k);
    }
  }
  if (nearest) *nearest = arg;
  return best;
}

MapPoints project_readings(const double* readings, const double* px, const double* py, const double* ph,
                           std::size_t rows, const ProjectionOptions& o) {
  MapPoints m;
  const std::size_t every = static_cast<std::size_t>(std::max(1, o.every));
  m.x.reserve(rows / every * sim::kSensors / 2 + 1);
  m.y.reserve(rows / every * sim::kSensors / 2 + 1);
  for (std::size_t t = 0; t < rows; t += every) {
    if (!std::isfinite(px[t]) || !std::isfinite(py[t]) || !std::isfinite(ph[t])) continue;
    for (int i = 0; i < sim::kSensors; ++i) {
      double d = readings[t * sim::kSensors + i];
      if (!std::isfinite(d) || d >= o.max_reading || d < o.min_reading) continue;
      d = std::max(d, 0.0);
      double a = ph[t] + sim::sensor_angle(i);
      double r = o.radius + d * o.range;
      m.x.push_back(px[t] + r * std::cos(a));
      m.y.push_back(py[t] + r * std::sin(a));
    }
  }
  return m;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  double rank = std::ceil(q / 100.0 * static_cast<double>(v.size()));
  std::size_t k = static_cast<std::size_t>(std::clamp(rank, 1.0, static_cast<double>(v.size()))) - 1;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

MapQuality map_quality(const MapGeometry& g, const MapPoints& pts, const MapQualityOptions& o) {
  if (!(o.tolerance > 0) || !std::isfinite(o.tolerance)) throw Error("map.tolerance", "must be a positive number");
  if (!(o.coverage_step > 0) || !std::isfinite(o.coverage_step))
    throw Error("map.coverage_step", "must be a positive number");
  if (pts.x.size() != pts.y.size()) throw Error("map.points", "x and y differ in length");
  MapQuality q;
  q.points = pts.size();
  // coverage bins per element
  const std::size_t n = g.size();
  std::vector<std::size_t> first(n + 1, 0);
  for (std::size_t k = 0; k < n; ++k)
    first[k + 1] = first[k] + std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(element_length(g, k) / o.coverage_step)));
  std::vector<std::uint8_t> hit(first[n], 0);

  std::vector<double> dist(pts.size());
  double sum = 0.0;
  std::size_t within = 0;
  for (std::size_t j = 0; j < pts.size(); ++j) {
    sim::Vec2 p{pts.x[j], pts.y[j]};
    double best = std::numeric_limits<double>::infinity(), best_s = 0.0;
    std::size_t arg = 0;
    for (std::size_t k = 0; k < n; ++k) {
      double s = 0;
      double d = element_distance(g, k, p, &s);
      if (d < best) {
        best = d;
        best_s = s;
        arg = k;
      }
    }
    dist[j] = best;
    sum += best;
    if (best < o.tolerance) {
      ++within;
      std::size_t bins = first[arg + 1] - first[arg];
      std::size_t b = std::min(bins - 1, static_cast<std::size_t>(best_s / o.coverage_step));
      hit[first[arg] + b] = 1;
    }
  }
  if (pts.size() == 0 || n == 0) {
    q.mean = q.median = q.p90 = kNaN;
    q.within = 0.0;
    q.coverage = 0.0;
    return q;
  }
  q.mean = sum / static_cast<double>(pts.size());
  q.median = percentile(dist, 50.0);
  q.p90 = percentile(std::move(dist), 90.0);
  q.within = static_cast<double>(within) / static_cast<double>(pts.size());
  std::size_t covered = 0;
  for (auto h : hit) covered += h;
  q.coverage = static_cast<double>(covered) / static_cast<double>(hit.size());
  return q;
}

Json MapQuality::to_json() const {
  Json j = Json::object();
  j["points"] = points;
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  j["mean"] = num(mean);
  j["median"] = num(median);
  j["p90"] = num(p90);
  j["within"] = within;
  j["coverage"] = coverage;
  return j;
}

}  // namespace rcnav::exp

namespace rcnav::exp {

Json points_json(const MapPoints& p, std::size_t max_points) {
  std::size_t step = max_points > 0 && p.size() > max_points ? (p.size() + max_points - 1) / max_points : 1;
  std::vector<double> x, y;
  for (std::size_t i = 0; i < p.size(); i += step) {
    x.push_back(p.x[i]);
    y.push_back(p.y[i]);
  }
  Json j = Json::object();
  j["x"] = compact(x, 5);
  j["y"] = compact(y, 5);
  return j;
}

Json geometry_json(const MapGeometry& g) {
  std::vector<double> x, y;
  auto brk = [&] {
    x.push_back(kNaN);
    y.push_back(kNaN);
  };
  for (const auto& s : g.segments) {
    x.insert(x.end(), {s.a.x, s.b.x});
    y.insert(y.end(), {s.a.y, s.b.y});
    brk();
  }
  for (const auto& c : g.circles) {
    for (int i = 0; i <= 24; ++i) {
      double a = 2.0 * sim::kPi * i / 24.0;
      x.push_back(c.c.x + c.r * std::cos(a));
      y.push_back(c.c.y + c.r * std::sin(a));
    }
    brk();
  }
  for (const auto& b : g.boxes) {
    sim::Vec2 v[5];
    box_sides(b, v);
    for (const auto& q : v) {
      x.push_back(q.x);
      y.push_back(q.y);
    }
    brk();
  }
  Json j = Json::object();
  j["x"] = compact(x, 6);
  j["y"] = compact(y, 6);
  return j;
}

void xy_from_json(const Json& j, std::vector<double>* x, std::vector<double>* y) {
  x->clear();
  y->clear();
  if (!j.is_object() || !j.contains("x") || !j.contains("y")) return;
  for (const auto& v : j["x"]) x->push_back(v.is_number() ? v.get<double>() : kNaN);
  for (const auto& v : j["y"]) y->push_back(v.is_number() ? v.get<double>() : kNaN);
}

Series map_walls_series(const Json& geometry) {
  Series walls;
  walls.label = "walls";
  walls.color = "#888888";
  xy_from_json(geometry, &walls.x, &walls.y);
  return walls;
}

Series map_points_series(const Json& xy, const std::string& label, const std::string& colour) {
  Series s;
  s.label = label;
  s.color = colour;
  s.line = false;
  s.markers = true;
  s.marker_radius = 1.0;
  s.opacity = 0.6;
  xy_from_json(xy, &s.x, &s.y);
  return s;
}

PlotOptions map_plot_options(const std::string& title) {
  PlotOptions o;
  o.title = title;
  o.equal_aspect = true;
  o.xlabel = "x (d.u.)";
  o.ylabel = "y (d.u.)";
  o.width = 560;
  o.height = 560;
  return o;
}

std::vector<esn::TrainingRun> training_segments(const esn::SequenceView& seq, int train, int washout, int folds) {
  std::vector<esn::TrainingRun> runs;
  for (int f = 0; f < folds; ++f) {
    esn::TrainingRun tr;
    tr.seq = seq;
    tr.t_begin = static_cast<int>(static_cast<long long>(train) * f / folds);
    tr.t_end = static_cast<int>(static_cast<long long>(train) * (f + 1) / folds);
    tr.washout = washout;
    tr.fold = f;
    tr.run_id = static_cast<std::uint64_t>(f);
    runs.push_back(tr);
  }
  return runs;
}

std::vector<esn::TrainedReadout> train_from_start(const esn::TrainOptions& readout, const esn::SequenceView& seq,
                                                  int train, int washout, const std::vector<esn::Reservoir>& res,
                                                  const RunContext& rc) {
  const int folds = readout.cv.lambdas.empty() ? 1 : readout.cv.folds;
  esn::TrainOptions topt = readout;
  topt.keep_final_states = true;
  topt.cancel = rc.cancel;
  return esn::train(*rc.ctx, pointers(res), training_segments(seq, train, washout, folds), topt);
}

Json finite_or_null(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

Json summary_finite(const std::vector<double>& v) {
  std::vector<double> f;
  for (double x : v)
    if (std::isfinite(x)) f.push_back(x);
  Json s = summary(f);
  s["non_finite"] = v.size() - f.size();
  return s;
}

std::size_t median_index(const std::vector<double>& v) {
  std::vector<std::size_t> idx(v.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
    double x = std::isfinite(v[a]) ? v[a] : 1e300, y = std::isfinite(v[b]) ? v[b] : 1e300;
    return x < y;
  });
  return idx.empty() ? 0 : idx[(idx.size() - 1) / 2];
}

VisitStats target_visits(const double* x, const double* y, std::size_t n, const std::vector<sim::Vec2>& targets,
                         double radius, std::size_t max_period) {
  VisitStats v;
  if (max_period == 0) max_period = targets.size();
  for (std::size_t t = 0; t < n; ++t) {
    if (!std::isfinite(x[t]) || !std::isfinite(y[t])) continue;
    for (std::size_t k = 0; k < targets.size(); ++k) {
      double dx = x[t] - targets[k].x, dy = y[t] - targets[k].y;
      if (dx * dx + dy * dy <= radius * radius) {
        if (v.sequence.empty() || v.sequence.back() != static_cast<int>(k)) v.sequence.push_back(static_cast<int>(k));
        break;
      }
    }
  }
  std::vector<int> seen(targets.size(), 0);
  for (int s : v.sequence) seen[static_cast<std::size_t>(s)] = 1;
  for (int s : seen) v.distinct += s;
  const std::size_t m = v.sequence.size();
  for (std::size_t p = 2; p <= max_period && v.period == 0; ++p) {
    if (m < 2 * p) break;
    bool ok = true;
    for (std::size_t i = 0; i + p < m && ok; ++i) ok = v.sequence[i] == v.sequence[i + p];
    if (ok) v.period = static_cast<int>(p);
  }
  return v;
}

std::size_t first_exceed(const double* err, std::size_t n, double threshold) {
  for (std::size_t i = 0; i < n; ++i)
    if (!(err[i] <= threshold)) return i;
  return n;
}

void read_map_options(const Json* m, const std::string& field, ProjectionOptions* projection,
                      MapQualityOptions* quality) {
  if (m == nullptr) return;
  JsonReader mr(*m, field);
  mr.get("tolerance", quality->tolerance);
  mr.get("coverage_step", quality->coverage_step);
  mr.get("max_reading", projection->max_reading);
  mr.finish();
  if (!(quality->tolerance > 0) || quality->tolerance > 1e4) throw Error(mr.field("tolerance"), "must be in (0, 10000]");
  if (!(quality->coverage_step > 0) || quality->coverage_step > 1e4)
    throw Error(mr.field("coverage_step"), "must be in (0, 10000]");
  // the step sizes the wall samples (wall length / step of them): a resource bound, like a count
  if (quality->coverage_step < kMinCoverageStep)
    throw Error(ErrorCode::kLimit, mr.field("coverage_step"),
                "must be at least 0.01 d.u. (the wall samples: outline length / coverage_step)");
  if (!(projection->max_reading > 0) || projection->max_reading > 1.5)
    throw Error(mr.field("max_reading"), "must be in (0, 1.5]");
}

Json map_options_to_json(const ProjectionOptions& projection, const MapQualityOptions& quality) {
  return Json{{"tolerance", quality.tolerance},
              {"coverage_step", quality.coverage_step},
              {"max_reading", projection.max_reading}};
}

}  // namespace rcnav::exp
