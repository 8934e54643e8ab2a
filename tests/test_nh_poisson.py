"""The 3-D pressure solve `amg_line` (wave_solver/nonhydrostatic/poisson.py): its answer against
SuperLU, its iteration count against the point-smoothed `amg`, the vertical-line smoother's
choice, the initial guess from previous solutions, and its failure modes."""
import numpy as np
import pytest
import scipy.sparse.linalg as spla

from coupler.errors import SimulationError
from wave_solver.nonhydrostatic import kernels, kernels_projection
from wave_solver.nonhydrostatic.grid import NG, SigmaGrid, depth_with_ghosts, sigma_levels
from wave_solver.nonhydrostatic.model import Model
from wave_solver.nonhydrostatic.poisson import AUTO_BAND, PressureSolver

W, P_ = kernels.WALL, kernels.PERIODIC


def state(nx=14, ny=12, nz=5, dx=2.0, depth=5.0, codes=(W, W, P_, P_), seed=3):
    """A 3-D basin with a sloping bed, a wavy surface and random velocities (m, m/s)."""
    g = SigmaGrid(nx, ny, nz, dx, dx, 0.0, 0.0, sigma_levels(nz))
    x, y = np.meshgrid(g.xc(), g.yc())
    L = nx * dx
    h = depth_with_ghosts(g, depth * (1.0 + 0.2 * x / L), codes)
    D = h.copy()
    D[g.interior] += 0.02 * depth * np.cos(2 * np.pi * x / L) * np.cos(2 * np.pi * y / (ny * dx))
    kernels.fill_ghosts(D[None], NG, nx, ny, *codes, 1.0, 1.0)
    rng = np.random.default_rng(seed)
    U, V, Wv = (0.05 * rng.standard_normal(g.shape3) for _ in range(3))
    for a, px, py in ((U, -1.0, 1.0), (V, 1.0, -1.0), (Wv, 1.0, 1.0)):
        kernels.fill_ghosts(a, NG, nx, ny, *codes, px, py)
    return g, codes, h, D, U, V, Wv


def solver(st, method, tol=1e-8):
    g, codes, h, D, U, V, Wv = st
    s = PressureSolver(g, codes, method=method, tol=tol)
    zero = np.zeros((g.ny, g.nx))
    kernels_projection.assemble_poisson(D, h, U, V, Wv, zero, zero.astype(np.int8), zero,
                                        g.sigf, g.sigc, g.dsig, g.dsd, NG, g.nx, g.ny, g.dx,
                                        g.dy, True, *codes, g.nz, s.slot_pos, s.data, s.rhs)
    return s


def rel_residual(s, x):
    return np.linalg.norm(s.matrix() @ x - s.rhs) / np.linalg.norm(s.rhs)


def test_amg_line_matches_superlu_in_3d():
    """dx = 2 m over 5 m of water in 5 layers (the bouncing-block tank): the line-smoothed
    solve reaches its tolerance and agrees with SuperLU to within the tolerance times a
    modest condition factor."""
    st = state()
    d = solver(st, "direct")
    x_ref = d.solve(np.zeros(d.n), 0.0)
    for tol in (1e-8, 1e-11):
        s = solver(st, "amg_line", tol=tol)
        x = s.solve(np.zeros(s.n), 0.0)
        assert s.line  # vertical coupling dominates here
        assert rel_residual(s, x) < tol
        err = np.linalg.norm(x - x_ref) / np.linalg.norm(x_ref)
        assert err < 100 * tol, err


def test_line_smoother_needs_fewer_iterations_than_point_smoother():
    """From a zero guess to 1e-10 on the tank problem: at most 6 BiCGStab iterations with the
    vertical-line smoother; the point Gauss-Seidel `amg` needs more
    than 6."""
    st = state(nx=20, ny=20)
    s_old = solver(st, "amg", tol=1e-10)
    s_old.solve(np.zeros(s_old.n), 0.0)
    s_new = solver(st, "amg_line", tol=1e-10)
    s_new.solve(np.zeros(s_new.n), 0.0)
    assert s_new.last_iterations <= 6 < s_old.last_iterations, \
        (s_new.last_iterations, s_old.last_iterations)


