"""The mirror's geometry and stamps, checked against their defining equations (no ROS)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from eps_ros import scene
from eps_ros.dynamics import catalog
from eps_ros.dynamics.description import describe, read_description
from eps_ros.dynamics.simulation import Simulation
from eps_ros.host.rerun_settings import viewer_address
from eps_ros.host.stamps import nanoseconds
from eps_ros.mirror.document import markdown
from eps_ros.nodes.messages import stamp


def described(system, **params):
    sim = Simulation(catalog.build({**catalog.defaults(), "system": system, **params}))
    doc = describe(sim)
    return doc, read_description(doc)


@given(st.floats(min_value=0.0, max_value=1e7, allow_nan=False))
def test_the_timeline_is_the_ros_stamp_to_the_nanosecond(t):
    msg = stamp(t)
    assert nanoseconds(t) == msg.sec * 1_000_000_000 + msg.nanosec
    assert 0 <= msg.nanosec < 1_000_000_000


@pytest.mark.parametrize("system, coordinates, curve", [
    ("suslov", "omega", True), ("chaplygin_sleigh", "omega", True),
    ("euler_top", "omega", False), ("caratheodory_sleigh", "omega", False),
    ("suslov_son", "z", False)])
def test_the_drawn_energy_level_and_half_lines_are_at_the_described_energy(
        system, coordinates, curve):
    doc, lines = described(system)
    space = scene.phase_space(lines)
    T, inertia, N = doc["energy"], np.array(doc["inertia"]), lines.system.N
    assert (space.curve is not None) == curve
    # a point drawn at x has kinetic energy 1/2 omega.I.omega = T, omega recovered from x
    to_omega = (lambda x: x) if coordinates == "omega" else (lambda x: N @ x[:N.shape[1]])
    if space.surface is not None:
        for strip in scene.ellipsoid_wireframe(space.surface, 2 * T):
            for x in strip:
                w = to_omega(x)
                assert 0.5 * w @ inertia @ w == pytest.approx(T, rel=1e-12)
    if curve:
        metric, basis = space.curve
        for x in scene.ellipse(metric, 2 * T, basis):
            w = to_omega(x)
            assert 0.5 * w @ inertia @ w == pytest.approx(T, rel=1e-12)
            assert np.allclose(lines.system.constraints @ w, 0.0, atol=1e-12)
    segments = scene.half_line_segments(lines, space, T)
    assert len(segments) == 2 * len(doc["steady_motions"])
    for (label, segment, stability), half in zip(segments, lines.halves):
        w = to_omega(segment[1])
        assert 0.5 * w @ inertia @ w == pytest.approx(T, rel=1e-12)
        # along the half-line's own direction, not the opposite one
        d = half.direction
        assert np.allclose(w / np.linalg.norm(w), d / np.linalg.norm(d), atol=1e-12)
        assert stability == half.stability
        assert stability.replace("_", " ") in label


def test_the_body_box_has_the_principal_moments_of_the_inertia_up_to_scale():
    rotation = np.linalg.qr(np.array([[1.0, 2.0, 0.5], [0.3, -1.0, 2.0], [1.5, 0.2, 1.0]]))[0]
    inertia = rotation @ np.diag([2.0, 3.0, 4.0]) @ rotation.T
    half, axes, moments = scene.body_box(inertia)
    assert np.allclose(axes @ np.diag(moments) @ axes.T, inertia, atol=1e-12)
    assert np.linalg.det(axes) == pytest.approx(1.0)
    # a homogeneous box: I_i = m/3 (a_j^2 + a_k^2)
    box = np.array([half[1]**2 + half[2]**2, half[0]**2 + half[2]**2, half[0]**2 + half[1]**2])
    assert np.allclose(box / box.sum(), moments / moments.sum(), rtol=1e-12)


def test_an_inertia_no_rigid_body_has_is_drawn_with_a_thin_side():
    # the catalog's Suslov top: principal moments 1.51, 2.75, 4.73 break I1 + I2 >= I3
    half, _, moments = scene.body_box(catalog.defaults()["suslov.inertia"])
    assert moments[0] + moments[1] < moments[2]
    assert np.isclose(half.min(), 0.04) and np.isclose(half.max(), 0.5)


@pytest.mark.parametrize("xi, eta", [(0.4, 0.0), (-0.3, -0.2), (0.0, 0.0), (5.0, 1.0)])
def test_the_sleigh_outline_holds_the_blade_point_and_the_centre_of_mass(xi, eta):
    hull, blade = scene.sleigh_outline(xi, eta)
    (x0, y0), (x1, y1) = hull.min(axis=0), hull.max(axis=0)
    for x, y in [(0.0, 0.0), (xi, eta), *blade]:
        assert x0 < x < x1 and y0 < y < y1
    assert np.all(blade[:, 1] == 0.0)       # the blade lies along the body's x axis
    placed = scene.planar([[xi, eta]], 1.0, 2.0, math.pi / 2)
    assert np.allclose(placed, [[1.0 - eta, 2.0 + xi]])


def test_the_description_page_lists_every_half_line_and_the_index_sum():
    doc, _ = described("euler_top")
    page = markdown(doc)
    assert page.startswith("# euler_top\n")
    rows = [line for line in page.splitlines() if line.startswith("| ") and
            line.split("|")[1].strip().isdigit()]
    assert len(rows) == 3
    for row, motion in zip(rows, doc["steady_motions"]):
        assert f"| {motion['stability'][0]} |" in row and f"| {motion['index']} |" in row
    assert f"Index sum {doc['index_sum']}" in page


@pytest.mark.parametrize("url, address", [
    ("rerun+http://127.0.0.1:9876/proxy", ("127.0.0.1", 9876)),
    ("rerun+https://viewer.lab:443/proxy", ("viewer.lab", 443)),
    ("rerun://laptop/proxy", ("laptop", 9876))])
def test_a_viewer_url_gives_its_host_and_port(url, address):
    assert viewer_address(url) == address


@pytest.mark.parametrize("url", ["http://127.0.0.1:9876", "rerun+http://:9876/proxy",
                                 "rerun+http://host:99999/proxy", "viewer"])
def test_a_url_that_is_not_a_viewer_is_refused_with_the_form_expected(url):
    with pytest.raises(ValueError, match="rerun"):
        viewer_address(url)


def symmetric_top_document():
    sim = Simulation(catalog.build({**catalog.defaults(), "system": "euler_top",
                                    "euler_top.inertia": [1, 0, 0, 0, 1, 0, 0, 0, 2]}),
                     initial_omega=[1.0, 0.0, 0.03])
    doc = describe(sim)
    doc.update(sim_time=0.0, revision=0, recording_id="families")
    return doc


def test_a_family_is_drawn_on_the_energy_level_in_its_plane_with_its_stability(tmp_path):
    """The symmetric top's plane w3 = 0: its ellipse on T, in a real file read back."""
    from recordings import Recording as Recorded

    from eps_ros.mirror.recording import Recording
    from eps_ros.mirror.simulator_mirror import SimulatorMirror
    doc = symmetric_top_document()
    lines = read_description(doc)
    T, inertia = doc["energy"], np.array(doc["inertia"])
    (label, strip, stability), = scene.family_curves(lines, scene.phase_space(lines), T)
    assert stability == "degenerate" and label == "family 0: degenerate"
    np.testing.assert_allclose(0.5 * np.einsum("ki,ij,kj->k", strip, inertia, strip), T,
                               rtol=1e-12)
    np.testing.assert_allclose(strip[:, 2], 0.0, atol=1e-15)
    path = tmp_path / "family.rrd"
    mirror = SimulatorMirror(Recording("save", "families", path=str(path), log=lambda *a: None))
    mirror.describe(doc)
    mirror.close()
    recorded = Recorded(path)
    (_, row), = recorded.rows["/phase/family/0"]
    drawn = np.array(row["LineStrips3D:strips"][0])
    np.testing.assert_allclose(drawn, strip, rtol=1e-6)     # float32 in the file
    assert row["LineStrips3D:colors"] == [int.from_bytes(bytes(
        (*scene.STABILITY_COLORS["degenerate"], 255)), "big")]
    (page,) = recorded.rows["/description"][0][1]["TextDocument:text"]
    assert "## Families of steady motions" in page and "Theorem 3 (the index sum) does " \
        "not apply" in page and "Index sum" not in page


