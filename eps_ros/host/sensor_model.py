"""The system a monitor watching a sensor holds: built from parameters as the simulator would.

No simulator publishes eps/description when the motion is a real body's (an IMU's
topic): the monitor then takes the catalog parameters of the simulator (``system``,
``euler_top.inertia``, ``custom.file``, ... from the same params file) and builds,
checks and analyses the system with the simulator's own :class:`ParameterPolicy`.
Its description carries a revision of its own, bumped by every accepted change.
"""

from __future__ import annotations

import uuid

from ..dynamics import catalog
from ..dynamics.description import describe
from ..dynamics.simulation import Simulation
from .parameter_policy import SIMULATOR_PARAMETERS


class SensorModel:
    """The described system of catalog parameters ``params`` (a change makes a revision)."""

    #: The parameters it owns: the catalog's (the node's own are the simulator's business).
    PARAMETERS = catalog.PARAMETERS

    def __init__(self, policy, params):
        self.policy = policy
        # the node parameters at their defaults: the policy checks a set as the simulator's
        self.params = {spec.name: spec.default for spec in SIMULATOR_PARAMETERS}
        self.params.update(params)
        change = policy.start(self.params)
        self.params, self.model = change.params, change.model
        self.revision = 0
        self.recording_id = str(uuid.uuid4())

    def change(self, changes):
        """Apply ``changes`` (ParameterRefused if refused); return True if the model changed."""
        change = self.policy.change(self.params, changes, self.model, rebuild=False)
        self.params = change.params
        if change.model is None:
            return False
        self.model = change.model
        self.revision += 1
        return True

    def description(self):
        """Return the eps/description document of the system (steady motions analysed)."""
        p = self.params
        sim = Simulation(self.model, method=p["integration.method"], dt=p["integration.dt"],
                         initial_omega=p["initial.omega"])
        doc = describe(sim, parameters={spec.name: p[spec.name] for spec in self.PARAMETERS})
        doc.update(revision=self.revision, recording_id=self.recording_id, sim_time=0.0,
                   paused=False)
        return doc
