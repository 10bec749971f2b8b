#!/usr/bin/python3
"""Measures the engine's scaling with the reservoir size and plots it (docs/PERFORMANCE.md).

    /usr/bin/python3 scripts/scaling.py WORKLOAD_BENCH [--sizes 100,200,...] [--svg FILE]

Runs WORKLOAD_BENCH (build/bench/workload_bench) once per size N with the E4 shape (17 inputs,
3 outputs fed back, 40 non-zeros per row, fixed lambda, double, 2 threads, 2400 training and
1200 test steps) and K reservoirs (30 up to N = 400, fewer above so that every size takes
seconds, not minutes), then prints a Markdown table of the CPU seconds per reservoir of each
stage (wall x workers / K) and the two constants of the cost model, fitted on these runs:

  runs     seconds = a x (non-zeros + N (I + M + 1)) x steps   (harvest and free run)
  readout  seconds = (rows F (F + 1) + F^3 / 3) / b             (Gram and Cholesky; b in flop/s)

and writes an SVG log-log plot of the measured stages and the model's whole-call line.
"""
import argparse
import math
import re
import subprocess
import sys

STAGES = ["build", "harvest", "gram", "solve", "free_run", "whole"]
COLOURS = {"build": "#8c564b", "harvest": "#1f77b4", "gram": "#2ca02c", "solve": "#d62728",
           "free_run": "#9467bd", "whole": "#000000"}
INPUTS, OUTPUTS, NNZ_ROW, TRAIN, TEST, WASHOUT, THREADS = 17, 3, 40, 2400, 1200, 100, 2


def reservoirs_for(n):
    return 30 if n <= 400 else max(2, int(round(30 * (400.0 / n) ** 2)))


def run(bench, n):
    k = reservoirs_for(n)
    reps = 3 if n <= 400 else 1
    cmd = [bench, f"--n={n}", f"--nnz-per-row={min(NNZ_ROW, n)}", f"--reservoirs={k}", f"--repetitions={reps}",
           f"--threads={THREADS}", f"--train-steps={TRAIN}", f"--test-steps={TEST}", f"--washout={WASHOUT}"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    medians = {}
    for line in out.splitlines():
        m = re.match(r"^(build|whole|harvest|gram|solve|free_run)\s+([0-9.]+)", line)
        if m:
            medians[m.group(1)] = float(m.group(2))
    peak = re.search(r"measured whole peak above the resident size before the first stage: ([0-9.]+) MiB", out)
    workers = min(THREADS, k)
    per = {s: medians[s] * workers / k for s in STAGES}
    return {"n": n, "k": k, "cpu": per, "peak_mib": float(peak.group(1)) if peak else float("nan")}


def model_terms(n):
    f = n + INPUTS + OUTPUTS + 1
    rows = TRAIN - WASHOUT
    per_step = min(NNZ_ROW, n) * n + n * (INPUTS + OUTPUTS + 1)
    return per_step * TRAIN, per_step * TEST, rows * f * (f + 1) + f ** 3 / 3.0


def median(v):
    v = sorted(v)
    return v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])


