// SVG rendering: every wall, object and location is drawn; trajectories and hits are added.
#include "rcnav/sim/svg.h"

#include <gtest/gtest.h>

#include "rcnav/sim/simulation.h"

namespace rcnav::sim {
namespace {

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST(Svg, DrawsWallsObjectsLocations) {
  Environment env = load_environment("e5");
  std::string svg = render_svg(env, {});
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_EQ(count(svg, "<line "), env.world.walls().size());
  EXPECT_EQ(count(svg, "<polygon "), env.world.locations().size());
  EXPECT_EQ(count(svg, "<rect ") - 2, env.world.objects().size());  // minus background and bounds
  EXPECT_NE(svg.find(">30</text>"), std::string::npos);
  EXPECT_EQ(count(svg, "<polyline"), 0u);
  // a wall at world (0, 0) is drawn at the bottom-left (y flipped): y = margin + 1500 * scale
  EXPECT_NE(svg.find("<line x1=\"10.00\" y1=\"760.00\""), std::string::npos);
}

TEST(Svg, TrajectoriesAndHits) {
  Environment env = load_environment("e1");
  ExecutionContext ctx(1);
  SimulateOptions o;
  o.steps = 500;
  o.robots = 2;
  std::vector<Dataset> ds = simulate(env, o, ctx);
  SvgOptions so;
  so.hits = true;
  so.hit_every = 100;
  std::string svg = render_svg(env, {&ds[0], &ds[1]}, so);
  EXPECT_EQ(count(svg, "<polyline"), 2u);
  // hit points: one per sensor with d < 1 on rows 0, 100, ..., 400 of each trajectory
  std::size_t hits = 0;
  for (const Dataset& d : ds)
    for (std::size_t t = 0; t < d.steps(); t += 100)
      for (int i = 0; i < kSensors; ++i) hits += d.distance[t * kSensors + i] < 1.0;
  EXPECT_EQ(count(svg, "r=\"1\"/>"), hits);
  so.scale = 0;
  EXPECT_THROW(render_svg(env, {}, so), Error);
}

}  // namespace
}  // namespace rcnav::sim
