"""The pressure projection of the slab model (``slabs.SlabModel``) over MPI ranks, solved by
PETSc (petsc4py: a distributed AIJ matrix, BiCGStab with its smoothed-aggregation algebraic
multigrid GAMG; Balay et al., PETSc users manual, ANL-21/39; Adams et al. 2004, SIAM J. Sci.
Comput. 25, for GAMG's aggregation).

Each rank assembles the rows of its own columns with the serial kernel
(``kernels_projection.assemble_poisson`` on the slab, whose halo sides are interior faces
reading the exchanged ghost columns) into the slab's pattern (``poisson.build_pattern``);
``SlabPressure`` maps every entry of that pattern to its global column (the rows of rank r are
numbered after those of the ranks before it, each rank's in the serial order: row, column,
level), so the rows go into PETSc as they are. The velocity correction
(``kernels_projection.correct``) runs on the slab with the slab's own neighbour map, which
wraps at the halo sides; ``halo_correction`` then adds what the neighbours' pressure changes
there (the correction is linear in P; only the x gradient of the NG columns next to a halo
side sees it), so the corrected velocities are those of one rank to the solver's tolerance.
"""
from __future__ import annotations

import sys

import numpy as np

from coupler.errors import SimulationError

from . import kernels, kernels_projection
from .grid import NG
from .lid import Lid
from .model import NO_COVER, _neighbours
from .poisson import build_pattern, count_iterations, neighbour_map


def petsc():
    """petsc4py's PETSc module, initialised without the process's command line (the MPI
    library already started by mpi4py)."""
    if "petsc4py.PETSc" not in sys.modules:
        import petsc4py  # noqa: PLC0415 (optional dependency)

        petsc4py.init([sys.argv[0]])
    from petsc4py import PETSc  # noqa: PLC0415

    return PETSc


def global_columns(slab, levels: int, slot_pos: np.ndarray, nnz: int) -> np.ndarray:
    """The global column of every entry of the slab's pattern (``slot_pos`` from
    ``build_pattern`` on the slab's grid): the neighbour (i + di, j + dj, m + dm) of each row
    through the whole domain's boundaries (mirrored at walls, wrapped when periodic), numbered
    in its owner rank's rows."""
    g, G = slab.grid, slab.global_grid
    nl = levels
    edges = np.array([e[0] for e in slab.slabs] + [G.nx])
    mx = neighbour_map(G.nx, *slab.global_codes[:2])
    my = neighbour_map(g.ny, *slab.codes[2:])
    j, i, m = np.meshgrid(np.arange(g.ny), np.arange(g.nx), np.arange(nl), indexing="ij")
    j, i, m = j.ravel(), i.ravel(), m.ravel()
    out = np.full(nnz, -1, dtype=np.int64)
    for slot in range(27):
        rows = np.flatnonzero(slot_pos[:, slot] >= 0)
        if not rows.size:
            continue
        di, dj, dm = slot // 9 - 1, (slot // 3) % 3 - 1, slot % 3 - 1
        gi = mx[slab.i0 + i[rows] + di + 1]
        gj = my[j[rows] + dj + 1]
        owner = np.searchsorted(edges, gi, side="right") - 1
        width = edges[owner + 1] - edges[owner]
        col = edges[owner] * g.ny * nl + (gj * width + gi - edges[owner]) * nl + m[rows] + dm
        pos = slot_pos[rows, slot]
        clash = (out[pos] >= 0) & (out[pos] != col)
        if np.any(clash):
            raise ValueError("slab pattern entry with two global columns (slab too narrow)")
        out[pos] = col
    return out


