"""Implicit coupling (coupler.implicit): the accelerators (IQN-ILS, IQN-IMVJ, Aitken, constant) on
linear fixed-point problems with a known answer, the window driver (covered cells changing,
the scaled residual), and the 2-D heaving block in one process (coupler.inprocess.LocalPair:
IQN-ILS against Aitken), and /coupling/windows of a run through the coordinator."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from coupler.config import CouplingParams, scene_from_text
from coupler.inprocess import LocalPair
from coupler.implicit import (WAVE_LAYOUT, AitkenRelaxation, ConstantRelaxation, IQNILS,
                              IQNIMVJ, InterfaceScales, _qr_filter, implicit_window,
                              interface_matrix, make_accelerator)
from coupler.errors import SimulationError
from coupler.fields import WaveFields

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from coupled_accuracy import HEAVE_2D  # noqa: E402

h5py = pytest.importorskip("h5py")


def linear_problem(n, radius, seed):
    """A (n, n) with spectral radius ``radius`` (random eigenvectors, eigenvalues of both
    signs), b, and the fixed point x* = (I - A)^-1 b."""
    rng = np.random.default_rng(seed)
    lam = radius * np.linspace(-1.0, 1.0, n)
    lam[n // 2] = 0.3 * radius  # no zero eigenvalue
    P = rng.normal(size=(n, n))
    A = P @ np.diag(lam) @ np.linalg.inv(P)
    b = rng.normal(size=n)
    return A, b, np.linalg.solve(np.eye(n) - A, b)


def passes_to_converge(accel, A, b, x0, tol=1e-9, maxit=200, cells=None, cover=None,
                       window=None):
    """Passes x~ = A x + b until |x~ - x| <= tol |x*| scale (1-column layout, unit scales;
    ``cells``: the unknowns' cell numbers, default 0..n-1; ``cover``: the window's covered
    cells; ``window``: its length, s); returns (passes, last x~)."""
    n = b.size
    cells = np.arange(n) if cells is None else np.asarray(cells)
    x = x0.reshape(n, 1).copy()
    col = np.ones(1)
    accel.start_window(cover, window)
    for it in range(1, maxit + 1):
        xt = (A @ x[:, 0] + b).reshape(n, 1)
        if np.max(np.abs(xt - x)) <= tol:
            accel.end_window(cells)
            return it, xt[:, 0]
        x = accel.update(x, xt, cells, col)
    return maxit + 1, x[:, 0]


@pytest.mark.parametrize("n", [3, 8, 20])
def test_iqn_ils_solves_a_linear_map_in_n_plus_1_updates(n):
    """x = A x + b, n unknowns, spectral radius 1.8 (plain iteration diverges, as a light floe
    does): IQN-ILS's (n+1)-th iterate is the fixed point, so the residual is under 1e-9 at
    pass n + 2 at the latest, and x~ equals x* to 1e-8."""
    A, b, xs = linear_problem(n, 1.8, seed=n)
    it, x = passes_to_converge(IQNILS(0.5, reuse=0, filter=1e-10), A, b, np.zeros(n))
    assert it <= n + 2
    np.testing.assert_allclose(x, xs, atol=1e-8 * max(1.0, np.abs(xs).max()))


def test_constant_and_aitken_relaxation_are_slower_on_the_same_map():
    """The same kind of map (n = 8, spectral radius 1.8): constant relaxation 0.5 diverges (an
    eigenvalue of I - 0.5 (I - A) is 1.4 in modulus), Aitken needs more passes than IQN-ILS
    (or does not converge in 200)."""
    n = 8
    A, b, _ = linear_problem(n, 1.8, seed=n)
    it_c, _ = passes_to_converge(ConstantRelaxation(0.5), A, b, np.zeros(n))
    it_a, _ = passes_to_converge(AitkenRelaxation(0.5), A, b, np.zeros(n))
    it_q, _ = passes_to_converge(IQNILS(0.5, reuse=0, filter=1e-10), A, b, np.zeros(n))
    assert it_c > 200
    assert it_a > it_q + 2


def test_reuse_of_the_last_window_gives_the_jacobian_at_once():
    """Two windows of the same linear map with different b: with reuse = 1 the first window's
    n secant pairs make the second window converge in 2 passes (one update, one check);
    without reuse it takes up to n + 2 again."""
    n = 6
    A, b, _ = linear_problem(n, 1.5, seed=3)
    b2 = b + np.random.default_rng(4).normal(size=n)
    xs2 = np.linalg.solve(np.eye(n) - A, b2)
    with_reuse = IQNILS(0.5, reuse=1, filter=1e-10)
    it1, x1 = passes_to_converge(with_reuse, A, b, np.zeros(n))
    it2, x2 = passes_to_converge(with_reuse, A, b2, x1)
    assert it1 <= n + 2 and it2 == 2
    np.testing.assert_allclose(x2, xs2, atol=1e-8 * np.abs(xs2).max())
    it3, _ = passes_to_converge(IQNILS(0.5, reuse=0, filter=1e-10), A, b2, x1)
    assert it3 > 2


@pytest.mark.parametrize("n", [3, 8, 20])
def test_iqn_imvj_solves_a_linear_map_in_n_plus_1_updates(n):
    """The IQN-ILS test's maps: in its first window IQN-IMVJ's multi-secant Jacobian
    (from (1 - omega) I) also gives the fixed point at pass n + 2 at the latest."""
    A, b, xs = linear_problem(n, 1.8, seed=n)
    it, x = passes_to_converge(IQNIMVJ(0.5, reuse=4, filter=1e-10), A, b, np.zeros(n))
    assert it <= n + 2
    np.testing.assert_allclose(x, xs, atol=1e-8 * max(1.0, np.abs(xs).max()))


def test_iqn_imvj_keeps_the_jacobian_when_the_cells_change():
    """Window 1 on cells 0..5 (map A), window 2 on cells 0..6 (a seventh, decoupled unknown
    joins: a floe covering one more cell), window 3 back on 0..5 with a new b. IQN-IMVJ keeps
    what window 1 learnt on the common cells: window 2 converges in at most 4 passes and
    window 3 in 2; IQN-ILS, which reuses only windows on the same cells, needs n + 1 in
    window 2."""
    n = 6
    A, b, _ = linear_problem(n, 1.5, seed=3)
    A7 = np.zeros((n + 1, n + 1))
    A7[:n, :n] = A
    A7[n, n] = 0.5
    b7 = np.append(b + 0.3, 1.0)
    b3 = b - 0.7
    xs3 = np.linalg.solve(np.eye(n) - A, b3)
    its = {}
    for acc in (IQNIMVJ(0.5, reuse=4, filter=1e-10), IQNILS(0.5, reuse=4, filter=1e-10)):
        it1, x1 = passes_to_converge(acc, A, b, np.zeros(n))
        it2, x2 = passes_to_converge(acc, A7, b7, np.append(x1, 0.0), cells=np.arange(n + 1))
        it3, x3 = passes_to_converge(acc, A, b3, x2[:n])
        its[acc.name] = (it1, it2, it3)
        np.testing.assert_allclose(x3, xs3, atol=1e-8 * np.abs(xs3).max())
    assert its["iqn-imvj"][0] <= n + 2
    assert its["iqn-imvj"][1] <= 4 and its["iqn-imvj"][2] == 2, its
    assert its["iqn-ils"][1] >= n + 1, its


def first_update_probe(A, b):
    """A pass at x = 1 of the map A x + b + 1 for a window's first update: (cells, the unit
    column scale, x, x~, the constant relaxation x + 0.5 (x~ - x))."""
    n = b.size
    x = np.ones((n, 1))
    xt = (A @ x[:, 0] + b + 1.0).reshape(n, 1)
    return np.arange(n), np.ones(1), x, xt, x + 0.5 * (xt - x)


#: the quasi-Newton accelerators as the cover and length tests build them
QUASI_NEWTON = (lambda: IQNILS(0.5, reuse=4, filter=1e-10),
                lambda: IQNIMVJ(0.5, reuse=4, filter=1e-10))


def test_a_cover_switch_keeps_past_windows_off_the_switched_cells():
    """Two windows on cells 0..5 of one linear map; in the third, cell 5 is covered (a cell
    whose lid now heaves against its ice has another pass map). IQN-ILS reuses past columns
    only on the same cover: its first update in the third window is the constant relaxation
    x + omega r (no column used), and with the cover unchanged it uses the past columns.
    IQN-IMVJ keeps the past Jacobian on the cells whose cover did not change: on cell 5 its
    first update is x + omega r, on the others not. Both still reach the fixed point."""
    n = 6
    A, b, _ = linear_problem(n, 1.5, seed=3)
    open_, covered = np.arange(n - 1), np.arange(n)
    cells, col, x, xt, relaxed = first_update_probe(A, b)
    for make in QUASI_NEWTON:
        first = {}
        for cover in (open_, covered):
            a = make()
            _, x1 = passes_to_converge(a, A, b, np.zeros(n), cover=open_)
            passes_to_converge(a, A, b - 0.3, x1, cover=open_)
            a.start_window(cover)
            first[len(cover)] = (a.update(x, xt, cells, col), a.used)
            it, x3 = passes_to_converge(a, A, b + 0.4, x, cover=cover)
            xs = np.linalg.solve(np.eye(n) - A, b + 0.4)
            np.testing.assert_allclose(x3, xs, atol=1e-8 * np.abs(xs).max())
        same, switched = first[n - 1][0], first[n][0]
        if a.name == "iqn-ils":
            assert first[n - 1][1] > 0 and first[n][1] == 0
            np.testing.assert_allclose(switched, relaxed, rtol=1e-13)
            assert np.abs(same - relaxed).max() > 1e-3
        else:
            np.testing.assert_allclose(switched[n - 1], relaxed[n - 1], rtol=1e-13)
            assert abs(same[n - 1, 0] - relaxed[n - 1, 0]) > 1e-3
            assert np.abs(switched[:n - 1] - relaxed[:n - 1]).max() > 1e-3


def test_a_window_of_another_length_does_not_reuse_past_windows():
    """Windows of 0.1 s, then a run's last window cut to 0.04 s: its pass map is another, so
    IQN-ILS's first update is the plain relaxation (no column used) and IQN-IMVJ's is
    x + omega r everywhere; a window 3 % longer than the past ones reuses them."""
    n = 5
    A, b, _ = linear_problem(n, 1.2, seed=11)
    cells, col, x, xt, relaxed = first_update_probe(A, b)
    for make in QUASI_NEWTON:
        out = {}
        for last in (0.04, 0.103):
            a = make()
            _, x1 = passes_to_converge(a, A, b, np.zeros(n), window=0.1)
            passes_to_converge(a, A, b - 0.2, x1, window=0.1)
            a.start_window(None, last)
            out[last] = a.update(x, xt, cells, col)
        np.testing.assert_allclose(out[0.04], relaxed, rtol=1e-13)
        assert np.abs(out[0.103] - relaxed).max() > 1e-3, a.name


def test_iqn_imvj_state_round_trips():
    """A checkpoint's accelerator state (``get_state``, packed as the checkpoint packs the
    loop's state, ``set_state``) gives the same next update."""
    from coupler.state import pack, unpack
    n = 5
    A, b, _ = linear_problem(n, 1.2, seed=7)
    a1 = IQNIMVJ(0.5, reuse=2, filter=1e-10)
    passes_to_converge(a1, A, b, np.zeros(n))
    a2 = IQNIMVJ(0.5, reuse=2, filter=1e-10)
    a2.set_state(unpack(*pack(a1.get_state())))
    cells, col = np.arange(n), np.ones(1)
    x = np.ones((n, 1))
    xt = (A @ x[:, 0] + b + 1.0).reshape(n, 1)
    outs = []
    for a in (a1, a2):
        a.start_window()
        outs.append(a.update(x, xt, cells, col))
    np.testing.assert_array_equal(outs[0], outs[1])
    assert not np.allclose(outs[0], x + 0.5 * (xt - x))  # the kept Jacobian was used


