#!/usr/bin/python3
"""Regenerates the seed corpus of the fuzz targets (tests/fuzz/corpus/<target>/seed-*).

  fuzz_job_request: the request bodies of tests/smoke.sh (taken from the script, $ENV = e1,
                    $DS = ds_e1, $MODEL = mdl_1, $FB_MODEL = mdl_fb: the rows the fuzz target's
                    store holds, tests/server/store_rows.h) and of
                    tests/server/*_test.cc (written out below), and one experiment job per preset
                    ({"kind": "experiment", "preset": ...}) plus two with the preset inline.
  fuzz_configs:     the experiment presets (experiments/*.json but reproduce.json) and the
                    bundled environments (simulator/environments/*.json), compact, plus the
                    reservoir and readout blocks of the tests.

and the dictionary tests/fuzz/json.dict (libFuzzer -dict=): JSON tokens, every key of the
corpus and its short string values (kinds, modes, environment names).

Files not named seed-* (the findings, finding-*) are left alone. Run from anywhere:
  /usr/bin/python3 tests/fuzz/gen_corpus.py
"""
import hashlib
import json
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT = ROOT / "tests" / "fuzz" / "corpus"


def compact(obj):
    return json.dumps(obj, separators=(",", ":"))


def smoke_bodies():
    text = (ROOT / "tests" / "smoke.sh").read_text()
    subst = {"$ENV": "e1", "$DS": "ds_e1", "$FB_MODEL": "mdl_fb", "$MODEL": "mdl_1"}
    out = []
    for m in re.finditer(r"""(?:POST|PUT) /v1/jobs (?:'([^']*)'|"((?:[^"\\]|\\.)*)")""", text):
        body = m.group(1) if m.group(1) is not None else m.group(2).replace('\\"', '"')
        for k, v in subst.items():
            body = body.replace(k, v)
        if "$" not in body:
            out.append(body)
    for m in re.finditer(r'submit "((?:[^"\\]|\\.)*)"', text):
        body = m.group(1).replace('\\"', '"')
        for k, v in subst.items():
            body = body.replace(k, v)
        if "$" not in body:
            out.append(body)
    return out


# tests/server/job_kinds_test.cc, jobs_test.cc, model_jobs_test.cc
SERVER_TEST_BODIES = [
    {"kind": "simulate", "environment": "e1"},
    {"kind": "simulate", "environment": "e1", "episodes": 3, "robots": 4},
    {"kind": "simulate", "environment": "e2", "seed": 99, "episodes": 6, "robots": 2, "steps": 2000},
    {"kind": "simulate", "environment": "e1", "steps": 1000000, "robots": 2},
    {"kind": "simulate", "environment": "e1", "max_steps": 5},
    {"kind": "simulate"},
    {"kind": 5},
    {"kind": "train", "dataset": "ds_e1"},
    {"kind": "train", "dataset": "ds_e1", "readout": {"cv": None, "ridge": {"lambda": 1e-3}}},
    {"kind": "train", "dataset": "ds_e1", "readout": {"precision": "float"}},
    {"kind": "train", "dataset": "ds_e1", "reservoir": {"size": 100}},
    {"kind": "train", "dataset": "ds_e1", "reservoir": {"size": 80, "seed": 3}, "washout": 50, "end": 4000,
     "readout": {"cv": {"lambda_min": 1e-6, "lambda_max": 1, "lambda_count": 4, "folds": 3}}},
    {"kind": "train", "dataset": "ds_e1", "reservoir": {"size": 80, "seed": 3},
     "readout": {"free_run_training": {"rounds": 2}}},
    {"kind": "train", "dataset": "ds_e1", "inputs": ["distance", "smell"]},
    {"kind": "train", "dataset": "ds_e1", "inputs": ["distance", "colour"], "outputs": ["x_norm", "y_norm"]},
    {"kind": "train", "dataset": "ds_e1", "reservoir": {"inputs": 3}},
    {"kind": "train", "dataset": "ds_e1", "end": 5000},
    {"kind": "train", "dataset": "ds_other"},
    {"kind": "evaluate", "model": "mdl_1", "dataset": "ds_e1"},
    {"kind": "evaluate", "model": "mdl_fb", "dataset": "ds_e1", "mode": "free", "begin": 2000, "warmup": 50},
    {"kind": "evaluate", "model": "mdl_1", "dataset": "ds_e1", "mode": "free"},
    {"kind": "evaluate", "model": "mdl_1", "dataset": "ds_e1", "broken_sensors": [3, 17]},
    {"kind": "evaluate", "model": "mdl_1", "dataset": "ds_e1", "mode": "dreamy"},
    {"kind": "evaluate", "dataset": "ds_e1"},
    {"kind": "dream", "model": "mdl_1", "dataset": "ds_e1"},
    {"kind": "dream", "model": "mdl_fb", "dataset": "ds_e1"},
    {"kind": "dream", "model": "mdl_fb", "dataset": "ds_e1", "prefix": 10, "steps": 20},
    {"kind": "dream", "model": "mdl_fb", "dataset": "ds_e1", "prefix": 2000, "steps": 1000},
    {"kind": "dream", "model": "mdl_nope", "dataset": "ds_e1"},
    {"kind": "experiment"},
    {"kind": "experiment", "preset": "reproduce"},
    {"kind": "experiment", "preset": "tmaze_e1", "runs": 3},
    {"kind": "experiment", "preset": "tmaze_e1", "source": "x"},
    {"kind": "experiment", "config": 5},
]

