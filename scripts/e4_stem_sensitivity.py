#!/usr/bin/env python3
"""E4 stem-length sensitivity (a diagnostic, docs/experiments-localisation.md).

Writes, for each stem length L, an environment e4_stem<L>.json (simulator/environments/e4.json
with the stem floor, its side walls, the stem target, the start and the stem locations moved so
that the stem is L long; the bar and arms unchanged) and a preset localisation_e4_stem<L>.json
(experiments/localisation_e4.json pointing at it), then prints the commands that run them.
L = 2400 reproduces e4.json's geometry, so its scores equal localisation_e4's.

  /usr/bin/python3 scripts/e4_stem_sensitivity.py /tmp/stem 300 600 1200 1800 2400
"""
import copy
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BAR_Y = 2400  # the bar's lower wall in e4.json; the stem runs from its floor up to here


def stem_variant(base, length):
    e = copy.deepcopy(base)
    floor = BAR_Y - length
    e["name"] = f"e4_stem{length}"
    e["description"] = f"E4 with a stem of {length} d.u. (diagnostic; e4 has 2400)"
    e["bounds"]["y0"] = floor
    walls = []
    for w in base["walls"]:
        if w["y0"] == 0 and w["y1"] == 0:  # the stem floor
            walls.append(dict(w, y0=floor, y1=floor))
        elif w["x0"] == w["x1"] and w["y1"] <= BAR_Y:  # a stem side wall segment
            if w["y1"] > floor:
                walls.append(dict(w, y0=max(w["y0"], floor)))
        else:
            walls.append(w)
    e["walls"] = walls
    for o in e["objects"]:
        if o["name"] == "target_stem":
            o["y"] = floor + 100
    e["locations"] = [loc for loc in base["locations"] if loc["y"] >= floor + 100]
    e["protocol"]["start"]["y"] = floor + min(300, length // 2)
    return e


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(ROOT, "simulator/environments/e4.json")) as f:
        base = json.load(f)
    with open(os.path.join(ROOT, "experiments/localisation_e4.json")) as f:
        preset = json.load(f)
    for arg in sys.argv[2:]:
        length = int(arg)
        if not 200 <= length <= BAR_Y:
            sys.exit(f"stem length {length}: must be in [200, {BAR_Y}]")
        env_path = os.path.join(out, f"e4_stem{length}.json")
        with open(env_path, "w") as f:
            json.dump(stem_variant(base, length), f, indent=1)
        p = copy.deepcopy(preset)
        p["name"] = f"localisation_e4_stem{length}"
        p["description"] = f"localisation_e4 on a stem of {length} d.u. (diagnostic)"
        p["environment"] = env_path
        preset_path = os.path.join(out, f"localisation_e4_stem{length}.json")
        with open(preset_path, "w") as f:
            json.dump(p, f, indent=1)
        print(f"build/server/rcnav run {preset_path} --threads 2 --quiet")


if __name__ == "__main__":
    main()
