// Scalar ray casts and distances against closed forms.
#include "rcnav/sim/geometry.h"

#include <gtest/gtest.h>

namespace rcnav::sim {
namespace {

TEST(Geometry, WrapAngle) {
  EXPECT_DOUBLE_EQ(wrap_angle(0.0), 0.0);
  EXPECT_DOUBLE_EQ(wrap_angle(kPi), kPi);
  EXPECT_DOUBLE_EQ(wrap_angle(-kPi), kPi);  // (-pi, pi]
  EXPECT_NEAR(wrap_angle(3 * kPi + 0.25), -kPi + 0.25, 1e-12);
  EXPECT_NEAR(wrap_angle(-0.5 - 4 * kPi), -0.5, 1e-12);
  EXPECT_NEAR(wrap_angle(deg2rad(370.0)), deg2rad(10.0), 1e-12);
}

TEST(Geometry, RaySegmentStraightAhead) {
  // ray along +x from the origin, wall x = 100 spanning y in [-50, 50]
  EXPECT_DOUBLE_EQ(ray_segment({0, 0}, {1, 0}, {100, -50}, {100, 50}), 100.0);
  // the same wall behind the ray is not hit
  EXPECT_EQ(ray_segment({0, 0}, {-1, 0}, {100, -50}, {100, 50}), kInf);
  // a wall beside the ray's line is missed
  EXPECT_EQ(ray_segment({0, 0}, {1, 0}, {100, 10}, {100, 50}), kInf);
  // parallel
  EXPECT_EQ(ray_segment({0, 0}, {1, 0}, {0, 5}, {100, 5}), kInf);
}

TEST(Geometry, RaySegmentAtAnAngle) {
  // ray at angle a towards the wall x = 100: distance 100 / cos(a), hit height 100 tan(a)
  for (double deg : {-60.0, -30.0, -5.0, 0.0, 20.0, 45.0, 70.0}) {
    double a = deg2rad(deg);
    double t = ray_segment({0, 0}, unit(a), {100, -1000}, {100, 1000});
    EXPECT_NEAR(t, 100.0 / std::cos(a), 1e-9) << deg;
  }
  // slanted wall y = 200 - x, ray straight up from (50, 0): hits at y = 150
  EXPECT_NEAR(ray_segment({50, 0}, {0, 1}, {0, 200}, {200, 0}), 150.0, 1e-12);
}

TEST(Geometry, RayCircle) {
  EXPECT_NEAR(ray_circle({0, 0}, {1, 0}, {100, 0}, 10), 90.0, 1e-12);
  // off-centre by h: t = cx - sqrt(r^2 - h^2)
  EXPECT_NEAR(ray_circle({0, 0}, {1, 0}, {100, 6}, 10), 100.0 - 8.0, 1e-12);
  EXPECT_EQ(ray_circle({0, 0}, {1, 0}, {100, 11}, 10), kInf);
  EXPECT_EQ(ray_circle({0, 0}, {-1, 0}, {100, 0}, 10), kInf);
  EXPECT_EQ(ray_circle({100, 5}, {1, 0}, {100, 0}, 10), 0.0);  // inside
}

TEST(Geometry, RayBox) {
  EXPECT_NEAR(ray_box({0, 0}, {1, 0}, {50, -10}, {60, 10}), 50.0, 1e-12);
  // diagonal ray into the corner region: hits face y = 30 at x = 30 (box x >= 20)
  Vec2 d = unit(deg2rad(45.0));
  EXPECT_NEAR(ray_box({0, 0}, d, {20, 30}, {80, 90}), 30.0 * std::sqrt(2.0), 1e-9);
  EXPECT_EQ(ray_box({0, 0}, {0, 1}, {50, -10}, {60, 10}), kInf);
  EXPECT_EQ(ray_box({55, 0}, {0, 1}, {50, -10}, {60, 10}), 0.0);  // inside
  EXPECT_EQ(ray_box({0, 20}, {1, 0}, {50, -10}, {60, 10}), kInf);  // passes above
}

TEST(Geometry, PointDistances) {
  EXPECT_DOUBLE_EQ(point_segment_distance({5, 3}, {0, 0}, {10, 0}), 3.0);
  EXPECT_DOUBLE_EQ(point_segment_distance({13, 4}, {0, 0}, {10, 0}), 5.0);  // beyond the end
  EXPECT_DOUBLE_EQ(point_circle_distance({0, 0}, {10, 0}, 4), 6.0);
  EXPECT_DOUBLE_EQ(point_circle_distance({10, 1}, {10, 0}, 4), 0.0);
  EXPECT_DOUBLE_EQ(point_box_distance({0, 0}, {3, 4}, {10, 10}), 5.0);
  EXPECT_DOUBLE_EQ(point_box_distance({5, 5}, {3, 4}, {10, 10}), 0.0);
}

}  // namespace
}  // namespace rcnav::sim
