"""docs/python.md runs: each Python block in order, its printed output compared with the page.

The page is the tutorial of the library's front door; a change that breaks it, or
changes a number it shows, fails here.  The figure it draws is written to a
temporary directory and checked to be a PNG.
"""

import contextlib
import io
import os
import re
from pathlib import Path

PAGE = Path(__file__).resolve().parents[1] / "docs" / "python.md"
BLOCK = re.compile(r"```(python|text)\n(.*?)```", re.S)


def blocks():
    """Return [(code, expected output or None)] in page order."""
    found = BLOCK.findall(PAGE.read_text(encoding="utf-8"))
    out = []
    for kind, body in found:
        if kind == "python":
            out.append([body, None])
        else:
            assert out and out[-1][1] is None, "a text block must follow a python block"
            out[-1][1] = body
    return out


def test_the_page_has_about_sixty_lines_of_python_and_shows_its_output():
    code = [c for c, _ in blocks()]
    lines = sum(len([x for x in c.splitlines() if x.strip()]) for c in code)
    assert 40 <= lines <= 90, lines
    assert sum(expected is not None for _, expected in blocks()) >= 4


def test_every_block_runs_and_prints_what_the_page_shows(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "tutorial"}
    for k, (code, expected) in enumerate(blocks()):
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            exec(compile(code, f"{PAGE.name} block {k}", "exec"), namespace)
        if expected is not None:
            assert printed.getvalue() == expected, f"block {k}:\n{printed.getvalue()}"
    png = tmp_path / "suslov_reversal.png"
    assert png.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    committed = PAGE.parent / "images" / "python_suslov_reversal.png"
    assert committed.exists() and os.path.getsize(committed) > 10_000
