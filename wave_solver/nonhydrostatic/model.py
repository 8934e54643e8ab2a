"""The non-hydrostatic sigma-coordinate wave model: state and time stepping.

Sequences the kernels in the order of Ma, Shi & Kirby (2012) section 3: per Runge-Kutta stage,
HLL fluxes from WENO5-Z (``kernels_weno``) or MUSCL-TVD (``kernels``) face values -> explicit
update of D, D u, D v, D w (hydrostatic pressure in the fluxes) -> pressure Poisson equation
on the sigma faces -> velocity correction. The classical RK4, SSP-RK2 (Heun) or SSP-RK3
(Shu & Osher 1988) combine the stages (``RK``). The step is
dt = min(growth * dt_old, cfl * min dx / (|u| + sqrt(g D)), dt_max).

The column data ``D`` (m) is the water thickness between the bed z = -h and the upper sigma
level z = D - h of each column. What bounds the columns from above is the stage's ``top``:
``FreeSurface`` in open water (eta = D - h with p = 0 on it), or the ice lid (``lid.Lid``,
``set_lid``) when floating ice or an object covers a column; both give the stage the same
calls (flux depth, edge fluxes, terms after the update, the projection, the end of the step).
"""
from __future__ import annotations

import copy
import time

import numpy as np

from coupler.errors import SimulationError

from . import kernels, kernels_projection, kernels_weno
from .grid import NG, SigmaGrid
from .lid import Lid, LidContext
from .poisson import PressureSolver

_LIMITERS = {"vanleer": kernels.LIM_VANLEER, "minmod": kernels.LIM_MINMOD,
             "none": kernels.LIM_NONE, "koren": kernels.LIM_KOREN}
_CODES = {"wall": kernels.WALL, "periodic": kernels.PERIODIC, "wavemaker": kernels.INFLOW}

#: Runge-Kutta schemes of projected forward-Euler stages, one row per stage (alpha, b, c, w):
#: u(i) = sum_j alpha_j u(j) + b E(u(i-1)) over the states u(0) .. u(i-1) before it, with E the
#: projected forward-Euler stage over dt evaluated at t + c dt, and w the weight of stage i's
#: increment in the step (the Butcher b_i; the lid's pressure impulse and drag work integrate
#: with it). 2 and 3: the optimal SSP schemes (Shu & Osher 1988, J. Comput. Phys. 77; Gottlieb,
#: Shu & Tadmor 2001, SIAM Review 43); 4: the classical fourth-order scheme (Kutta 1901), its
#: half steps written as u(0) + (E(u) - u) / 2, not SSP but with four times the stability
#: interval of SSP-RK2 along the imaginary axis and a damping of (omega dt)^6 / 144 per step
#: against (omega dt)^4 / 24 (SSP-RK3).
RK = {2: (((0.0,), 1.0, 0.0, 0.5), ((0.5, 0.0), 0.5, 1.0, 0.5)),
      3: (((0.0,), 1.0, 0.0, 1.0 / 6.0), ((0.75, 0.0), 0.25, 1.0, 1.0 / 6.0),
          ((1.0 / 3.0, 0.0, 0.0), 2.0 / 3.0, 0.5, 2.0 / 3.0)),
      4: (((0.5,), 0.5, 0.0, 1.0 / 6.0), ((1.0, -0.5), 0.5, 0.5, 1.0 / 3.0),
          ((1.0, 0.0, -1.0), 1.0, 0.5, 1.0 / 3.0),
          ((-1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0, 1.0 / 6.0), 1.0 / 6.0, 1.0, 1.0 / 6.0))}

#: the cover arguments of ``kernels_projection.correct`` in open water (read under a lid only)
NO_COVER = np.zeros((1, 1), dtype=np.int8)

#: the Courant number of the adaptive step per scheme when the scene gives none
DEFAULT_CFL = {2: 0.5, 3: 0.5, 4: 1.0}