def test_qr_filter_drops_a_dependent_column():
    """Columns v1, v2, v1 + v2 + 1e-6 noise, v3: the third is dropped at filter 1e-3 (its part
    orthogonal to v1, v2 is ~1e-6 of its norm) and kept at 1e-9; V[:, kept] = Q R, Q
    orthonormal, R upper triangular."""
    rng = np.random.default_rng(0)
    v1, v2, v3 = rng.normal(size=(3, 10))
    V = np.stack([v1, v2, v1 + v2 + 1e-6 * rng.normal(size=10), v3], axis=1)
    keep, Q, R = _qr_filter(V, 1e-3)
    assert keep == [0, 1, 3]
    np.testing.assert_allclose(Q @ R, V[:, keep], atol=1e-12)
    np.testing.assert_allclose(Q.T @ Q, np.eye(3), atol=1e-12)
    assert np.allclose(R, np.triu(R))
    assert _qr_filter(V, 1e-9)[0] == [0, 1, 2, 3]


def test_window_driver_handles_a_growing_cell_set():
    """implicit_window on a linear map of the wave fields (interface "force": eta, force per
    cell) where the output carries a cell the first guess lacks: the unknown moves to the
    union of the cells (the guess's rows zero there), IQN-ILS still reaches the fixed point
    (12 unknowns on 3 cells) within 12 + 2 passes, and the residual is reported scaled."""
    n_cells, width = 3, 4
    n = n_cells * width
    A, b, xs = linear_problem(n, 1.6, seed=11)
    cells = np.arange(n_cells, dtype=np.int64)
    calls = {"restore": 0}
    seen = {}

    def ice_step(w0, w1):
        seen["x"] = interface_matrix(w1, cells, WAVE_LAYOUT).ravel()
        return None, {}

    def wave_step(ice):
        y = (A @ seen["x"] + b).reshape(n_cells, width)
        return WaveFields(cells=cells.copy(), eta=y[:, 0].copy(), force=y[:, 1:].copy()), {}

    def restore():
        calls["restore"] += 1

    prev = WaveFields(cells=cells[:2].copy(), eta=np.zeros(2), force=np.zeros((2, 3)))
    c = CouplingParams(scheme="implicit", tolerance=1e-9, max_iterations=40,
                       accelerator="iqn-ils", interface="force", reuse=0, filter=1e-10)
    scales = InterfaceScales(WAVE_LAYOUT, [1.0, 1.0])
    w1, _, _, _, it, res = implicit_window(c, make_accelerator(c), scales, None, prev,
                                           wave_step, ice_step, restore, 0.0)
    assert it <= n + 2 and res <= 1e-9
    assert calls["restore"] == it - 1
    got = np.column_stack([w1.eta, w1.force]).ravel()
    np.testing.assert_allclose(got, xs, atol=1e-7 * np.abs(xs).max())


