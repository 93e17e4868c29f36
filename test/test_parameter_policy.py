"""The simulator's parameter rules without ROS: every value is refused with a reason or runs.

Property-based (hypothesis): parameter values of every type and size, custom
system files (random YAML, bytes that are not UTF-8, deep nesting, alias
bombs), params files and perturbations.  Asserted: nothing escapes but the
refusal type, a refusal names the parameter and what is allowed, and an
accepted value builds a system whose state stays finite.  ``make fuzz`` runs
the deep profile (HYPOTHESIS_PROFILE=deep).
"""

import math
import os
import time

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

from eps_ros.dynamics import catalog
from eps_ros.dynamics.bounded_yaml import MAX_BYTES, load_yaml
from eps_ros.dynamics.errors import ModelError
from eps_ros.dynamics.integrators import METHODS
from eps_ros.dynamics.simulation import Simulation
from eps_ros.host.parameter_policy import (
    BY_NAME,
    CHOICES,
    MAX_STEPS_PER_SECOND,
    SIMULATOR_PARAMETERS,
    ParameterPolicy,
    ParameterRefused,
    check,
)
from eps_ros.params_file import load_params_file

# make test: the same examples on every run (derandomized), so that a clean clone's suite
# costs the same every time and a failure is one every run sees; make fuzz draws anew
settings.register_profile("ci", max_examples=150, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow,
                                                 HealthCheck.function_scoped_fixture])
settings.register_profile("deep", parent=settings.get_profile("ci"), max_examples=3000,
                          derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

NAMES = [p.name for p in SIMULATOR_PARAMETERS]
POLICY = ParameterPolicy()
DEFAULTS = POLICY.start({p.name: p.default for p in SIMULATOR_PARAMETERS})
#: Words a refusal uses to say what is allowed.
ALLOWED = ("must", "allowed", "at most", "read-only", "cannot", "needs", "out of range",
           "not valid", "not UTF-8", "nested", "expected", "unknown", "give exactly",
           "required", "linearly dependent", "is not a Lie algebra", "stands for")

def spd(n, seed):
    a = np.random.default_rng(seed).standard_normal((n, n))
    return (a @ a.T + n * np.eye(n)).ravel().tolist()


floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, -0.0, 1e308, -1e308, 1e-308, 5e-324, 1e-7, 0.1000001,
                                    1e6, 1e12, 1e13]))
scalars = st.one_of(floats, st.integers(-2**70, 2**70), st.booleans(),
                    st.text(max_size=20), st.sampled_from(catalog.SYSTEMS + ("gauss4", "rk8")))
arrays = st.one_of(st.lists(floats, max_size=70), st.lists(st.integers(-10, 10), max_size=20),
                   st.lists(scalars, max_size=5))
values = st.one_of(scalars, arrays)


def near_valid(name):
    """Values of the right type, mostly inside the range: the accepted paths get exercised."""
    spec = BY_NAME[name]
    lo = -10.0 if spec.minimum is None else spec.minimum
    hi = 10.0 if spec.maximum is None else spec.maximum
    if spec.kind == "double":
        return st.floats(lo, hi)
    if spec.kind == "integer":
        return st.integers(int(lo), int(min(hi, 50)))
    if spec.kind == "bool":
        return st.booleans()
    if spec.kind == "string":
        return st.sampled_from(CHOICES.get(name, ("odom", "base_link", "map")))
    sizes = {"suslov.inertia": 9, "euler_top.inertia": 9, "suslov.constraint": 3,
             "initial.omega": 3, "suslov_son.mass_tensor": 16}
    n = sizes[name]
    if n in (9, 16):
        side = int(n ** 0.5)
        return st.integers(0, 10**6).map(lambda seed: spd(side, seed))
    return st.lists(st.floats(-5.0, 5.0), min_size=n, max_size=n)


assignments = st.sampled_from(NAMES).flatmap(
    lambda name: st.tuples(st.just(name), st.one_of(near_valid(name), near_valid(name), values)))


def note(kind):
    if currently_in_test_context():
        event(kind)


def assert_refusal_is_clear(exc, names):
    note("refused")
    text = str(exc)
    assert exc.name in names, (exc.name, names)
    assert exc.name in text or exc.name.split(".")[-1] in text, text
    assert any(word in text for word in ALLOWED), text


def assert_runs(change):
    """An accepted change builds a Simulation whose state stays finite for a few steps."""
    note("accepted, rebuilt" if change.model else "accepted")
    model = change.model or DEFAULTS.model
    if model.system.p > 5:
        return      # the steady-motion search of p > 5 takes seconds; its model was built
    params = change.params
    sim = Simulation(model, method=params["integration.method"], dt=params["integration.dt"],
                     initial_omega=params["initial.omega"] if len(params["initial.omega"]) ==
                     model.system.n else None)
    sim.step(5)
    assert sim.is_finite() and math.isfinite(sim.energy)
    assert params["real_time_factor"] / params["integration.dt"] <= MAX_STEPS_PER_SECOND