def test_vertical_ratio_and_smoother_choice():
    """vertical_ratio (the sigma Laplacian's couplings within columns over those between
    them) is smallest where the cells are about as wide as the layers are thick (measured
    0.08 at dx = 1 m, 5 layers in 5 m; 0.37 at 0.5 m, 1.15 at 2 m) and grows as dx^2 / dz^2
    beyond. From LINE_THRESHOLD up the line smoother is taken and needs no more iterations
    than point Gauss-Seidel on the same hierarchy from a zero guess to 1e-10 (measured 13
    against 18 at dx = 0.25 m, 9 against 10 at 0.5 m, 6 against 7 at 2 m); below it (dx =
    1 m) point Gauss-Seidel is taken, which needs no more iterations than the lines there."""
    from wave_solver.nonhydrostatic.poisson import LINE_THRESHOLD
    ratio, its, line = {}, {}, {}
    for dx in (0.25, 0.5, 1.0, 2.0, 4.0):
        st = state(dx=dx, nz=5)
        s = solver(st, "amg_line", tol=1e-10)
        s.solve(np.zeros(s.n), 0.0)
        ratio[dx], line[dx] = s.vertical_ratio, s.line
        p = solver(st, "amg_line", tol=1e-10)
        p._setup(p.matrix())
        p.line = not s.line
        p.solve(np.zeros(p.n), 0.0)
        its[dx] = (s.last_iterations, p.last_iterations)  # (the chosen, the other)
    assert ratio[4.0] / ratio[2.0] == pytest.approx(4.0, rel=0.35)
    assert ratio[1.0] < LINE_THRESHOLD <= min(ratio[0.25], ratio[0.5], ratio[2.0])
    assert line == {0.25: True, 0.5: True, 1.0: False, 2.0: True, 4.0: True}
    assert all(chosen <= other for chosen, other in its.values()), its
    assert its[0.25][0] < its[0.25][1], its


def test_amg_line_with_ice_lid_matches_superlu():
    """The lid matrix (nz + 1 levels; open columns' top rows are P = 0, covered columns' top
    level the lid pressure) of a model step with a fixed 10 x 10 m block of draft 0.9 m in the
    tank (dx = 2 m, 5 layers): the line solve of each column includes the lid level."""
    nx = ny = 16
    g = SigmaGrid(nx, ny, 5, 2.0, 2.0, 0.0, 0.0, sigma_levels(5))
    h = depth_with_ghosts(g, np.full((ny, nx), 5.0), (W, W, W, W))
    m = Model(g, h, poisson_solver="amg_line", poisson_tol=1e-9)
    x, y = np.meshgrid(g.xc(), g.yc())
    m.set_surface(0.05 * np.cos(2 * np.pi * x / 32.0))
    cov = ((np.abs(x - 16.0) < 5.0) & (np.abs(y - 16.0) < 5.0)).astype(np.int8)
    zb = np.where(cov != 0, -0.9, 0.0)
    m.set_lid(lambda t: (cov, zb, np.zeros((ny, nx)), np.zeros((ny, nx, 3))))
    m.step(m.propose_dt())
    s = m.lid.solver
    assert s.method == "amg_line" and s.levels == 6 and s.line
    x_ref = spla.spsolve(s.matrix().tocsc(), s.rhs)
    xs = s.solve(np.zeros(s.n), 0.0)
    assert rel_residual(s, xs) < 1e-9
    assert np.linalg.norm(xs - x_ref) / np.linalg.norm(x_ref) < 1e-7
    top = xs.reshape(ny, nx, 6)[..., -1]
    assert np.abs(top[cov == 0]).max() < 1e-12 * np.abs(xs).max()  # free surface: P = 0
    assert np.abs(top[cov == 1]).min() > 0


