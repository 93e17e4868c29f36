"""The engine as a Python library: EPS systems, their motion, steady motions and reversals.

The front door for users in Python and Jupyter (numpy/scipy only; nothing here
imports rclpy or rerun)::

    from eps_ros import dynamics as eps

    model = eps.catalog_model("suslov")          # or custom_model(path), model_of(EPSSystem)
    steady = eps.steady_motions(model.system)    # every SLSM (4.3), stability, index (4.7)
    steady.families                              # steady motions that are not isolated
    path = eps.trajectory(model, 30.0)           # omega, reaction, energy, pose
    events = eps.reversal_events(path)           # unstable_steady, departure, reversal,
                                                 # each forecast and scored
    held = eps.trajectory(model, 30.0, effort=lambda t, omega: -0.1 * omega)   # a command u

A system is (g, I, A, K) as in V. V. Kozlov, *The phenomenon of reversal in the
Euler-Poincare-Suslov nonholonomic systems*: a Lie algebra g
(:class:`LieAlgebra`), an SPD inertia I, constraints A omega = 0 and a Rayleigh
dissipation K (:class:`EPSSystem`, eqs. 1.3, 1.4, 3.1).  The names below are
the public ones; everything else in ``eps_ros.dynamics`` is an internal of the
ROS nodes and may change.  The tutorial is docs/python.md; ``make docs`` builds
the reference.
"""

from .catalog import Model, catalog_model, custom_model, model_of
from .description import describe
from .effort import Effort
from .eps_system import EPSSystem
from .errors import ModelError
from .forecast import Forecaster
from .lie_algebra import LieAlgebra
from .reversal import Event, ReversalDetector, reversal_events
from .simulation import Simulation, Trajectory, ensemble, trajectory
from .steady_families import Family
from .steady_motions import SLSM, SteadySet, steady_motions

__all__ = [
    # systems
    "LieAlgebra", "EPSSystem", "Model", "catalog_model", "custom_model", "model_of",
    "ModelError",
    # motion
    "trajectory", "Trajectory", "ensemble", "Simulation", "Effort",
    # steady motions
    "steady_motions", "SteadySet", "SLSM", "Family",
    # the reversal
    "reversal_events", "Event", "ReversalDetector", "Forecaster",
    # the description document
    "describe",
]
