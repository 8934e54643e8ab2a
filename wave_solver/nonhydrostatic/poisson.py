"""The pressure Poisson solve: fixed sparsity pattern, values refilled every stage.

The operator (see ``kernels_projection.assemble_poisson``) couples each pressure level to at most 15
neighbours (Ma et al. 2012: "15 diagonal lines"): (di, dm) with di, dm in {-1, 0, 1} and
(dj, dm) with dj in {-1, 1}. The pattern depends only on the grid and the boundary types, so
it is built once; only ``data`` changes (through D). Solvers:

* ``amg``: BiCGStab preconditioned by one V(1,1)-cycle of smoothed-aggregation AMG (Vanek,
  Mandel & Brezina 1996). pyamg builds the hierarchy (aggregation, smoothed prolongation,
  Galerkin coarse matrices); the Krylov iteration and the cycles (Gauss-Seidel smoothing,
  dense coarsest solve) run in numba (``kernels_poisson.bicgstab``), the finest level always with
  the current matrix. The hierarchy is built from the matrix of one stage and reused for
  ``rebuild`` solves, or until a solve needs more than twice the iterations of the first one
  after the last rebuild: the matrix moves only with the free surface.
* ``amg_line``: the same BiCGStab and SA hierarchy with two changes that cut the work per
  solve. (1) Vertical-line smoothing on the finest level: each column's tridiagonal block
  is solved exactly (Thomas) inside a block Gauss-Seidel sweep over the columns
  (``hybrid_gauss_seidel``), where ``vertical_ratio`` (sum |a_ij| within columns over sum
  |a_ij| between columns) is at least ``LINE_THRESHOLD`` when the hierarchy is built: there
  it needs fewer iterations than point Gauss-Seidel; below, where the columns are weakly
  coupled (cells about as wide as the layers are thick), it needs as many at a higher cost
  per sweep, and point Gauss-Seidel is used. Point Gauss-Seidel also until the next rebuild
  after a column block turned singular.
  (2) The initial guess of least residual in the span of the last ``history`` (6)
  solutions (``mr_guess``; Fischer 1998, projection onto previous solutions), which
  contains the model's guess. The hierarchy is rebuilt when the residual reduction per
  iteration has halved against the first solve after the last rebuild
  (``benchmarks/wave_throughput.py``, ``benchmarks/README_wave.md``).
  Both run on numba's threads with the same result on any number of them
  (``kernels_poisson``).
* ``pyamg``: the same as ``amg`` with pyamg's own BiCGStab and cycles (Python-level), for
  comparison.
* ``banded``: for grids with a horizontal axis whose sides are not periodic, the matrix
  ordered with the sigma level fastest, then the other horizontal axis, then that one
  (``band_order``) is banded with n_other levels + 1 diagonals on either side (2-D flumes,
  ny = 1: levels + 1): LAPACK's banded LU (gbtrf, O(n w^2), w the band) of one matrix serves
  the later ones by iterative refinement to the tolerance (O(n w) per step), and is
  factorised again where that takes more than ``BAND_REFINE`` steps.
* ``direct``: SuperLU factorisation of every matrix (scipy), for comparison.
* ``auto``: ``banded`` where its band is at most ``AUTO_BAND`` wide (2-D flumes and narrow
  strips), else ``amg_line``.
"""
from __future__ import annotations

import math
import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from coupler.errors import SimulationError

from . import kernels
from .grid import SigmaGrid
from .kernels_poisson import (SWEEP_ROWS, _dot, bicgstab, csr_diagonal, line_factor, mr_guess,
                              parallel_to, vertical_ratio)

