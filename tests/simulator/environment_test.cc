// Bundled environment files load; malformed or inconsistent files give errors naming the field.
#include "rcnav/sim/environment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>

namespace rcnav::sim {
namespace {

Json bundled_json(const std::string& name) {
  return read_json_file(std::string(RCNAV_ENV_DIR) + "/" + name + ".json");
}

// the field path of the error thrown by parsing j
std::string error_field(const Json& j) {
  try {
    parse_environment(j, "test");
  } catch (const Error& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(Environment, AllBundledLoad) {
  std::vector<std::string> names = bundled_environments();
  std::set<std::string> have(names.begin(), names.end());
  for (const char* n : {"e1", "e2", "e3", "e4", "e4_arms", "e4_cycle", "e4_targets", "e5"}) {
    ASSERT_TRUE(have.count(n)) << n;
    Environment env = load_environment(n);
    EXPECT_EQ(env.name, n);
    EXPECT_FALSE(env.world.walls().empty());
  }
}

TEST(Environment, PaperDimensionsAndProtocols) {
  // T-maze stem lengths 900 / 1500 / 2400, bar 1050 wide; corridor 150
  const std::pair<const char*, double> stems[] = {{"e1", 900}, {"e2", 1500}, {"e3", 2400}};
  for (const auto& [n, stem] : stems) {
    Environment env = load_environment(n);
    EXPECT_EQ(env.protocol.kind, ProtocolKind::kTMaze);
    EXPECT_DOUBLE_EQ(env.world.hi().y - env.world.lo().y, stem + 150) << n;
    EXPECT_DOUBLE_EQ(env.world.hi().x - env.world.lo().x, 1050) << n;
    ASSERT_EQ(env.protocol.sides.size(), 2u);
    // the left cross and goal lie left of the right ones; the cross is controller-only
    const auto& obj = env.world.objects();
    EXPECT_LT(obj[env.protocol.sides[0].goal].centre.x, obj[env.protocol.sides[1].goal].centre.x);
    EXPECT_FALSE(obj[env.protocol.sides[0].cross].sensed);
    EXPECT_TRUE(obj[env.protocol.sides[0].sign].sensed);
  }
  Environment e4 = load_environment("e4");
  EXPECT_EQ(e4.protocol.kind, ProtocolKind::kTargets);
  EXPECT_GE(e4.world.locations().size(), 12u);
  EXPECT_LE(e4.world.locations().size(), 16u);
  // e4_arms (sensitivity variant): e4's walls and locations, targets only at the two arm corners
  Environment e4a = load_environment("e4_arms");
  EXPECT_EQ(e4a.world.walls().size(), e4.world.walls().size());
  EXPECT_EQ(e4a.world.locations().size(), e4.world.locations().size());
  ASSERT_EQ(e4a.protocol.targets.size(), 2u);
  for (int t : e4a.protocol.targets) EXPECT_GT(e4a.world.objects()[t].centre.y, 2400.0);  // in the bar
  EXPECT_EQ(e4.protocol.targets.size(), 3u);
  EXPECT_EQ(e4.protocol.order, TargetOrder::kRandom);  // the default: a random other target
  // e4_cycle (diagnostic variant): e4 with the fixed cycle left arm -> stem -> right arm -> stem
  Environment e4c = load_environment("e4_cycle");
  EXPECT_EQ(e4c.protocol.order, TargetOrder::kCycle);
  EXPECT_EQ(e4c.protocol.targets, (std::vector<int>{0, 2, 1, 2}));
  EXPECT_EQ(e4c.world.walls().size(), e4.world.walls().size());
  EXPECT_EQ(e4c.world.locations().size(), e4.world.locations().size());
  ASSERT_EQ(e4c.world.objects().size(), e4.world.objects().size());
  for (std::size_t k = 0; k < e4.world.objects().size(); ++k) {
    EXPECT_EQ(e4c.world.objects()[k].centre.x, e4.world.objects()[k].centre.x);
    EXPECT_EQ(e4c.world.objects()[k].centre.y, e4.world.objects()[k].centre.y);
  }
  EXPECT_NE(e4c.description.find("diagnostic"), std::string::npos);
  Environment e4t = load_environment("e4_targets");
  EXPECT_EQ(e4t.protocol.targets.size(), e4.protocol.targets.size() + 4);
  EXPECT_GT(e4t.robot.motor_noise_deg, 0.0);
  Environment e5 = load_environment("e5");
  EXPECT_EQ(e5.protocol.kind, ProtocolKind::kExplore);
  EXPECT_GE(e5.world.locations().size(), 30u);
  EXPECT_LT(e5.world.walls().size(), 200u);
  EXPECT_GT(e5.robot.motor_noise_deg, 0.0);
  // two blinking blocks, at locations 8 and 30
  int blinking = 0;
  for (const Object& o : e5.world.objects())
    if (o.blinks) {
      ++blinking;
      int loc = e5.world.nearest_location(o.centre);
      EXPECT_TRUE(loc == 8 || loc == 30) << o.name << " at location " << loc;
    }
  EXPECT_EQ(blinking, 2);
}

// The paper: "each object has a particular color, denoting its respective class". In every bundled
// environment the obstacles (walls and obstacle objects) share one hue, 240; the T-maze road sign
// (the cue, an obstacle-class patch on the wall named by protocol.sides[].sign) has its own, 60;
// each class of target shares one hue of its own: T-maze crosses 120 and goals 300, the targets of
// the targets protocol 120. No hue codes a position.
TEST(Environment, ColoursDenoteTheClass) {
  constexpr double kObstacle = 240, kSign = 60, kCross = 120, kGoal = 300, kTarget = 120;
  for (const std::string& n : bundled_environments()) {
    Environment env = load_environment(n);
    const auto& obj = env.world.objects();
    std::set<int> signs, crosses, goals;
    for (const TMazeSide& t : env.protocol.sides) signs.insert(t.sign), crosses.insert(t.cross), goals.insert(t.goal);
    for (const Wall& w : env.world.walls()) EXPECT_EQ(w.hue, kObstacle) << n;
    for (int k = 0; k < static_cast<int>(obj.size()); ++k) {
      const Object& o = obj[k];
      if (signs.count(k)) EXPECT_EQ(o.hue, kSign) << n << " " << o.name;
      else if (crosses.count(k)) EXPECT_EQ(o.hue, kCross) << n << " " << o.name;
      else if (goals.count(k)) EXPECT_EQ(o.hue, kGoal) << n << " " << o.name;
      else if (o.cls == ObjectClass::kObstacle) EXPECT_EQ(o.hue, kObstacle) << n << " " << o.name;
      else EXPECT_EQ(o.hue, kTarget) << n << " " << o.name;
      // every target object has a role in the protocol
      if (o.cls == ObjectClass::kTarget && env.protocol.kind == ProtocolKind::kTargets)
        EXPECT_NE(std::find(env.protocol.targets.begin(), env.protocol.targets.end(), k), env.protocol.targets.end())
            << n << " " << o.name;
    }
    if (env.protocol.kind == ProtocolKind::kTMaze) EXPECT_EQ(signs.size(), 2u) << n;
  }
}

TEST(Environment, ErrorsNameTheField) {
  const Json base = bundled_json("e1");
  auto with = [&](auto edit) {
    Json j = base;
    edit(j);
    return error_field(j);
  };
  EXPECT_EQ(with([](Json&) {}), "<no error>");
  EXPECT_EQ(with([](Json& j) { j["walls"][3]["x1"] = j["walls"][3]["x0"]; j["walls"][3]["y1"] = j["walls"][3]["y0"]; }),
            "walls[3].x1");  // zero length
  EXPECT_EQ(with([](Json& j) { j["walls"][2]["y1"] = 99999; }), "walls[2].y1");  // outside bounds
  EXPECT_EQ(with([](Json& j) { j["walls"][1]["x0"] = "left"; }), "walls[1].x0");  // wrong type
  EXPECT_EQ(with([](Json& j) { j["walls"][0]["colour"] = 3; }), "walls[0].colour");  // unknown key
  EXPECT_EQ(with([](Json& j) { j["walls"][0]["hue"] = 0; }), "walls[0].hue");  // hue 0 is reserved
  EXPECT_EQ(with([](Json& j) { j["locations"][2]["x"] = -5; }), "locations[2].x");
  EXPECT_EQ(with([](Json& j) { j["locations"][2]["id"] = j["locations"][1]["id"]; }), "locations[2].id");
  EXPECT_EQ(with([](Json& j) { j["protocol"]["sides"][1]["goal"] = 17; }), "protocol.sides[1].goal");
  EXPECT_EQ(with([](Json& j) { j["protocol"]["sides"][0]["cross"] = 0; }), "protocol.sides[0].cross");  // a sign, not a target
  EXPECT_EQ(with([](Json& j) { j["robot"]["range"] = -300; }), "robot.range");
  EXPECT_EQ(with([](Json& j) { j["robot"]["radius"] = 0; }), "robot.radius");
  EXPECT_EQ(with([](Json& j) { j["controller"]["k_front"] = -1; }), "controller.k_front");
  EXPECT_EQ(with([](Json& j) { j["controller"]["gain"] = 1; }), "controller.gain");
  EXPECT_EQ(with([](Json& j) { j["objects"][2]["shape"] = "triangle"; }), "objects[2].shape");
  EXPECT_EQ(with([](Json& j) { j["objects"][2]["r"] = -1; }), "objects[2].r");
  EXPECT_EQ(with([](Json& j) { j["objects"][0]["x1"] = 440; }), "objects[0].x1");  // x1 < x0
  EXPECT_EQ(with([](Json& j) { j["protocol"]["kind"] = "race"; }), "protocol.kind");
  EXPECT_EQ(with([](Json& j) { j["protocol"]["start"]["x"] = 455; }), "protocol.start");  // inside a wall
  EXPECT_EQ(with([](Json& j) { j["protocol"]["balance_block"] = 7; }), "protocol.balance_block");
  EXPECT_EQ(with([](Json& j) { j.erase("walls"); }), "walls");
  EXPECT_EQ(with([](Json& j) { j["bounds"]["x1"] = -1; }), "bounds.x1");

  const Json e4 = bundled_json("e4");
  Json t = e4;
  t["protocol"]["targets"][2] = 9;
  EXPECT_EQ(error_field(t), "protocol.targets[2]");
  t = e4;
  t["protocol"]["targets"] = Json::array({0});
  EXPECT_EQ(error_field(t), "protocol.targets");
  // order: "random" (each object once) or "cycle" (repeats allowed, never adjacent)
  t = e4;
  t["protocol"]["order"] = "shuffle";
  EXPECT_EQ(error_field(t), "protocol.order");
  t["protocol"]["order"] = 3;
  EXPECT_EQ(error_field(t), "protocol.order");  // wrong type
  t["protocol"]["order"] = "random";
  EXPECT_EQ(error_field(t), "<no error>");
  t["protocol"]["targets"] = Json::array({0, 2, 1, 2});
  EXPECT_EQ(error_field(t), "protocol.targets");  // a repeat needs order "cycle"
  t["protocol"]["order"] = "cycle";
  EXPECT_EQ(error_field(t), "<no error>");
  t["protocol"]["targets"] = Json::array({0, 2, 2, 1});
  EXPECT_EQ(error_field(t), "protocol.targets[2]");  // the same target twice in a row
  t["protocol"]["targets"] = Json::array({2, 0, 1, 2});
  EXPECT_EQ(error_field(t), "protocol.targets[0]");  // ... counting the wrap-around
  t = base;  // tmaze: no order
  t["protocol"]["order"] = "cycle";
  EXPECT_EQ(error_field(t), "protocol.order");
  const Json e5 = bundled_json("e5");
  t = e5;
  t["protocol"]["blink"]["max_steps"] = 100;
  EXPECT_EQ(error_field(t), "protocol.blink.max_steps");
}

TEST(Environment, LoadByPathAndUnknownName) {
  EXPECT_NO_THROW(load_environment(std::string(RCNAV_ENV_DIR) + "/e2.json"));
  try {
    load_environment("no_such_env");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_NE(std::string(e.what()).find("e1"), std::string::npos);  // lists the bundled ones
  }
  // a name longer than the file system's NAME_MAX (a description pasted as a name) is a
  // missing environment, not a filesystem_error (found by fuzz_configs)
  for (const std::string& name : {std::string(300, 'x'), std::string(300, 'x') + ".json", "a/" + std::string(300, 'x')}) {
    try {
      load_environment(name);
      FAIL() << name;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kNotFound);
      EXPECT_EQ(e.field(), "env");
    }
  }
}

}  // namespace
}  // namespace rcnav::sim