def rotating_rhs(s, b1, b2, k):
    s.rhs[:] = np.cos(0.3 * k) * b1 + np.sin(0.3 * k) * b2


def test_guess_from_previous_solutions():
    """Right sides rotating in a plane (fixed matrix): the solutions span two dimensions, so
    after two solves the least-residual guess over the stored solutions is exact to the
    tolerance, where the model's own guess (the last solution) leaves a residual of order
    0.3 of |b|. A guess not parallel to the last solution (the lid's re-based solution, a
    restore) joins the span: the guess stays exact, where the guess alone leaves its own
    residual."""
    st = state()
    s = solver(st, "amg_line", tol=1e-10)
    b1 = s.rhs.copy()
    b2 = np.roll(b1, 7)
    x = np.zeros(s.n)
    for k in range(5):
        rotating_rhs(s, b1, b2, k)
        plain = rel_residual(s, x)
        x = s.solve(x, 0.0)
        if k >= 2:
            assert plain > 0.05
            assert s.last_initial_residual < 1e-7
            assert s.last_iterations <= 1
    rotating_rhs(s, b1, b2, 5)
    other = np.random.default_rng(0).standard_normal(s.n)
    alone = rel_residual(s, other)
    s.solve(other, 0.0)
    assert alone > 1.0
    assert s.last_initial_residual < 1e-7


def test_saved_history_repeats_a_solve_exactly():
    st = state()
    s = solver(st, "amg_line", tol=1e-8)
    b1 = s.rhs.copy()
    b2 = np.roll(b1, 5)
    x = np.zeros(s.n)
    for k in range(3):
        rotating_rhs(s, b1, b2, k)
        x = s.solve(x, 0.0)
    saved, x_saved = s.save_state(), x.copy()
    rotating_rhs(s, b1, b2, 3)
    first = s.solve(x, 0.0).copy()
    rotating_rhs(s, b1, b2, 4)
    s.solve(first, 0.0)
    s.restore_state(saved)
    rotating_rhs(s, b1, b2, 3)
    np.testing.assert_array_equal(s.solve(x_saved, 0.0), first)


def test_bad_solver_name_and_singular_column_are_named():
    st = state()
    with pytest.raises(ValueError, match="'amg-line'"):
        PressureSolver(st[0], st[1], method="amg-line")
    s = solver(st, "amg_line")
    s.solve(np.zeros(s.n), 0.0)  # hierarchy from the good matrix
    nl = s.levels
    rows = np.arange(3 * nl, 4 * nl)  # column 3: all entries zero
    for r in rows:
        s.data[s.indptr[r]:s.indptr[r + 1]] = 0.0
    with pytest.raises(SimulationError, match=r"t = 1.5 s \(row 15, column 3"):
        s.solve(np.zeros(s.n), 1.5)


@pytest.mark.parametrize("nx, ny, codes, w", [
    (14, 3, (W, W, P_, P_), 3 * 5 + 1),   # a strip along x, periodic across: x slowest
    (3, 14, (P_, P_, W, W), 3 * 5 + 1),   # the same strip along y: y slowest
    (14, 4, (W, W, W, W), 4 * 5 + 1),     # walls all round: the shorter band (x slowest)
])
def test_banded_solve_of_narrow_strips_is_exact(nx, ny, codes, w):
    """A 3-D strip whose long axis has no periodic sides: reordered with that axis slowest,
    the matrix is banded with (short axis cells x levels + 1) diagonals on either side, and
    the banded LU solves it to round-off, as SuperLU does; ``auto`` takes it where the band is
    at most ``AUTO_BAND`` wide."""
    st = state(nx=nx, ny=ny, codes=codes)
    x_ref = solver(st, "direct").solve(np.zeros(nx * ny * 5), 0.0)
    s = solver(st, "auto")
    assert s.method == "banded" and s.bw == w
    x = s.solve(np.zeros(s.n), 0.0)
    assert rel_residual(s, x) < 1e-12
    assert np.linalg.norm(x - x_ref) / np.linalg.norm(x_ref) < 1e-11