def test_scaled_residual_is_per_quantity():
    """A residual of 1 mm in eta against a 0.1 m scale and of 1 N in force against 1e4 N: the
    residual is the larger ratio, 1e-2, whatever the units (the unscaled norm would be ~1)."""
    sc = InterfaceScales(WAVE_LAYOUT, [0.1, 1e4])
    r = np.zeros((4, 4))
    r[:, 0] = 1e-3
    r[:, 3] = 1.0
    s = sc.scales()
    assert sc.per_quantity(r, s) == pytest.approx({"eta": 1e-2, "force": 1.0 / 1e4 / 3 ** 0.5})
    assert sc.residual(r, s) == pytest.approx(1e-2)
    sc.observe(np.full((4, 4), 0.5))  # eta RMS 0.5 > floor 0.1: the scale follows the run
    assert sc.scales()[0] == pytest.approx(0.5)


def test_non_convergence_names_the_time_the_quantity_and_the_accelerator():
    """A map that the tolerance cannot be reached on (it flips sign every pass): the stop
    names max_iterations, t, the dominant quantity and the accelerator."""
    cells = np.arange(2, dtype=np.int64)
    state = {"k": 0}

    def ice_step(w0, w1):
        return None, {}

    def wave_step(ice):
        state["k"] += 1
        s = (-1.0) ** state["k"]
        return WaveFields(cells=cells.copy(), eta=np.full(2, s), force=np.zeros((2, 3))), {}

    prev = WaveFields(cells=cells.copy(), eta=np.zeros(2), force=np.zeros((2, 3)))
    c = CouplingParams(scheme="implicit", tolerance=1e-6, max_iterations=4,
                       accelerator="aitken", interface="force")
    with pytest.raises(SimulationError, match=r"max_iterations = 4 iterations at t = 1\.5 s "
                       r"\(residual .*largest in eta.*accelerator aitken"):
        implicit_window(c, make_accelerator(c), InterfaceScales(WAVE_LAYOUT, [1.0, 1.0]), None,
                        prev, wave_step, ice_step, lambda: None, 1.5)


