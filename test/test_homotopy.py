"""The per-path tracker against the common-step tracker it replaced, and its endgame."""

import numpy as np
import pytest
import reference_homotopy
from random_systems import random_spd, random_system
from reference_homotopy import same_lines

from eps_ros.dynamics import catalog, homotopy
from eps_ros.dynamics.eps_system import EPSSystem
from eps_ros.dynamics.lie_algebra import LieAlgebra
from eps_ros.dynamics.steady_motions import steady_motions

#: Random systems per p compared with the reference in the suite (bench/steady.py: 50 each,
#: the same verdict on every run so far); the reference tracker's cost grows as 2^p, so the
#: larger p get fewer: ~15 CPU-seconds in all.
SAMPLES = {3: 20, 4: 20, 5: 10, 6: 6, 7: 3, 8: 2}


@pytest.mark.parametrize("p", sorted(SAMPLES))
def test_same_lines_as_the_reference_on_random_systems(p):
    rng = np.random.default_rng(1000 + p)
    for trial in range(SAMPLES[p]):
        sysm = random_system(rng, p)
        stats = homotopy.Tracking()
        new = homotopy.real_projective_solutions(sysm.Q, stats=stats)
        old = reference_homotopy.real_projective_solutions(sysm.Q)
        assert same_lines(new, old), f"p={p} trial={trial}: {len(new)} lines, reference {len(old)}"
        # a generic system: every path ends at a regular point, none is lost
        assert stats.paths == 2 ** (p - 1)
        assert stats.nonsingular == stats.paths, stats


@pytest.mark.parametrize("name", [s for s in catalog.SYSTEMS if s != "custom"])
def test_catalog_lines_and_indices_unchanged(name):
    """Every catalog system (defaults): the same lines, hence the same indices, as before."""
    model = catalog.build(catalog.defaults() | {"system": name})
    sysm = model.system
    steady = steady_motions(sysm)
    if steady.all_steady:
        return
    W = np.eye(sysm.p) if not np.any(sysm.D) else None
    if W is None:
        from scipy.linalg import null_space
        W = null_space(sysm.D, rcond=1e-12)
    P = np.einsum("aij,ib,jc->abc", sysm.Q, W, W)
    old = [W @ y for y in reference_homotopy.real_projective_solutions(P)]
    new = [line.z / np.linalg.norm(line.z) for line in steady.lines]
    assert same_lines(new, [x / np.linalg.norm(x) for x in old])


def test_a_double_root_is_found_by_the_endgame():
    """(y1 - y2)^2 = 0: both paths end at the double root [1 : 1]; Cauchy's loop closes."""
    P = np.array([[[1.0, -1.0], [-1.0, 1.0]]])
    stats = homotopy.Tracking()
    ends = homotopy.track_all(P, stats=stats)
    assert stats.paths == 2 and stats.failed == 0 and stats.endgame + stats.singular == 2
    assert stats.endgame >= 1
    for y in ends[np.isfinite(ends).all(axis=1)]:
        assert abs(y[0] / y[1] - 1.0) < 1e-6
    found = homotopy.real_projective_solutions(P)
    assert len(found) == 1
    np.testing.assert_allclose(found[0], [2 ** -0.5, 2 ** -0.5], atol=1e-7)


def test_an_isolated_point_beside_a_line_of_solutions():
    """y1 y3 = y2 y3 = 0: the point [0 : 0 : 1] and the line y3 = 0 (not isolated).

    One path ends at the regular point; the other three end on the line, where the
    Jacobian is singular: they are recognised (endgame or singular), none stalls.
    """
    P = np.zeros((2, 3, 3))
    P[0, 0, 2] = P[0, 2, 0] = 0.5
    P[1, 1, 2] = P[1, 2, 1] = 0.5
    stats = homotopy.Tracking()
    homotopy.track_all(P, stats=stats)
    assert stats.paths == 4 and stats.nonsingular == 1 and stats.failed == 0, stats
    found = homotopy.real_projective_solutions(P)
    assert any(np.allclose(np.abs(x), [0, 0, 1], atol=1e-12) for x in found)


def test_progress_is_reported_and_can_stop_the_solve():
    rng = np.random.default_rng(3)
    sysm = EPSSystem(LieAlgebra.so(5), random_spd(rng, 10), rng.standard_normal((3, 10)))
    seen = []

    def progress(fraction):
        seen.append(fraction)
        if fraction > 0.5:
            raise homotopy.Cancelled

    with pytest.raises(homotopy.Cancelled):
        homotopy.real_projective_solutions(sysm.Q, progress=progress)
    assert seen == sorted(seen) and seen[0] == 0.0 and 0.5 < seen[-1] < 1.0


def test_paths_that_meet_are_tracked_again(monkeypatch):
    """Two regular paths ending at one point (a jump) are tracked again with smaller steps."""
    rng = np.random.default_rng(8)
    P = random_system(rng, 6).Q
    P = P / np.abs(P).max()
    clean = homotopy.track_all(P)
    calls = []
    track_paths = homotopy._track_paths

    def jumping(H, y0, c0, max_step, stats, progress):
        ends, how = track_paths(H, y0, c0, max_step, stats, progress)
        calls.append((len(y0), max_step))
        if len(calls) == 1:
            ends[1] = ends[0]        # path 1 "jumped" onto path 0
        return ends, how

    monkeypatch.setattr(homotopy, "_track_paths", jumping)
    stats = homotopy.Tracking()
    ends = homotopy.track_all(P, stats=stats)
    assert calls == [(32, homotopy.MAX_STEP), (2, homotopy.MAX_STEP / 4)]
    assert stats.retracked == 2
    np.testing.assert_allclose(ends, clean, atol=1e-8)
    assert homotopy._meeting(ends).size == 0


class InProcessChunks:
    """A ``run_chunks`` that runs the chunks here, one after the other."""

    def spans(self, paths):
        return homotopy.chunk_spans(paths, 5)

    def __call__(self, task, spans, progress=None):
        return [task(span) for span in spans]


def test_chunks_polish_their_own_points_and_the_retracked_are_polished_again(monkeypatch):
    """On chunks each end point is polished in its chunk; one that met, again after retracking.

    The lines are those of the search in one piece, in the same order.
    """
    rng = np.random.default_rng(8)
    P = random_system(rng, 6).Q
    whole = homotopy.real_projective_solutions(P)
    calls = []
    track_paths, real_points = homotopy._track_paths, homotopy.real_points

    def jumping(H, y0, c0, max_step, stats, progress):
        ends, how = track_paths(H, y0, c0, max_step, stats, progress)
        calls.append(len(y0))
        if len(calls) == 1:
            ends[1] = ends[0]        # path 1 "jumped" onto path 0, in the first chunk
        return ends, how

    def counted(P, ends, tol=1e-9):
        calls.append(("polish", len(ends)))
        return real_points(P, ends, tol)

    monkeypatch.setattr(homotopy, "_track_paths", jumping)
    monkeypatch.setattr(homotopy, "real_points", counted)
    stats = homotopy.Tracking()
    chunked = homotopy.real_projective_solutions(P, stats=stats, run_chunks=InProcessChunks())
    sizes = [stop - start for start, stop in homotopy.chunk_spans(32, 5)] + [2]   # + the met
    assert calls == [call for size in sizes for call in (size, ("polish", size))]
    assert stats.retracked == 2 and stats.paths == 32
    assert len(chunked) == len(whole)
    for x, y in zip(chunked, whole):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
