// rcnav/sim/world.h — the static geometry of one environment and the batched ray-cast kernel.
//
// A World is immutable after construction and shared read-only by every robot of a batch
// (engineering-style: immutable model, mutable batch state). It holds
//  * walls: line segments, each with a hue (HSV H in degrees, in (0, 360)); stored twice: as
//    Wall structs and as SoA float arrays (a.x, a.y, b-a, hue), padded to a multiple of
//    kWallPad with degenerate segments that no ray hits, for the vectorised kernel;
//  * objects: circles or axis-aligned boxes with a hue, a class (obstacle / target) and flags
//    (sensed by the sensors or by the controller only, blocking motion, initially visible,
//    blinking). Whether an object is currently shown is per-robot state: a 64-bit mask,
//    bit k = object k (so at most kMaxObjects objects);
//  * labelled locations: points with ids; a robot's location is the nearest one.
//
// The ray kernel works on RayBatch, kRayLanes rays in SoA form; lane j holds origin (ox, oy),
// unit direction (dx, dy), the running nearest distance t (initialise to the range) and the
// hue of that hit (initialise to 0). Lanes past the real rays have d = 0 and never hit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rcnav/sim/geometry.h"

namespace rcnav::sim {

inline constexpr int kMaxObjects = 64;
inline constexpr int kRayLanes = 24;  // >= kSensors, a multiple of 8 floats
inline constexpr int kWallPad = 8;

enum class Shape { kCircle, kBox };
enum class ObjectClass { kObstacle, kTarget };

struct Wall {
  Vec2 a, b;          // end points
  double hue = 0.0;   // degrees, (0, 360)
};

struct Object {
  std::string name;                        // for people and SVG labels
  Shape shape = Shape::kCircle;
  Vec2 centre;                             // circle centre (boxes: computed from lo/hi)
  double radius = 0.0;                     // circle radius
  Vec2 lo, hi;                             // box corners (lo < hi)
  double hue = 0.0;                        // degrees, (0, 360)
  ObjectClass cls = ObjectClass::kObstacle;
  bool sensed = true;                      // seen by the sensors (false: controller only)
  bool blocks = true;                      // blocks the robot's motion
  bool visible = true;                     // shown at the start of a run
  bool blinks = false;                     // toggled on the protocol's blink schedule
};

struct Location {
  int id = 0;  // label shown on maps and written to the dataset
  Vec2 p;
};

struct RayBatch {
  alignas(32) float ox[kRayLanes];
  alignas(32) float oy[kRayLanes];
  alignas(32) float dx[kRayLanes];
  alignas(32) float dy[kRayLanes];
  alignas(32) float t[kRayLanes];
  alignas(32) float hue[kRayLanes];
};

class World {
 public:
  World() = default;
  // Geometry must already be valid (environment.cc validates files); asserts invariants only.
  World(std::vector<Wall> walls, std::vector<Object> objects, std::vector<Location> locations,
        Vec2 lo, Vec2 hi);

  const std::vector<Wall>& walls() const { return walls_; }
  const std::vector<Object>& objects() const { return objects_; }
  const std::vector<Location>& locations() const { return locations_; }
  Vec2 lo() const { return lo_; }  // world bounds
  Vec2 hi() const { return hi_; }

  // mask of the objects visible at the start of a run
  std::uint64_t initial_visibility() const { return initial_mask_; }
  // mask of the objects that blink
  std::uint64_t blinking() const { return blink_mask_; }

  // id of the nearest labelled location, -1 when there are none
  int nearest_location(Vec2 p) const;

  // Ray casts. Updates rays->t / rays->hue lane by lane where a nearer hit is found.
  void cast_walls(RayBatch* rays) const;
  // visible objects that the sensors see: circles exactly (t = 0 from inside), boxes as their
  // four edges (a ray starting inside a box hits its far side; robots never start inside one)
  void cast_objects(std::uint64_t visible, RayBatch* rays) const;
  // true when no wall crosses the segment [a, b] (objects do not occlude)
  bool segment_clear(Vec2 a, Vec2 b) const;
  // distance from p to the nearest wall or visible blocking object (0 inside an object)
  double clearance(std::uint64_t visible, Vec2 p) const;

  // padded SoA arrays (size padded_walls()), for benchmarks and tests
  int padded_walls() const { return static_cast<int>(ax_.size()); }

 private:
  std::vector<Wall> walls_;
  std::vector<Object> objects_;
  std::vector<Location> locations_;
  Vec2 lo_, hi_;
  std::uint64_t initial_mask_ = 0, blink_mask_ = 0;
  // SoA float walls: a, e = b - a, hue; padded
  std::vector<float> ax_, ay_, ex_, ey_, hue_, inv_len2_;  // inv_len2 = 1 / |e|^2 (0 for padding)
  // box objects as four edges each (slot 4k..4k+3 for object k), same layout
  std::vector<float> bx_, by_, bex_, bey_, bhue_;
};

}  // namespace rcnav::sim