#: the weight of HLL's jump terms with the WENO5-Z face values (``kernels.hll``): the jump
#: term is the flux's numerical dissipation, and HLL's speeds are the shallow-water celerity
#: sqrt(g D), faster than a dispersive wave's; a quarter of it keeps the grid-scale modes
#: damped while a resolved wave's jumps, O((k dx)^5) with WENO5, lose little
WENO_JUMP = 0.25


def _neighbours(n: int, lo: int, hi: int) -> np.ndarray:
    """Interior index of the neighbours -3 .. n + 2 of a row of n cells: mirrored at walls and
    driven boundaries (-1 -> 0, -2 -> 1, -3 -> 2), wrapped when periodic."""
    i = np.arange(-3, n + 3)
    out = i.copy()
    lo_side = i < 0
    hi_side = i >= n
    out[lo_side] = (i[lo_side] % n) if lo == kernels.PERIODIC else np.minimum(-i[lo_side] - 1,
                                                                             n - 1)
    out[hi_side] = (i[hi_side] % n) if hi == kernels.PERIODIC else np.maximum(
        2 * n - 1 - i[hi_side], 0)
    return out.astype(np.int64)


def face_reconstruction(reconstruction: str, flux_dissipation: float, limiter, grid):
    """``face_fluxes``'s (kernel, argument along x, argument along y): ``kernels_weno.fluxes``
    with (the weight of the jump terms, the cell size across the faces in m), or
    ``kernels.fluxes`` (MUSCL-TVD) with its limiter code (``limiter`` None: van Leer)."""
    if reconstruction == "weno5":
        phi = float(flux_dissipation)
        return kernels_weno.fluxes, (phi, float(grid.dx)), (phi, float(grid.dy))
    code = _LIMITERS[limiter or "vanleer"]
    return kernels.fluxes, code, code


def face_fluxes(D, hf, U, V, W, grid, grav, rec, codes, faces):
    """HLL fluxes of every layer (Ma et al. 2012 section 3.2) through the x faces and, in 3-D,
    the y faces into ``faces`` (x: D, D u, D v, D w fluxes; y: D, D v, D u, D w); ``rec``
    (kernel, argument along x, argument along y) from ``face_reconstruction``. One kernel per
    reconstruction: the y faces are the x faces of the transposed arrays, with v the normal
    velocity."""
    kern, arg_x, arg_y = rec
    kern(D, hf, U, V, W, NG, grid.nx, grid.ny, grav, arg_x, codes[0], codes[1], *faces[0])
    if grid.has_y:
        t = _transposed
        kern(D.T, hf.T, t(V), t(U), t(W), NG, grid.ny, grid.nx, grav, arg_y, codes[2],
             codes[3], *(t(a) for a in faces[1]))


def _transposed(a):
    """The (nz, x, y) view of an (nz, y, x) array."""
    return a.transpose(0, 2, 1)


class FreeSurface:
    """Open water: the top of every column is the free surface eta = D - h with p = 0 on it.
    The stage interface of ``lid.Lid`` without its terms (the flux kernels run on the bed
    depth, the open-water projection of ``Model``)."""

    def __init__(self, model):
        self.model = model

    @property
    def flux_depth(self):
        return self.model.h

    def before_stage(self, t, weight):
        pass

    def edge_fluxes(self, D, hf, U, V, W, faces):
        pass

    def after_update(self, D, hf, dst, t, dt, weight):
        pass

    def project(self, dst, seff, t, dt, weight, p_dt):
        return self.model._project(dst, seff, t, dt, p_dt)

    def combine(self, alpha, states, b, out, dst):
        pass

    def end_step(self, dt, P, p_dt):
        return P


