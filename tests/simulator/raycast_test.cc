// The batched float ray kernel and the robot's sensors against exact scalar references and
// analytic cases; collision handling.
#include <gtest/gtest.h>

#include "rcnav/core/rng.h"
#include "rcnav/sim/robot.h"
#include "rcnav/sim/world.h"

namespace rcnav::sim {
namespace {

World box_world(std::vector<Object> objects = {}) {
  // a 1000 x 1000 square room with a distinct hue per wall
  std::vector<Wall> w = {{{0, 0}, {1000, 0}, 10}, {{1000, 0}, {1000, 1000}, 20},
                         {{1000, 1000}, {0, 1000}, 30}, {{0, 1000}, {0, 0}, 40}};
  return World(w, std::move(objects), {{1, {250, 250}}, {2, {750, 750}}}, {0, 0}, {1000, 1000});
}

void set_ray(RayBatch* r, int j, Vec2 o, Vec2 d, double range) {
  r->ox[j] = static_cast<float>(o.x);
  r->oy[j] = static_cast<float>(o.y);
  r->dx[j] = static_cast<float>(d.x);
  r->dy[j] = static_cast<float>(d.y);
  r->t[j] = static_cast<float>(range);
  r->hue[j] = 0.0f;
}
RayBatch empty_rays() {
  RayBatch r;
  for (int j = 0; j < kRayLanes; ++j) set_ray(&r, j, {0, 0}, {0, 0}, 300);
  return r;
}

TEST(RayCast, KernelMatchesScalarReference) {
  // random segments and rays; the kernel (float) must agree with min over ray_segment (double)
  RngStream rng(make_key(7, 1));
  std::vector<Wall> walls;
  for (int k = 0; k < 37; ++k) {
    Vec2 a{rng.uniform(0, 1000), rng.uniform(0, 1000)};
    Vec2 b = a + Vec2{rng.uniform(-300, 300), rng.uniform(-300, 300)};
    walls.push_back({a, b, 1.0 + k});
  }
  World w(walls, {}, {}, {-1000, -1000}, {2000, 2000});
  for (int trial = 0; trial < 50; ++trial) {
    RayBatch r;
    std::vector<Vec2> o(kRayLanes), d(kRayLanes);
    for (int j = 0; j < kRayLanes; ++j) {
      o[j] = {rng.uniform(0, 1000), rng.uniform(0, 1000)};
      d[j] = unit(rng.uniform(-kPi, kPi));
      set_ray(&r, j, o[j], d[j], 300);
    }
    // use the float-rounded rays in the reference too
    w.cast_walls(&r);
    for (int j = 0; j < kRayLanes; ++j) {
      Vec2 of{static_cast<float>(o[j].x), static_cast<float>(o[j].y)};
      Vec2 df{static_cast<float>(d[j].x), static_cast<float>(d[j].y)};
      double best = 300, hue = 0;
      for (const Wall& s : walls) {
        double t = ray_segment(of, df, s.a, s.b);
        if (t < best) {
          best = t;
          hue = s.hue;
        }
      }
      EXPECT_NEAR(r.t[j], best, 1e-3 * std::max(1.0, best)) << trial << " " << j;
      if (std::abs(r.t[j] - best) < 1e-3) {
        EXPECT_EQ(r.hue[j], hue);
      }
    }
  }
}

TEST(RayCast, ObjectKernelMatchesScalarReference) {
  // random circles and boxes (all visible, sensed) against min over ray_circle / ray_box
  RngStream rng(make_key(7, 2));
  std::vector<Object> objs;
  for (int k = 0; k < 12; ++k) {
    Object o;
    o.hue = 10.0 + k;
    if (k % 2) {
      o.shape = Shape::kCircle;
      o.centre = {rng.uniform(0, 1000), rng.uniform(0, 1000)};
      o.radius = rng.uniform(5, 80);
    } else {
      o.shape = Shape::kBox;
      o.lo = {rng.uniform(0, 900), rng.uniform(0, 900)};
      o.hi = o.lo + Vec2{rng.uniform(5, 100), rng.uniform(5, 100)};
    }
    objs.push_back(o);
  }
  World w = box_world(objs);
  const auto& placed = w.objects();
  for (int trial = 0; trial < 50; ++trial) {
    RayBatch r;
    std::vector<Vec2> o(kRayLanes), d(kRayLanes);
    for (int j = 0; j < kRayLanes; ++j) {
      // origins outside every object (as for a robot's perimeter)
      bool inside;
      do {
        o[j] = {rng.uniform(0, 1000), rng.uniform(0, 1000)};
        inside = false;
        for (const Object& ob : placed)
          inside |= (ob.shape == Shape::kCircle ? point_circle_distance(o[j], ob.centre, ob.radius)
                                                 : point_box_distance(o[j], ob.lo, ob.hi)) < 1.0;
      } while (inside);
      d[j] = unit(rng.uniform(-kPi, kPi));
      set_ray(&r, j, o[j], d[j], 300);
    }
    w.cast_objects(~std::uint64_t{0}, &r);
    for (int j = 0; j < kRayLanes; ++j) {
      Vec2 of{static_cast<float>(o[j].x), static_cast<float>(o[j].y)};
      Vec2 df{static_cast<float>(d[j].x), static_cast<float>(d[j].y)};
      double best = 300, hue = 0;
      for (const Object& ob : placed) {
        double t = ob.shape == Shape::kCircle ? ray_circle(of, df, ob.centre, ob.radius) : ray_box(of, df, ob.lo, ob.hi);
        if (t < best) best = t, hue = ob.hue;
      }
      EXPECT_NEAR(r.t[j], best, 2e-3 * std::max(1.0, best)) << trial << " " << j;
      if (std::abs(r.t[j] - best) < 1e-3) {
        EXPECT_EQ(r.hue[j], hue);
      }
    }
  }
}

TEST(RayCast, StraightAheadAngledCornerOutOfRange) {
  World w = box_world();
  RayBatch r = empty_rays();
  set_ray(&r, 0, {500, 500}, {1, 0}, 600);                      // straight to the east wall
  set_ray(&r, 1, {500, 500}, unit(deg2rad(30)), 1000);          // angled: 500 / cos 30
  set_ray(&r, 2, {900, 900}, unit(deg2rad(45)), 1000);          // into the corner: 100 sqrt 2
  set_ray(&r, 3, {500, 500}, {0, 1}, 300);                      // wall at 500 > range 300
  set_ray(&r, 4, {1000, 500}, {-1, 0}, 300);                    // starts on the east wall, points away
  w.cast_walls(&r);
  EXPECT_NEAR(r.t[0], 500.0, 1e-3);
  EXPECT_EQ(r.hue[0], 20.0f);
  EXPECT_NEAR(r.t[1], 500.0 / std::cos(deg2rad(30)), 1e-3);
  EXPECT_NEAR(r.t[2], 100.0 * std::sqrt(2.0), 1e-3);
  EXPECT_EQ(r.t[3], 300.0f);
  EXPECT_EQ(r.hue[3], 0.0f);
  EXPECT_NEAR(r.t[4], 0.0, 1e-3);  // the wall it starts on counts (t = 0)
  for (int j = 5; j < kRayLanes; ++j) EXPECT_EQ(r.t[j], 300.0f);  // idle lanes never hit
}

TEST(RayCast, ObjectsCircleBoxVisibilityAndSensing) {
  Object circle;
  circle.shape = Shape::kCircle;
  circle.centre = {700, 500};
  circle.radius = 50;
  circle.hue = 100;
  Object box;
  box.shape = Shape::kBox;
  box.lo = {450, 650};
  box.hi = {550, 700};
  box.hue = 200;
  Object ghost = circle;  // controller-only: the sensors do not see it
  ghost.centre = {300, 500};
  ghost.sensed = false;
  World w = box_world({circle, box, ghost});
  RayBatch r = empty_rays();
  set_ray(&r, 0, {500, 500}, {1, 0}, 300);
  set_ray(&r, 1, {500, 500}, {0, 1}, 300);
  set_ray(&r, 2, {500, 500}, {-1, 0}, 600);
  w.cast_walls(&r);
  w.cast_objects(0b111, &r);
  EXPECT_NEAR(r.t[0], 150.0, 1e-4);
  EXPECT_EQ(r.hue[0], 100.0f);
  EXPECT_NEAR(r.t[1], 150.0, 1e-4);
  EXPECT_EQ(r.hue[1], 200.0f);
  EXPECT_NEAR(r.t[2], 500.0, 1e-3);  // through the ghost to the west wall
  EXPECT_EQ(r.hue[2], 40.0f);
  // hidden objects are not seen
  RayBatch h = empty_rays();
  set_ray(&h, 0, {500, 500}, {1, 0}, 300);
  w.cast_walls(&h);
  w.cast_objects(0b110, &h);
  EXPECT_EQ(h.t[0], 300.0f);
}

TEST(Sensors, PerimeterOriginRangeColourContact) {
  World w = box_world();
  RobotParams p;  // radius 15, range 300
  RayBatch scratch;
  SensorFrame f;
  // facing the east wall from 100 d.u.: centre sensor reads (100 - 15) / 300
  Pose pose{900, 500, 0.0};
  sense(w, p, 0, pose, &scratch, &f);
  EXPECT_NEAR(f.distance[8], 85.0 / 300.0, 1e-5);
  EXPECT_NEAR(f.colour[8], 20.0 / 360.0, 1e-7);
  // sensor i at theta_i: perimeter origin (900 + 15 cos, 500 + 15 sin); east wall at x = 1000
  for (int i = 0; i < kSensors; ++i) {
    double th = sensor_angle(i);
    double expect = std::cos(th) > 1e-9 ? (100.0 - 15.0 * std::cos(th)) / std::cos(th) : kInf;
    // other walls are 500 away or more, beyond the range
    double d = std::min(1.0, expect / 300.0);
    EXPECT_NEAR(f.distance[i], d, 1e-4) << i;
    EXPECT_EQ(f.contact[i], 0.0);
    if (d == 1.0) {
      EXPECT_EQ(f.colour[i], 0.0);
    }
  }
  // touching: body 0.5 from the wall -> the front sensors are in contact
  Pose touch{1000 - 15.5, 500, 0.0};
  sense(w, p, 0, touch, &scratch, &f);
  EXPECT_NEAR(f.distance[8], 0.5 / 300.0, 1e-5);
  EXPECT_EQ(f.contact[8], 1.0);
  EXPECT_EQ(f.contact[0], 0.0);   // pointing along the wall
  EXPECT_EQ(f.contact[16], 0.0);
}

TEST(Sensors, NoiseIsClippedAndKeyed) {
  RobotParams p;
  p.distance_noise = 0.2;
  SensorFrame a{}, b{};
  for (int i = 0; i < kSensors; ++i) a.distance[i] = b.distance[i] = i / 16.0;
  RngStream r1(make_key(3, 1, 0, 5)), r2(make_key(3, 1, 0, 5));
  add_sensor_noise(p, r1, &a);
  add_sensor_noise(p, r2, &b);
  bool changed = false;
  for (int i = 0; i < kSensors; ++i) {
    EXPECT_EQ(a.distance[i], b.distance[i]);
    EXPECT_GE(a.distance[i], 0.0);
    EXPECT_LE(a.distance[i], 1.0);
    changed |= a.distance[i] != i / 16.0;
  }
  EXPECT_TRUE(changed);
}

TEST(Collision, BlockedMoveKeepsPositionAndTurns) {
  Object block;
  block.shape = Shape::kBox;
  block.lo = {520, 400};
  block.hi = {560, 600};
  block.hue = 50;
  World w = box_world({block});
  RobotParams p;
  // free move: one speed unit along the new heading
  Pose pose{500, 500, 0.0};
  EXPECT_FALSE(move(w, p, 0, 10.0, &pose));
  EXPECT_NEAR(pose.x, 500 + std::cos(deg2rad(10)), 1e-12);
  EXPECT_NEAR(pose.y, 500 + std::sin(deg2rad(10)), 1e-12);
  // the box (visible) is 20 ahead minus radius 15: the 5th move is refused
  pose = {500, 500, 0.0};
  int moved = 0;
  for (int k = 0; k < 10; ++k) moved += move(w, p, 1, 0.0, &pose) ? 0 : 1;
  EXPECT_EQ(moved, 5);
  EXPECT_NEAR(pose.x, 505.0, 1e-12);
  Pose before = pose;
  EXPECT_TRUE(move(w, p, 1, 15.0, &pose));  // still blocked after turning 15°
  EXPECT_EQ(pose.x, before.x);
  EXPECT_EQ(pose.y, before.y);
  EXPECT_NEAR(pose.heading, deg2rad(15), 1e-12);
  // hidden, the box does not block
  pose = {500, 500, 0.0};
  for (int k = 0; k < 10; ++k) EXPECT_FALSE(move(w, p, 0, 0.0, &pose));
  // walls block too
  pose = {984.5, 500, 0.0};
  EXPECT_TRUE(move(w, p, 0, 0.0, &pose));
}

}  // namespace
}  // namespace rcnav::sim