class SlabPressure:
    """The pressure solver of a slab (the interface of ``poisson.PressureSolver`` that the
    model and the lid use: ``slot_pos``, ``data``, ``rhs``, ``solve``, states and statistics):
    the slab's rows of -A P = -div* in a PETSc MPIAIJ matrix, BiCGStab preconditioned by GAMG
    (right preconditioning, converged when the true residual is below ``tol`` times the
    right side's norm, as the serial solvers). The GAMG hierarchy is reused over solves and
    rebuilt after ``rebuild`` solves, or when a solve needs more than twice the iterations
    of the first after the last rebuild. PETSc options with the prefix ``wave_`` (e.g.
    ``-wave_ksp_type gmres``, ``-wave_pc_type hypre`` where PETSc has hypre) override these
    choices."""

    method = "petsc_gamg"

    def __init__(self, slab, levels: int, *, tol=1e-10, maxiter=200, rebuild=200, **_):
        PETSc = petsc()
        self._land = slab._mpi.LAND
        g = slab.grid
        self.comm = slab.comm
        self.levels = int(levels)
        self.n = g.nx * g.ny * self.levels
        self.tol, self.maxiter, self.rebuild = float(tol), int(maxiter), int(rebuild)
        self.indptr, self.indices, self.slot_pos, _, _ = build_pattern(g, slab.codes,
                                                                       self.levels)
        self.data = np.zeros(self.indices.size)
        self.rhs = np.zeros(self.n)
        cols = global_columns(slab, self.levels, self.slot_pos, self.indices.size)
        rows = np.repeat(np.arange(self.n), np.diff(self.indptr))
        self._perm = np.lexsort((cols, rows))  # each row's global columns ascending
        it = PETSc.IntType
        self._ptr = self.indptr.astype(it)
        self._cols = cols[self._perm].astype(it)
        N = slab.global_grid.nx * g.ny * self.levels
        pcomm = PETSc.Comm(self.comm)
        self.A = PETSc.Mat().createAIJ(size=((self.n, N), (self.n, N)),
                                       csr=(self._ptr, self._cols, self.data[self._perm]),
                                       comm=pcomm)
        self.A.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, True)
        self.x, self.b = self.A.createVecRight(), self.A.createVecLeft()
        ksp = PETSc.KSP().create(pcomm)
        ksp.setOptionsPrefix("wave_")
        ksp.setType("bcgs")
        ksp.getPC().setType("gamg")
        ksp.setPCSide(PETSc.PC.Side.RIGHT)
        ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
        ksp.setInitialGuessNonzero(True)
        ksp.setOperators(self.A)
        ksp.setFromOptions()
        self.ksp = ksp
        self._since = rebuild  # build the hierarchy at the first solve
        self._ref_iters = None
        self.pending = None  # the last solution, for the model's halo correction
        self.solves = self.iterations = self.setups = self.last_iterations = 0
        self.time_setup = self.time_solve = 0.0

    def solve(self, x0: np.ndarray, t: float, retry: bool = True) -> np.ndarray:
        """P of the slab's rows (its flat order) from the guess x0; the same call on every
        rank."""
        import time  # noqa: PLC0415

        bnorm = np.sqrt(self.comm.allreduce(float(self.rhs @ self.rhs)))
        self.solves += 1
        if bnorm == 0.0:
            self.last_iterations = 0
            self.pending = np.zeros(self.n)
            return self.pending
        t0 = time.perf_counter()
        self.A.setValuesCSR(self._ptr, self._cols, self.data[self._perm])
        self.A.assemble()
        rebuild = self._since >= self.rebuild
        self.ksp.getPC().setReusePreconditioner(not rebuild)
        if rebuild:
            self.ksp.setOperators(self.A)
            self.ksp.setUp()
            self.setups += 1
            self._since = 0
            self._ref_iters = None
            t1 = time.perf_counter()
            self.time_setup += t1 - t0
            t0 = t1
        self.ksp.setTolerances(rtol=self.tol, atol=self.tol * bnorm, max_it=self.maxiter)
        self.b.getArray()[:] = self.rhs
        self.x.getArray()[:] = x0
        self.ksp.solve(self.b, self.x)
        its = self.ksp.getIterationNumber()
        ok = self.ksp.getConvergedReason() > 0
        x = self.x.getArray().copy()
        ok = self.comm.allreduce(bool(ok and np.all(np.isfinite(x))), op=self._land)
        self.time_solve += time.perf_counter() - t0
        self._since += 1
        if not ok:
            if retry and not rebuild:
                self._since = self.rebuild
                return self.solve(x0, t, retry=False)
            raise SimulationError(
                f"nonhydrostatic wave solver: pressure solve over ranks did not converge at "
                f"t = {t:.6g} s ({its} PETSc {self.ksp.getType()} iterations, reason "
                f"{self.ksp.getConvergedReason()}, tolerance {self.tol:g})")
        count_iterations(self, its)
        self.pending = x
        return x

    def solve_matrix(self, A, b):
        raise SimulationError("nonhydrostatic wave solver: the staggered floe edge of a 2-D "
                              "flume (ny = 1) is not available over MPI ranks")

    def save_state(self):
        return None

    def restore_state(self, hist) -> None:
        self.pending = None

    def get_state(self) -> dict:
        """A checkpoint's solver state in ``PressureSolver.get_state``'s form, without a
        hierarchy: either solver continues from it and builds its own at the next solve."""
        return {"hist": [], "h": None, "line": False, "vertical_ratio": float("nan"),
                "since": self.rebuild, "ref_iters": None, "last_initial_residual": 1.0,
                "stats": [self.solves, self.iterations, self.setups, self.last_iterations]}

    def set_state(self, s: dict) -> None:
        self.solves, self.iterations, self.setups, self.last_iterations = s["stats"]
        self._since = self.rebuild

    def stats(self) -> dict:
        return {"solves": self.solves, "iterations": self.iterations,
                "iterations_per_solve": self.iterations / max(self.solves, 1),
                "amg_setups": self.setups, "time_setup_s": self.time_setup,
                "time_solve_s": self.time_solve}