#: ``amg_line`` smooths the finest level by vertical lines where ``vertical_ratio`` is at least
#: this (benchmarks/README_wave.md, "3-D pressure solve")
LINE_THRESHOLD = 0.2
#: ``auto`` takes the banded solve where the half band is at most this wide: up to there it
#: costs no more than amg_line in open water, and less under a lid of sub-cell floes, where
#: amg_line needs many iterations (benchmarks/README_wave.md, "Narrow strips")
AUTO_BAND = 32
#: the banded solve refines on the LU of an earlier matrix for at most this many steps
#: before it factorises the current one (``PressureSolver._solve_banded``)
BAND_REFINE = 2
#: seed of the random start vectors of pyamg's set-up (``sa_hierarchy``)
AMG_SEED = 20180101
#: ``PressureSolver.ml`` of a hierarchy restored in packed form only (``set_state``)
_PACKED = "packed"


def sa_hierarchy(A):
    """pyamg's smoothed-aggregation hierarchy of A (Vanek, Mandel & Brezina 1996). pyamg
    draws the start vectors of its spectral-radius estimates (the prolongation smoother's
    weight) from numpy's global random generator; they are drawn here from a fixed seed, so
    that the hierarchy is a function of A alone and a run (and a restarted one) repeats bit
    for bit. The global generator's state is left as it was."""
    import pyamg

    saved = np.random.get_state()
    np.random.seed(AMG_SEED)
    try:
        return pyamg.smoothed_aggregation_solver(A, symmetry="nonsymmetric", max_coarse=100)
    finally:
        np.random.set_state(saved)


def neighbour_map(n: int, lo: int, hi: int) -> np.ndarray:
    """Interior index used for the neighbours -1 .. n of a row of n cells (length n + 2):
    mirrored at walls and inflow boundaries (zero normal pressure gradient), wrapped when
    periodic."""
    m = np.empty(n + 2, dtype=np.int64)
    m[1:-1] = np.arange(n)
    m[0] = n - 1 if lo == kernels.PERIODIC else 0
    m[-1] = 0 if hi == kernels.PERIODIC else n - 1
    return m


def band_order(grid: SigmaGrid, codes, levels: int):
    """The banded ordering of the pressure unknowns, or None where both horizontal axes are
    periodic: (perm, w) with perm[k] the band position of unknown k (the pattern's order,
    ``build_pattern``: level fastest, then x, then y) and w the half bandwidth. Of the axes
    whose sides are not periodic, the one that gives the narrower band is taken slowest; a
    periodic wrap of the other axis stays inside the band."""
    nx, ny = grid.nx, grid.ny
    best = None
    if codes[0] != kernels.PERIODIC:  # x slowest: w = ny levels + 1
        best = (ny * levels + 1 if grid.has_y else levels + 1, "x")
    if grid.has_y and codes[2] != kernels.PERIODIC and (best is None or nx < ny):
        best = (nx * levels + 1, "y")
    if best is None:
        return None
    k = np.arange(nx * ny * levels)
    if best[1] == "y":
        return k, best[0]
    m, col = k % levels, k // levels
    i, j = col % nx, col // nx
    return (i * ny + j) * levels + m, best[0]


