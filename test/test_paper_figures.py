"""make figures end to end (small sizes), what each figure claims, and docs/paper.md current."""

import json
import os
import re
import subprocess
import sys

import numpy as np
from recordings import Recording, verify

from eps_ros.dynamics import catalog
from eps_ros.paper import FIGURES, claims, report

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PNG = b"\x89PNG\r\n\x1a\n"


def test_figures_and_their_claims(tmp_path):
    """``python -m eps_ros.paper --small --rrd``: every PNG and file, every figure's claim."""
    out = subprocess.run([sys.executable, "-m", "eps_ros.paper", "--small", "--out",
                          str(tmp_path), "--rrd", str(tmp_path / "rrd")], cwd=ROOT,
                         capture_output=True, text=True, check=True, timeout=300,
                         # one BLAS thread, as in the test processes (conftest.py)
                         env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    checks = json.loads(out.stdout)
    for module in FIGURES:
        png = (tmp_path / f"{module.NAME}.png").read_bytes()
        assert png.startswith(PNG)
        width = int.from_bytes(png[16:20], "big")
        assert width == 1000                       # README width, not blurred
    energy, plane, pile_up = (c["residual"] for c in checks["fig1_suslov_portrait"])
    assert energy < 1e-12 and plane < 1e-14        # on the level and the plane (1.5), (1.6)
    assert pile_up < 1e-4                           # all 60 end at the stable point (1.7)
    assert max(c["residual"] for c in checks["fig2_sleigh_geometry"]) < 1e-14
    for c in checks["fig3_sleigh_turns"]:
        assert c["turned_around"] and c["residual"] < 1e-7      # |turn| = pi A
    (limit,) = checks["friction_limit"]
    assert limit["shrinks_with_k"] and limit["residual"] < 1e-8
    assert checks["euler_top_lines"][0]["residual"] < 1e-12     # indices 2, -2, 2 on the axes
    assert max(c["residual"] for c in checks["suslov_son_reversal"]) < 1e-10
    # --rrd: the 3D figures as Rerun files; every trajectory point on T = 1
    rrd = tmp_path / "rrd"
    assert sorted(p.name for p in rrd.glob("*.rrd")) == ["euler_top_lines.rrd",
                                                         "fig1_suslov_portrait.rrd"]
    verify(*rrd.glob("*.rrd"))
    rec = Recording(rrd / "fig1_suslov_portrait.rrd", timeline="t")
    assert rec.stores == [("eps_ros_paper", "fig1_suslov_portrait")]
    strips = rec.static["/omega/trajectories"]["LineStrips3D:strips"]
    inertia = catalog.build(catalog.defaults() | {"system": "suslov"}).system.inertia
    assert len(strips) == 60
    states = [np.array(v["Points3D:positions"], dtype=float)
              for _, v in rec.rows["/omega/states"]]
    assert len(states) == 81 and all(len(s) == 60 for s in states)    # every time, every one
    for w in [np.array(strip, dtype=float) for strip in strips] + states:
        assert np.abs(0.5 * np.einsum("ki,ij,kj->k", w, inertia, w) - 1.0).max() < 1e-6


def committed_rows():
    """Return the rows of docs/paper.md's claims table as lists of cells."""
    text = open(os.path.join(ROOT, "docs", "paper.md"), encoding="utf-8").read()
    rows = [line for line in text.splitlines() if re.match(r"^\| \d+ \|", line)]
    return [[cell.strip() for cell in row.strip("|").split(" | ")] for row in rows]


def test_the_paper_report_is_current_and_names_tests_that_exist():
    """Every claim of a new run is in docs/paper.md as committed, with a residual that agrees.

    One run of the claims (~10 CPU-seconds) serves both checks.
    """
    fresh = claims.run()
    rows = committed_rows()
    assert len(rows) == len(fresh), "docs/paper.md is stale: run make figures"
    for row, line in zip(rows, report.table(fresh)[2:], strict=True):
        expected = [cell.strip() for cell in line.strip("|").split(" | ")]
        assert row[:5] == expected[:5], f"docs/paper.md is stale (run make figures): {row}"
    for row, (claim, r) in zip(rows, fresh, strict=True):
        assert report.within(row[5], r), f"{claim.where}: committed {row[5]}, now {r}"
    # every claim names a test that exists, and a claim that holds holds to < 1e-3
    for claim, r in fresh:
        path, name = claim.test.split("::")
        source = open(os.path.join(ROOT, "test", path), encoding="utf-8").read()
        assert f"def {name}(" in source, claim.test
        if claim.verdict != claims.FAILS and r is not None:
            assert r < 1e-3, (claim.where, claim.statement, r)

