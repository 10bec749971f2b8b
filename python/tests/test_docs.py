"""The engine examples of docs/python.md run as one script (the blocks between its two markers), so
the docs cannot rot: each block's asserts hold and the printed lines shown as `# ->` comments in
the docs are what the run prints."""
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
        assert line in printed, f"docs/python.md shows {line!r}, the run printed:\n{printed}"