# reservoir and readout blocks of tests/engine and tests/server
CONFIG_BLOCKS = [
    {"size": 50, "inputs": 34, "outputs": 2, "spectral_radius": 0.9, "seed": 2},
    {"size": 60, "leak_rate": 0.5, "state_noise": 0.001, "state_noise_at": "activation", "activation": "tanh"},
    {"reservoir": {"size": 100, "sparsity": 0.9, "input": {"kind": "ternary", "scale": 0.2}}},
    {"readout": {"cv": None, "ridge": {"lambda": 1e-4}}},
    {"readout": {"precision": "float", "features": {"state": True, "input": True, "output": False, "bias": True},
                 "cv": {"lambda_min": 1e-4, "lambda_max": 1, "lambda_count": 5, "folds": 3, "validation": "gram"}}},
    {"free_run_steps": 100, "free_run_training": {"rounds": 2}},
]


def write(target, name, text):
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_text(text)


def main():
    for target in ("fuzz_job_request", "fuzz_configs"):
        for f in (OUT / target).glob("seed-*"):
            f.unlink()
    bodies = smoke_bodies() + [compact(b) for b in SERVER_TEST_BODIES]
    presets = sorted(p for p in (ROOT / "experiments").glob("*.json") if p.name != "reproduce.json")
    for p in presets:
        bodies.append(compact({"kind": "experiment", "preset": p.stem}))
    for p in presets[:2]:
        bodies.append(compact({"kind": "experiment", "config": json.loads(p.read_text())}))
    seen = set()
    for b in bodies:
        h = hashlib.sha1(b.encode()).hexdigest()[:12]
        if h not in seen:
            seen.add(h)
            write("fuzz_job_request", f"seed-{h}.json", b)
    for p in presets:
        write("fuzz_configs", f"seed-preset-{p.stem}.json", compact(json.loads(p.read_text())))
    for p in sorted((ROOT / "simulator" / "environments").glob("*.json")):
        write("fuzz_configs", f"seed-env-{p.stem}.json", compact(json.loads(p.read_text())))
    for i, b in enumerate(CONFIG_BLOCKS):
        write("fuzz_configs", f"seed-block-{i}.json", compact(b))
    write_dict()


JSON_TOKENS = ["{", "}", "[", "]", ":", ",", '"', "null", "true", "false", "-", "0", "1", "-1", "0.5",
               "1e-6", "1e308", "1e400", "-0", "2147483648", "9223372036854775808", "18446744073709551616",
               "\\u0000", "\\ud800", "\\\\", "\\n", "\xff", "\xc3\xa9"]


def collect(obj, keys, values):
    if isinstance(obj, dict):
        for k, v in obj.items():
            keys.add(k)
            collect(v, keys, values)
    elif isinstance(obj, list):
        for v in obj:
            collect(v, keys, values)
    elif isinstance(obj, str) and re.fullmatch(r"[A-Za-z0-9_]{1,32}", obj):
        values.add(obj)


def escape(token):
    out = ""
    try:
        data = token.encode("latin-1")  # the tokens above are bytes written as str
    except UnicodeEncodeError:
        data = token.encode("utf-8")
    for ch in data:
        c = chr(ch)
        if c in '"\\' or ch < 0x20 or ch >= 0x7f:
            out += "\\x%02x" % ch
        else:
            out += c
    return out


def write_dict():
    keys, values = set(), set()
    for f in sorted(OUT.glob("*/*")):
        try:
            collect(json.loads(f.read_text()), keys, values)
        except (ValueError, UnicodeDecodeError):
            pass
    lines = ["# JSON tokens and the field names and short values of the corpus (gen_corpus.py)"]
    lines += ['"%s"' % escape(t) for t in JSON_TOKENS]
    lines += ['"%s"' % escape('"' + k + '":') for k in sorted(keys)]
    lines += ['"%s"' % escape('"' + v + '"') for v in sorted(values - keys)]
    (ROOT / "tests" / "fuzz" / "json.dict").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
