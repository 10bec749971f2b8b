// map_quality: projection of readings, point-to-obstacle distances, map statistics and the path
// metrics, on hand-made cases with closed-form answers.
#include "rcnav/exp/map_quality.h"

#include <cmath>

#include <gtest/gtest.h>

#include "rcnav/core/error.h"
#include "rcnav/sim/robot.h"
#include "rcnav/sim/world.h"

namespace rcnav::exp {
namespace {

MapGeometry one_wall(double x0, double y0, double x1, double y1) {
  MapGeometry g;
  g.segments.push_back({{x0, y0}, {x1, y1}});
  return g;
}

TEST(MapQualityDistance, SegmentInteriorAndEnds) {
  MapGeometry g = one_wall(0, 0, 100, 0);
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {50, 0}), 0.0);
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {30, 7}), 7.0);
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {30, -12.5}), 12.5);
  // beyond an end: distance to the end point, a 3-4-5 triangle
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {103, 4}), 5.0);
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {-6, -8}), 10.0);
  // a slanted wall: the line x + y = 10, point (10, 10) at distance 10 / sqrt(2)
  MapGeometry s = one_wall(0, 10, 10, 0);
  EXPECT_NEAR(distance_to_geometry(s, {10, 10}), 10.0 / std::sqrt(2.0), 1e-12);
}

TEST(MapQualityDistance, CirclesBoxesAndNearest) {
  MapGeometry g;
  g.circles.push_back({{0, 0}, 4});
  g.boxes.push_back({{100, 100}, {110, 120}});
  int k = -1;
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {10, 0}, &k), 6.0);
  EXPECT_EQ(k, 0);
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {1, 0}), 3.0);  // inside: distance to the outline
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {102, 110}, &k), 2.0);  // inside the box, near x = 100
  EXPECT_EQ(k, 1);
  EXPECT_DOUBLE_EQ(distance_to_geometry(g, {113, 124}), 5.0);  // outside the hi corner
  EXPECT_TRUE(std::isinf(distance_to_geometry(MapGeometry{}, {0, 0})));
}

TEST(MapQualityDistance, FromWorldKeepsWallsAndSensedObjects) {
  std::vector<sim::Wall> walls = {{{0, 0}, {10, 0}, 30}, {{0, 0}, {0, 10}, 60}};
  sim::Object seen;
  seen.shape = sim::Shape::kCircle;
  seen.centre = {5, 5};
  seen.radius = 1;
  seen.hue = 90;
  sim::Object hidden = seen;
  hidden.sensed = false;
  sim::Object box;
  box.shape = sim::Shape::kBox;
  box.lo = {2, 2};
  box.hi = {3, 3};
  box.centre = {2.5, 2.5};
  box.hue = 120;
  sim::World w(walls, {seen, hidden, box}, {}, {0, 0}, {10, 10});
  MapGeometry g = MapGeometry::from_world(w);
  EXPECT_EQ(g.segments.size(), 2u);
  EXPECT_EQ(g.circles.size(), 1u);
  EXPECT_EQ(g.boxes.size(), 1u);
}

TEST(MapQualityProjection, ClosedForm) {
  ProjectionOptions o;  // radius 15, range 300, max_reading 0.9
  // rows: pose (0, 0, heading 0) and (100, 50, heading pi/2)
  std::vector<double> r(2 * sim::kSensors, 1.0);
  r[8] = 0.5;                       // ahead: 15 + 150 = 165 along +x
  r[0] = 0.1;                       // rightmost (-90 deg): 45 along -y
  r[16] = 0.95;                     // at range: no point
  r[4] = std::nan("");              // not finite: no point
  r[sim::kSensors + 8] = 0.0;       // ahead at heading pi/2: 15 along +y
  r[sim::kSensors + 16] = -0.2;     // undershoot clamps to 0: leftmost at heading pi/2 -> -x
  r[sim::kSensors + 12] = -0.7;     // below min_reading: dropped
  double px[] = {0, 100}, py[] = {0, 50}, ph[] = {0, sim::kPi / 2};
  MapPoints m = project_readings(r.data(), px, py, ph, 2, o);
  ASSERT_EQ(m.size(), 4u);
  EXPECT_NEAR(m.x[0], 0.0, 1e-9);
  EXPECT_NEAR(m.y[0], -45.0, 1e-9);
  EXPECT_NEAR(m.x[1], 165.0, 1e-9);
  EXPECT_NEAR(m.y[1], 0.0, 1e-9);
  EXPECT_NEAR(m.x[2], 100.0, 1e-9);
  EXPECT_NEAR(m.y[2], 65.0, 1e-9);
  EXPECT_NEAR(m.x[3], 85.0, 1e-9);
  EXPECT_NEAR(m.y[3], 50.0, 1e-9);
  o.every = 2;
  EXPECT_EQ(project_readings(r.data(), px, py, ph, 2, o).size(), 2u);
}

