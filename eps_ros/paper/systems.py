"""The paper's systems as catalog models, for the figures and the claims alike."""

from __future__ import annotations

import numpy as np

from ..dynamics import catalog


def suslov(inertia, a):
    """Return the catalog's Suslov model with inertia I (3 x 3) and constraint vector a."""
    return catalog.build({"system": "suslov", "suslov.inertia": list(np.ravel(inertia)),
                          "suslov.constraint": list(a)})


def sleigh(J0, xi, eta, m=1.0, friction=None):
    """Return the catalog's Chaplygin sleigh, or the friction sleigh with ``friction`` k."""
    params = {"system": "chaplygin_sleigh" if friction is None else "caratheodory_sleigh",
              "sleigh.mass": m, "sleigh.inertia": J0, "sleigh.xi": xi, "sleigh.eta": eta}
    if friction is not None:
        params["sleigh.friction"] = friction
    return catalog.build(params)
