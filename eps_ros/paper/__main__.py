"""Write the figures and docs/paper.md: ``python -m eps_ros.paper [--small] [--rrd DIR]``.

Writes every figure as ``DIR/<name>.png`` (default docs/figures) and, unless
``--small``, the claims report (default docs/paper.md); prints the checks as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from . import FIGURES, claims, report


def make(out, small=False, rrd=None):
    """Compute, check and draw every figure into ``out``; return {name: checks}.

    With ``rrd`` (a folder) the figures with 3D content are also written as Rerun files.
    """
    checks = {}
    for module in FIGURES:
        data = module.compute(small=small)
        checks[module.NAME] = module.checks(data)
        if not small:
            claims.remember_figure(module.NAME, checks[module.NAME])
        module.draw(data, os.path.join(out, module.NAME + ".png"))
        if rrd is not None and hasattr(module, "strips"):
            from ..mirror.figure_recording import save
            os.makedirs(rrd, exist_ok=True)
            times, states = module.states(data)
            save(os.path.join(rrd, module.NAME + ".rrd"), module.NAME, module.strips(data),
                 times, states)
    return checks


def main(argv=None):
    """Write the PNGs (and the report) and print the checks as JSON."""
    ap = argparse.ArgumentParser(prog="python -m eps_ros.paper", description=__doc__)
    ap.add_argument("--out", default=os.path.join("docs", "figures"))
    ap.add_argument("--report", default=os.path.join("docs", "paper.md"))
    ap.add_argument("--rrd", metavar="DIR", help="also write the 3D figures as Rerun files")
    ap.add_argument("--small", action="store_true",
                    help="fewer trajectories, shorter runs; no report")
    args = ap.parse_args(argv)
    checks = make(args.out, args.small, args.rrd)
    if not args.small:
        results = claims.run()
        with open(args.report, "w", encoding="utf-8") as fh:
            fh.write(report.render(results))
        checks["claims"] = [{"where": c.where, "verdict": c.verdict, "residual": r}
                            for c, r in results]
    json.dump(checks, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