def test_the_process_noise_is_recorded_beside_the_command(tmp_path):
    """plots/noise holds the noise force of each state as given, plots/effort the command."""
    from recordings import Recording as Recorded

    from eps_ros import dynamics as eps
    from eps_ros.mirror.recording import Recording
    from eps_ros.mirror.simulator_mirror import SimulatorMirror
    path = eps.trajectory(eps.catalog_model("euler_top"), 0.05, process_noise=0.3, seed=9,
                          effort=[0.1, 0.0, 0.0])
    file = tmp_path / "noise.rrd"
    mirror = SimulatorMirror(Recording("save", "noise", path=str(file), log=lambda *a: None))
    mirror.describe({**describe(Simulation(eps.catalog_model("euler_top"))),
                     "revision": 0, "recording_id": "r", "sim_time": 0.0, "paused": False})
    for t, omega, u, noise in zip(path.t, path.omega, path.effort, path.noise):
        mirror.state(t, omega, np.zeros(3), None, tuple(u), noise)
    mirror.close()
    recorded = Recorded(file)
    noise = recorded.series("/plots/noise")
    assert [t for t, _ in noise] == [nanoseconds(t) for t in path.t]
    np.testing.assert_allclose([v for _, v in noise], path.noise, rtol=1e-15)
    np.testing.assert_allclose([v for _, v in recorded.series("/plots/effort")], path.effort)