// The simulator's own sensing, projected back, lands on the walls it hit.
TEST(MapQualityProjection, SimulatedReadingsLieOnTheWalls) {
  std::vector<sim::Wall> walls = {{{0, 0}, {400, 0}, 30},
                                  {{400, 0}, {400, 300}, 60},
                                  {{400, 300}, {0, 300}, 90},
                                  {{0, 300}, {0, 0}, 120},
                                  {{150, 100}, {250, 180}, 150}};
  sim::World w(walls, {}, {}, {0, 0}, {400, 300});
  sim::RobotParams rp;
  MapGeometry g = MapGeometry::from_world(w);
  std::vector<double> readings, px, py, ph;
  sim::RayBatch rays;
  const sim::Pose poses[] = {{60, 60, 0.3}, {300, 200, -2.0}, {80, 250, 1.9}, {350, 40, 3.0}};
  for (const auto& p : poses) {
    sim::SensorFrame f;
    sim::sense(w, rp, 0, p, &rays, &f);
    readings.insert(readings.end(), f.distance, f.distance + sim::kSensors);
    px.push_back(p.x);
    py.push_back(p.y);
    ph.push_back(p.heading);
  }
  ProjectionOptions o;
  o.radius = rp.radius;
  o.range = rp.range;
  o.max_reading = 0.999;
  MapPoints m = project_readings(readings.data(), px.data(), py.data(), ph.data(), px.size(), o);
  ASSERT_GT(m.size(), 30u);
  for (std::size_t i = 0; i < m.size(); ++i) EXPECT_LT(distance_to_geometry(g, {m.x[i], m.y[i]}), 0.05) << i;
  MapQuality q = map_quality(g, m);
  EXPECT_LT(q.p90, 0.05);
  EXPECT_DOUBLE_EQ(q.within, 1.0);
}

TEST(MapQualityStats, PercentileNearestRank) {
  std::vector<double> v = {10, 9, 8, 7, 6, 5, 4, 3, 2, 1};
  EXPECT_DOUBLE_EQ(percentile(v, 50), 5.0);
  EXPECT_DOUBLE_EQ(percentile(v, 90), 9.0);
  EXPECT_DOUBLE_EQ(percentile(v, 100), 10.0);
  EXPECT_DOUBLE_EQ(percentile(v, 0), 1.0);
  EXPECT_DOUBLE_EQ(percentile({3.0}, 90), 3.0);
  EXPECT_TRUE(std::isnan(percentile({}, 50)));
}

TEST(MapQualityStats, PointsAtKnownDistances) {
  MapGeometry g = one_wall(0, 0, 100, 0);
  MapPoints m;
  for (int i = 0; i < 10; ++i) {  // distances 0, 1, ..., 9 (above and below the wall)
    m.x.push_back(5.0 + 10.0 * i);
    m.y.push_back(i % 2 ? -static_cast<double>(i) : static_cast<double>(i));
  }
  MapQualityOptions o;
  o.tolerance = 5.0;
  o.coverage_step = 10.0;
  MapQuality q = map_quality(g, m, o);
  EXPECT_EQ(q.points, 10u);
  EXPECT_DOUBLE_EQ(q.mean, 4.5);
  EXPECT_DOUBLE_EQ(q.median, 4.0);  // nearest rank: 5th of 10
  EXPECT_DOUBLE_EQ(q.p90, 8.0);     // 9th of 10
  EXPECT_DOUBLE_EQ(q.within, 0.5);  // 0..4 are closer than 5
  // 10 bins of 10 d.u.; the points within tolerance sit over bins 0..4
  EXPECT_DOUBLE_EQ(q.coverage, 0.5);
}

TEST(MapQualityStats, CoverageCountsEachBinOnce) {
  MapGeometry g = one_wall(0, 0, 100, 0);
  g.segments.push_back({{0, 50}, {100, 50}});
  MapPoints m;
  for (int i = 0; i < 20; ++i) {  // 20 points over the first 20 d.u. of wall 0 only
    m.x.push_back(i);
    m.y.push_back(0.5);
  }
  MapQuality q = map_quality(g, m);  // tolerance 10, step 10: 20 bins in all, 2 covered
  EXPECT_DOUBLE_EQ(q.coverage, 2.0 / 20.0);
  EXPECT_DOUBLE_EQ(q.mean, 0.5);
}

