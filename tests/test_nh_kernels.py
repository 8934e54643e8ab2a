"""The numba kernels of the nonhydrostatic solver against their plain-numpy twins."""
import numpy as np
import pytest

from wave_solver.nonhydrostatic import (kernels, kernels_lid, kernels_projection,
                                      kernels_records, kernels_weno, reference)
from wave_solver.nonhydrostatic.grid import NG, SigmaGrid, depth_with_ghosts, sigma_levels
from wave_solver.nonhydrostatic.poisson import PressureSolver

W, P_, IN = kernels.WALL, kernels.PERIODIC, kernels.INFLOW


def random_state(nx=17, nz=4, codes=(W, W, W, W), seed=0, stretch=0.0):
    rng = np.random.default_rng(seed)
    g = SigmaGrid(nx, 1, nz, 0.1, 1.0, 0.0, 0.0, sigma_levels(nz, stretch))
    x = g.xc()
    h_int = (1.0 + 0.3 * np.sin(2.1 * x) + 0.05 * rng.standard_normal(nx))[None]
    h = depth_with_ghosts(g, h_int, codes)
    D = h.copy()
    D[g.interior] += 0.05 * np.cos(3 * x) + 0.01 * rng.standard_normal(nx)
    s3 = g.shape3
    U, V, Wv = (0.1 * rng.standard_normal(s3) * D[None] for _ in range(3))
    for a, px in ((D[None], 1.0), (U, -1.0), (V, 1.0), (Wv, 1.0)):
        kernels.fill_ghosts(a, NG, nx, 1, *codes, px, 1.0)
    return g, h, D, U, V, Wv


def assemble_open(s, g, D, h, U, V, Wv, seff, codes):
    """The open-water pressure equation (no lid, nz levels) into the solver ``s``."""
    zero = np.zeros((g.ny, g.nx))
    kernels_projection.assemble_poisson(D, h, U, V, Wv, seff, zero.astype(np.int8), zero,
                                        g.sigf, g.sigc, g.dsig, g.dsd, NG, g.nx, g.ny, g.dx,
                                        g.dy, g.has_y, *codes, g.nz, s.slot_pos, s.data, s.rhs)


@pytest.mark.parametrize("lim", [kernels.LIM_VANLEER, kernels.LIM_KOREN, kernels.LIM_MINMOD,
                                 kernels.LIM_NONE])
@pytest.mark.parametrize("codes", [(W, W, W, W), (P_, P_, W, W), (IN, W, W, W)])
def test_fluxes_x_match_numpy(lim, codes):
    g, h, D, U, V, Wv = random_state(codes=codes)
    out = [np.zeros((g.nz, 1, g.nx + 1)) for _ in range(4)]
    kernels.fluxes(D, h, U, V, Wv, NG, g.nx, 1, 9.81, lim, codes[0], codes[1], *out)
    ref = reference.fluxes_x(D, h, U, V, Wv, NG, g.nx, 1, 9.81, lim, codes[0], codes[1])
    for a, b in zip(out, ref):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)
    if codes[0] == W:  # no mass through walls
        assert np.all(out[0][..., 0] == 0) and np.all(out[0][..., -1] == 0)


@pytest.mark.parametrize("phi", [1.0, 0.25])
@pytest.mark.parametrize("codes", [(W, W, W, W), (P_, P_, W, W), (IN, W, W, W)])
def test_weno5_fluxes_x_match_numpy(phi, codes):
    """``kernels_weno.fluxes`` against its numpy twin on a random state (the six-cell stencils
    reach the three ghost columns)."""
    g, h, D, U, V, Wv = random_state(codes=codes)
    out = [np.zeros((g.nz, 1, g.nx + 1)) for _ in range(4)]
    kernels_weno.fluxes(D, h, U, V, Wv, NG, g.nx, 1, 9.81, (phi, g.dx), codes[0], codes[1],
                        *out)
    ref = reference.fluxes_x(D, h, U, V, Wv, NG, g.nx, 1, 9.81, 0, codes[0], codes[1], phi=phi,
                             dx=g.dx)
    for a, b in zip(out, ref):
        np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-14)
    if codes[0] == W:
        assert np.all(out[0][..., 0] == 0) and np.all(out[0][..., -1] == 0)


