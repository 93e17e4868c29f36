"""The description document as the Markdown page a recording shows beside the plots."""

from __future__ import annotations


def _number(x):
    return f"{x:.6g}"


def _vector(v):
    return "(" + ", ".join(_number(x) for x in v) + ")"


def _eigenvalues(pairs):
    return ", ".join(_number(re) if im == 0 else f"{_number(re)}{im:+.4g}i" for re, im in pairs)


def markdown(doc):
    """Return a Markdown page of an eps/description document: system, parameters, SLSMs."""
    name = doc.get("system", "?")
    out = [f"# {name}",
           f"n = {doc.get('n')}, p = {doc.get('p')}, labels {', '.join(doc.get('labels', []))}; "
           f"{doc.get('method', '?')} with dt = {doc.get('dt', '?')} s; revision "
           f"{doc.get('revision', 0)} at t = {_number(doc.get('sim_time', 0.0))} s",
           "",
           f"Energy of the initial condition T = {_number(doc.get('energy', 0.0))}; "
           f"initial omega = {_vector(doc.get('initial_omega', []))}",
           "",
           "## Straight lines of steady motions (eq. 4.3)",
           ""]
    motions = doc.get("steady_motions", [])
    if doc.get("all_steady"):
        out.append("Every motion is steady: there are no isolated lines.")
    elif not motions:
        out.append("No isolated real steady line.")
    else:
        out += ["| line | direction (T = 1) | + half | eigenvalues (4.6) | - half | eigenvalues "
                "| index (4.7) |", "|---|---|---|---|---|---|---|"]
        for k, m in enumerate(motions):
            plus, minus = m["stability"]
            out.append(f"| {k} | {_vector(m['direction'])} | {plus} | "
                       f"{_eigenvalues(m['eigenvalues'])} | {minus} | "
                       f"{_eigenvalues(m['eigenvalues_reversed'])} | {m['index']} |")
    families = doc.get("families", [])
    if families:
        out += ["", "## Families of steady motions (not isolated)", "",
                "| family | dimension | degree | span | real points (T = 1): stability |",
                "|---|---|---|---|---|"]
        for k, f in enumerate(families):
            span = "; ".join(_vector(v) for v in f["span"]) if f.get("span") else "not linear"
            points = "; ".join(f"{_vector(w)}: {st}" for w, st in zip(
                f["real_points"], f["stability"])) or "none found"
            out.append(f"| {k} | {f['dimension']} | {f['degree']} | {span} | {points} |")
    if doc.get("theorem3"):
        out += ["", f"Theorem 3 (the index sum) does not apply: {doc['theorem3']}."]
    elif motions:
        out += ["", f"Index sum {doc.get('index_sum')} (Theorem 3: the Euler characteristic of "
                    f"the energy level, {doc.get('euler_characteristic')})"]
    params = doc.get("parameters") or {}
    if params:
        out += ["", "## Parameters", "", "| name | value |", "|---|---|"]
        out += [f"| {key} | {value} |" for key, value in sorted(params.items())]
    return "\n".join(out) + "\n"