@given(assignments)
@example(("sleigh.mass", 1e308))
@example(("sleigh.inertia", 1e308))
@example(("suslov.inertia", [1e308, 0, 0, 0, 1e308, 0, 0, 0, 1e308]))
@example(("euler_top.inertia", [1e308] * 9))
@example(("integration.dt", 1e-7))
@example(("integration.dt", 0.1000001))
@example(("publish_rate", 1e-9))
@example(("publish_rate", 0.0))
@example(("publish_rate", 100))
@example(("initial.omega", [1e150, 0.0, 0.0]))
@example(("system", "custom"))
@example(("use_sim_time", True))
def test_any_single_value_is_refused_clearly_or_runs(assignment):
    name, value = assignment
    try:
        change = POLICY.change(DEFAULTS.params, {name: value}, DEFAULTS.model)
    except ParameterRefused as exc:
        assert_refusal_is_clear(exc, {name})
        return
    assert_runs(change)
    if name in change.params:
        # what was accepted is the canonical value: an integer given for a double is a double
        assert type(change.params[name]) is type(check(name, change.params[name]))


@given(st.lists(assignments, min_size=2, max_size=5))
def test_any_parameter_set_is_refused_clearly_or_runs(assignments):
    changes = dict(assignments)
    try:
        change = POLICY.change(DEFAULTS.params, changes, DEFAULTS.model)
    except ParameterRefused as exc:
        assert_refusal_is_clear(exc, set(changes))
        return
    assert_runs(change)


@pytest.mark.parametrize("system", catalog.SYSTEMS[:-1])
def test_a_value_for_a_system_not_running_is_refused_when_set(system):
    # sleigh.inertia = 1e308 used to be accepted while the Suslov top ran, then crash the
    # switch to the sleigh; now every system a value feeds is built when it is set
    for name, bad in (("sleigh.inertia", 1e308), ("euler_top.inertia", [1e308] * 9),
                      ("suslov_son.mass_tensor", [1e12, 0, 0, 1e-12])):
        with pytest.raises(ParameterRefused) as refused:
            POLICY.change({**DEFAULTS.params, "system": system}, {name: bad}, DEFAULTS.model)
        assert refused.value.name == name


def test_the_rules_of_rates_and_steps():
    p, model = DEFAULTS.params, DEFAULTS.model
    with pytest.raises(ParameterRefused, match="steps per wall second"):
        POLICY.change({**p, "integration.dt": 1e-4}, {"real_time_factor": 100.0}, model)
    with pytest.raises(ParameterRefused, match=r"publish_rate must be in \[0.1, 2000\]; "
                                               r"got 1e-09"):
        POLICY.change(p, {"publish_rate": 1e-9}, model)
    assert POLICY.change(p, {"publish_rate": 100}, model).params["publish_rate"] == 100.0
    with pytest.raises(ParameterRefused, match="read-only"):
        POLICY.change(p, {"publish_clock": False}, model)
    # rclpy's own parameters are not the policy's business
    assert POLICY.change(p, {"use_sim_time": True}, model).changed == frozenset()
    with pytest.raises(ParameterRefused, match="must be a double; got a string"):
        POLICY.change(p, {"publish_rate": "fast"}, model)


def test_what_a_change_does():
    p, model = DEFAULTS.params, DEFAULTS.model
    physics = POLICY.change(p, {"suslov.inertia": spd(3, 1)}, model)
    assert physics.model is not None and physics.keep_state
    switch = POLICY.change(p, {"system": "euler_top"}, model)
    assert switch.model.name == "euler_top" and not switch.keep_state
    other = POLICY.change(p, {"sleigh.mass": 2.0}, model)      # feeds a system not running
    assert other.model is None and other.touches("sleigh.mass")
    start = POLICY.change(p, {"initial.omega": [1.0, 0.5, 0.0]}, model)
    assert start.model is None and start.touches("initial.omega")


# -- files ---------------------------------------------------------------------

yaml_values = st.recursive(
    st.one_of(floats, st.integers(-5, 5), st.text(max_size=5), st.none(), st.booleans()),
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.sampled_from(
                                ["name", "labels", "basis", "structure_constants", "inertia",
                                 "constraints", "dissipation", "other"]), inner, max_size=4)),
    max_leaves=30)
