// rcnav/sim/svg.h — pictures of environments and recorded trajectories, for people to look at.
//
// render_svg draws the world bounds, the walls and objects in their hues (targets dashed,
// controller-only objects faded), the labelled locations as small triangles with their ids,
// the trajectories as polylines (one colour per trajectory) and, optionally, the distance-sensor
// hit points (pose + (radius + d * range) along each sensor with d < 1) of every hit_every-th
// row. World y points up; the SVG is flipped so the picture looks like the maps in the paper.
#pragma once

#include <string>
#include <vector>

#include "rcnav/data/dataset.h"
#include "rcnav/sim/environment.h"

namespace rcnav::sim {

struct SvgOptions {
  double scale = 0.5;          // pixels per distance unit
  bool locations = true;       // draw labelled locations with their ids
  bool objects = true;         // draw objects (all of them, whatever their visibility)
  bool hits = false;           // draw sensor hit points of the trajectories
  int hit_every = 25;          // rows between drawn hit points
  int max_points = 20000;      // polyline points per trajectory (longer ones are subsampled)
};

// Validates options (Error naming "svg.<field>").
std::string render_svg(const Environment& env, const std::vector<const data::Dataset*>& trajectories,
                       const SvgOptions& opts = {});
// Writes text to path; Error(kIo, path, ...) on failure.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace rcnav::sim
