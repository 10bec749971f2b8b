// Strict loading and validation of environment files.
#include "rcnav/sim/environment.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "rcnav/core/data_dir.h"

namespace rcnav::sim {

const char* protocol_name(ProtocolKind k) {
  switch (k) {
    case ProtocolKind::kTMaze: return "tmaze";
    case ProtocolKind::kTargets: return "targets";
    case ProtocolKind::kExplore: return "explore";
  }
  return "?";
}

const char* target_order_name(TargetOrder o) {
  switch (o) {
    case TargetOrder::kRandom: return "random";
    case TargetOrder::kCycle: return "cycle";
  }
  return "?";
}

namespace {

double read_hue(JsonReader& r, const char* key, double fallback, bool required) {
  double h = fallback;
  if (required) h = r.required<double>(key);
  else r.get(key, h);
  if (!(h > 0.0 && h < 360.0)) throw Error(r.field(key), "hue must be in (0, 360) degrees (0 means 'nothing seen')");
  return h;
}

void check_inside(const std::string& field, double v, double lo, double hi) {
  check_finite(field, v);
  if (v < lo || v > hi) throw Error(field, "lies outside the world bounds");
}

std::vector<JsonReader> array_of_objects(JsonReader& r, const char* key, bool required) {
  std::vector<JsonReader> out;
  const Json* v = required ? &r.require(key) : r.find(key);
  if (v == nullptr) return out;
  std::string f = r.field(key);
  if (!v->is_array()) throw Error(f, "expected an array");
  for (std::size_t i = 0; i < v->size(); ++i) out.emplace_back((*v)[i], index_field(f, i));
  return out;
}

RobotParams read_robot(JsonReader r) {
  RobotParams p;
  r.get("radius", p.radius);
  r.get("speed", p.speed);
  r.get("max_turn_deg", p.max_turn_deg);
  r.get("range", p.range);
  r.get("contact_gap", p.contact_gap);
  r.get("distance_noise", p.distance_noise);
  r.get("colour_noise", p.colour_noise);
  r.get("motor_noise_deg", p.motor_noise_deg);
  r.finish();
  check_positive(r.field("radius"), p.radius);
  check_positive(r.field("speed"), p.speed);
  check_range(r.field("max_turn_deg"), p.max_turn_deg, 0.0, 180.0);
  check_positive(r.field("range"), p.range);
  check_nonnegative(r.field("contact_gap"), p.contact_gap);
  check_nonnegative(r.field("distance_noise"), p.distance_noise);
  check_nonnegative(r.field("colour_noise"), p.colour_noise);
  check_nonnegative(r.field("motor_noise_deg"), p.motor_noise_deg);
  if (p.speed >= p.radius) throw Error(r.field("speed"), "must be smaller than the radius (no tunnelling through walls)");
  return p;
}

ControllerGains read_controller(JsonReader r) {
  ControllerGains g;
  r.get("k_obstacle", g.k_obstacle);
  r.get("k_front", g.k_front);
  r.get("front_half_angle_deg", g.front_half_angle_deg);
  r.get("k_centre", g.k_centre);
  r.get("centre_min_angle_deg", g.centre_min_angle_deg);
  r.get("k_target", g.k_target);
  r.get("target_gate_power", g.target_gate_power);
  r.get("target_bias", g.target_bias);
  r.get("epsilon", g.epsilon);
  r.get("side_width", g.side_width);
  r.get("escape_turn_deg", g.escape_turn_deg);
  r.get("target_range", g.target_range);
  r.get("target_fov_deg", g.target_fov_deg);
  r.get("target_line_of_sight", g.target_line_of_sight);
  r.finish();
  const std::pair<const char*, double> nonneg[] = {
      {"k_obstacle", g.k_obstacle}, {"k_front", g.k_front}, {"k_centre", g.k_centre},
      {"k_target", g.k_target}, {"target_gate_power", g.target_gate_power},
      {"target_bias", g.target_bias}, {"escape_turn_deg", g.escape_turn_deg}};
  for (const auto& [key, v] : nonneg) check_nonnegative(r.field(key), v);
  check_range(r.field("front_half_angle_deg"), g.front_half_angle_deg, 0.0, 90.0);
  check_range(r.field("centre_min_angle_deg"), g.centre_min_angle_deg, 0.0, 90.0);
  check_finite(r.field("epsilon"), g.epsilon);
  check_positive(r.field("side_width"), g.side_width);
  if (!(g.target_range > 0.0)) throw Error(r.field("target_range"), "must be > 0 (leave it out for unlimited range)");
  check_range(r.field("target_fov_deg"), g.target_fov_deg, 0.0, 360.0);
  return g;
}

int read_object_index(const Json& v, const std::string& field, const std::vector<Object>& objects,
                      bool must_be_target) {
  int k = json_as<int>(v, field);
  if (k < 0 || k >= static_cast<int>(objects.size()))
    throw Error(field, "no object with index " + std::to_string(k) + " (there are " +
                           std::to_string(objects.size()) + ")");
  if (must_be_target && objects[k].cls != ObjectClass::kTarget)
    throw Error(field, "object " + std::to_string(k) + " is not of class 'target'");
  return k;
}

}  // namespace

Environment parse_environment(const Json& j, const std::string& name) {
  Environment env;
  JsonReader r(j, "");
  env.name = r.get_or<std::string>("name", name);
  r.get("description", env.description);

  // bounds
  JsonReader b = r.object("bounds");
  Vec2 lo{b.required<double>("x0"), b.required<double>("y0")};
  Vec2 hi{b.required<double>("x1"), b.required<double>("y1")};
  b.finish();
  check_finite(b.field("x0"), lo.x);
  check_finite(b.field("y0"), lo.y);
  if (!(hi.x > lo.x)) throw Error(b.field("x1"), "must be greater than x0");
  if (!(hi.y > lo.y)) throw Error(b.field("y1"), "must be greater than y0");

  double wall_hue = read_hue(r, "wall_hue", 240.0, false);

  std::vector<Wall> walls;
  for (JsonReader& w : array_of_objects(r, "walls", true)) {
    Wall s;
    s.a = {w.required<double>("x0"), w.required<double>("y0")};
    s.b = {w.required<double>("x1"), w.required<double>("y1")};
    s.hue = read_hue(w, "hue", wall_hue, false);
    w.finish();
    check_inside(w.field("x0"), s.a.x, lo.x, hi.x);
    check_inside(w.field("y0"), s.a.y, lo.y, hi.y);
    check_inside(w.field("x1"), s.b.x, lo.x, hi.x);
    check_inside(w.field("y1"), s.b.y, lo.y, hi.y);
    if (norm(s.b - s.a) <= 0.0) throw Error(w.field("x1"), "wall has zero length");
    walls.push_back(s);
  }
  if (walls.empty()) throw Error("walls", "needs at least one wall");

  std::vector<Object> objects;
  for (JsonReader& o : array_of_objects(r, "objects", false)) {
    Object ob;
    ob.name = o.get_or<std::string>("name", "object" + std::to_string(objects.size()));
    std::string shape = o.required<std::string>("shape");
    if (shape == "circle") {
      ob.shape = Shape::kCircle;
      ob.centre = {o.required<double>("x"), o.required<double>("y")};
      ob.radius = o.required<double>("r");
      check_inside(o.field("x"), ob.centre.x, lo.x, hi.x);
      check_inside(o.field("y"), ob.centre.y, lo.y, hi.y);
      check_positive(o.field("r"), ob.radius);
    } else if (shape == "box") {
      ob.shape = Shape::kBox;
      ob.lo = {o.required<double>("x0"), o.required<double>("y0")};
      ob.hi = {o.required<double>("x1"), o.required<double>("y1")};
      check_inside(o.field("x0"), ob.lo.x, lo.x, hi.x);
      check_inside(o.field("y0"), ob.lo.y, lo.y, hi.y);
      check_inside(o.field("x1"), ob.hi.x, lo.x, hi.x);
      check_inside(o.field("y1"), ob.hi.y, lo.y, hi.y);
      if (!(ob.hi.x > ob.lo.x)) throw Error(o.field("x1"), "must be greater than x0");
      if (!(ob.hi.y > ob.lo.y)) throw Error(o.field("y1"), "must be greater than y0");
    } else {
      throw Error(o.field("shape"), "must be 'circle' or 'box', got '" + shape + "'");
    }
    ob.hue = read_hue(o, "hue", 0.0, true);
    std::string cls = o.get_or<std::string>("class", "obstacle");
    if (cls == "obstacle") ob.cls = ObjectClass::kObstacle;
    else if (cls == "target") ob.cls = ObjectClass::kTarget;
    else throw Error(o.field("class"), "must be 'obstacle' or 'target', got '" + cls + "'");
    ob.sensed = ob.cls == ObjectClass::kObstacle;
    ob.blocks = ob.cls == ObjectClass::kObstacle;
    o.get("sensed", ob.sensed);
    o.get("blocks", ob.blocks);
    o.get("visible", ob.visible);
    o.get("blink", ob.blinks);
    o.finish();
    objects.push_back(ob);
  }
  if (objects.size() > static_cast<std::size_t>(kMaxObjects))
    throw Error("objects", "at most " + std::to_string(kMaxObjects) + " objects");

  std::vector<Location> locations;
  std::set<int> ids;
  for (JsonReader& l : array_of_objects(r, "locations", false)) {
    Location loc;
    loc.id = l.required<int>("id");
    loc.p = {l.required<double>("x"), l.required<double>("y")};
    l.finish();
    check_inside(l.field("x"), loc.p.x, lo.x, hi.x);
    check_inside(l.field("y"), loc.p.y, lo.y, hi.y);
    if (!ids.insert(loc.id).second) throw Error(l.field("id"), "duplicate location id " + std::to_string(loc.id));
    locations.push_back(loc);
  }

  env.robot = r.find("robot") ? read_robot(r.object("robot")) : RobotParams{};
  env.controller = r.find("controller") ? read_controller(r.object("controller")) : ControllerGains{};

  // protocol
  ProtocolParams& p = env.protocol;
  JsonReader pr = r.object("protocol");
  std::string kind = pr.required<std::string>("kind");
  if (kind == "tmaze") p.kind = ProtocolKind::kTMaze;
  else if (kind == "targets") p.kind = ProtocolKind::kTargets;
  else if (kind == "explore") p.kind = ProtocolKind::kExplore;
  else throw Error(pr.field("kind"), "must be 'tmaze', 'targets' or 'explore', got '" + kind + "'");
  {
    JsonReader s = pr.object("start");
    p.start.x = s.required<double>("x");
    p.start.y = s.required<double>("y");
    double hd = s.required<double>("heading_deg");
    s.finish();
    check_inside(s.field("x"), p.start.x, lo.x, hi.x);
    check_inside(s.field("y"), p.start.y, lo.y, hi.y);
    check_finite(s.field("heading_deg"), hd);
    p.start.heading = wrap_angle(deg2rad(hd));
  }
  pr.get("start_jitter", p.start_jitter);
  pr.get("heading_jitter_deg", p.heading_jitter_deg);
  pr.get("capture_gap", p.capture_gap);
  check_nonnegative(pr.field("start_jitter"), p.start_jitter);
  check_range(pr.field("heading_jitter_deg"), p.heading_jitter_deg, 0.0, 180.0);
  check_nonnegative(pr.field("capture_gap"), p.capture_gap);
  if (p.kind == ProtocolKind::kTMaze) {
    std::vector<JsonReader> sides = array_of_objects(pr, "sides", true);
    if (sides.size() != 2) throw Error(pr.field("sides"), "needs exactly two sides: [left, right]");
    for (JsonReader& s : sides) {
      TMazeSide t;
      t.sign = read_object_index(s.require("sign"), s.field("sign"), objects, false);
      t.cross = read_object_index(s.require("cross"), s.field("cross"), objects, true);
      t.goal = read_object_index(s.require("goal"), s.field("goal"), objects, true);
      s.finish();
      p.sides.push_back(t);
    }
    pr.get("balance_block", p.balance_block);
    if (p.balance_block < 2 || p.balance_block % 2 != 0)
      throw Error(pr.field("balance_block"), "must be an even number >= 2");
  } else if (p.kind == ProtocolKind::kTargets) {
    const Json& t = pr.require("targets");
    std::string f = pr.field("targets");
    if (!t.is_array()) throw Error(f, "expected an array");
    for (std::size_t i = 0; i < t.size(); ++i)
      p.targets.push_back(read_object_index(t[i], index_field(f, i), objects, true));
    if (p.targets.size() < 2) throw Error(f, "needs at least two targets");
    std::string order = pr.get_or<std::string>("order", "random");
    if (order == "random") p.order = TargetOrder::kRandom;
    else if (order == "cycle") p.order = TargetOrder::kCycle;
    else throw Error(pr.field("order"), "must be 'random' or 'cycle', got '" + order + "'");
    if (p.order == TargetOrder::kRandom) {
      std::set<int> uniq(p.targets.begin(), p.targets.end());
      if (uniq.size() != p.targets.size()) throw Error(f, "lists an object twice (allowed only with order 'cycle')");
    } else {
      // a repeat is allowed, but capturing a target must show another one
      for (std::size_t i = 0; i < p.targets.size(); ++i) {
        std::size_t prev = (i + p.targets.size() - 1) % p.targets.size();
        if (p.targets[i] == p.targets[prev])
          throw Error(index_field(f, i), i == 0 ? "equals the last target (the cycle would repeat it)"
                                                : "equals the target before it");
      }
    }
  }
  if (const Json* bl = pr.find("blink")) {
    JsonReader br(*bl, pr.field("blink"));
    br.get("min_steps", p.blink_min_steps);
    br.get("max_steps", p.blink_max_steps);
    br.finish();
    check_positive(br.field("min_steps"), p.blink_min_steps);
    if (!(p.blink_max_steps >= p.blink_min_steps))
      throw Error(br.field("max_steps"), "must be at least min_steps");
  }
  pr.finish();
  r.finish();

  env.world = World(std::move(walls), std::move(objects), std::move(locations), lo, hi);
  // the start must leave room for the body (checked against walls and visible blocking objects)
  std::uint64_t mask = env.world.initial_visibility();
  for (const TMazeSide& s : p.sides) mask &= ~(std::uint64_t{1} << s.sign);
  if (env.world.clearance(mask, {p.start.x, p.start.y}) < env.robot.radius + p.start_jitter * std::sqrt(2.0))
    throw Error("protocol.start", "the robot (with its start jitter) overlaps a wall or an obstacle");
  return env;
}

// RCNAV_ENV_DIR (the environment variable), the source tree's folder or the installed copy
static std::string bundled_env_dir() { return data_dir("RCNAV_ENV_DIR", RCNAV_ENV_DIR, RCNAV_ENV_INSTALL_DIR); }

Environment load_environment(const std::string& name_or_path) {
  namespace fs = std::filesystem;
  fs::path path(name_or_path);
  bool is_path = name_or_path.find('/') != std::string::npos || path.extension() == ".json";
  if (!is_path) path = fs::path(bundled_env_dir()) / (name_or_path + ".json");
  std::error_code ec;  // a name too long for the file system is a missing file, not an exception
  if (!fs::exists(path, ec)) {
    std::string known;
    for (const std::string& n : bundled_environments()) known += (known.empty() ? "" : ", ") + n;
    throw Error(ErrorCode::kNotFound, "env",
                "no environment '" + name_or_path + "'" + (is_path ? "" : " (bundled: " + known + ")"));
  }
  Json j = read_json_file(path.string());
  return parse_environment(j, path.stem().string());
}

std::vector<std::string> bundled_environments() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(bundled_env_dir(), ec))
    if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace rcnav::sim
