"""The running system without ROS: what the simulator node hosts, and every change to it.

:class:`SimulationHost` owns the running :class:`~eps_ros.dynamics.simulation.Simulation`,
a switch waiting for its steady motions, the background search of a large
system, the revision, the running parameters and the real-time pacing.  The
``eps_simulator`` node only maps ROS onto it: its on-set-parameters callback
calls :meth:`SimulationHost.check` (validation, no effect), its post-set
callback :meth:`SimulationHost.apply`, every tick :meth:`SimulationHost.advance`,
the services :meth:`reset`, :meth:`reverse`, :meth:`kick`, :meth:`pause` and
the subscriptions :meth:`perturb` and :meth:`effort`.

Every change of what eps/description says goes through one place,
``_announce``: it bumps the revision and hands the new document to the node,
which publishes it.  That is also where the recording's note of a change is
written, so a change is logged, noted and described at one sim time.

When a change takes effect (the contract docs/ros.md states):

- a change that keeps the model takes effect in the call;
- a switch to a system of at most ``SYNC_PATHS`` homotopy paths (p <= 8) waits
  for its steady motions (its default start is off its first line) on a worker
  thread while the running system goes on: the call is answered at once, the
  search starts at the next :meth:`advance` (one search at a time), and the
  switch takes effect at the first :meth:`advance` that finds it done (a few
  ticks later), noted and described at the sim time of that step; a newer switch
  supersedes a waiting one, so a burst of switches never stops the running system;
- a larger system takes effect in the call; its lines arrive in a later revision.

While paused, a user's change (reset, reverse, kick, perturbation, parameter) is
published once, stamped one nanosecond after the state before it: the clock
never goes back, and no stamp ever carries two different states.
"""

from __future__ import annotations

import copy
import math
import time
import uuid
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..dynamics.description import describe
from ..dynamics.effort import labelled_effort
from ..dynamics.errors import ModelError
from ..dynamics.noise import ProcessNoise, chosen_seed, measured, streams
from ..dynamics.simulation import Simulation
from ..dynamics.steady_motions import SteadySet
from ..dynamics.steady_search import (
    SteadySearch,
    find_steady_motions,
    runs_in_background,
    search_paths,
)
from .pacing import Pacer
from .parameter_policy import Change, ParameterRefused, start_omega
from .repeated_log import RepeatedLog, clipped
from .rerun_settings import start_stamp

#: While paused, each change of the state moves sim time on by this much [s], so that
#: the changed state has a stamp of its own (one nanosecond: the stamps' resolution).
PAUSED_STEP = 1e-9
#: A repeated refusal (eps/perturb, parameters) is logged once per this many seconds.
LOG_INTERVAL = 10.0
#: Most wall seconds of work one eps/step call may take: the node answers nothing else
#: during it (a service call is one callback), and Ctrl-C must end it within a second or two.
STEP_CALL_SECONDS = 2.0
#: Wall seconds of trial steps that estimate a call's cost before it is taken.
TRIAL_SECONDS = 0.05


def new_simulation(model, params, steady):
    """Return the Simulation of ``model`` with the integration and start ``params`` ask for."""
    return Simulation(model, method=params["integration.method"], dt=params["integration.dt"],
                      initial_omega=start_omega(model, params), steady=steady)


def _on_cluster(search, scheduler):
    """Return ``search`` (a SteadySearch class), made to run on ``scheduler`` if one is named.

    The scheduler is reached once here, so that one that is not there stops the start
    with a reason (ParameterRefused) instead of failing each search later.
    """
    if not scheduler:
        return search
    from ..cluster import chunk_runner
    try:
        with chunk_runner(scheduler=scheduler):
            pass
    except ModelError as exc:
        raise ParameterRefused("steady_search.scheduler", f"steady_search.scheduler: {exc}") \
            from None
    return partial(search, run_chunks=partial(chunk_runner, scheduler=scheduler))


def _fmt(v):
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