so3 = {"basis": [[[0, 0, 0], [0, 0, -1], [0, 1, 0]], [[0, 0, 1], [0, 0, 0], [-1, 0, 0]],
                 [[0, -1, 0], [1, 0, 0], [0, 0, 0]]],
       "inertia": [[2, 0, 0], [0, 3, 0], [0, 0, 4]]}


def custom_change(tmp_path, payload):
    path = tmp_path / "system.yaml"
    path.write_bytes(payload if isinstance(payload, bytes) else payload.encode())
    return POLICY.change({**DEFAULTS.params, "system": "custom"}, {"custom.file": str(path)},
                         DEFAULTS.model)


@given(st.one_of(yaml_values,
                 st.fixed_dictionaries({}, optional={**{k: yaml_values for k in so3},
                                                     "constraints": yaml_values,
                                                     "name": yaml_values})))
def test_any_custom_file_is_refused_clearly_or_runs(tmp_path, doc):
    try:
        change = custom_change(tmp_path, yaml.safe_dump(doc))
    except ParameterRefused as exc:
        assert_refusal_is_clear(exc, {"custom.file"})
        return
    assert_runs(change)


@pytest.mark.parametrize("payload,reason", [
    (b"name: \xff\xfe\n", "not UTF-8"),
    ("[" * 20000 + "]" * 20000, "nested more than"),
    ("a: &a [1,1,1,1,1,1,1,1,1]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\nc: &c [*b,*b,*b,*b,*b,*b,"
     "*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\ne: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\n"
     "f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]\nname: [*f,*f,*f,*f,*f,*f,*f,*f,*f]\n", "stands for"),
    ("x" * (MAX_BYTES + 1), "bytes; at most"),
    (yaml.safe_dump({**so3, "name": ["not", "a", "string"]}), "'name' must be a string"),
])
def test_hostile_custom_files_are_refused_without_blocking(tmp_path, payload, reason):
    start = time.monotonic()
    with pytest.raises(ParameterRefused, match=reason):
        custom_change(tmp_path, payload)
    # not a benchmark (a refusal takes 0.5 s at most here): the unbounded parse of the
    # nested file blocked the node for 17 s, the alias bomb for longer
    assert time.monotonic() - start < 10.0


def test_a_good_custom_file_runs(tmp_path):
    assert_runs(custom_change(tmp_path, yaml.safe_dump({**so3, "constraints": [[0, 0, 1]]})))


@given(st.binary(max_size=200) | st.text(max_size=200) | yaml_values.map(yaml.safe_dump))
def test_any_params_file_is_read_or_refused(tmp_path, payload):
    path = tmp_path / "params.yaml"
    path.write_bytes(payload if isinstance(payload, bytes) else payload.encode())
    try:
        params = load_params_file(str(path))
    except ModelError as exc:
        assert "params file" in str(exc)
        return
    assert isinstance(params, dict)