def test_weno5_face_values_are_fifth_order_and_do_not_overshoot_a_jump():
    """The WENO5-Z face value of cell averages of sin x converges at fifth order (the error
    falls by more than 2^4.8 per halving of the cells); at a step the face values stay within
    the two sides' values (no new extremum)."""
    errs = []
    for n in (16, 32, 64):
        dx = 2 * np.pi / n
        xf = np.arange(n + 6) * dx - 3 * dx  # left edges of cells -3 .. n + 2
        avg = (np.cos(xf) - np.cos(xf + dx)) / dx
        eps = kernels_weno.weno_eps(dx, 1.0, 9.81)[0]
        left = np.array([reference.weno5_left(*avg[i - 2:i + 3], eps) for i in range(3, n + 3)])
        errs.append(np.abs(left - np.sin(xf[3:n + 3] + dx)).max())
    assert errs[0] / errs[1] > 2 ** 4.8 and errs[1] / errs[2] > 2 ** 4.8, errs
    q = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])
    got = [kernels_weno.face_pair(q, i, 1e-12) for i in (2, 3, 4)]  # the faces 2|3, 3|4, 4|5
    for lft, rgt in got:
        assert -1e-12 <= lft <= 1 + 1e-12 and -1e-12 <= rgt <= 1 + 1e-12, got
    # the face across the step takes each side's own value
    assert got[1][0] == pytest.approx(0.0, abs=1e-9) and got[1][1] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("weno", [False, True])
def test_y_faces_are_the_x_faces_of_the_transposed_state(weno):
    """``model.face_fluxes`` on a state varying along y only (1 x 9 columns): its y-face fluxes
    are the x-face fluxes of the same state laid along x (9 x 1), v and u swapped."""
    from wave_solver.nonhydrostatic.model import face_fluxes, face_reconstruction
    g, h, D, U, V, Wv = random_state(nx=9)
    gy = SigmaGrid(1, 9, g.nz, 1.0, 0.1, 0.0, 0.0, g.sigf)
    T = lambda a: np.ascontiguousarray(np.swapaxes(a, -1, -2))  # noqa: E731
    # the transposed state: one interior column, its ghosts copies of it
    Dy = np.ascontiguousarray(np.repeat(T(D)[:, NG:NG + 1], 1 + 2 * NG, axis=1))
    hy = np.ascontiguousarray(np.repeat(T(h)[:, NG:NG + 1], 1 + 2 * NG, axis=1))
    Uy = np.ascontiguousarray(np.repeat(T(V)[:, :, NG:NG + 1], 1 + 2 * NG, axis=2))
    Vy = np.ascontiguousarray(np.repeat(T(U)[:, :, NG:NG + 1], 1 + 2 * NG, axis=2))
    Wy = np.ascontiguousarray(np.repeat(T(Wv)[:, :, NG:NG + 1], 1 + 2 * NG, axis=2))
    faces_y = (tuple(np.zeros((g.nz, 9, 2)) for _ in range(4)),
               tuple(np.zeros((g.nz, 10, 1)) for _ in range(4)))
    kind = "weno5" if weno else "muscl"
    face_fluxes(Dy, hy, Uy, Vy, Wy, gy, 9.81, face_reconstruction(kind, 0.25, None, gy),
                (W, W, W, W), faces_y)
    faces_x = (tuple(np.zeros((g.nz, 1, 10)) for _ in range(4)), ())
    face_fluxes(D, h, U, V, Wv, g, 9.81, face_reconstruction(kind, 0.25, None, g),
                (W, W, W, W), faces_x)
    for gy_, fx in zip(faces_y[1], faces_x[0]):  # D, normal, tangential, vertical
        np.testing.assert_allclose(gy_[:, :, 0], fx[:, 0, :], rtol=1e-12, atol=1e-15)
    assert np.abs(faces_y[1][1]).max() > 0  # (not all zero)