def halo_correction(slab, Dn, Un, P: np.ndarray, levels: int) -> None:
    """Add to ``Un`` what the pressure of the neighbouring slabs changes in the correction
    (``kernels_projection.correct``) that the slab ran with its own neighbour map: the
    correction of the slab widened by NG columns on either side with the difference
    between the neighbours' P (exchanged) and the wrapped P the slab used in those columns,
    zero in the slab's own columns. The sigma derivative and the y gradient read the own
    column only, so D v and D w keep their correction."""
    g = slab.grid
    nx, ny, nl = g.nx, g.ny, levels
    Pl = P.reshape(ny, nx, nl)
    halo = slab.exchange_columns(Pl)
    delta = np.zeros((ny, nx + 2 * NG, nl))
    wrapped = slab.imap_x
    for side, got in enumerate(halo):
        if got is None:
            continue
        sl = slice(0, NG) if side == 0 else slice(nx + NG, nx + 2 * NG)
        delta[:, sl] = got - Pl[:, wrapped[sl]]
    # the widened slab: interior columns -NG .. nx + NG - 1, its ghosts clamped to the array
    cols = np.clip(np.arange(-NG, nx + 3 * NG), 0, nx + 2 * NG - 1)
    De, he = Dn[:, cols], slab.h[:, cols]
    dU = np.zeros((g.nz,) + De.shape)
    dV, dW = np.zeros_like(dU), np.zeros_like(dU)
    w = nx + 2 * NG
    cover_x, cover_y = NO_COVER, NO_COVER
    if nl > g.nz:  # the lid's: the stencil cover of the slab's own columns (``Lid.cover``)
        cx, cy = slab.lid.cover
        cover_x = np.zeros((ny, w + 2 * NG), dtype=np.int8)
        cover_x[:, NG:NG + nx + 2 * NG] = cx
        cover_y = np.zeros((ny + 2 * NG, w), dtype=np.int8)
        cover_y[:, NG:NG + nx] = cy
    kernels_projection.correct(De, he, delta.ravel(), g.sigc, g.dsig, NG, w, ny, g.dx, g.dy,
                               g.has_y, _neighbours(w, kernels.PERIODIC, kernels.PERIODIC),
                               slab.imap_y, dU, dV, dW, slab.matched, nl, cover_x, cover_y)
    Un[:, :, NG:NG + nx] += dU[:, :, 2 * NG:2 * NG + nx]


