"""Fixed-step integrators for the reduced field, one small class per method.

Every method has the same interface (:class:`FixedStepMethod`): ``step(z, h)``
advances one state (p,) or a batch (B, p) by one step.  ``METHODS`` maps the
``integration.method`` parameter values to the classes.
"""

from .base import FixedStepMethod
from .explicit import RK4, RK8, ExplicitRungeKutta
from .gauss import Gauss4, Gauss6, GaussLegendre

METHODS = {cls.name: cls for cls in (Gauss4, Gauss6, RK4, RK8)}

__all__ = ["FixedStepMethod", "GaussLegendre", "Gauss4", "Gauss6", "ExplicitRungeKutta", "RK4",
           "RK8", "METHODS", "make_method"]


def make_method(name, system) -> FixedStepMethod:
    """Return the integrator ``name`` for ``system``; ModelError lists the allowed names."""
    from ..errors import ModelError
    try:
        cls = METHODS[name] if isinstance(name, str) else None
        if cls is None:
            raise KeyError(name)
    except KeyError:
        raise ModelError(
            f"unknown integration method {name!r}; allowed: {sorted(METHODS)}") from None
    return cls(system)