# ----------------------------------------------------------------------------- coupled scene

SMOKE = ["scene.duration=1.0", "grid.nx=100", "grid.dx=1.0", "wave.nonhydrostatic.layers=4",
         "wave.nonhydrostatic.sponge_west=15", "wave.nonhydrostatic.sponge_east=15",
         "coupling.tolerance=1e-6"]


def heave_run(accelerator, *sets):
    sc = scene_from_text(HEAVE_2D.format(scheme="implicit"), "<heave_2d smoke>",
                         SMOKE + [f'coupling.accelerator="{accelerator}"', *sets])
    p = LocalPair(sc).run(sc.scene.duration)
    return p, p.series("ice")["floe0"]["com_z"]


def test_heaving_block_iqn_ils_needs_fewer_passes_than_aitken_same_trajectory():
    """The 2-D heaving block (10 m x 1 m, 920 kg/m^3, released 5 cm up; added mass ~2x its
    mass, so plain iteration diverges) at smoke size (dx = 1 m, 4 layers, 1 s, 20 windows),
    in one process, interface "force": every window reaches the tolerance 1e-6 with both
    accelerators; IQN-ILS needs at most 0.6x Aitken's passes per window on average (measured
    2.9 against 6.9) and at most 7 in any window (the first, without past windows); the
    centre-of-mass heights of both agree to 2e-6 m at every window end (4e-5 of the release
    height)."""
    q, zq = heave_run("iqn-ils")
    a, za = heave_run("aitken")
    iq, ia = np.array(q.iterations), np.array(a.iterations)
    assert iq.size == ia.size >= 15
    assert max(q.residuals) <= 1e-6 and max(a.residuals) <= 1e-6
    assert iq.mean() <= 0.6 * ia.mean(), (iq.mean(), ia.mean())
    assert iq.max() <= 7
    assert zq.shape == za.shape
    assert np.abs(zq - za).max() < 2e-6
    # the block moves: it has fallen by more than 1 cm from its release in 1 s
    assert zq[0] - zq[-1] > 0.01


