"""The engine examples of docs/python.md run as one script (the blocks between its two markers), so
the docs cannot rot: each block's asserts hold and the printed lines shown as `# ->` comments in
the docs are what the run prints: the same text, and the same numbers to 1e-3 relative (the last
bits of a fit differ between machines, by the Gram and Cholesky kernels the build picks for the
CPU, docs/engine-readout.md; a 500-step free run turns a 1e-8 difference of the readout into
1e-6 of its NMSE, and the validation scores at λ = 1e-9, where the Gram is ill-conditioned,
differed by 2.3e-4 between an AVX2 and an AVX-512 machine)."""
import io
import re
from contextlib import redirect_stdout
from pathlib import Path

import pytest

from _engine import engine

rcnav = engine()

DOCS = Path(__file__).resolve().parents[2] / "docs" / "python.md"


def engine_blocks():
    text = DOCS.read_text()
    a = text.index("<!-- the code blocks below")
    b = text.index("<!-- end of the engine examples -->")
    return re.findall(r"^```python\n(.*?)^```", text[a:b], re.S | re.M)


def test_engine_examples_run_and_print_what_the_docs_show(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = engine_blocks()
    assert len(blocks) >= 5, "docs/python.md lost its engine examples"
    out = io.StringIO()
    g = {}
    with redirect_stdout(out):
        for i, b in enumerate(blocks):
            exec(compile(b, f"docs/python.md engine block {i}", "exec"), g)
    printed = out.getvalue()
    shown = [m.strip() for b in blocks for m in re.findall(r"# -> (.*)$", b, re.M)]
    assert shown, "the examples show no output"
    for line in shown:
        assert any(shows(line, p) for p in printed.splitlines()), \
            f"docs/python.md shows {line!r}, the run printed:\n{printed}"


NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def shows(shown, printed, rel=1e-3):
    """Whether the printed line holds the shown text, its numbers equal to `rel` relative."""
    parts = NUMBER.split(shown)
    pattern = "(" + NUMBER.pattern + ")"
    rx = re.compile(pattern.join(re.escape(p) for p in parts))
    want = [float(x) for x in NUMBER.findall(shown)]
    for m in rx.finditer(printed):
        got = [float(x) for x in m.groups()]
        if all(abs(g - w) <= rel * max(abs(w), 1e-300) for g, w in zip(got, want)):
            return True
    return False


def test_shows_compares_the_text_and_the_numbers_to_1e3():
    assert shows("nmse 0.007299455517514808 ok", "x nmse 0.007299444997090158 ok")  # 1.4e-6 apart
    assert shows("1e-09 [8.282912319790348e-08]", "1e-09 [8.28477208417714e-08]")  # 2.3e-4 apart
    assert not shows("nmse 2.5048614115609398e-06 ok", "x nmse 2.508e-06 ok")  # 1.3e-3 apart
    assert not shows("nmse 2.5e-06 ok", "x mse 2.5e-06 ok")  # the text differs
    assert shows("[0.1, 2]", "[0.1, 2]")