def svg_plot(results, a, b, path):
    w, h, left, right, top, bottom = 720, 460, 70, 150, 20, 50
    xs = [r["n"] for r in results]
    ys = [r["cpu"][s] for r in results for s in STAGES if r["cpu"][s] > 0]
    x0, x1 = math.log10(min(xs)), math.log10(max(xs))
    y0, y1 = math.floor(math.log10(min(ys))), math.ceil(math.log10(max(ys)))
    px = lambda x: left + (math.log10(x) - x0) / (x1 - x0) * (w - left - right)
    py = lambda y: top + (y1 - math.log10(y)) / (y1 - y0) * (h - top - bottom)
    el = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
          f'<rect width="{w}" height="{h}" fill="white"/>']
    for e in range(int(y0), int(y1) + 1):
        y = py(10.0 ** e)
        el.append(f'<line x1="{left}" y1="{y:.1f}" x2="{w - right}" y2="{y:.1f}" stroke="#ddd"/>')
        el.append(f'<text x="{left - 6}" y="{y + 4:.1f}" text-anchor="end">1e{e}</text>')
    for x in xs:
        el.append(f'<line x1="{px(x):.1f}" y1="{top}" x2="{px(x):.1f}" y2="{h - bottom}" stroke="#eee"/>')
        el.append(f'<text x="{px(x):.1f}" y="{h - bottom + 16}" text-anchor="middle">{x}</text>')
    el.append(f'<text x="{(left + w - right) / 2}" y="{h - 12}" text-anchor="middle">reservoir size N (40 non-zeros per row, E4 shape)</text>')
    el.append(f'<text x="16" y="{(top + h - bottom) / 2}" text-anchor="middle" transform="rotate(-90 16 {(top + h - bottom) / 2})">CPU seconds per reservoir</text>')
    for i, s in enumerate(STAGES):
        pts = " ".join(f"{px(r['n']):.1f},{py(r['cpu'][s]):.1f}" for r in results if r["cpu"][s] > 0)
        el.append(f'<polyline points="{pts}" fill="none" stroke="{COLOURS[s]}" stroke-width="2"/>')
        for r in results:
            if r["cpu"][s] > 0:
                el.append(f'<circle cx="{px(r["n"]):.1f}" cy="{py(r["cpu"][s]):.1f}" r="3" fill="{COLOURS[s]}"/>')
        ly = top + 14 + 18 * i
        el.append(f'<line x1="{w - right + 10}" y1="{ly - 4}" x2="{w - right + 30}" y2="{ly - 4}" stroke="{COLOURS[s]}" stroke-width="2"/>')
        label = {"whole": "whole call", "free_run": "free run"}.get(s, s)
        el.append(f'<text x="{w - right + 36}" y="{ly}">{label}</text>')
    # the model's runs + readout (build excluded: it is not in the model)
    model = []
    for r in results:
        tr, te, fl = model_terms(r["n"])
        model.append((r["n"], a * (tr + te) + fl / b))
    pts = " ".join(f"{px(n):.1f},{py(t):.1f}" for n, t in model)
    el.append(f'<polyline points="{pts}" fill="none" stroke="#000" stroke-width="1.5" stroke-dasharray="6,4"/>')
    ly = top + 14 + 18 * len(STAGES)
    el.append(f'<line x1="{w - right + 10}" y1="{ly - 4}" x2="{w - right + 30}" y2="{ly - 4}" stroke="#000" stroke-dasharray="6,4"/>')
    el.append(f'<text x="{w - right + 36}" y="{ly}">model (runs +</text>')
    el.append(f'<text x="{w - right + 36}" y="{ly + 14}">readout)</text>')
    el.append(f'<text x="{w - right + 10}" y="{ly + 40}" font-size="10">whole call = train +</text>')
    el.append(f'<text x="{w - right + 10}" y="{ly + 53}" font-size="10">evaluate, build excluded</text>')
    el.append("</svg>")
    with open(path, "w") as fh:
        fh.write("\n".join(el) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bench")
    ap.add_argument("--sizes", default="100,200,400,1000,2000,4000,8000")
    ap.add_argument("--svg", default="")
    o = ap.parse_args()
    sizes = [int(s) for s in o.sizes.split(",")]
    results = []
    for n in sizes:
        print(f"N = {n} ...", file=sys.stderr, flush=True)
        results.append(run(o.bench, n))
    # constants: runs from the harvest and free run (all sizes), readout from N >= 1000
    a = median([(r["cpu"]["harvest"] + r["cpu"]["free_run"]) / sum(model_terms(r["n"])[:2]) for r in results])
    big = [r for r in results if r["n"] >= 1000] or results
    b = median([model_terms(r["n"])[2] / (r["cpu"]["gram"] + r["cpu"]["solve"]) for r in big])
    print("| N | K | build | harvest | Gram | solve | free run | whole | model (runs + readout) | whole peak MiB |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        tr, te, fl = model_terms(r["n"])
        c = r["cpu"]
        print(f"| {r['n']} | {r['k']} | " + " | ".join(f"{c[s]:.3g}" for s in STAGES) +
              f" | {a * (tr + te) + fl / b:.3g} | {r['peak_mib']:.0f} |")
    print(f"\nruns: a = {a * 1e9:.3f} ns per non-zero-step (one core); "
          f"readout: b = {b / 1e9:.1f} GFLOP/s per core (rows F (F+1) + F^3/3, N >= 1000)")
    if o.svg:
        svg_plot(results, a, b, o.svg)
        print(f"wrote {o.svg}", file=sys.stderr)


if __name__ == "__main__":
    main()
