"""The manual: the site builds clean, every link resolves, every Python block runs.

``make docs`` is Sphinx with MyST-Parser over ``docs/`` (the Markdown pages and the
API reference) in nitpicky mode with warnings as errors: a link to a page or heading
that does not exist, a picture that is not there, a reference that does not resolve,
or a docstring Sphinx cannot parse fails it, and so this test.  The README is the
front page on GitHub, outside the site: its links to pages and pictures are checked
here.  Every ```python block of the README and of every page runs, page by page in
order in one namespace (a page is one session); where a ```text block follows, what
the block prints must be exactly that text.  The tutorial draws a figure, written to
a temporary directory and checked to be a PNG.
"""

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from eps_ros import dynamics as eps

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
BLOCK = re.compile(r"^```(python|text)\n(.*?)^```", re.S | re.M)
LINK = re.compile(r"\]\(([^)#\s]+)(#[^)\s]*)?\)")


def blocks(page):
    """Return [(code, expected output or None)] of a page, in page order."""
    out = []
    for kind, body in BLOCK.findall(page.read_text(encoding="utf-8")):
        if kind == "python":
            out.append([body, None])
        elif out and out[-1][1] is None:
            out[-1][1] = body
    return out


def test_the_site_builds_without_a_warning_and_holds_every_page(tmp_path):
    out = subprocess.run([sys.executable, "-m", "sphinx", "-W", "-n", "-q", "-b", "html",
                          str(DOCS), str(tmp_path / "html")],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    for page in DOCS.glob("*.md"):                 # every page is in the site
        assert (tmp_path / "html" / f"{page.stem}.html").is_file(), page.name
    reference = (tmp_path / "html" / "api" / "index.html").read_text(encoding="utf-8")
    for name in eps.__all__:
        assert f'id="eps_ros.dynamics.{name}"' in reference, f"{name} is not in the reference"


def test_a_broken_link_fails_the_build(tmp_path):
    """The check the site relies on: MyST reports a missing page and a missing heading."""
    site = tmp_path / "docs"
    site.mkdir()
    (site / "conf.py").write_text((DOCS / "conf.py").read_text(encoding="utf-8"))
    (site / "index.md").write_text("# Index\n\n```{toctree}\nother\n```\n\n"
                                   "[gone](nowhere.md) and [no heading](other.md#none)\n")
    (site / "other.md").write_text("# Other\n")
    out = subprocess.run([sys.executable, "-m", "sphinx", "-n", "-q", "-b", "html",
                          str(site), str(tmp_path / "html")],
                         capture_output=True, text=True, timeout=300)
    assert "'nowhere.md'" in out.stderr and "'none'" in out.stderr, out.stderr


def test_the_readme_links_to_pages_and_pictures_that_exist():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    targets = [m.group(1) for m in LINK.finditer(text) if "://" not in m.group(1)]
    assert len(targets) >= 10
    for target in targets:
        assert (ROOT / target).is_file(), target
    assert len(text.splitlines()) <= 200


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p)], ids=lambda p: p.name)
def test_every_python_block_runs_and_prints_what_the_page_shows(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": page.stem}
    for k, (code, expected) in enumerate(blocks(page)):
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            exec(compile(code, f"{page.name} block {k}", "exec"), namespace)
        if expected is not None:
            assert printed.getvalue() == expected, f"block {k}:\n{printed.getvalue()}"
    if page.name == "python.md":
        assert (tmp_path / "suslov_reversal.png").read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
        committed = DOCS / "images" / "python_suslov_reversal.png"
        assert committed.exists() and os.path.getsize(committed) > 10_000


def test_the_tutorial_has_about_sixty_lines_of_python_and_shows_its_output():
    found = blocks(DOCS / "python.md")
    lines = sum(len([x for x in c.splitlines() if x.strip()]) for c, _ in found)
    assert 40 <= lines <= 90, lines
    assert sum(expected is not None for _, expected in found) >= 4


def commands(prefix):
    """Return every shell line of the README and the pages that starts with ``prefix``."""
    found = []
    for page in PAGES:
        for body in re.findall(r"^```sh\n(.*?)^```", page.read_text(encoding="utf-8"),
                               re.S | re.M):
            found += [(page.name, line.split("#")[0].split()) for line in body.splitlines()
                      if line.startswith(prefix)]
    return found


def test_every_launch_line_passes_arguments_the_launch_file_declares_and_uses():
    """No argument of the monitor beside monitor:=false, none the file does not declare."""
    import xml.etree.ElementTree as ET
    launch = ET.parse(ROOT / "launch" / "eps.launch.xml").getroot()
    declared = {arg.get("name") for arg in launch.iter("arg")}
    monitor = next(node for node in launch.iter("node") if node.get("exec") == "monitor")
    monitor_only = {re.search(r"\$\(var (\w+)\)", p.get("value")).group(1)
                    for p in monitor.iter("param")} - {
        re.search(r"\$\(var (\w+)\)", p.get("value") or p.get("from")).group(1)
        for node in launch.iter("node") if node is not monitor for p in node.iter("param")}
    assert monitor_only == {"angle_tolerance"}
    lines = commands("ros2 launch eps_ros eps.launch.xml")
    assert len(lines) >= 3
    for page, words in lines:
        given = dict(word.split(":=", 1) for word in words[4:])
        assert set(given) <= declared, (page, words)
        if given.get("monitor") == "false":
            assert not set(given) & monitor_only, (page, words)


def test_every_echo_of_the_description_asks_for_the_whole_string():
    """ros2 topic echo cuts strings at 128 characters unless given --full-length."""
    lines = [(page, words) for page, words in commands("ros2 topic echo")
             if "/eps/description" in words]
    assert lines
    for page, words in lines:
        assert "--full-length" in words, (page, words)