@dataclass
class Accepted:
    """A checked parameter change, ready for :meth:`SimulationHost.apply`.

    ``search`` is the steady-motion search of a rebuilt small system once a
    step has started it (None before: a check starts no thread), ``sim`` the
    Simulation of a rebuilt large one; ``note`` says what was set, for the
    recording.
    """

    change: Change
    note: str
    restart: bool = False
    search: SteadySearch = None
    sim: Simulation = None


@dataclass
class Answer:
    """What a service call did: ``success`` and the sentence that says so."""

    success: bool
    message: str


class SimulationHost:
    """The running system of one simulator: its Simulation, pending switch, revision and pacing.

    ``policy`` is a :class:`~eps_ros.host.parameter_policy.ParameterPolicy`,
    ``params`` every simulator parameter by name; a start that cannot run raises
    ParameterRefused.  ``clock`` gives monotonic wall seconds (the pacing's and
    the health report's); ``log(level, text)`` writes a log line (level 'INFO',
    'WARN', 'ERROR'); ``search`` makes the steady-motion searches
    (:class:`SteadySearch`, or a subclass a test controls).  :meth:`listen`
    connects the node's outputs.

    Sim time is the one clock: it never goes back (eps/reset and a ``system``
    switch restart the trajectory, not the clock), and a stamp is never
    published twice (:meth:`advance` says when there is a new state to publish).
    """

    def __init__(self, policy, params, clock=time.monotonic, log=None, search=SteadySearch):
        self.policy, self.clock = policy, clock
        self.log = log or (lambda level, text: None)
        start = policy.start(params)
        self._search_class = _on_cluster(search, start.params["steady_search.scheduler"])
        self.params = start.params          # what the parameters say
        self.running_params = start.params  # what the running Simulation was built from
        self.model = start.model            # the model the parameters describe
        self.search = None                  # the running system's background search
        if runs_in_background(start.model.system):
            steady = SteadySet(start.model.system.p, pending=True)
            self.search = self._search_class(start.model.system)
        else:
            steady = find_steady_motions(start.model.system)   # a ModelError stops the start
        self.sim = new_simulation(start.model, start.params, steady)
        self.rng = np.random.default_rng(self.params["seed"])
        self.noise_seed = None      # the seed both noise streams run from (chosen if 0)
        self._reseed(start.params["noise.seed"])
        self.revision = -1                  # the first announcement is revision 0
        self.recording_id = str(uuid.uuid4())
        self.recording_started = start_stamp()  # names the run's recordings (both nodes')
        self.recording_file = ""   # the simulator's own .rrd, set by a node that saves one
        self.paused = False
        self.halted = None      # why integration stopped on its own, or None
        self.building = None    # an Accepted switch waiting for its steady motions
        self._superseded = []   # cancelled searches of earlier switches, until they end
        self._lapsed = None         # (received, expires) of the command whose lapse was logged
        self.commands = 0           # eps/effort commands taken
        self.published_t = None     # sim time of the last state published
        self.state_changed = False  # by a user since then (shown even while paused)
        self.pacer = Pacer(self.params["real_time_factor"], self.period)
        self.refusals = RepeatedLog(lambda text: self.log("ERROR", text), LOG_INTERVAL)
        self._window = (clock(), self.sim.t, self.pacer.overruns)
        self._describe = self._note = self._restore_parameters = None
        self._step_seconds = None   # wall seconds per step of the last eps/step call

    # -- noise --------------------------------------------------------------------
    def _reseed(self, seed, params=None):
        """Take the noise seed (0: a fresh one) and start both streams from it."""
        self.noise_seed = chosen_seed(seed)
        self._seed_told = False
        self._tell_seed(params or self.params)
        self._restart_noise()

    def _tell_seed(self, params):
        """Log a chosen seed once there is noise to replay (a quiet run says nothing of it).

        The description carries the seed either way.
        """
        noisy = params["noise.process"] or params["noise.measurement"]
        if noisy and not params["noise.seed"] and not self._seed_told:
            self._seed_told = True
            self.log("INFO", f"noise.seed 0: the noise runs from seed {self.noise_seed} (set "
                             "noise.seed to it to replay this run)")

    def _restart_noise(self):
        """Start the process and measurement streams afresh from the seed."""
        process, self._measurement_rng = streams(self.noise_seed)
        self.sim.set_noise(ProcessNoise(self.params["noise.process"], process))

    def measured(self, omega):
        """Return ``omega`` (the state's) plus N(0, noise.measurement^2) per coordinate.

        What eps/measurement carries: one draw per published state.
        """
        return measured(omega, self.params["noise.measurement"], self._measurement_rng)

    def listen(self, describe, note=None, restore=None):
        """Connect the outputs and announce the running system (revision 0).

        ``describe(doc)`` publishes a description; ``note(t, text, level)`` puts a
        command, change or refusal into the recording at sim time t;
        ``restore(params)`` sets the parameters back to ``params`` (a switch
        accepted earlier that cannot run after all).
        """
        self._describe = describe
        self._note = note or (lambda t, text, level: None)
        self._restore_parameters = restore or (lambda params: None)
        self._announce()

    # -- what the node reads --------------------------------------------------
    @property
    def period(self):
        """Seconds between ticks (1 / publish_rate)."""
        return 1.0 / self.params["publish_rate"]

    def lines_found(self):
        """Return how the steady lines of the running system stand, as words."""
        if self.sim.steady.pending:
            return (f"steady motions searched in the background ({search_paths(self.sim.system)}"
                    " paths; eps/description marks them pending)")
        return f"{len(self.sim.steady.lines)} steady lines"

    def description(self):
        """Return the eps/description document of the running system now."""
        doc = describe(self.sim, parameters=dict(self.params))
        doc.update(revision=self.revision, recording_id=self.recording_id,
                   recording_started=self.recording_started,
                   recording_file=self.recording_file,
                   sim_time=self.sim.t, paused=self.paused, noise_seed=self.noise_seed)
        return doc

    def _announce(self, note=None, level="INFO"):
        """Bump the revision, note what changed, hand the new description to the node."""
        self.revision += 1
        self._step_seconds = None       # what a step costs may have changed
        if note:
            self.note(note, level)
        if self._describe is not None:
            self._describe(self.description())

    def note(self, text, level="INFO"):
        """Put ``text`` into the recording at the current sim time."""
        if self._note is not None:
            self._note(self.sim.t, text, level)

    def refused(self, kind, text):
        """Log a refusal (once per LOG_INTERVAL per kind, with a count) and note it.

        The text is clipped: it repeats what a user sent, which may be anything long.
        """
        text = clipped(text)
        self.refusals.log(kind, text)
        self.note(text, "WARN")

    # -- parameters -----------------------------------------------------------
    def check(self, changes):
        """Return the Accepted change ``changes`` (name -> value) make, or raise ParameterRefused.

        Nothing that runs changes: the values are checked, the models they ask
        for built, a small system's steady-motion search started (its result is
        taken in by a later :meth:`advance`; a search that fails there restores
        the parameters) and a large system's Simulation made.
        """
        change = self.policy.change(self.params, changes, self.model,
                                    rebuild=self.building is not None)
        note = "set " + ", ".join(f"{name} = {value!r}" for name, value in changes.items()
                                  if name in change.params)
        if change.model is None:
            if change.touches("integration.method", "integration.dt") and \
                    not change.touches("initial.omega"):
                self._check_running_state(change.params)
            return Accepted(change, note)
        restart = not change.keep_state or (self.building is not None and
                                            self.building.restart)
        if self.building is not None:
            note = f"{self.building.note}; {note}"      # the earlier change goes with this one
        system = change.model.system
        if runs_in_background(system):
            try:
                sim = new_simulation(change.model, change.params,
                                     SteadySet(system.p, pending=True))
            except ModelError as exc:
                raise ParameterRefused("system", f"{change.model.name} cannot run: "
                                                 f"{exc}") from None
            return Accepted(change, note, restart, sim=sim)
        # the search starts at the next step (:meth:`_finish_build`): a burst of switches
        # starts one search per tick at most, never one per call
        return Accepted(change, note, restart)

    def _check_running_state(self, params):
        """Refuse a method or step that the running state cannot be integrated with."""
        name = "integration.dt" if params["integration.dt"] != self.params["integration.dt"] \
            else "integration.method"
        try:
            Simulation(self.sim.model, params["integration.method"], params["integration.dt"],
                       initial_omega=self.sim.omega, steady=self.sim.steady).check_step()
        except ModelError as exc:
            raise ParameterRefused(name, f"{name}: the running state cannot be integrated "
                                         f"this way: {exc}") from None

    def apply(self, accepted):
        """Carry out a checked change (a switch still searching: at a later :meth:`advance`)."""
        change = accepted.change
        self.params = change.params
        if change.model is None:
            self._carry_out(change)
            return self._announce(accepted.note)
        self.model = change.model
        if self.building is not None:
            if self.building.search is not None:
                self.building.search.cancel()   # superseded by this change
                self._superseded.append(self.building.search)
            self.building = None
        if accepted.sim is not None:
            return self._swap(accepted, accepted.sim,
                              self._search_class(change.model.system))
        self.building = accepted
        return None

    def _carry_out(self, change):
        """Carry out a change on the running Simulation (the model stays)."""
        sim, params = self.sim, change.params
        if change.touches("integration.method", "integration.dt"):
            sim.set_integration(params["integration.method"], params["integration.dt"])
        if change.touches("initial.omega"):
            sim.set_initial(params["initial.omega"])
            sim.reset()
            self.halted = None
        self.state_changed = True
        if change.touches("seed"):
            self.rng = np.random.default_rng(params["seed"])
        if change.touches("noise.seed"):
            self._reseed(params["noise.seed"], params)
        elif change.touches("noise.process"):
            sim.noise.sigma = params["noise.process"]
        if change.touches("noise.process", "noise.measurement"):
            self._tell_seed(params)
        self.pacer.real_time_factor = params["real_time_factor"]
        self.pacer.tick_period = self.period
        self.pacer.anchor(self.clock(), self.sim.t)
        self.running_params = params

    def _swap(self, accepted, sim, search):
        """Run the new Simulation of a changed model from now on (its search may go on)."""
        old = self.sim
        if self.search is not None:
            self.search.cancel()        # the old system's: nobody needs its lines now
        self.search = search
        if accepted.restart:
            sim.reset(t=old.t)
        else:
            sim.continue_from(old)
        if not accepted.change.touches("system") and sim.system.n == old.system.n:
            sim.take_effort(old)        # a system switch clears u, other rebuilds keep it
        noise = old.noise
        old.set_noise(None)             # its step computed ahead gives its draw back
        sim.set_noise(noise)            # the stream goes on
        self.sim, self.halted = sim, None
        self.log("INFO", f"{sim.model.name}: " + (
            "restarted from its initial condition" if accepted.restart
            else f"state kept, energy {old.energy:.12g} -> {sim.energy:.12g}")
            + f"; {self.lines_found()}")
        self._carry_out(accepted.change)
        self._announce(accepted.note)

    def _finish_build(self):
        """Start a waiting switch's search, or swap it in once the search ended."""
        build = self.building
        if build is None:
            return
        if self._superseded:
            self._superseded = [s for s in self._superseded if not s.done()]
        if build.search is None:
            if self._superseded:
                return          # one search at a time: a burst must not pile up threads
            build.search = self._search_class(build.change.model.system)
            if not build.search.done(wait=0.0):
                self.log("INFO", f"{build.change.model.name}: searching its steady motions "
                                 f"in the background; {self.sim.model.name} goes on meanwhile")
        if not build.search.done():
            return
        self.building = None
        change = build.change
        try:
            if build.search.error is not None:
                raise build.search.error
            sim = new_simulation(change.model, change.params, build.search.result)
        except ModelError as exc:
            # the call was answered long ago: the parameters go back
            self.log("ERROR", f"{change.model.name} cannot run: {exc}; "
                              f"{self.sim.model.name} goes on, parameters restored")
            self.note(f"{build.note} failed: {change.model.name} cannot run: {exc}", "ERROR")
            self.params, self.model = self.running_params, self.sim.model
            self._restore_parameters(self.running_params)
            return
        self._swap(build, sim, None)

    def _finish_search(self):
        """Put the lines of a finished background search into the description."""
        search = self.search
        if search is None or not search.done():
            return
        self.search = None
        if search.error is not None:
            self.log("ERROR", f"{self.sim.model.name}: {search.error}; the description "
                              "lists no steady motions (search_failed says why)")
            steady = SteadySet(self.sim.system.p, failed=str(search.error))
        else:
            steady = search.result
            self.log("INFO", f"{self.sim.model.name}: {len(steady.lines)} steady lines found "
                             f"in {search.seconds:.3g} s ({search.stats.paths} paths)")
        self.sim.set_steady(steady)
        self._announce()

    # -- running --------------------------------------------------------------
    def advance(self, wall, share=None):
        """Integrate what is due at monotonic time ``wall``; return True if there is a new state.

        A finished search is taken in first.  With ``share`` the integration may
        take that share of a tick period of real time (time.monotonic()); what
        it could not do is counted as an overrun.  While paused, a user's change
        is still shown (at the paused time).
        """
        self._finish_build()
        self._finish_search()
        if self.halted:
            return False
        if self.paused:
            if self.state_changed:
                self.sim.shift_time(PAUSED_STEP)    # its own stamp, the clock goes on
            return self._published_if(self.state_changed)
        target = self.pacer.target(wall, self.sim.t)
        deadline = None if share is None else time.monotonic() + share * self.period

        def run():
            if not self.sim.advance_to(target, latest_step=True, deadline=deadline):
                self.pacer.fell_behind(wall, target, self.sim.t)

        if not self._integrated(run):
            return False
        # a stamp is never published twice by the clock
        return self._published_if(self.published_t is None or self.sim.t > self.published_t)

    def _integrated(self, run):
        """Call ``run`` (it integrates); return True, or False after halting on its failure.

        The one place a failed step or a non-finite state halts the integration, for
        the paced run and for eps/step alike; the watchdog is checked after either.
        """
        try:
            run()
        except ModelError as exc:
            return self._halt(str(exc))
        if not self.sim.is_finite():
            return self._halt(f"the state became non-finite near t = {self.sim.t:.6g} s")
        self._watch_effort()
        return True

    def _watch_effort(self):
        """Log once when the last command's time ran out (it no longer acts: u = 0)."""
        effort = self.sim.effort
        if effort is None or self.sim.applied_effort is not None:
            return
        # by when it was taken and when it ran out, not by identity: a rebuild (a
        # constraint change) moves the command to the new system as a new object
        lapse = (effort.received, effort.expires)
        if self.sim.t >= effort.expires and lapse != self._lapsed:
            self._lapsed = lapse
            text = (f"eps/effort: no command for effort.timeout = "
                    f"{effort.expires - effort.received:g} s; u = 0 from t = "
                    f"{effort.expires:.6g} s")
            self.log("INFO", text)
            self.note(text)

    def _published_if(self, new):
        if new:
            self.published_t, self.state_changed = self.sim.t, False
        return new

    def _halt(self, reason):
        self.halted = f"{reason}; integration stopped, call eps/reset"
        self.log("ERROR", self.halted)
        self.note(self.halted, "ERROR")
        return False

    def health(self, wall=None):
        """Return (level, message, values) of /diagnostics over the window since the last call."""
        wall = self.clock() if wall is None else wall
        t, overruns = self.sim.t, self.pacer.overruns
        wall0, t0, overruns0 = self._window
        self._window = (wall, t, overruns)
        achieved = (t - t0) / (wall - wall0) if wall > wall0 and t >= t0 else 0.0
        energy = self.sim.energy if self.sim.is_finite() else math.nan
        if self.halted is None and not math.isfinite(energy):
            self._halt(f"the energy overflowed near t = {t:.6g} s")
        if self.halted:
            level, message = "ERROR", self.halted
        elif overruns > overruns0:
            level, message = "WARN", (
                f"running at {achieved:.3g} x real time instead of "
                f"{self.pacer.real_time_factor:g}: {overruns - overruns0} ticks ran out of "
                f"time in the last {wall - wall0:.2g} s")
        else:
            level, message = "OK", "paused" if self.paused else "running"
        values = {
            "system": self.sim.model.name,
            "energy": energy,
            "energy_drift": self.sim.energy_drift if math.isfinite(energy) else math.nan,
            "sim_time": t,
            "real_time_factor": achieved,
            "window": wall - wall0,
            "real_time_factor_target": self.pacer.real_time_factor,
            "overruns": overruns,
            "lost_sim_time": self.pacer.lost_sim_time,
            "paused": self.paused,
            "halted": self.halted is not None,
            "building": self.building.change.model.name if self.building else "",
            "steady_search": (f"{self.search.fraction:.2f}" if self.search is not None
                              else "done"),
            "method": self.sim.method.name,
            "dt": self.sim.dt,
            "steps": self.sim.steps,
            "substeps": self.sim.substeps,
            "refused_inputs": self.refusals.total,
        }
        values.update(self._effort_values())
        return level, message, values

    @property
    def acting_effort(self):
        """The command acting now (an Effort), or None: u = 0, or paused.

        While paused nothing acts: a command taken then is held for the next step (the
        Simulation has that step under it already) and acts once the run resumes.
        """
        return None if self.paused else self.sim.applied_effort

    @property
    def acting_noise(self):
        """The process noise force acting now (n values), or None: no noise, or paused."""
        return None if self.paused else self.sim.noise_u

    def _effort_values(self):
        """Return the /diagnostics values of the command input: u applied, its age, its power."""
        sim = self.sim
        applied = self.acting_effort
        u = applied.u if applied is not None else (0.0,) * sim.system.n
        noise = self.acting_noise
        return {
            "effort": _fmt(u),
            "effort_age": sim.t - sim.effort.received if sim.effort is not None else math.nan,
            "effort_power": applied.power_at(sim.z) if applied is not None else 0.0,
            "effort_commands": self.commands,
            "noise": _fmt(noise if noise is not None else (0.0,) * sim.system.n),
            "noise_seed": self.noise_seed,
        }

    # -- services and input ---------------------------------------------------
    def reset(self):
        """Back to the initial condition (a new trajectory_start, a new revision).

        After a halt the command is dropped too (u = 0): it may be what the state
        could not take, and sim time, which the effort.timeout watchdog counts, stood
        still.
        """
        if self.halted:
            self.sim.clear_effort()
        self.sim.reset()
        self.rng = np.random.default_rng(self.params["seed"])
        self._restart_noise()       # a replay from the reset draws what this run drew
        try:
            self.sim.check_step()
        except ModelError as exc:
            self.halted = (f"the initial condition cannot be integrated: {exc}; set "
                           "initial.omega or integration.dt")
            return Answer(False, self.halted)
        self.halted, self.state_changed = None, True
        self.pacer.anchor(self.clock(), self.sim.t)
        answer = Answer(True, f"reset to omega = {_fmt(self.sim.omega)} at t = {self.sim.t:.6g}")
        self._announce()      # a new trajectory_start: the monitor restarts its tracking
        return answer

    def reverse(self):
        """Omega -> -omega: the paper's experiment."""
        if self.halted:
            return Answer(False, self.halted)
        self.sim.reverse()
        self.state_changed = True
        return Answer(True, f"omega reversed to {_fmt(self.sim.omega)} at t = {self.sim.t:.6g}")

    def kick(self):
        """Add a random perturbation of relative size ``perturbation.magnitude``."""
        if self.halted:
            return Answer(False, self.halted)
        try:
            delta = self.sim.kick(self.rng, self.params["perturbation.magnitude"])
        except ModelError as exc:
            return Answer(False, f"eps/kick refused: {exc}")
        self.state_changed = True
        return Answer(True, f"kicked by delta omega = {_fmt(delta)} at t = {self.sim.t:.6g}")

    def step(self):
        """Advance a paused simulation by exactly ``step.count`` steps (eps/step, lockstep).

        The steps start at the state shown (its time becomes a grid point), a
        command taken before acts in them under the zero-order hold, and the
        effort.timeout watchdog counts their sim time.  The node publishes the
        state at the last step.
        """
        if not self.paused:
            return Answer(False, "eps/step refused: it advances a paused simulation; call "
                                 "eps/pause with data: true first")
        if self.halted:
            return Answer(False, self.halted)
        count = self.params["step.count"]
        self.sim.align()
        known = self._step_seconds
        cost = known * count if known is not None and known * count < 0.25 * \
            STEP_CALL_SECONDS else self._step_cost(count)
        if cost > STEP_CALL_SECONDS:
            per = cost / count
            return Answer(False, (
                f"eps/step refused: {count} steps would take ~{cost:.3g} s here "
                f"({per:.3g} s each, as measured here); one call may take "
                f"{STEP_CALL_SECONDS:g} s, so that the node keeps answering its services and "
                f"signals: set step.count to at most {max(1, int(STEP_CALL_SECONDS / per))} "
                "and call eps/step again (the state is unchanged)"))
        started = time.perf_counter()
        if not self._integrated(lambda: self.sim.step(count)):
            return Answer(False, self.halted)
        # the next call's cost from this one's, until a revision (a change) makes it unknown
        self._step_seconds = (time.perf_counter() - started) / count
        self._published_if(True)        # the node publishes the state at the last step
        return Answer(True, f"stepped {count} x dt = {self.sim.dt!r} s to t = {self.sim.t!r}")

    def _step_cost(self, count):
        """Return the wall seconds ``count`` steps take here, estimated on a copy.

        The copy takes 1, 2, 4, ... steps until TRIAL_SECONDS have passed (or all of
        them are done): its own noise stream, so the real steps draw what they would
        have.  A copy that fails leaves the failure to the real steps.
        """
        trial = copy.deepcopy(self.sim)
        done, k, started = 0, 1, time.perf_counter()
        try:
            while done < count:
                k = min(k, count - done)
                trial.step(k)
                done += k
                if time.perf_counter() - started > TRIAL_SECONDS:
                    break
                k *= 2
        except ModelError:
            return 0.0
        return (time.perf_counter() - started) / max(done, 1) * count

    def pause(self, paused):
        """Stop (True) or resume (False) the integration; the description says which."""
        paused = bool(paused)
        if self.paused != paused:
            self.paused = paused
            self._announce()    # consumers see why states stop
        if not paused:
            self.pacer.anchor(self.clock(), self.sim.t)
        return Answer(True, ("paused" if paused else "resumed") + f" at t = {self.sim.t:.6g}")

    def effort(self, names, values):
        """Take a command (labelled generalized force); return False when refused.

        It acts from the next step boundary for effort.timeout sim seconds (0: until
        the next command); while paused it is kept and acts once running again.
        """
        try:
            u = labelled_effort(self.sim.system, names, values, self.params["effort.max"],
                                bound="effort.max")
            self.sim.command(u, self.params["effort.timeout"])
            self.commands += 1
        except ModelError as exc:
            self.refused(f"eps/effort: {exc}",
                         f"eps/effort refused: {exc}; the previous command stays")
            return False
        return True

    def perturb(self, delta_omega):
        """Add delta-omega (projected onto the constraints); return False when refused."""
        try:
            if self.halted:
                raise ModelError(self.halted)
            self.sim.perturb(delta_omega)
        except ModelError as exc:
            self.refused(f"eps/perturb: {exc}", f"eps/perturb refused: {exc}")
            return False
        self.state_changed = True
        self.note(f"eps/perturb: delta omega = {_fmt(delta_omega)}")
        return True