def test_a_new_description_clears_the_last_ones_phase_geometry_entity_by_entity(tmp_path):
    """The Euler top's six half-line segments, then the Suslov top's two: at the second
    description's time each entity the first drew and the second does not is cleared
    (flat clears; Rerun's recursive clear is deprecated), and the rest drawn anew."""
    from recordings import Recording

    from eps_ros.mirror.recording import Recording as Sink
    from eps_ros.mirror.simulator_mirror import SimulatorMirror
    docs = []
    for t, system in ((0.0, "euler_top"), (2.0, "suslov")):
        doc = describe(Simulation(catalog.build({"system": system})))
        doc.update(sim_time=t, recording_id="r")
        docs.append(doc)
    path = tmp_path / "switch.rrd"
    mirror = SimulatorMirror(Sink("save", "r", path=str(path)))
    for doc in docs:
        mirror.describe(doc)
        mirror.state(doc["sim_time"] + 0.5, np.array(doc["initial_omega"]),
                     np.zeros(len(doc["initial_omega"])))
    mirror.close()
    rec = Recording(path)
    second = nanoseconds(2.0)
    cleared = {entity for entity, rows in rec.rows.items()
               if any(t == second and "Clear:is_recursive" in v for t, v in rows)}
    first_segments = {e for e in rec.rows if e.startswith("/phase/steady/") and
                      any(t == 0 for t, _ in rec.rows[e])}
    assert len(first_segments) == 6 and first_segments <= cleared
    assert "/phase/energy_level" in cleared and "/phase/trajectory" in cleared
    assert all(v["Clear:is_recursive"] in (False, [False]) for e in cleared for t, v in rec.rows[e]
               if "Clear:is_recursive" in v)
    drawn_again = {e for e in rec.rows if e.startswith("/phase/steady/") and
                   any(t == second and "LineStrips3D:strips" in v for t, v in rec.rows[e])}
    assert len(drawn_again) == 2


def _views(container):
    """Yield (view name, its enclosing container kinds) of a blueprint's tree."""
    for item in getattr(container, "contents", ()):
        if hasattr(item, "contents") and not hasattr(item, "origin"):
            yield from ((name, (type(item).__name__, *kinds)) for name, kinds in _views(item))
        else:
            yield item.name, ()


@pytest.mark.parametrize("noise", [0.0, 0.2])
def test_the_default_layout_shows_the_process_noise_only_when_there_is_some(noise):
    """A quiet run's layout has no process-noise panel and keeps the command u to one small
    row; with noise.process the two share that row as tabs."""
    from eps_ros.host.parameter_policy import SIMULATOR_PARAMETERS
    from eps_ros.mirror.blueprint import default_blueprint, views_of
    params = {spec.name: spec.default for spec in SIMULATOR_PARAMETERS}
    params["noise.process"] = noise
    doc = describe(Simulation(catalog.build({"system": "suslov"})), parameters=params)
    lines = read_description(doc)
    blueprint = default_blueprint(views_of(doc, lines, scene.phase_space(lines)))
    views = dict(_views(blueprint.root_container))
    command = "command u on eps/effort (generalized force)"
    noise_view = "process noise beside u (noise.process)"
    assert command in views
    if noise:
        assert views[noise_view][-1] == "Tabs" and views[command][-1] == "Tabs"
    else:
        assert noise_view not in views and views[command][-1] != "Tabs"