def test_the_bounded_reader_reads_what_a_user_writes(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("inertia: &I [[1, 0], [0, 1]]\ncopy: *I\n")
    assert load_yaml(str(path), "file") == {"inertia": [[1, 0], [0, 1]], "copy": [[1, 0], [0, 1]]}


# -- perturbations ---------------------------------------------------------------

SUSLOV = Simulation(catalog.build({"system": "suslov"}))


@given(st.one_of(st.lists(floats, max_size=6), st.lists(st.integers(-2**70, 2**70), max_size=4),
                 st.lists(scalars, max_size=4)))
@example([1e300, 0.0, 0.0])
@example([1e6, 1e6, 0.0])
@example([362, -8325, 362])
def test_any_perturbation_is_refused_clearly_or_integrated_or_halts(delta):
    sim = Simulation(SUSLOV.model, steady=SUSLOV.steady)
    z = sim.z
    try:
        sim.perturb(delta)
    except ModelError as exc:
        assert "perturb" in str(exc) and any(word in str(exc) for word in ALLOWED)
        np.testing.assert_array_equal(sim.z, z)     # refused: the state is unchanged
        return
    try:
        sim.step(3)
    except ModelError as exc:
        # |omega| dt far from small: the node halts with this reason until eps/reset
        assert "non-finite" in str(exc) or "converge" in str(exc), exc
        sim.reset()
        sim.step(3)
    assert sim.is_finite() and math.isfinite(sim.energy)


def test_an_unquoted_off_is_the_mirror_mode_off():
    # `-p rerun.mode:=off` and `rerun: {mode: off}` reach the node as YAML's false
    assert check("rerun.mode", False) == "off"
    with pytest.raises(ParameterRefused, match="rerun.mode must be a string; got a bool"):
        check("rerun.mode", True)


# -- every accepted state runs: tiny and huge omega, large perturbations ----------------
#: The energy each method keeps over at most 10 s, relative (Gauss: rounding; explicit: the
#: substep rule's 1e-6 per step over at most 1000 grid steps).
ENERGY_TOLERANCE = {"gauss4": 1e-10, "gauss6": 1e-10, "rk4": 2e-3, "rk8": 2e-3}
RUN = settings(max_examples=max(8, settings().max_examples // 10), deadline=None)


#: Sim seconds an accepted start or perturbation of the drawn examples is run: a halt came
#: at the first steps after acceptance; near the largest |omega| accepted (~1e6) every
#: step is thousands of substeps, so 10 s of one example took 50 CPU-seconds.
DRAWN_SECONDS = 1.0


def runs(params, omega=None, perturbation=None, seconds=10.0):
    """Accepted (check_initial / perturb) means: ``seconds`` of sim time, finite, energy kept."""
    model = POLICY.build(params)
    sim = Simulation(model, params["integration.method"], params["integration.dt"],
                     initial_omega=omega)
    if perturbation is not None:
        try:
            sim.perturb(perturbation)
        except ModelError as exc:
            event("perturbation refused")
            assert "cannot be integrated" in str(exc) or "<= 1e+06" in str(exc), exc
            return False
    energy = sim.energy
    sim.advance_to(sim.t + seconds)
    assert sim.is_finite(), (omega, perturbation)
    if energy > 0.0:
        assert abs(sim.energy / energy - 1.0) <= ENERGY_TOLERANCE[sim.method.name]
    assert sim.pose.drift() < 1e-12
    return True


@RUN
@given(exponent=st.floats(-300.0, 6.0), direction=st.lists(st.floats(-1.0, 1.0), min_size=3,
                                                            max_size=3),
       method=st.sampled_from(sorted(METHODS)))
@example(exponent=-300.0, direction=[1.0, 1.0, 0.0], method="gauss4")
@example(exponent=-200.0, direction=[1.0, 0.0, 0.0], method="gauss4")
@example(exponent=-300.0, direction=[1.0, 1.0, 0.0], method="rk4")
def test_an_accepted_initial_omega_runs_from_1e_300_to_1e6(exponent, direction, method):
    omega = [10.0 ** exponent * x for x in direction]
    params = {**DEFAULTS.params, "integration.method": method, "initial.omega": omega}
    try:
        POLICY.change(DEFAULTS.params, {"integration.method": method, "initial.omega": omega},
                      DEFAULTS.model)
    except ParameterRefused as exc:
        event("refused")
        assert "cannot be integrated" in str(exc) or "<= 1e+06" in str(exc), exc
        return
    if not any(omega):
        return
    runs(params, omega=omega, seconds=DRAWN_SECONDS)


@RUN
@given(size=st.floats(0.0, 1e6), method=st.sampled_from(sorted(METHODS)))
@example(size=5000.0, method="gauss4")
@example(size=6000.0, method="gauss4")
@example(size=9000.0, method="gauss4")
def test_an_accepted_perturbation_runs(size, method):
    runs({**DEFAULTS.params, "integration.method": method}, perturbation=[size, size, 0.0],
         seconds=DRAWN_SECONDS)


def test_no_islands_every_perturbation_up_to_9000_is_taken_and_runs():
    """Before: 2000, 4000, 7000, 8000 refused; 3000 ran; 5000, 6000, 9000 taken and halted."""
    for size in range(1000, 10000, 1000):
        assert runs(DEFAULTS.params, perturbation=[size, size, 0.0]), size


def test_refusals_read_as_sentences():
    # no numpy reprs, no warnings on the way, one "refused" per refusal
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for changes in ({"initial.omega": [1e7, 0.0, 0.0]},
                        {"suslov.constraint": [1e308, 1e308, 0.0]},
                        {"suslov.inertia": [1e150, 0, 0, 0, 1, 0, 0, 0, 1]}):
            with pytest.raises(ParameterRefused) as refused:
                POLICY.change(DEFAULTS.params, changes, DEFAULTS.model)
            assert "np." not in str(refused.value), refused.value


def test_start_values_of_systems_that_do_not_run_are_checked_at_start(tmp_path):
    deep = tmp_path / "deep.yaml"
    deep.write_text("name: " + "[" * 40 + "]" * 40 + "\n")
    for name, value, reason in (
            ("euler_top.inertia", [1.0, 0, 0, 0, -2.0, 0, 0, 0, 3.0], "positive definite"),
            ("suslov_son.mass_tensor", [1.0, 2.0, 3.0], "16 values"),
            ("custom.file", str(deep), "nested")):
        with pytest.raises(ParameterRefused, match=reason) as refused:
            POLICY.start({**DEFAULTS.params, name: value})
        assert refused.value.name == name
        assert name in str(refused.value) or refused.value.name == name