@pytest.mark.parametrize("central", [False, True])
def test_update_matches_numpy(central):
    g, h, D, U, V, Wv = random_state()
    F = [np.zeros((g.nz, 1, g.nx + 1)) for _ in range(4)]
    kernels.fluxes(D, h, U, V, Wv, NG, g.nx, 1, 9.81, 0, W, W, *F)
    rng = np.random.default_rng(3)
    src = 0.01 * rng.standard_normal((1, g.nx))
    gamma = np.abs(rng.standard_normal((1, g.nx)))
    outs = [np.zeros(g.shape2)] + [np.zeros(g.shape3) for _ in range(3)]
    seff = np.zeros((1, g.nx))
    dummy = np.zeros((1, 1, 1))
    kernels.update(D, h, U, V, Wv, *F, dummy, dummy, dummy, dummy, False, g.dsig, src, gamma,
                   0.01, g.dx, g.dy, 9.81, NG, g.nx, 1, *outs, seff, central)
    ref = reference.update(D, h, U, V, Wv, *F, g.dsig, src, gamma, 0.01, g.dx, 9.81, NG, g.nx, 1,
                           central)
    sl = (slice(None),) + g.interior
    np.testing.assert_allclose(outs[0][g.interior], ref[0], rtol=1e-13)
    for a, b in zip(outs[1:], ref[1:4]):
        np.testing.assert_allclose(a[sl], b, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(seff, ref[4], rtol=1e-11, atol=1e-14)


@pytest.mark.parametrize("codes", [(W, W, W, W), (P_, P_, W, W), (IN, W, W, W)])
@pytest.mark.parametrize("stretch", [0.0, 1.5])
def test_poisson_rows_are_the_dual_cell_continuity(codes, stretch):
    """M P - rhs from the assembled matrix equals the continuity residual that the numpy twin
    computes from the corrected fluxes, for a random P, sloping bed and wavy surface."""
    g, h, D, U, V, Wv = random_state(codes=codes, stretch=stretch, nz=5)
    s = PressureSolver(g, codes, method="direct")
    seff = 0.01 * np.random.default_rng(1).standard_normal((1, g.nx))
    assemble_open(s, g, D, h, U, V, Wv, seff, codes)
    P = np.random.default_rng(2).standard_normal(g.cells) * 1e-3
    got = s.matrix() @ P - s.rhs
    ref = reference.dual_divergence(D, h, U, V, Wv, seff, P, g.sigf, g.sigc, g.dsig, g.dsd,
                                    NG, g.nx, 1, g.dx, g.dy, codes)
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    # and the solution zeroes it
    Ps = s.solve(np.zeros(g.cells), 0.0)
    res = reference.dual_divergence(D, h, U, V, Wv, seff, Ps, g.sigf, g.sigc, g.dsig, g.dsd,
                                    NG, g.nx, 1, g.dx, g.dy, codes)
    assert np.abs(res).max() < 1e-10 * np.abs(s.rhs).max()


@pytest.mark.parametrize("matched", [False, True])
@pytest.mark.parametrize("codes", [(W, W, W, W), (P_, P_, W, W)])
def test_correct_matches_numpy(matched, codes):
    from wave_solver.nonhydrostatic.model import NO_COVER, _neighbours
    g, h, D, U, V, Wv = random_state(codes=codes)
    P = np.random.default_rng(5).standard_normal(g.cells)
    Un, Vn, Wn = U.copy(), V.copy(), Wv.copy()
    kernels_projection.correct(D, h, P, g.sigc, g.dsig, NG, g.nx, 1, g.dx, g.dy, False,
                               _neighbours(g.nx, codes[0], codes[1]),
                               _neighbours(1, codes[2], codes[3]), Un, Vn, Wn, matched, g.nz,
                               NO_COVER, NO_COVER)
    dU, dV, dW = reference.correction(D, h, P, g.sigc, g.dsig, NG, g.nx, 1, g.dx, g.dy, codes,
                                      matched)
    sl = (slice(None),) + g.interior
    np.testing.assert_allclose(U[sl] - Un[sl], dU, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Wv[sl] - Wn[sl], dW, rtol=1e-12, atol=1e-14)


def test_matched_gradient_symbol():
    """The matched gradient of sin(kx) is s(k dx) / dx cos(kx) with
    s(t) = 29/16 sin t - sin 2t / 2 + sin 3t / 16, which is 2 tan(t / 2) (the symbol whose face
    average is the compact face difference) to O(t^7): s - 2 tan(t / 2) = -t^7 / 64 + ..."""
    from wave_solver.nonhydrostatic.reference import _grad
    n, dx = 64, 2 * np.pi / 64
    x = (np.arange(n) + 0.5) * dx
    for k in (1, 4, 8):
        Pc = np.sin(k * x)[None, None, :]
        gk = _grad(Pc, 2, n, P_, P_, dx, True)[0, 0]
        th = k * dx
        exact = (29 / 16 * np.sin(th) - np.sin(2 * th) / 2 + np.sin(3 * th) / 16) / dx
        np.testing.assert_allclose(gk, exact * np.cos(k * x), atol=1e-12)
        if k == 1:
            assert exact * dx - 2 * np.tan(th / 2) == pytest.approx(-th ** 7 / 64, rel=0.02)


def test_cfl_scan_and_ghosts():
    g, h, D, U, V, Wv = random_state()
    out = np.empty((1, 2))
    kernels.cfl_scan(D, h, U, V, NG, g.nx, 1, g.dx, g.dy, 9.81, False, out)
    assert out[0, 1] == -1
    assert out[0, 0] == pytest.approx(reference.cfl_time_scale(D, U, NG, g.nx, 1, g.dx, 9.81),
                                      rel=1e-14)
    D2 = D.copy()
    D2[NG, NG + 5] = np.nan
    kernels.cfl_scan(D2, h, U, V, NG, g.nx, 1, g.dx, g.dy, 9.81, False, out)
    assert out[0, 1] == 5
    # ghosts: mirror (odd for the normal velocity) and periodic wrap, as numpy.pad does
    a = np.random.default_rng(0).standard_normal((2, 1 + 2 * NG, 6 + 2 * NG))
    b = a.copy()
    kernels.fill_ghosts(b, NG, 6, 1, W, W, W, W, -1.0, 1.0)
    inner = a[:, NG:NG + 1, NG:NG + 6]
    np.testing.assert_array_equal(b[:, NG, :NG], -inner[:, 0, :NG][:, ::-1])
    kernels.fill_ghosts(b, NG, 6, 1, P_, P_, W, W, 1.0, 1.0)
    np.testing.assert_array_equal(b[:, NG:NG + 1], np.pad(inner, ((0, 0), (0, 0), (NG, NG)),
                                                          mode="wrap"))


@pytest.mark.parametrize("method", ["amg", "pyamg"])
def test_amg_krylov_matches_direct_solve_in_3d(method):
    """A 3-D basin (12 x 10 x 4, periodic in y, sloping bed, wavy surface): the numba
    BiCGStab + V-cycle (and pyamg's) reach the tolerance and agree with SuperLU."""
    nx, ny, nz = 12, 10, 4
    codes = (W, W, P_, P_)
    g = SigmaGrid(nx, ny, nz, 0.2, 0.25, 0.0, 0.0, sigma_levels(nz))
    x, y = np.meshgrid(g.xc(), g.yc())
    h = depth_with_ghosts(g, 1.0 + 0.2 * x / x.max(), codes)
    D = h.copy()
    D[g.interior] += 0.03 * np.cos(2 * x) * np.cos(2 * np.pi * y / 2.5)
    kernels.fill_ghosts(D[None], NG, nx, ny, *codes, 1.0, 1.0)
    rng = np.random.default_rng(4)
    U, V, Wv = (0.05 * rng.standard_normal(g.shape3) for _ in range(3))
    for a, px, py in ((U, -1.0, 1.0), (V, 1.0, -1.0), (Wv, 1.0, 1.0)):
        kernels.fill_ghosts(a, NG, nx, ny, *codes, px, py)
    sols = {}
    for m in ("direct", method):
        s = PressureSolver(g, codes, method=m, tol=1e-11)
        assemble_open(s, g, D, h, U, V, Wv, np.zeros((ny, nx)), codes)
        sols[m] = s.solve(np.zeros(g.cells), 0.0)
        res = np.linalg.norm(s.matrix() @ sols[m] - s.rhs) / np.linalg.norm(s.rhs)
        assert res < 1e-10
    assert 0 < s.last_iterations < 40
    np.testing.assert_allclose(sols[method], sols["direct"], rtol=1e-7,
                               atol=1e-9 * np.abs(sols["direct"]).max())


def test_record_kernels_match_numpy():
    """The gauges (bilinear in the plan, ``np.interp`` in sigma; points inside, on a cell
    centre, at the bed and above the surface) and the region and domain sums of the column energies (eq 15) against their
    numpy twins, on a random 3-D state: gauges to the bit, energies to round-off."""
    rng = np.random.default_rng(4)
    nx, ny, nz = 9, 6, 5
    g = SigmaGrid(nx, ny, nz, 0.5, 0.7, 0.0, 0.0, sigma_levels(nz, 0.3))
    h = depth_with_ghosts(g, 2.0 + 0.1 * rng.standard_normal((ny, nx)), (W, W, W, W))
    D = h + 0.05 * rng.standard_normal(h.shape)
    U, V, Wv = (0.1 * rng.standard_normal(g.shape3) for _ in range(3))
    P = rng.standard_normal((nz + 1, ny, nx))
    n = 5
    rows = rng.integers(0, ny, (n, 4))
    cols = rng.integers(0, nx, (n, 4))
    w = rng.random((n, 4))
    w[0, 1:] = 0.0   # a point on a cell centre
    w[1, 2:] = 0.0   # a 2-D flume's two corners
    z = np.array([-1.0, -5.0, 0.5, -0.3, -1.9])  # inside, below the bed, above the surface
    for p in (P, np.zeros((0, 0, 0))):
        out = np.zeros((5, n))
        kernels_records.gauges(D, h, U, V, Wv, p, rows, cols, w, z, g.sigc, g.sigf, NG, out)
        assert np.array_equal(out, reference.gauges(D, h, U, V, Wv, p, rows, cols, w, z,
                                                    g.sigc, g.sigf, NG))
    assert np.any(out[4] == 0.0) and np.all(out[1] != 0.0)
    masks = np.zeros((2, ny, nx), dtype=np.int8)
    masks[0, 1:4, 2:7] = 1
    masks[1] = 1
    sums, tot = np.zeros(2), np.zeros(2)
    kernels_records.energy_sums(D, h, U, V, Wv, g.dsig, 1025.0, 9.81, NG, nx, ny, masks, sums,
                                tot)
    ke, pe = reference.column_energy(D, h, U, V, Wv, g.dsig, 1025.0, 9.81, NG, nx, ny)
    e = ke + pe
    assert np.allclose(sums, [e[1:4, 2:7].sum(), e.sum()], rtol=1e-13, atol=0)
    assert np.allclose(tot, [ke.sum(), pe.sum()], rtol=1e-13, atol=0)


@pytest.mark.parametrize("axis", [0, 1])
def test_lid_central_fluxes_match_numpy(axis):
    """The lid edge's central fluxes on a random 3-D state and a random set of faces (x or y)
    against their numpy twin, to the bit; the faces not in the set keep their values."""
    rng = np.random.default_rng(7 + axis)
    nx, ny, nz = 9, 6, 4
    g = SigmaGrid(nx, ny, nz, 0.5, 0.7, 0.0, 0.0, sigma_levels(nz))
    h = depth_with_ghosts(g, 2.0 + 0.1 * rng.standard_normal((ny, nx)), (W, W, W, W))
    D = h + 0.05 * rng.standard_normal(h.shape)
    hf = h - 0.2 * (rng.random(h.shape) < 0.4)
    U, V, Wv = (0.1 * rng.standard_normal(g.shape3) for _ in range(3))
    shape = (nz, ny, nx + 1) if axis == 0 else (nz, ny + 1, nx)
    rows, nf = (ny, nx + 1) if axis == 0 else (nx, ny + 1)
    edge = rng.random((rows, nf)) < 0.5
    a, f = np.nonzero(edge)
    N, T = (U, V) if axis == 0 else (V, U)
    out = [rng.standard_normal(shape) for _ in range(4)]
    ref = [o.copy() for o in out]
    orig = out[0].copy()
    kernels_lid.central_fluxes(D, hf, N, T, Wv, a, f, axis, NG, 9.81, *out)
    reference.central_fluxes(D, hf, N, T, Wv, a, f, axis, NG, 9.81, *ref)
    for o, r in zip(out, ref):
        assert np.array_equal(o, r)
    sel = np.zeros(shape[1:], dtype=bool)
    sel[(a, f) if axis == 0 else (f, a)] = True
    assert np.all(out[0][:, sel] != orig[:, sel])
    assert np.array_equal(out[0][:, ~sel], orig[:, ~sel])


@pytest.mark.parametrize("split", [False, True])
def test_lid_side_pressure_matches_numpy(split):
    """The floe side's push on the open columns next to covered ones (x and y faces, a random
    cover with open columns between two covered ones) against its numpy twin, to the bit;
    only open columns next to a covered one change."""
    rng = np.random.default_rng(11)
    nx, ny, nz = 9, 7, 4
    g = SigmaGrid(nx, ny, nz, 0.5, 0.7, 0.0, 0.0, sigma_levels(nz))
    h = depth_with_ghosts(g, 2.0 + 0.1 * rng.standard_normal((ny, nx)), (W, W, W, W))
    cov = (rng.random((ny, nx)) < 0.4).astype(np.int8)
    hmod = h.copy()
    hmod[g.interior] -= 0.2 * cov
    D = h + 0.05 * rng.standard_normal(h.shape)
    hf = hmod + 0.01 * rng.standard_normal(h.shape)
    for axis, ds in ((0, g.dx), (1, g.dy)):
        A = rng.standard_normal(g.shape3)
        ref, orig = A.copy(), A.copy()
        kernels_lid.side_pressure(D, hf, hmod, cov, A, axis, NG, 9.81, 0.01, ds, split)
        reference.side_pressure(D, hf, hmod, cov, ref, axis, NG, 9.81, 0.01, ds, split)
        assert np.array_equal(A, ref)
        c = np.pad(cov != 0, 1)
        near = c[:-2, 1:-1] | c[2:, 1:-1] if axis == 1 else c[1:-1, :-2] | c[1:-1, 2:]
        changed = np.any(A[(slice(None),) + g.interior] != orig[(slice(None),) + g.interior],
                         axis=0)
        assert changed.any() and np.all(near[changed] & (cov[changed] == 0))


@pytest.mark.parametrize("has_y", [False, True])
def test_lid_drag_matches_numpy(has_y):
    """The floe bottom's drag on the top layer (random state, cover and ice velocity) against
    its numpy twin, to the bit: momenta, energy removed and stress; open columns untouched."""
    rng = np.random.default_rng(13)
    nx, ny, nz = 9, 6, 4
    g = SigmaGrid(nx, ny, nz, 0.5, 0.7, 0.0, 0.0, sigma_levels(nz))
    h = depth_with_ghosts(g, 2.0 + 0.1 * rng.standard_normal((ny, nx)), (W, W, W, W))
    D = h + 0.05 * rng.standard_normal(h.shape)
    U, V = (0.1 * rng.standard_normal(g.shape3) * D[None] for _ in range(2))
    cov = rng.random((ny, nx)) < 0.5
    uobs = 0.1 * rng.standard_normal((ny, nx, 3))
    out = [U.copy(), V.copy(), np.empty((ny, nx)), np.empty((ny, nx, 2))]
    ref = [U.copy(), V.copy(), np.empty((ny, nx)), np.empty((ny, nx, 2))]
    for o in (out, ref):
        fn = kernels_lid.drag if o is out else reference.drag
        fn(D, o[0], o[1], cov, uobs, g.dsig[-1], 1e-3, 0.41, 1025.0, 0.01, has_y, NG, o[2], o[3])
    for o, r in zip(out, ref):
        assert np.array_equal(o, r)
    top = (nz - 1,) + g.interior
    assert np.all(out[0][top][cov] != U[top][cov]) and np.array_equal(out[0][top][~cov],
                                                                       U[top][~cov])
    assert np.all(out[2][cov] > 0.0) and np.all(out[2][~cov] == 0.0)
    assert np.array_equal(out[1], V) != has_y