TEST(MapQualityStats, EmptyMapAndBadOptions) {
  MapGeometry g = one_wall(0, 0, 100, 0);
  MapQuality q = map_quality(g, MapPoints{});
  EXPECT_EQ(q.points, 0u);
  EXPECT_TRUE(std::isnan(q.mean));
  EXPECT_DOUBLE_EQ(q.coverage, 0.0);
  EXPECT_TRUE(q.to_json()["mean"].is_null());
  MapQualityOptions bad;
  bad.tolerance = 0;
  try {
    map_quality(g, MapPoints{}, bad);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "map.tolerance");
  }
}

TEST(PathMetrics, VisitsAndPeriod) {
  std::vector<sim::Vec2> targets = {{0, 0}, {100, 0}, {0, 100}};
  // a path that goes 0 -> 1 -> 2 -> 0 -> 1 -> 2 -> 0, lingering at each target for 3 steps
  std::vector<double> x, y;
  const int order[] = {0, 1, 2, 0, 1, 2, 0};
  for (int t : order) {
    for (int i = 0; i < 3; ++i) {
      x.push_back(targets[static_cast<std::size_t>(t)].x + i);
      y.push_back(targets[static_cast<std::size_t>(t)].y);
    }
    x.push_back(50);  // between targets, far from all
    y.push_back(50);
  }
  VisitStats v = target_visits(x.data(), y.data(), x.size(), targets, 10.0);
  EXPECT_EQ(v.sequence, (std::vector<int>{0, 1, 2, 0, 1, 2, 0}));
  EXPECT_EQ(v.distinct, 3);
  EXPECT_EQ(v.period, 3);
  // alternating between two targets: period 2
  std::vector<double> ax = {0, 100, 0, 100, 0}, ay = {0, 0, 0, 0, 0};
  EXPECT_EQ(target_visits(ax.data(), ay.data(), 5, targets, 10.0).period, 2);
  // random order: no period; too few visits: no period
  std::vector<double> rx = {0, 100, 0, 0, 100, 0}, ry = {0, 0, 100, 0, 0, 0};
  VisitStats r = target_visits(rx.data(), ry.data(), 6, targets, 10.0);
  EXPECT_EQ(r.sequence, (std::vector<int>{0, 1, 2, 0, 1, 0}));
  EXPECT_EQ(r.period, 0);
  EXPECT_EQ(target_visits(rx.data(), ry.data(), 3, targets, 10.0).period, 0);
  // a cycle that revisits a target (0 1 2 1 0 1 2 1, e.g. left arm, stem, right arm, stem) has
  // period 4: found only when max_period allows it
  std::vector<double> cx, cy;
  for (int t : {0, 1, 2, 1, 0, 1, 2, 1}) {
    cx.push_back(targets[static_cast<std::size_t>(t)].x);
    cy.push_back(targets[static_cast<std::size_t>(t)].y);
  }
  EXPECT_EQ(target_visits(cx.data(), cy.data(), cx.size(), targets, 10.0).period, 0);
  EXPECT_EQ(target_visits(cx.data(), cy.data(), cx.size(), targets, 10.0, 4).period, 4);
  EXPECT_EQ(target_visits(cx.data(), cy.data(), 7, targets, 10.0, 4).period, 0);  // < 2 periods
  // NaN positions are skipped, not visits
  std::vector<double> nx = {std::nan(""), 0}, ny = {0, 0};
  EXPECT_EQ(target_visits(nx.data(), ny.data(), 2, targets, 10.0).sequence, (std::vector<int>{0}));
}

TEST(PathMetrics, FirstExceed) {
  std::vector<double> e = {1, 5, 99, 100, 101, 3};
  EXPECT_EQ(first_exceed(e.data(), e.size(), 100.0), 4u);
  EXPECT_EQ(first_exceed(e.data(), e.size(), 200.0), e.size());
  EXPECT_EQ(first_exceed(e.data(), e.size(), 0.5), 0u);
  std::vector<double> n = {1, std::nan(""), 1};
  EXPECT_EQ(first_exceed(n.data(), n.size(), 100.0), 1u);
}

TEST(PathMetrics, MedianIndexAndFiniteSummary) {
  EXPECT_EQ(median_index({5, 1, 3}), 2u);
  EXPECT_EQ(median_index({4, 3, 2, 1}), 2u);  // lower median: value 2
  EXPECT_EQ(median_index({std::nan(""), 1, 2}), 2u);
  Json s = summary_finite({1.0, 3.0, std::nan("")});
  EXPECT_DOUBLE_EQ(s["mean"].get<double>(), 2.0);
  EXPECT_EQ(s["non_finite"].get<int>(), 1);
  EXPECT_EQ(s["n"].get<int>(), 2);
}

}  // namespace
}  // namespace rcnav::exp
