"""``python -m eps_ros.paper [--small] [--out DIR] [--report FILE]``: figures and claims.

Writes every figure as ``DIR/<name>.png`` (default docs/figures) and, unless
``--small``, the claims report (default docs/paper.md); prints the checks as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from . import FIGURES, claims, report


def make(out, small=False):
    """Compute, check and draw every figure into ``out``; return {name: checks}."""
    checks = {}
    for module in FIGURES:
        data = module.compute(small=small)
        checks[module.NAME] = module.checks(data)
        if not small:
            claims.remember_figure(module.NAME, checks[module.NAME])
        module.draw(data, os.path.join(out, module.NAME + ".png"))
    return checks


def main(argv=None):
    """Write the PNGs (and the report) and print the checks as JSON."""
    ap = argparse.ArgumentParser(prog="python -m eps_ros.paper", description=__doc__)
    ap.add_argument("--out", default=os.path.join("docs", "figures"))
    ap.add_argument("--report", default=os.path.join("docs", "paper.md"))
    ap.add_argument("--small", action="store_true",
                    help="fewer trajectories, shorter runs; no report")
    args = ap.parse_args(argv)
    checks = make(args.out, args.small)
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