def test_coordinator_writes_iterations_and_residuals(tmp_path):
    """Through the coordinator (`waveice run`, processes and messages), 0.3 s of the smoke
    heave: /coupling/windows/iterations >= 2 and residual <= the tolerance in every row, one
    row per window (as many as the ice series has windows), the same counts as in-process."""
    from conftest import run_cli

    scene = tmp_path / "heave.toml"
    scene.write_text(HEAVE_2D.format(scheme="implicit"))
    out = tmp_path / "heave.h5"
    sets = [s.replace("scene.duration=1.0", "scene.duration=0.3") for s in SMOKE]
    args = ["run", scene, "--out", out, "--quiet"]
    for s in sets:
        args += ["--set", s]
    r = run_cli(*args, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    with h5py.File(out, "r") as f:
        it = f["coupling/windows/iterations"][:]
        res = f["coupling/windows/residual"][:]
        n_ice = f["ice/floe0/time"].shape[0]
    assert it.size == n_ice - 1 >= 5
    assert it.min() >= 2 and np.all(res <= 1e-6)
    q, _ = heave_run("iqn-ils", "scene.duration=0.3")
    assert it.tolist() == q.iterations


def test_window_driver_on_the_ice_fields():
    """interface "ice": a linear map of the ice fields on 2 cells (18 unknowns, spectral radius
    1.2) started 1 % off its fixed point (volumes and thicknesses stay positive): the driver
    passes wave, then ice, and IQN-ILS reaches the fixed point within 18 + 2 passes."""
    from coupler.implicit import ICE_LAYOUT, ice_from_matrix

    n_cells, width = 2, 9
    n = n_cells * width
    A, _, _ = linear_problem(n, 1.2, seed=5)
    xs = np.tile([0.1, -0.9, 5.0, 0.0, 0.0, 0.05, 0.0, 0.0, -0.3], n_cells)
    b = xs - A @ xs
    cells = np.array([4, 5], dtype=np.int64)
    seen = {}

    def wave_step(ice):
        seen["x"] = interface_matrix(ice, cells, ICE_LAYOUT).ravel()
        return WaveFields(cells=cells.copy(), eta=np.zeros(2), force=np.zeros((2, 3))), {}

    def ice_step(w0, w1):
        return ice_from_matrix((A @ seen["x"] + b).reshape(n_cells, width), cells), {}

    x0 = xs * (1 + 0.01 * np.random.default_rng(6).normal(size=n))
    ice0 = ice_from_matrix(x0.reshape(n_cells, width), cells)
    c = CouplingParams(scheme="implicit", tolerance=1e-10, max_iterations=40,
                       accelerator="iqn-ils", interface="ice", reuse=0, filter=1e-10)
    scales = InterfaceScales(ICE_LAYOUT, [1.0, 1.0, 1.0, 1.0, 1.0])
    _, ice, _, _, it, res = implicit_window(c, make_accelerator(c), scales, ice0, None,
                                            wave_step, ice_step, lambda: None, 0.0)
    assert it <= n + 2 and res <= 1e-10
    np.testing.assert_allclose(interface_matrix(ice, cells, ICE_LAYOUT).ravel(), xs,
                               atol=1e-8)


def test_an_update_without_ice_in_a_cell_sends_open_water_there():
    """A guess row with volume <= 0 or z_t <= z_b (an extrapolating update can make one) is
    left out of the IceFields sent to the wave side."""
    from coupler.implicit import ice_from_matrix

    a = np.array([[0.1, -0.9, 5.0] + [0.0] * 6,      # ice
                  [0.1, -0.9, -1e-3] + [0.0] * 6,    # negative volume
                  [-0.5, -0.4, 2.0] + [0.0] * 6])    # z_t below z_b
    f = ice_from_matrix(a, np.array([1, 2, 3], dtype=np.int64))
    assert f.cells.tolist() == [1]
    assert f.volume.tolist() == [5.0]


def test_unknown_accelerator_is_refused_naming_the_key():
    from coupler.errors import ConfigError

    with pytest.raises(ConfigError, match=r"coupling\.accelerator"):
        scene_from_text(HEAVE_2D.format(scheme="implicit"), "<heave_2d>",
                        ['coupling.accelerator="newton"'])
    with pytest.raises(ConfigError, match=r"coupling\.filter"):
        scene_from_text(HEAVE_2D.format(scheme="implicit"), "<heave_2d>", ["coupling.filter=1.5"])