def build_pattern(grid: SigmaGrid, codes, levels: int | None = None):
    """CSR pattern (indptr, indices) and ``slot_pos`` (nrow, 27): the entry of each offset
    (di, dj, dm) of each row (-1 where the offset has no unknown). ``levels``: pressure
    levels per column (default nz; nz + 1 with the ice lid, ``kernels_projection``)."""
    nx, ny = grid.nx, grid.ny
    nz = grid.nz if levels is None else int(levels)
    mx = neighbour_map(nx, codes[0], codes[1])
    my = neighbour_map(ny, codes[2], codes[3])
    nrow = nx * ny * nz
    j, i, m = np.meshgrid(np.arange(ny), np.arange(nx), np.arange(nz), indexing="ij")
    j, i, m = j.ravel(), i.ravel(), m.ravel()
    rows = (j * nx + i) * nz + m
    cols = np.full((nrow, 27), -1, dtype=np.int64)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di != 0 and dj != 0:
                continue
            if dj != 0 and not grid.has_y:
                continue
            for dm in (-1, 0, 1):
                slot = (di + 1) * 9 + (dj + 1) * 3 + (dm + 1)
                mm = m + dm
                ok = (mm >= 0) & (mm < nz)
                ii = mx[i + di + 1]
                jj = my[j + dj + 1]
                c = (jj * nx + ii) * nz + mm
                cols[rows[ok], slot] = c[ok]
    # each row's distinct columns, ascending: as keys row * (nrow + 1) + column, which sort
    # rows first, so that the sorted distinct keys are the CSR entries in order
    span = nrow + 1
    valid = cols >= 0
    keys = np.sort((np.arange(nrow)[:, None] * span + cols)[valid])
    keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])]
    counts = np.bincount(keys // span, minlength=nrow)
    indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    slot_pos = np.full((nrow, 27), -1, dtype=np.int64)
    slot_pos[valid] = np.searchsorted(keys, (np.arange(nrow)[:, None] * span + cols)[valid])
    return indptr, (keys % span).astype(np.int32), slot_pos, mx, my


def count_iterations(solver, its: int) -> None:
    """Count a solve's iterations on ``solver``: the first solve after a rebuild sets the
    reference; one that needs more than twice it (plus one) rebuilds the hierarchy at the
    next solve (``rebuild`` solves since the last)."""
    if solver._ref_iters is None:
        solver._ref_iters = max(its, 1)
    elif its > 2 * solver._ref_iters + 1:
        solver._since = solver.rebuild
    solver.last_iterations = its
    solver.iterations += its


class PressureSolver:
    """Solves -A P = -div* for P = dt p / rho (m^2/s) on the sigma faces."""

    def __init__(self, grid: SigmaGrid, codes, *, method="amg", tol=1e-10, maxiter=200,
                 rebuild=200, levels: int | None = None, history: int = 6):
        self.grid = grid
        self.levels = grid.nz if levels is None else int(levels)
        self.n = grid.nx * grid.ny * self.levels
        band = band_order(grid, codes, self.levels)
        if method == "auto":
            method = "banded" if band is not None and band[1] <= AUTO_BAND else "amg_line"
        if method not in ("amg", "amg_line", "pyamg", "banded", "direct"):
            raise ValueError(f"poisson_solver = {method!r}: not one of auto, amg, amg_line, "
                             "pyamg, banded, direct")
        if method == "banded" and band is None:
            raise ValueError("the banded pressure solver needs a horizontal axis without "
                             "periodic sides (both are periodic here)")
        self.method = method
        self.tol = tol
        self.maxiter = maxiter
        self.rebuild = rebuild
        self.indptr, self.indices, self.slot_pos, self.imap_x, self.imap_y = \
            build_pattern(grid, codes, self.levels)
        self.data = np.zeros(self.indices.size)
        if method == "banded":
            self.perm, self.bw = band
            rows = self.perm[np.repeat(np.arange(self.n), np.diff(self.indptr))]
            cols = self.perm[self.indices]
            self._ab_idx = (2 * self.bw + rows - cols, cols)
            self._bp = np.zeros(self.n)
            # gbtrf's band array (bw rows for the LU's fill-in above the band), Fortran order,
            # kept between factorisations
            self._gb = np.zeros((3 * self.bw + 1, self.n), order="F")
            self._gbtrf, self._gbtrs = sla.get_lapack_funcs(("gbtrf", "gbtrs"), (self._gb,))
        #: banded: (LU, pivots, the matrix values it factors) of the latest factorisation;
        #: replaced, never changed in place (``save_state`` keeps a reference)
        self._lu = None
        self.rhs = np.zeros(self.n)
        self.history = int(history)
        self.line = False
        self.vertical_ratio = float("nan")
        self._hist: list[np.ndarray] = []
        self.last_initial_residual = 1.0
        self.ml = None
        self._since = 0
        self._ref_iters = None
        # statistics
        self.solves = 0
        self.iterations = 0
        self.setups = 0
        self.time_setup = 0.0
        self.time_solve = 0.0
        self.last_iterations = 0

    def matrix(self) -> sp.csr_matrix:
        n = self.n
        return sp.csr_matrix((self.data, self.indices, self.indptr), shape=(n, n))

    def solve_matrix(self, A: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
        """Exact solve of A x = b for a matrix beyond the fixed pattern (the staggered floe
        edge's, ``lid_edge``): banded LU when the bandwidth is at most three columns' levels
        (2-D flumes), else SuperLU. Counted in the solver's statistics."""
        t0 = time.perf_counter()
        self.solves += 1
        A = A.tocoo()
        bw = int(np.abs(A.row - A.col).max()) if A.nnz else 0
        if self.grid.ny == 1 and bw <= 3 * self.levels:
            ab = np.zeros((2 * bw + 1, self.n))
            np.add.at(ab, (bw + A.row - A.col, A.col), A.data)
            x = sla.solve_banded((bw, bw), ab, b, overwrite_ab=True, check_finite=False)
        else:
            x = spla.splu(A.tocsc()).solve(b)
        self.time_solve += time.perf_counter() - t0
        self.last_iterations = 1
        self.iterations += 1
        return x

    def solve(self, x0: np.ndarray, t: float) -> np.ndarray:
        b = self.rhs
        bnorm = math.sqrt(_dot(b, b))  # (numba: no BLAS threads)
        self.solves += 1
        if bnorm == 0.0:
            self.last_iterations = 0
            return np.zeros_like(b)
        if self.method == "banded":
            t0 = time.perf_counter()
            x, its = self._solve_banded(b, bnorm)
            self.time_solve += time.perf_counter() - t0
            self.last_iterations = its
            self.iterations += its
            return x
        if self.method == "direct":
            t0 = time.perf_counter()
            x = spla.splu(self.matrix().tocsc()).solve(b)
            self.time_solve += time.perf_counter() - t0
            self.last_iterations = 1
            self.iterations += 1
            return x
        if self.method == "amg_line":
            return self._solve_line(b, x0, t)
        A = self.matrix()
        if self.ml is None or self._since >= self.rebuild:
            t0 = time.perf_counter()
            self.ml = sa_hierarchy(A)
            if self.method == "pyamg":
                self.M = self.ml.aspreconditioner()
            else:
                self._pack(self.ml)
            self.time_setup += time.perf_counter() - t0
            self.setups += 1
            self._since = 0
            self._ref_iters = None
        t0 = time.perf_counter()
        if self.method == "pyamg":
            import pyamg
            res = []
            x, info = pyamg.krylov.bicgstab(A, b, x0=x0, tol=self.tol, maxiter=self.maxiter,
                                            M=self.M, residuals=res)
            its = max(len(res) - 1, 0)
        else:
            h = self._h
            nnz0 = self.data.size
            h["a_dat"][:nnz0] = self.data
            line_factor(h["a_ptr"], h["a_ind"], h["a_dat"], self.n, 1, h["sub"], h["cp"], h["w"])
            x = np.array(x0, dtype=np.float64)
            its, rel, _ = self._bicgstab(x, b, line=False, shortcut=False)
            info = 0 if rel < self.tol else 1
        self.time_solve += time.perf_counter() - t0
        self._since += 1
        if info != 0 or not np.all(np.isfinite(x)):
            r = np.linalg.norm(b - A @ x) / bnorm if np.all(np.isfinite(x)) else np.inf
            if self._since > 1:  # retry once with a fresh hierarchy
                self._since = self.rebuild
                return self.solve(x0, t)
            raise SimulationError(
                f"nonhydrostatic wave solver: pressure solve did not converge at t = {t:.6g} s "
                f"(relative residual {r:.3g} after {its} BiCGStab iterations, tolerance "
                f"{self.tol:g})")
        count_iterations(self, its)
        return x

    def _solve_banded(self, b: np.ndarray, bnorm: float) -> tuple[np.ndarray, int]:
        """(x, LU solves): iterative refinement (Wilkinson 1963, Rounding Errors in Algebraic
        Processes) on the LU of an earlier matrix, x <- x + LU^-1 (b - A x), to the
        tolerance: the pressure matrix moves only with the free surface and the lid, little
        from one stage to the next, so one or two refinement steps of O(n w) each replace the
        O(n w^2) factorisation. Where ``BAND_REFINE`` steps do not reach the tolerance, the
        current matrix is factorised and solved exactly."""
        if self._lu is not None:
            A = self.matrix()
            x = self._lu_solve(b)
            for k in range(1, BAND_REFINE + 2):
                r = b - A @ x
                if math.sqrt(_dot(r, r)) <= self.tol * bnorm:
                    return x, k
                if k <= BAND_REFINE:
                    x += self._lu_solve(r)
        self._factor(self.data.copy())
        return self._lu_solve(b), 1

    def _factor(self, data: np.ndarray) -> None:
        """LAPACK's banded LU (gbtrf) of the matrix of CSR values ``data``, kept in ``_lu``."""
        t0 = time.perf_counter()
        gb = self._gb
        gb[:] = 0.0
        gb[self._ab_idx] = data
        lu, piv, info = self._gbtrf(gb, self.bw, self.bw)
        if info > 0:
            raise np.linalg.LinAlgError("singular matrix")
        if info < 0:
            raise ValueError(f"illegal value in argument {-info} of gbtrf")
        self._lu = (lu, piv, data)
        self.setups += 1
        self.time_setup += time.perf_counter() - t0

    def _lu_solve(self, b: np.ndarray) -> np.ndarray:
        """LU^-1 b (gbtrs) on the kept factorisation, in the pattern's order."""
        lu, piv, _ = self._lu
        self._bp[self.perm] = b
        x, info = self._gbtrs(lu, self.bw, self.bw, self._bp, piv)
        if info < 0:
            raise ValueError(f"illegal value in argument {-info} of gbtrs")
        return x[self.perm]

    def _setup(self, A):
        """(Re)build the pyamg hierarchy from A and pack it for the numba cycles."""
        t0 = time.perf_counter()
        # (a copy: pyamg may reorder or prune the matrix it is given in place)
        self.ml = sa_hierarchy(A.copy())
        self._pack(self.ml)
        self.vertical_ratio = vertical_ratio(A.indptr, A.indices, A.data, self.n, self.levels)
        self.line = self.vertical_ratio >= LINE_THRESHOLD
        self.time_setup += time.perf_counter() - t0
        self.setups += 1
        self._since = 0
        self._ref_iters = None

    def _guess(self, b, x0):
        """Initial guess of minimal residual over the span of the last ``history`` solutions
        and the model's own guess x0 (a Galerkin-free extrapolation in time: min |b - A V c|
        over c, V those vectors; Fischer 1998, Comput. Methods Appl. Mech. Engrg. 163,
        projection onto previous solutions). x0 (the last solution scaled to this dt) mostly
        lies in the span of the solutions already; where it does not (the lid re-bases its
        solution into the head between steps, ``lid.Lid._split_head``; a restore) it joins
        the span. Never worse than x0 in the residual norm."""
        h = self._hist
        x0 = np.ascontiguousarray(x0, dtype=np.float64)
        if not h:
            return np.array(x0, dtype=np.float64)
        V = np.stack(h if parallel_to(x0, h[-1], 1e-12) else h + [x0])
        x = np.zeros(self.n)
        hh = self._h
        mr_guess(hh["a_ptr"], hh["a_ind"], hh["a_dat"], self.n, V, b, x)
        return x

    def _solve_line(self, b, x0, t, retry=True):
        if self.ml is None or self._since >= self.rebuild:
            self._setup(self.matrix())
        h = self._h
        nnz0 = self.data.size
        h["a_dat"][:nnz0] = self.data
        t0 = time.perf_counter()
        bad = -1
        if self.line:
            bad = line_factor(h["a_ptr"], h["a_ind"], h["a_dat"], self.n, self.levels,
                              h["sub"], h["cp"], h["w"])
            if bad >= 0:  # a singular column block: point smoothing until the next rebuild
                self.line = False
        if not self.line:
            r = line_factor(h["a_ptr"], h["a_ind"], h["a_dat"], self.n, 1, h["sub"], h["cp"],
                            h["w"])
            if r >= 0:
                raise SimulationError(
                    f"nonhydrostatic wave solver: zero or non-finite diagonal of the pressure "
                    f"equation at t = {t:.6g} s (row {r}, column {r // self.levels}"
                    + (f"; the vertical line solve failed at row {bad}" if bad >= 0 else "")
                    + ")")
        x = self._guess(b, x0)
        its, rel, rel0 = self._bicgstab(x, b, line=self.line, shortcut=True)
        self.time_solve += time.perf_counter() - t0
        self._since += 1
        if not (rel < self.tol) or not np.all(np.isfinite(x)):
            if retry and self._since > 1:  # retry once with a fresh hierarchy
                self._since = self.rebuild
                return self._solve_line(b, x0, t, retry=False)
            raise SimulationError(
                f"nonhydrostatic wave solver: pressure solve did not converge at t = {t:.6g} s "
                f"(relative residual {rel:.3g} after {its} BiCGStab iterations, tolerance "
                f"{self.tol:g})")
        # an old hierarchy is rebuilt when the residual reduction per iteration has halved
        # (in decades) against the first solve after the last rebuild
        if its >= 3 and rel0 > 0 and rel > 0:
            rate = math.log(rel / rel0) / its
            if self._ref_iters is None:
                self._ref_iters = rate
            elif its >= 4 and rate > 0.5 * self._ref_iters:
                self._since = self.rebuild
        self.last_iterations = its
        self.iterations += its
        self.last_initial_residual = rel0
        self._hist.append(x.copy())
        if len(self._hist) > self.history:
            del self._hist[0]
        return x

    def _bicgstab(self, x, b, line, shortcut):
        """``kernels_poisson.bicgstab`` on the packed hierarchy (x: guess in, solution out);
        the finest level smoothed by blocks of one column (``line``) or one row."""
        h = self._h
        bl = self.levels if line else 1
        return bicgstab(x, b, self.tol, self.maxiter, h["nlev"], h["n"], h["a_ptr"], h["a_po"],
                        h["a_ind"], h["a_dat"], h["a_no"], h["diag"], h["winv"], h["p_ptr"],
                        h["p_po"], h["p_ind"], h["p_dat"], h["p_no"], h["r_ptr"], h["r_po"],
                        h["r_ind"], h["r_dat"], h["r_no"], h["v_off"], h["cinv"], bl, h["sub"],
                        h["cp"], h["w"], max(1, SWEEP_ROWS // bl), h["xo"], h["xs"], h["bs"],
                        h["rs"], shortcut)

    def save_state(self) -> dict:
        """The solution history of ``amg_line``'s initial guess and the banded solve's LU:
        part of the model's state for an exact repeat after restore (``restore_state``)."""
        return {"hist": [v.copy() for v in self._hist], "lu": self._lu}

    def restore_state(self, s) -> None:
        self._hist = [v.copy() for v in s["hist"]] if s is not None else []
        self._lu = s["lu"] if s is not None else None

    def get_state(self) -> dict:
        """Everything a later solve depends on, for a checkpoint: the guess history, the
        packed AMG hierarchy and its rebuild counters (``set_state`` on a fresh solver of the
        same pattern continues bit for bit; pyamg's own cycles, method ``pyamg``, are not
        kept: that solver rebuilds its hierarchy after a restore)."""
        packed = self.ml is not None and self.method in ("amg", "amg_line")
        return {"hist": [v.copy() for v in self._hist],
                "band_data": None if self._lu is None else self._lu[2],
                "h": dict(self._h) if packed else None,
                "line": self.line, "vertical_ratio": self.vertical_ratio,
                "since": self._since, "ref_iters": self._ref_iters,
                "last_initial_residual": self.last_initial_residual,
                "stats": [self.solves, self.iterations, self.setups, self.last_iterations]}

    def set_state(self, s: dict) -> None:
        self._hist = [np.array(v) for v in s["hist"]]
        self._lu = None
        if s.get("band_data") is not None:  # the same LU, factorised again
            self._factor(np.array(s["band_data"], dtype=np.float64))
        if s["h"] is not None:
            self._h = {k: np.array(v) for k, v in s["h"].items()}
            self.ml = _PACKED
        self.line, self.vertical_ratio = bool(s["line"]), float(s["vertical_ratio"])
        self._since, self._ref_iters = int(s["since"]), s["ref_iters"]
        self.last_initial_residual = s["last_initial_residual"]
        self.solves, self.iterations, self.setups, self.last_iterations = s["stats"]

    def _pack(self, ml):
        """Flatten pyamg's hierarchy into the arrays of ``kernels_poisson.vcycle``; level 0's
        pattern is this solver's own (its values are refreshed every solve)."""
        levels = ml.levels
        mats = {"a": [], "p": [], "r": []}
        n = []
        for lev_i, lev in enumerate(levels):
            A = sp.csr_matrix((self.data, self.indices, self.indptr),
                              shape=(self.n,) * 2) if lev_i == 0 else lev.A.tocsr()
            A.sort_indices()
            mats["a"].append(A)
            n.append(A.shape[0])
            if lev_i < len(levels) - 1:
                mats["p"].append(lev.P.tocsr())
                mats["r"].append(lev.R.tocsr())
        out = {"nlev": len(levels), "n": np.array(n, dtype=np.int64)}
        for key, lst in mats.items():
            ptrs, inds, dats, po, no = [], [], [], [], []
            pos_p = pos_n = 0
            for M in lst:
                po.append(pos_p)
                no.append(pos_n)
                ptrs.append(M.indptr.astype(np.int64))
                inds.append(M.indices.astype(np.int64))
                dats.append(M.data.astype(np.float64))
                pos_p += M.indptr.size
                pos_n += M.indices.size
            if not lst:  # a single level: keep the arrays non-empty
                ptrs, inds, dats = [np.zeros(1, np.int64)], [np.zeros(1, np.int64)], [np.zeros(1)]
            out[f"{key}_ptr"] = np.concatenate(ptrs)
            out[f"{key}_ind"] = np.concatenate(inds)
            out[f"{key}_dat"] = np.concatenate(dats)
            out[f"{key}_po"] = np.array(po + [0], dtype=np.int64)
            out[f"{key}_no"] = np.array(no + [0], dtype=np.int64)
        v_off = np.concatenate([[0], np.cumsum(n)]).astype(np.int64)
        out["v_off"] = v_off
        tot = int(v_off[-1])
        out["diag"] = np.zeros(tot)
        for l in range(1, len(n)):
            csr_diagonal(out["a_ptr"], out["a_po"][l], out["a_ind"], out["a_dat"],
                                 out["a_no"][l], n[l], out["diag"], v_off[l])
        d = out["diag"]
        out["winv"] = np.divide(1.0, d, out=np.zeros(tot), where=d != 0.0)
        try:
            out["cinv"] = np.linalg.inv(mats["a"][-1].toarray())
        except np.linalg.LinAlgError:  # a singular coarsest matrix: least-squares solve
            out["cinv"] = np.linalg.pinv(mats["a"][-1].toarray())
        out["xs"], out["bs"], out["rs"] = np.zeros(tot), np.zeros(tot), np.zeros(tot)
        out["sub"], out["cp"], out["w"] = np.zeros(n[0]), np.zeros(n[0]), np.zeros(n[0])
        out["xo"] = np.zeros(n[0])
        self._h = out

    def stats(self) -> dict:
        return {"solves": self.solves, "iterations": self.iterations,
                "iterations_per_solve": self.iterations / max(self.solves, 1),
                "amg_setups": self.setups, "time_setup_s": self.time_setup,
                "time_solve_s": self.time_solve}