class Model:
    """State (D, U = D u, V = D v, W = D w with ghosts; P on sigma faces) and stepping."""

    def __init__(self, grid: SigmaGrid, h: np.ndarray, *, gravity=9.81, density=1025.0,
                 boundaries=("wall", "wall", "wall", "wall"), reconstruction="weno5",
                 limiter=None, flux_dissipation=WENO_JUMP, cfl=None, dt_growth=1.05,
                 dt_min=1e-4, dt_max=1.0, time_order=4, hydrostatic=False,
                 poisson_solver="auto", poisson_tol=1e-10, poisson_maxiter=200,
                 amg_rebuild=200, sponge=None, wavemaker=None, min_depth=1e-3, threads=1,
                 pressure_gradient="matched"):
        """``reconstruction``: "weno5" (``kernels_weno``, HLL's jump terms weighted by
        ``flux_dissipation``) or "muscl" (MUSCL-TVD with ``limiter``, default van Leer, and
        the full HLL flux); ``time_order``: the scheme of ``RK``; ``cfl`` None: the scheme's
        ``DEFAULT_CFL``."""
        self.grid = grid
        if threads > 0:
            kernels.set_num_threads(min(threads, kernels.config_threads()))
        self.g = float(gravity)
        self.rho = float(density)
        self.codes = tuple(_CODES[b] for b in boundaries)
        if reconstruction == "weno5" and limiter is not None:
            raise ValueError(f"limiter {limiter!r} applies to reconstruction 'muscl'")
        self.rec = face_reconstruction(reconstruction, flux_dissipation, limiter, grid)
        self.cfl = DEFAULT_CFL[time_order] if cfl is None else cfl
        self.dt_growth = dt_growth
        self.dt_min = dt_min
        self.dt_max = dt_max
        self.order = time_order
        self.hydrostatic = hydrostatic
        self.min_depth = min_depth
        self.h = np.ascontiguousarray(h, dtype=np.float64)
        assert self.h.shape == grid.shape2
        s2, s3 = grid.shape2, grid.shape3
        self.D = self.h.copy()
        self.U = np.zeros(s3)
        self.V = np.zeros(s3)
        self.W = np.zeros(s3)
        self._bufs = [(np.empty(s2), np.zeros(s3), np.zeros(s3), np.zeros(s3))
                      for _ in range(len(RK[time_order]))]
        nx, ny, nz = grid.nx, grid.ny, grid.nz
        x_faces = tuple(np.zeros((nz, ny, nx + 1)) for _ in range(4))  # D, D u, D v, D w
        y_faces = tuple(np.zeros((nz, ny + 1, nx)) if grid.has_y else np.zeros((1, 1, 1))
                        for _ in range(4))  # D, D v, D u, D w
        self.faces = (x_faces, y_faces)
        self.zero2 = np.zeros((ny, nx))
        self.seff = np.zeros((ny, nx))
        self.gamma = np.zeros((ny, nx)) if sponge is None else np.ascontiguousarray(sponge)
        self.wavemaker = wavemaker
        self._poisson_args = dict(method=poisson_solver, tol=poisson_tol,
                                  maxiter=poisson_maxiter, rebuild=amg_rebuild)
        self.solver = None if hydrostatic else PressureSolver(grid, self.codes,
                                                              **self._poisson_args)
        self.imap_x = _neighbours(nx, self.codes[0], self.codes[1])
        self.imap_y = _neighbours(ny, self.codes[2], self.codes[3])
        self.matched = pressure_gradient == "matched"
        self.P = np.zeros(grid.cells)
        self.p_dt = 1.0  # the dt of the stage that produced P (p = rho P / p_dt)
        self.t = 0.0
        self.dt_last = None
        self.steps = 0
        self._resets = 0  # restores and lid changes (``_state_id``)
        self._checked = (None, 0.0)  # (state id, CFL time scale) of the last health check
        self.timers = {"explicit": 0.0, "poisson": 0.0, "total": 0.0}
        self.free_surface = FreeSurface(self)
        self.lid: Lid | None = None  # the ice lid, from the first set_lid
        self._open = np.zeros((ny, nx), dtype=np.int8)  # the covered mask without a lid
        self._fill(self.D, self.U, self.V, self.W, 0.0)

    # ---- state access -----------------------------------------------------------------------

    @property
    def eta(self) -> np.ndarray:
        """Surface elevation (m) at the interior cells, (ny, nx)."""
        return (self.D - self.h)[self.grid.interior]

    def velocities(self):
        """u, v, w (m/s) at the interior cell centres, (nz, ny, nx) each."""
        sl = (slice(None),) + self.grid.interior
        d = self.D[self.grid.interior][None]
        return self.U[sl] / d, self.V[sl] / d, self.W[sl] / d

    def pressure(self) -> np.ndarray:
        """Non-hydrostatic pressure p (Pa) on the sigma faces 0..nz (surface: 0), shape
        (nz + 1, ny, nx); under ice relative to the hydrostatic pressure of z_b."""
        g = self.grid
        p = np.zeros((g.nz + 1, g.ny, g.nx))
        p[:-1] = (self.rho / self.p_dt * self.P).reshape(g.ny, g.nx, g.nz).transpose(2, 0, 1)
        if self.lid is not None:
            self.lid.add_pressure(p, self.p_dt)
        return p

    @property
    def lid_mask(self) -> np.ndarray:
        """Covered columns (int8 0/1), (ny, nx)."""
        return self._open if self.lid is None else self.lid.mask

    @property
    def lid_pressure(self) -> np.ndarray:
        """Pressure on the floe bottom (Pa, gauge) of each column, (ny, nx); 0 in open
        columns."""
        return np.zeros(self._open.shape) if self.lid is None else self.lid.top_pressure(
            self.p_dt)

    @property
    def drag_work(self) -> float:
        """Energy (J) the floe-bottom drag has dissipated (``lid.Lid._drag``)."""
        return 0.0 if self.lid is None else self.lid.drag_work

    def set_surface(self, eta: np.ndarray):
        """Set eta (m) at the interior cells, at rest (u = v = w = 0, p = 0)."""
        self.D[self.grid.interior] = self.h[self.grid.interior] + eta
        self.U[:] = 0.0
        self.V[:] = 0.0
        self.W[:] = 0.0
        self.P[:] = 0.0
        self._fill(self.D, self.U, self.V, self.W, self.t)
        self.check(0.0)

    def volume(self) -> float:
        """Water volume (m^3) of the interior cells."""
        g = self.grid
        return float(self.D[g.interior].sum()) * g.dx * g.dy

    def save(self) -> dict:
        """The state, the pressure solvers' guess histories included (a restored window
        repeats exactly)."""
        return {"D": self.D.copy(), "U": self.U.copy(), "V": self.V.copy(), "W": self.W.copy(),
                "P": self.P.copy(), "p_dt": self.p_dt, "t": self.t, "dt_last": self.dt_last,
                "steps": self.steps, "lid": None if self.lid is None else self.lid.save(),
                "solver_state": None if self.solver is None else self.solver.save_state()}

    def restore(self, s: dict):
        for k in ("D", "U", "V", "W", "P"):
            getattr(self, k)[...] = s[k]
        self.p_dt, self.t, self.dt_last, self.steps = s["p_dt"], s["t"], s["dt_last"], s["steps"]
        self._resets += 1
        if self.solver is not None:
            self.solver.restore_state(s["solver_state"])
        if self.lid is not None:
            self.lid.restore(s["lid"])

    def get_state(self) -> dict:
        """``save`` with the pressure solvers' full state (hierarchies, counters) and the
        lid's, for a checkpoint: ``set_state`` on a model built from the same scene continues
        bit for bit."""
        s = self.save()
        s["lid"] = None if self.lid is None else self.lid.get_state()
        s["solver_state"] = None if self.solver is None else self.solver.get_state()
        return s

    def set_state(self, s: dict) -> None:
        self.restore(dict(s, lid=None, solver_state=None))
        if self.solver is not None:
            self.solver.set_state(s["solver_state"])
        if s["lid"] is not None:
            if self.lid is None:
                self.lid = self._new_lid()
            self.lid.set_state(s["lid"])
        self.steps = int(s["steps"])

    def _new_lid(self) -> Lid:
        solver = None if self.hydrostatic else PressureSolver(
            self.grid, self.codes, levels=self.grid.nz + 1, **self._poisson_args)
        ctx = LidContext(grid=self.grid, codes=self.codes, h=self.h, gravity=self.g,
                         density=self.rho, min_depth=self.min_depth,
                         hydrostatic=self.hydrostatic, imap_x=self.imap_x,
                         imap_y=self.imap_y, matched=self.matched, gamma=self.gamma,
                         fill=self._fill, fail=self._fail)
        return Lid(ctx, solver)

    def set_lid(self, source, drag_roughness: float | None = None):
        """Floating ice or objects as a lid on the water (``lid.Lid``; paper section 2a).

        ``source(t) -> (mask, z_b, w_b, u_obs)``: per interior column (ny, nx) whether it is
        covered (int8 0/1), the floe-bottom elevation z_b (m, still water at 0), dz_b/dt
        (m/s) and the ice velocity (ny, nx, 3) (m/s) at time t (s); ``None`` removes the lid.
        ``drag_roughness``: K_s (m) of the log-law drag on the floe bottom (eq 6, eqs 7-9);
        None: no drag."""
        self._resets += 1
        if source is None:
            if self.lid is not None:
                self.lid.detach()
            return
        if self.lid is None:
            self.lid = self._new_lid()
        self.lid.attach(source, drag_roughness, self.t, (self.D, self.U, self.V, self.W))

    # ---- stepping ---------------------------------------------------------------------------

    def _fill(self, D, U, V, W, t):
        g, c = self.grid, self.codes
        kernels.fill_ghosts(D[None], NG, g.nx, g.ny, *c, 1.0, 1.0)
        kernels.fill_ghosts(U, NG, g.nx, g.ny, *c, -1.0, 1.0)
        kernels.fill_ghosts(V, NG, g.nx, g.ny, *c, 1.0, -1.0)
        kernels.fill_ghosts(W, NG, g.nx, g.ny, *c, 1.0, 1.0)
        if self.wavemaker is not None:
            self.wavemaker.ghosts(self, D, U, V, W, t)

    def _stage(self, src, dst, t, dt, weight, top):
        """dst = projection(forward-Euler step of src over dt from t (s)) with the columns'
        ``top`` (``FreeSurface`` or the lid); ``weight``: the stage's Runge-Kutta weight."""
        g = self.grid
        D, U, V, W = src
        Dn, Un, Vn, Wn = dst
        t0 = time.perf_counter()
        top.before_stage(t, weight)
        hf = top.flux_depth
        face_fluxes(D, hf, U, V, W, g, self.g, self.rec, self.codes, self.faces)
        top.edge_fluxes(D, hf, U, V, W, self.faces)
        src_mass = None if self.wavemaker is None else self.wavemaker.source(t)
        (FD, FU, FV, FW), (GD, GV, GU, GW) = self.faces
        kernels.update(D, hf, U, V, W, FD, FU, FV, FW, GD, GU, GV, GW, g.has_y, g.dsig,
                       self.zero2 if src_mass is None else src_mass, self.gamma, dt, g.dx,
                       g.dy, self.g, NG, g.nx, g.ny, Dn, Un, Vn, Wn, self.seff,
                       self.rec[0] is kernels_weno.fluxes)
        top.after_update(D, hf, dst, t + dt, dt, weight)
        self._fill(Dn, Un, Vn, Wn, t + dt)
        t1 = time.perf_counter()
        self.timers["explicit"] += t1 - t0
        if self.hydrostatic:
            return
        self.P = top.project(dst, self.seff, t, dt, weight, self.p_dt)
        self.p_dt = dt
        self._fill(Dn, Un, Vn, Wn, t + dt)
        self.timers["poisson"] += time.perf_counter() - t1

    def _project(self, dst, seff, t, dt, p_dt):
        """The open-water projection (Ma et al. 2012 eqs 19-26): P of the stage from t (s)
        over dt, the guess the last P scaled from its step p_dt; corrects ``dst``."""
        g = self.grid
        Dn, Un, Vn, Wn = dst
        s = self.solver
        kernels_projection.assemble_poisson(
            Dn, self.h, Un, Vn, Wn, seff, self._open, self.zero2, g.sigf, g.sigc, g.dsig,
            g.dsd, NG, g.nx, g.ny, g.dx, g.dy, g.has_y, *self.codes, g.nz, s.slot_pos,
            s.data, s.rhs)
        P = s.solve(self.P * (dt / p_dt), t + dt)
        kernels_projection.correct(Dn, self.h, P, g.sigc, g.dsig, NG, g.nx, g.ny, g.dx, g.dy,
                                   g.has_y, self.imap_x, self.imap_y, Un, Vn, Wn, self.matched,
                                   g.nz, NO_COVER, NO_COVER)
        return P

    def step(self, dt: float):
        """One Runge-Kutta step of dt (s) (``RK``), with a projection in every stage."""
        t0 = time.perf_counter()
        q0 = (self.D, self.U, self.V, self.W)
        top = self.free_surface
        if self.lid is not None and self.lid.before_step(self.t, q0):
            top = self.lid
        t = self.t
        stages = RK[self.order]
        states = [q0]
        scratch = self._bufs[0]
        for i, (alpha, b, c, w) in enumerate(stages):
            self._stage(states[-1], scratch, t + c * dt, dt, w, top)
            dst = q0 if i == len(stages) - 1 else self._bufs[i + 1]
            for n, (d, e) in enumerate(zip(dst, scratch)):
                if dst is q0:  # the last stage: u(0) is overwritten first
                    np.multiply(d, alpha[0], out=d)
                    d += b * e
                else:
                    np.multiply(e, b, out=d)
                    if alpha[0] != 0.0:
                        d += alpha[0] * q0[n]
                for a, u in zip(alpha[1:], states[1:]):
                    if a != 0.0:
                        d += a * u[n]
            top.combine(alpha, states, b, scratch, dst)
            if dst is not q0 and any(a != 0.0 for a in alpha):
                self._fill(*dst, t + stages[i + 1][2] * dt)  # the ghosts at its own time
            states.append(dst)
        self.t = t + dt
        self.steps += 1
        self.dt_last = dt
        self.P = top.end_step(dt, self.P, self.p_dt)
        self._fill(self.D, self.U, self.V, self.W, self.t)
        self.timers["total"] += time.perf_counter() - t0

    # ---- step size and health -------------------------------------------------------------

    def _scan(self):
        g = self.grid
        out = np.empty((g.ny, 2))
        kernels.cfl_scan(self.D, self.h, self.U, self.V, NG, g.nx, g.ny, g.dx, g.dy, self.g,
                         g.has_y, out)
        return float(out[:, 0].min()), out[:, 1]

    def _fail(self, t: float, column: int | None = None, cause: str = ""):
        g = self.grid
        if column is None:
            for name in ("D", "U", "V", "W"):
                a = getattr(self, name)
                a = a[g.interior] if a.ndim == 2 else a[(slice(None),) + g.interior]
                n = kernels.first_nonfinite(np.ascontiguousarray(a))
                if n >= 0:
                    k, rest = divmod(n, g.nx * g.ny) if a.ndim == 3 else (0, n)
                    column = rest
                    break
            else:
                column = 0
        j, i = divmod(int(column), g.nx)
        d = self.D[j + NG, i + NG]
        if not cause:
            if not np.isfinite(d):
                cause = "non-finite depth"
            elif d <= self.min_depth:
                cause = f"negative or vanishing depth D = {d:.4g} m"
            else:
                cause = "non-finite velocity"
        k = 0
        for kk in range(g.nz):
            vals = (self.U[kk, j + NG, i + NG], self.V[kk, j + NG, i + NG],
                    self.W[kk, j + NG, i + NG])
            if not all(np.isfinite(vals)):
                k = kk
                break
        raise SimulationError(f"nonhydrostatic wave solver: {cause} at t = {t:.6g} s in cell "
                              f"(i={i}, j={j}, k={k}) (x = {g.xc()[i]:.4g} m, "
                              f"y = {g.yc()[j]:.4g} m)")

    def check(self, t: float) -> float:
        """Health check (one pass over the state): raises SimulationError naming the cell and
        cause for non-finite values or D <= min_depth; returns the CFL time scale (s)."""
        tau, bad = self._scan()
        if np.any(bad >= 0):
            self._fail(t, int(bad[bad >= 0][0]))
        g = self.grid
        dmin = float(self.D[g.interior].min())
        if dmin <= self.min_depth:
            col = int(np.argmin(self.D[g.interior]))
            self._fail(t, col, f"depth D = {dmin:.4g} m at or below min_depth "
                       f"{self.min_depth:g} m")
        return tau

    def _state_id(self) -> tuple:
        """Identifies the state for the check cache: the step count and the count of
        restores and lid changes."""
        return (self.steps, self._resets)

    def _fastest_column(self) -> int:
        """Flat column index j nx + i of the smallest CFL time scale."""
        g = self.grid
        sl = (slice(None),) + g.interior
        d = self.D[g.interior]
        speed = np.abs(self.U[sl]).max(axis=0) / d + np.sqrt(self.g * d)
        if g.has_y:
            speed = np.maximum(speed, np.abs(self.V[sl]).max(axis=0) / d
                               + np.sqrt(self.g * d))
        return int(np.argmax(speed))

    def propose_dt(self) -> float:
        """dt = min(growth dt_old, cfl * CFL time scale, dt_max); SimulationError below
        dt_min. The CFL time scale of the health check after the last step is reused while
        no step, restore or lid change has touched the state since."""
        tau = self._checked[1] if self._checked[0] == self._state_id() else self.check(self.t)
        dt = min(self.cfl * tau, self.dt_max)
        if self.dt_last is not None:
            dt = min(dt, self.dt_growth * self.dt_last)
        if dt < self.dt_min:
            raise SimulationError(
                f"nonhydrostatic wave solver: stable step {dt:.3g} s below dt_min "
                f"{self.dt_min:g} s at t = {self.t:.6g} s (CFL {self.cfl}, fastest signal "
                f"{self.grid.dx / tau:.3g} m/s)")
        return dt

    def advance_to(self, t1: float, on_step=None):
        """Adaptive steps up to exactly t1 (s): the last step is shortened (or the last two
        made equal when the remainder would be a sliver). A remainder within 1e-6 of the
        proposed step (a window rounded to whole ticks) is taken as one step. The growth
        limit of the next step refers to the proposed step, not to the shortened one: steps
        then follow the state, not the window ends, and runs a round-off apart keep the same
        step sequence."""
        while self.t < t1 - 1e-12 * max(1.0, abs(t1)):
            dt = chosen = self.propose_dt()
            rest = t1 - self.t
            if dt >= rest * (1.0 - 1e-6):  # a window rounded to whole ticks is one step
                dt = rest
            elif dt > 0.5 * rest:
                dt = 0.5 * rest
            self.step(dt)
            self.dt_last = chosen
            tau = self.check(self.t)
            self._checked = (self._state_id(), tau)
            if dt > max(1.0, 1.25 * self.cfl) * tau:
                self._fail(self.t, self._fastest_column(),
                           f"CFL violation (Courant number {dt / tau:.3g} after a step of "
                           f"{dt:.3g} s)")
            if on_step is not None:
                on_step(self)
        self.t = t1

    def copy(self):
        return copy.deepcopy(self)