def test_banded_refines_on_an_earlier_lu_and_refactors_when_it_must():
    """The banded solve reuses the LU of an earlier matrix: a matrix moved by 1e-6 of its
    entries (a stage's change) is solved to the tolerance without a new factorisation, one
    moved by 20 % is factorised again and solved exactly; after a restore the same solve
    repeats to the bit, and so does a fresh solver from the checkpoint state."""
    st = state(nx=14, ny=3)
    s = solver(st, "banded", tol=1e-8)
    d0 = s.data.copy()
    s.solve(np.zeros(s.n), 0.0)
    assert s.setups == 1
    rng = np.random.default_rng(5)
    s.data[:] = d0 * (1.0 + 1e-6 * rng.standard_normal(d0.size))
    saved, data1 = s.save_state(), s.data.copy()
    x1 = s.solve(np.zeros(s.n), 0.0)
    assert s.setups == 1 and 2 <= s.last_iterations <= 3
    assert rel_residual(s, x1) < 1e-8
    s.data[:] = d0 * (1.0 + 0.2 * rng.standard_normal(d0.size))
    x2 = s.solve(np.zeros(s.n), 0.0)
    assert s.setups == 2 and rel_residual(s, x2) < 1e-12
    s.restore_state(saved)
    s.data[:] = data1
    np.testing.assert_array_equal(s.solve(np.zeros(s.n), 0.0), x1)
    fresh = solver(st, "banded", tol=1e-8)
    s.restore_state(saved)
    fresh.set_state(s.get_state())
    fresh.data[:] = data1
    np.testing.assert_array_equal(fresh.solve(np.zeros(s.n), 0.0), x1)


def test_auto_keeps_amg_line_for_wide_or_doubly_periodic_grids():
    assert AUTO_BAND < 12 * 5 + 1
    assert solver(state(nx=14, ny=12), "auto").method == "amg_line"  # band 61
    st = state(nx=14, ny=3, codes=(P_, P_, P_, P_))
    assert solver(st, "auto").method == "amg_line"
    with pytest.raises(ValueError, match="both are periodic"):
        PressureSolver(st[0], st[1], method="banded")


def test_singular_column_block_falls_back_to_point_smoothing():
    """Column 3's upper-left 2 x 2 block made singular (diagonal kept): the Thomas pivot
    vanishes, the finest level is smoothed pointwise until the next rebuild, and the solve
    still meets its tolerance."""
    s = solver(state(), "amg_line", tol=1e-8)
    s.solve(np.zeros(s.n), 0.0)
    assert s.line
    r0 = 3 * s.levels
    A = s.matrix()
    for r, c in ((r0, r0), (r0, r0 + 1), (r0 + 1, r0), (r0 + 1, r0 + 1)):
        q = s.indptr[r] + np.flatnonzero(s.indices[s.indptr[r]:s.indptr[r + 1]] == c)[0]
        s.data[q] = abs(A[r0, r0])
    x = s.solve(np.zeros(s.n), 0.0)
    assert not s.line
    assert rel_residual(s, x) < 1e-8


@pytest.mark.parametrize("method", ["amg", "amg_line"])
def test_same_matrix_same_solution_to_the_bit(method):
    """pyamg draws a random start vector to estimate a spectral radius while it builds the
    hierarchy: two solvers of the same system, with numpy's global generator in different
    states, still return the same pressure to the bit (a run repeats exactly)."""
    st = state()
    xs = []
    for seed in (1, 2):
        np.random.seed(seed)
        s = solver(st, method, tol=1e-6)
        xs.append(s.solve(np.zeros(s.n), 0.0))
    assert np.array_equal(xs[0], xs[1])
    assert np.random.get_state()[1][0] == np.random.RandomState(2).get_state()[1][0]
