#!/usr/bin/python3
"""Compares two sets of experiment result documents number by number.

    /usr/bin/python3 scripts/compare_results.py REFERENCE_DIR NEW_DIR [--allow PATH_PREFIX ...]

Every result document (*.json) of REFERENCE_DIR must exist in NEW_DIR. Inside each, the
"metrics", "per_run" and "arrays" members are walked together; every number must be equal bit
for bit (JSON numbers are written with round-trip precision, so equal floats mean equal bits),
every string and boolean equal, every list the same length and every object the same keys.
"timings", "threads", "version" and "config" are not compared (they describe the run, not its
results). A path starting with one of the --allow prefixes (e.g. metrics.closed_loop) may
differ: its values are printed side by side instead. Exit code 0 when everything outside the
allowed paths is identical, 1 otherwise.
"""
import argparse
import json
import math
import os
import struct
import sys

COMPARED = ("metrics", "per_run", "arrays")


def bits(x):
    return struct.pack("<d", float(x))


def same_number(a, b):
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    fa, fb = float(a), float(b)
    if math.isnan(fa) and math.isnan(fb):
        return True
    return bits(fa) == bits(fb)


def walk(a, b, path, out):
    """Appends (path, a, b) for every leaf where a and b differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            p = f"{path}.{k}" if path else k
            if k not in a or k not in b:
                out.append((p, a.get(k, "<absent>"), b.get(k, "<absent>")))
            else:
                walk(a[k], b[k], p, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append((f"{path}[len]", len(a), len(b)))
        for i, (x, y) in enumerate(zip(a, b)):
            walk(x, y, f"{path}[{i}]", out)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool) \
            and not isinstance(b, bool):
        if not same_number(a, b):
            out.append((path, a, b))
    elif a != b:
        out.append((path, a, b))


def strip_indices(path):
    """metrics.sensitivity[3].x -> metrics.sensitivity[].x (prefixes match any index)."""
    out, skip = [], False
    for ch in path:
        if ch == "[":
            skip = True
            out.append("[]")
        elif ch == "]":
            skip = False
        elif not skip:
            out.append(ch)
    return "".join(out)


def short(v):
    s = json.dumps(v)
    return s if len(s) <= 60 else s[:57] + "..."


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reference")
    ap.add_argument("new")
    ap.add_argument("--allow", action="append", default=[],
                    help="path prefix that may differ (printed side by side); [] matches any index")
    ap.add_argument("--max-print", type=int, default=40, help="differences printed per document")
    args = ap.parse_args()

    names = sorted(f for f in os.listdir(args.reference) if f.endswith(".json"))
    if not names:
        print(f"no result documents in {args.reference}", file=sys.stderr)
        return 2
    failed = 0
    leaves = 0
    for name in names:
        ref_path, new_path = os.path.join(args.reference, name), os.path.join(args.new, name)
        if not os.path.exists(new_path):
            print(f"{name}: MISSING in {args.new}")
            failed += 1
            continue
        with open(ref_path) as f:
            ref = json.load(f)
        with open(new_path) as f:
            new = json.load(f)
        diffs = []
        for key in COMPARED:
            walk(ref.get(key), new.get(key), key, diffs)
        leaves += sum(1 for key in COMPARED for _ in iter_leaves(ref.get(key)))
        allowed = [d for d in diffs if any(strip_indices(d[0]).startswith(p) for p in args.allow)]
        real = [d for d in diffs if d not in allowed]
        status = "identical" if not diffs else ("identical outside the allowed paths" if not real else "DIFFERENT")
        print(f"{name}: {status} ({len(real)} differences, {len(allowed)} in allowed paths)")
        for p, a, b in real[: args.max_print]:
            print(f"  DIFF {p}: {short(a)} -> {short(b)}")
        for p, a, b in allowed[: args.max_print]:
            print(f"  allowed {p}: {short(a)} -> {short(b)}")
        if real:
            failed += 1
    print(f"{len(names)} documents, {leaves} reference leaves compared; {failed} with differences")
    return 1 if failed else 0


def iter_leaves(v):
    if isinstance(v, dict):
        for x in v.values():
            yield from iter_leaves(x)
    elif isinstance(v, list):
        for x in v:
            yield from iter_leaves(x)
    else:
        yield v


if __name__ == "__main__":
    sys.exit(main())