class SlabLid(Lid):
    """The lid of a slab: its flux depth h - head gets the neighbours' ghost columns (the
    slab's ghost fill wraps at its halo sides), its terms across a halo side read the
    neighbours' cover and heads (``x_halo``), its volume sums run over the ranks (``total``),
    and a step is a lid step on every rank when any rank has a covered column (the stage
    makes the same collective calls everywhere: a slab without cover solves the lid's system
    with open columns only, whose P is the open water's)."""

    def __init__(self, slab, ctx, solver):
        super().__init__(ctx, solver)
        self._slab = slab
        self._side = (slab.left != slab._mpi.PROC_NULL, slab.right != slab._mpi.PROC_NULL)
        self._exchange = slab.exchange
        self._comm = slab.comm

    def _depth(self, head, out=None):
        out = super()._depth(head, out)
        self._exchange((out[None],))
        return out

    def total(self, x) -> float:
        return self._comm.allreduce(float(x))

    def _neighbours(self, a, wrap):
        """(the left neighbour's last column, the right one's first) of ``a`` (ny, nx), None
        where the slab has no neighbour, or, unless ``wrap``, where the neighbour is across
        the domain's periodic side (the serial lid's sums do not wrap there)."""
        left, right = self._slab.exchange_columns(np.ascontiguousarray(a))
        seam_l, seam_r = self._slab.i0 == 0, self._slab.i1 == self._slab.global_grid.nx
        return (None if left is None or (seam_l and not wrap) else left[:, -1],
                None if right is None or (seam_r and not wrap) else right[:, 0])

    def stencil_cover(self):
        cx, cy = super().stencil_cover()
        left, right = self._slab.exchange_columns(np.ascontiguousarray(self.mask))
        if left is not None:
            cx[:, :NG] = left
        if right is not None:
            cx[:, -NG:] = right
        return cx, cy

    def x_halo(self, a, wrap=False):
        out = super().x_halo(a, wrap)
        left, right = self._neighbours(a, wrap)
        if left is not None:
            out[:, 0] = left
        if right is not None:
            out[:, -1] = right
        return out

    def _edge_faces(self, axis):
        edge = super()._edge_faces(axis)
        if axis == 0:
            near = self.mask_halo != 0
            edge[:, 0] = near[:, 0] | near[:, 1] if self._side[0] else edge[:, 0]
            edge[:, -1] = near[:, -1] | near[:, -2] if self._side[1] else edge[:, -1]
        return edge

    def _side_pressure(self, D, hf, Un, Vn, dt):
        """``Lid._side_pressure`` and, on the x faces at the slab's sides, the push of the
        neighbour's floe on this slab's open column next to it."""
        super()._side_pressure(D, hf, Un, Vn, dt)
        g = self.ctx.grid
        cov = self.mask != 0
        got = self._neighbours(self.mask, wrap=False)
        split = self._hf_split is not None
        for side, nb in enumerate(got):
            if nb is None:
                continue
            a, b = (NG, NG - 1) if side == 0 else (NG + g.nx - 1, NG + g.nx)
            rows = np.flatnonzero((nb != 0) & ~cov[:, 0 if side == 0 else -1]) + NG
            if not rows.size:
                continue
            eta_a = D[rows, a] - hf[rows, a]
            if split:  # the floe's explicit surface carries the lid's head
                eta_a = eta_a - (D[rows, b] - hf[rows, b])
            step = self.hmod[rows, a] - self.hmod[rows, b]
            s = 1.0 if side == 1 else -1.0
            Un[:, rows, a] += (-s * dt * (0.25 * self.ctx.gravity * eta_a * step) / g.dx)[None]

    def before_step(self, t, state) -> bool:
        """``Lid.before_step`` (with the cover of the whole domain, ``total``)."""
        covered = super().before_step(t, state)
        if self.island is not None:
            raise SimulationError("nonhydrostatic wave solver: the staggered floe edge of a "
                                  "2-D flume (ny = 1) is not available over MPI ranks")
        return covered
