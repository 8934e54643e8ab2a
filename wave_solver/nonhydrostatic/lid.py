"""The ice lid: floating ice and prescribed objects as the top boundary of the water columns
they cover (Orzech et al. 2018, section 2a), in the sigma model of Ma, Shi & Kirby (2012).

A covered column's upper sigma level is the floe bottom z_b (m, still water at 0), so D = z_b + h
there; its top boundary is the kinematic condition of the floe bottom (paper eq 5, omega = 0)
and the lid pressure is an unknown of the projection (``kernels_projection``, nz + 1 levels per
column). Under the lid the pressure is split as p = rho g (H - z) + p': the explicit stage sees
the hydrostatic pressure of the head H = -z_b + ``excess`` (m) through the depth its flux
kernels run on (``flux_depth``), the projection supplies p', and after each step the solved
p' moves into the head (``_split_head``). Each stage takes the head at its own time
(``before_stage``): z_b of the lid then, and the excess extrapolated linearly from the last
two steps' solves, so that the part of the pressure the explicit stage carries is not a step
behind (the flux kernels' hydrostatic terms and the projection's gradient are different
discretisations, and the head's lag would show as a heave damping of first order in dt).

The interface ``Model`` calls (``model.FreeSurface`` is the same interface for open water):

- ``before_step(t, state)``: take the lid at time t; True when it covers a column this step;
- per Runge-Kutta stage: ``before_stage``, ``flux_depth``, ``edge_fluxes`` (after the flux
  kernels),
  ``after_update`` (after the explicit update), ``project`` (the projection);
- ``end_step``; ``save`` / ``restore`` with the model's state; ``top_pressure`` and
  ``add_pressure`` for the model's pressure fields.

The model hands the lid what it needs as a ``LidContext`` (grid, boundary codes, bed depth,
constants, its ghost-filling and failure callbacks); this module never imports ``model``.

Kept in one module (about 680 lines): one object, the lid, whose state (mask, head, faces,
guess history) every part of the interface above reads and writes.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import kernels, kernels_lid, kernels_projection
from .grid import NG, SigmaGrid
from .lid_edge import EdgeIsland

#: relaxation time of the covered columns' depth onto the lid, in steps: the kinematic
#: condition carries (z_b + h - D) / (RELAX dt), m/s; in 3-D at least h / min(dx, dy) steps
#: (``relax_steps``)
RELAX = 3.0


def relax_steps(h: np.ndarray, dx: float, dy: float | None) -> np.ndarray:
    """Relaxation time (steps) of each column's depth onto the lid: ``RELAX``, and in 3-D
    (``dy`` given) at least the column's bed depth h (m) over the cell size min(dx, dy) (m).

    The solved lid pressure moves into the head (``Lid._split_head``), which the next
    explicit stage applies hydrostatically over the whole depth, while the pressure under a
    lid a few cells wide decays within about its width: the stage drains a covered
    column's gap about h / dx times too fast, and the gap's relaxation then feeds that
    overshoot back: with RELAX steps a lid of a few cells at rest over water many cells
    deep grows without bound (tests/test_lid_fields.py). The 2-D flume's edge carries its
    fluxes on staggered faces (``lid_edge``) and keeps RELAX."""
    if dy is None:
        return np.full(h.shape, RELAX)
    return np.maximum(RELAX, h / min(dx, dy))


#: von Karman's constant of the log-law drag (paper eq 7)
KAPPA = 0.41


@dataclass
class LidContext:
    """What the lid takes from the model: ``h`` the bed depth with ghosts (m), ``gravity``
    (m/s^2), ``density`` (kg/m^3), ``min_depth`` (m), ``imap_x``/``imap_y`` the neighbour
    maps of the velocity correction, ``matched`` its gradient, ``gamma`` the sponge rate
    (1/s, (ny, nx)); ``fill(D, U, V, W, t)`` fills the ghost cells, ``fail(t, column,
    cause)`` raises the model's SimulationError."""

    grid: SigmaGrid
    codes: tuple
    h: np.ndarray
    gravity: float
    density: float
    min_depth: float
    hydrostatic: bool
    imap_x: np.ndarray
    imap_y: np.ndarray
    matched: bool
    gamma: np.ndarray
    fill: Callable
    fail: Callable


def switch_depths(D, h, zb, cov, new, opened, level=None, total=float):
    """Water depths (m, (ny, nx)) after the covered set changed, the volume kept: the
    newly covered columns ``new`` are set on the lid, D = z_b + h; the columns the ice left
    (``opened``) are filled to ``level`` (m, the surface the lid's pressure stood for there;
    None: the still water level), which the ice that stays in them (less than half a cell)
    floats in, with the water the newly covered columns lose (or gain) first, and the
    difference is spread evenly over the open columns. ``cov``: the covered columns after
    the change (bool); D, h, z_b: interior columns. ``total``: the sum of a rank's share
    over the domain (a slab's)."""
    out = D.copy()
    out[new] = zb[new] + h[new]
    rest = total(np.sum(D[new] - out[new]))  # m, summed over the columns (x cell area)
    lev = 0.0 if level is None else level
    hole = np.where(opened, np.maximum(h + lev - D, 0.0), 0.0)
    out += hole
    rest -= total(hole.sum())
    free = ~cov
    nfree = total(np.count_nonzero(free))
    if rest != 0.0 and nfree > 0:
        out[free] += rest / nfree
    return out


class Lid:
    """The lid's state (covered mask, z_b, head, the lid pressure P) and its terms of the
    model's stage. ``solver``: the pressure solver of the nz + 1 level system (None when the
    model is hydrostatic)."""

    def __init__(self, ctx: LidContext, solver):
        self.ctx = ctx
        g = ctx.grid
        shape = (g.ny, g.nx)
        self.source = None
        self.drag_ks = None  # m, K_s of the log-law drag; None: no drag
        self.mask = np.zeros(shape, dtype=np.int8)  # 1: covered column
        self.head = np.zeros(shape)  # m, -z_b in covered columns
        self.zb = np.zeros(shape)  # m, floe-bottom elevation
        self.w = np.zeros(shape)  # m/s, dz_b/dt
        # steps, the depth's relaxation onto the lid per column
        self.relax = relax_steps(ctx.h[g.interior], g.dx, g.dy if g.has_y else None)
        self.uobs = np.zeros(shape + (3,))  # m/s, ice velocity
        self.excess = np.zeros(shape)  # m, the solved lid pressure's head over -z_b
        # m/s, d(excess)/dt between the last two solves; nan: no solve yet in the column
        self.excess_rate = np.full(shape, np.nan)
        self._t_ref = None  # s, the start of the stage whose solve gave the excess
        self._ex_stage = self.excess  # m, the excess of the running stage
        self._t_stage = 0.0  # s, the start of the running stage
        self._head_mean = np.zeros(shape)  # m, the step's stage heads, Runge-Kutta weighted
        self.hmod = ctx.h.copy()  # m, flux depth h - head (ghosts filled)
        self.solver = solver
        self.P = None if solver is None else np.zeros(solver.n)  # dt p / rho, nz + 1 levels
        self.impulse = np.zeros(shape)  # Pa s, integral of the lid pressure over the steps
        self.drag_stress = np.zeros(shape + (2,))  # Pa, on the ice
        self.drag_work = 0.0  # J, dissipated by the drag (``_drag``)
        self._hf_split = None
        self.island = None  # the staggered floe edge of 2-D flumes (``lid_edge``)
        self._uf = []  # [[D of a stage state, its island face velocities (n, nz + 1)]]
        self._q0 = None  # D of the model's state
        self._stage_in = None  # (D, U, x mass fluxes) of the stage's explicit part
        self._walls = []  # the moving floe sides' fluxes of the stage (``EdgeIsland``)
        self._wall_src = None  # m/s, (ny, nx): their mass source in the open columns
        self._t_step = 0.0  # s, the start of the step (``before_step``)
        # the mask across the x sides and the correction's stencil cover (``_mask_moved``)
        self.mask_halo = np.zeros((g.ny, g.nx + 2), dtype=np.int8)
        self.cover = None

    # ---- the source --------------------------------------------------------------------

    def attach(self, source, drag_roughness, t, state):
        """``source(t) -> (mask, z_b, w_b, u_obs)`` per interior column (ny, nx): covered
        (int8 0/1), the floe bottom z_b (m), dz_b/dt (m/s) and the ice velocity (ny, nx, 3)
        (m/s). Every covered column starts on the lid (D = z_b + h); where the source replaces
        another that covered columns (the next window's ice), the columns that switch keep
        the water volume as in the steps (``_apply``); the first cover (no column covered
        before: a start, a restore to the state before any ice) displaces the water.

        A new source moves the lid at another velocity from t on, so the excess's rate of the
        solves before t is no trend of the solves after it (the impulsive pressure of the
        change): the rate starts again from the next two solves (``before_stage``). Carried
        over, it extrapolates the window-to-window alternation of a coupled floe's heave as
        2 e_n - e_{n-1}, three times that mode per window where a window is one step."""
        fresh = self.source is None or not self.total(np.count_nonzero(self.mask))
        self.excess_rate[...] = np.nan
        self.source = source
        self.drag_ks = drag_roughness
        self._apply(t, state, initial=True, fresh=fresh)

    def detach(self):
        """No source: every column open (the solver and its history stay for later ice)."""
        self.source = None
        self.drag_ks = None
        self.mask[:] = 0
        self._mask_moved()
        self.head[:] = 0.0
        self.island = None
        self._uf = []
        self._depth(self.head, out=self.hmod)

    def _apply(self, t, state, initial=False, fresh=False):
        """Take the lid at time t: a newly covered column gets D = z_b + h (every covered
        column when ``fresh``) and keeps its head; covered columns keep their excess head.
        Unless ``fresh`` (no column covered before) the water a newly covered
        column loses goes to the columns the ice left (``switch_depths``): the water volume is
        unchanged by cells switching. With ``initial`` (a new source, the next window's ice)
        the columns it keeps covered move by the step of the lid from the old source to the
        new one at t and keep their gap z_b + h - D, which the kinematic condition closes
        (``RELAX``): setting them onto the lid would add or remove that water at every
        window."""
        g = self.ctx.grid
        D, U, V, W = state
        mask, zb, wb, uobs = self.source(t)
        mask = np.asarray(mask, dtype=np.int8)
        new = (mask != 0) & (self.mask == 0)
        opened = (mask == 0) & (self.mask != 0)
        level = self.excess.copy()  # m: z_b + the lid's head, the surface it stood for
        kept = (mask != 0) & (self.mask != 0)
        zb_old = self.zb.copy()  # the lid at t (``end_step``, ``restore``)
        self.head[...] = np.where(mask != 0, -zb, 0.0)
        self.excess[...] = np.where(kept, self.excess, 0.0)
        self.excess_rate[...] = np.where(kept, self.excess_rate, np.nan)
        self.mask[...] = mask
        self._mask_moved()
        self.zb[...] = zb
        self.w = np.asarray(wb, dtype=np.float64)
        self.uobs[...] = uobs
        cov = mask != 0
        if self.total(np.count_nonzero(cov)):
            Di = D[g.interior]
            hi = self.ctx.h[g.interior]
            if np.any(zb[cov] + hi[cov] <= self.ctx.min_depth):
                col = int(np.flatnonzero((cov & (zb + hi <= self.ctx.min_depth)).ravel())[0])
                self.ctx.fail(t, col, "the floe bottom reaches the bed (z_b + h <= min_depth)")
            if fresh:
                Di[cov] = zb[cov] + hi[cov]
            else:
                Di[...] = switch_depths(Di, hi, zb, cov, new, opened, level, self.total)
                if initial:
                    Di[kept] += zb[kept] - zb_old[kept]
            D[g.interior] = Di
        self._depth(self.head, out=self.hmod)
        self._q0 = D
        self._update_island(state)
        self.ctx.fill(D, U, V, W, t)

    def _update_island(self, state):
        """The staggered floe edge (``lid_edge.EdgeIsland``) of the present footprint in a
        2-D flume: rebuilt when the footprint changes; its face velocities start from the
        cell velocities, those of faces that stay are kept. None in 3-D, in a hydrostatic
        model, without cover, or for a footprint within one cell of a periodic or driven
        boundary (the collocated lid then)."""
        ctx = self.ctx
        g = ctx.grid
        D, U = state[0], state[1]
        cov = self.mask != 0
        if g.has_y or ctx.hydrostatic or not np.any(cov):
            self.island = None
            self._uf = []
            return
        old = self.island
        if old is not None and np.array_equal(old.cov, cov):
            return
        try:
            isl = EdgeIsland(g, self.mask, ctx.codes)
        except ValueError:
            self.island = None
            self._uf = []
            return
        u = isl.initial_velocities(U, D, ctx.h)
        u_old = self._faces(D) if old is not None else None
        if u_old is not None:
            k = old.fidx[isl.fj, isl.ff]
            u[k >= 0] = u_old[k[k >= 0]]
        self.island = isl
        self._uf = [[D, u]]
        isl.cell_velocities(u, D, ctx.h, U)

    def _faces(self, D):
        """The island's face velocities of the stage state whose depth array is D."""
        for a, u in self._uf:
            if a is D:
                return u
        return None

    def _set_faces(self, D, u):
        for rec in self._uf:
            if rec[0] is D:
                rec[1] = u
                return
        self._uf.append([D, u])

    def _depth(self, head, out=None):
        """The flux kernels' depth h - head in covered columns (h elsewhere), ghosts filled
        (m); ``head`` (ny, nx) m."""
        ctx = self.ctx
        g = ctx.grid
        out = ctx.h.copy() if out is None else out
        out[...] = ctx.h
        out[g.interior] -= head * (self.mask != 0)
        kernels.fill_ghosts(out[None], NG, g.nx, g.ny, *ctx.codes, 1.0, 1.0)
        if ctx.codes[0] == kernels.INFLOW:  # the driven ghosts keep the still depth
            out[:, :NG] = ctx.h[:, :NG]
        return out

    # ---- the stage interface -----------------------------------------------------------

    def before_step(self, t, state) -> bool:
        """Take the lid at t and fix the step's head; whether it covers a column. Cell
        velocities of the island set from outside (not those of its faces) restart its face
        velocities."""
        self._hf_split = None
        self._t_step = t
        if self.source is None:
            return False
        self._apply(t, state)
        if not self.total(np.count_nonzero(self.mask)):
            return False
        isl = self.island
        if isl is not None:
            D, U = state[0], state[1]
            u = self._faces(D)
            Uc = U.copy()
            isl.cell_velocities(u, D, self.ctx.h, Uc)
            if not np.allclose(Uc, U, rtol=1e-12, atol=1e-14):
                u = isl.initial_velocities(U, D, self.ctx.h)
                self._uf = [[D, u]]
                isl.cell_velocities(u, D, self.ctx.h, U)
                self.ctx.fill(*state, t)
        if not self.ctx.hydrostatic:
            self._hf_split = self._depth(self.head + self.excess)
        self._head_mean[...] = 0.0
        return True

    def before_stage(self, t, weight):
        """The head of the explicit stage from t (s): -z_b of the lid at t plus the excess
        extrapolated to t from the last two solves (``excess_rate``), into the flux depth;
        the head, times the stage's Runge-Kutta ``weight``, adds to the step's mean head
        (the hydrostatic part of the impulse, ``end_step``)."""
        _, zb, _, _ = self.source(t)
        self.head[...] = np.where(self.mask != 0, -zb, 0.0)
        self._t_stage = t
        if self._hf_split is None:  # hydrostatic: the head alone
            self._depth(self.head, out=self.hmod)
            self._head_mean += weight * (self.head + self.excess)
            return
        ex = self.excess
        if self._t_ref is not None:
            ex = ex + np.where(np.isfinite(self.excess_rate), self.excess_rate, 0.0) * (
                t - self._t_ref)
        self._ex_stage = ex
        self._depth(self.head + ex, out=self._hf_split)
        self._head_mean += weight * (self.head + ex)

    @property
    def flux_depth(self) -> np.ndarray:
        """The depth (m, with ghosts) the flux kernels run on this step: under the lid h minus
        the head, so that they see the hydrostatic pressure of the head (Ma et al. 2012
        eq 8 with the head as the surface)."""
        return self.hmod if self._hf_split is None else self._hf_split

    def edge_fluxes(self, D, hf, U, V, W, faces):
        """Faces with a covered column on either side: central fluxes of the first-order face
        states instead of MUSCL-HLL (no numerical diffusion across the lid edge, where the
        sigma layers step by the draft in one cell). ``faces``: the model's face-flux arrays,
        x faces (D, D u, D v, D w fluxes) and y faces (D, D v, D u, D w fluxes)."""
        for axis in ((0, 1) if self.ctx.grid.has_y else (0,)):
            self._central(D, hf, U, V, W, axis, faces[axis])
        if self.island is not None:  # the mass fluxes of the staggered edge's faces
            self.island.mass_fluxes(self._faces(D), D, faces[0][0])
            self._stage_in = (D, U, faces[0][0])

    def after_update(self, D, hf, dst, t, dt, weight):
        """After the explicit update of the stage from ``D`` to ``dst`` (s, the stage's end
        time t): the floe side's push on the open columns (``_side_pressure``), the lid at t
        and the drag on the top layer (``_drag``, its work weighted by ``weight``)."""
        Dn, Un, Vn, Wn = dst
        isl = self.island
        if isl is None:
            self._side_pressure(D, hf, Un, Vn, dt)
        mask, zb, wb, uobs = self.source(t)
        self.w = np.asarray(wb, dtype=np.float64)
        self.zb[...] = zb
        self.uobs[...] = uobs
        cov = self.mask != 0
        if isl is not None:  # the face velocities' explicit step and the cells' from them
            D0, U0, FD = self._stage_in
            u = self._faces(D0)
            adv = isl.advection(u, U0, D0, FD, dt)
            us = isl.predict(u, D0, hf, dt, self.ctx.gamma, self.ctx.gravity, adv,
                              self.ctx.h)
            self._set_faces(Dn, us)
            self._moving_sides(D0, Dn, t - dt, dt)
            isl.cell_velocities(us, Dn, self.ctx.h, Un)
        if self.drag_ks is not None and np.any(cov):
            g = self.ctx.grid
            top = (g.nz - 1,) + g.interior
            before = Un[top] / Dn[g.interior] if isl is not None else None
            self._drag(Dn, Un, Vn, dt, cov, weight)
            if isl is not None:  # the drag's change of the top layer, onto the faces
                isl.add_top_increment(us, Un[top] / Dn[g.interior] - before)
                isl.cell_velocities(us, Dn, self.ctx.h, Un)

    def _moving_sides(self, D0, Dn, t0, dt):
        """Floe sides moving horizontally (a source with ``side_velocity(t)``, (ny, nx, 2) per
        covered column: u = u0 + u1 z, m/s) push the water of the open column next to them
        through the wall part above the opening (``EdgeIsland.wall_fluxes``, linearised: the
        sides stay at the footprint's faces): a mass source of the explicit stage from t0 (s)
        over dt, added to Dn here and to the projection's source (``project``)."""
        side = getattr(self.source, "side_velocity", None)
        self._walls = [] if side is None else self.island.wall_fluxes(D0, self.ctx.h,
                                                                      side(t0))
        if not self._walls:
            self._wall_src = None
            return
        g = self.ctx.grid
        src = np.zeros((g.ny, g.nx))
        self.island.wall_sources(self._walls, src)
        self._wall_src = src
        Di = Dn[g.interior]
        Di += dt * src
        Dn[g.interior] = Di

    def project(self, dst, seff, t, dt, weight, p_dt) -> np.ndarray:
        """The projection with the lid pressure as an unknown (``kernels_projection``), from
        the stage starting at t (s) over dt; the guess is the last solution scaled from its
        step p_dt. Accumulates the lid pressure's impulse (weighted as the Runge-Kutta scheme
        weighs the stage) and returns P of the nz levels below the top."""
        ctx = self.ctx
        g = ctx.grid
        Dn, Un, Vn, Wn = dst
        s = self.solver
        cov = self.mask != 0
        wl = np.where(cov, self.w, 0.0)
        gap = self.zb + ctx.h[g.interior] - Dn[g.interior]  # drive the column onto the lid
        if self.island is not None and self._wall_src is not None:
            seff += self._wall_src
        wl = wl + np.where(cov, gap / (self.relax * dt), 0.0)
        kernels_projection.assemble_poisson(
            Dn, ctx.h, Un, Vn, Wn, seff, self.mask_halo, wl, g.sigf, g.sigc,
            g.dsig, g.dsd, NG, g.nx, g.ny, g.dx, g.dy, g.has_y, *ctx.codes, g.nz + 1,
            s.slot_pos, s.data, s.rhs)
        isl = self.island
        if isl is None:
            P = s.solve(self.P * (dt / p_dt), t + dt)
        else:  # the staggered edge's terms (``EdgeIsland.poisson_terms``), solved directly
            u = self._faces(Dn)
            dA, drhs = isl.poisson_terms(u, Dn, ctx.h, Un, Wn)
            if self._walls:
                isl.wall_poisson(self._walls, Dn, ctx.h, drhs)
            P = s.solve_matrix(s.matrix() + dA, s.rhs + drhs)
        kernels_projection.correct(Dn, ctx.h, P, g.sigc, g.dsig, NG, g.nx, g.ny, g.dx, g.dy,
                                   g.has_y, ctx.imap_x, ctx.imap_y, Un, Vn, Wn, ctx.matched,
                                   g.nz + 1, *self.cover)
        if isl is not None:
            un = isl.correct(u, Dn, ctx.h, P)
            isl.correct_vertical(Dn, ctx.h, P, Wn)
            self._set_faces(Dn, un)
            isl.cell_velocities(un, Dn, ctx.h, Un)
        Pl = P.reshape(g.ny, g.nx, g.nz + 1)
        # rho P_top = the integral of p' over this stage
        self.impulse += np.where(cov, weight * ctx.density * Pl[..., -1], 0.0)
        self.P = P
        return np.ascontiguousarray(Pl[..., :-1]).ravel()

    def combine(self, alpha, states, b, out, dst):
        """The Runge-Kutta combination dst = sum_k alpha_k states_k + b out of the stage
        states (done by the model for D, U, V, W; ``model.RK``), for the island's face
        velocities; the island cells' U of dst from them."""
        isl = self.island
        if isl is None:
            return
        u = b * self._faces(out[0])
        for a, st in zip(alpha, states):
            if a != 0.0:
                u = u + a * self._faces(st[0])
        self._set_faces(dst[0], u)
        isl.cell_velocities(u, dst[0], self.ctx.h, dst[1])

    def end_step(self, dt, P, p_dt) -> np.ndarray:
        """After the step of dt (s): the lid at the step's end (a stage's forward-Euler state
        stands at its stage time plus dt, past the step's end for the last stage of every
        ``model.RK`` scheme), the hydrostatic part of the impulse (the stages' heads,
        ``before_stage``), and the solved lid pressure moved into the head
        (``_split_head``). Returns P of the nz levels below the
        top (``P`` when unchanged)."""
        ctx = self.ctx
        cov = self.mask != 0
        _, zb, wb, uobs = self.source(self._t_step + dt)
        self.zb[...] = zb
        self.w = np.asarray(wb, dtype=np.float64)
        self.uobs[...] = uobs
        self.impulse += np.where(cov, ctx.density * ctx.gravity * self._head_mean * dt, 0.0)
        if self._hf_split is None:
            return P
        return self._split_head(p_dt)

    # ---- pressure, state ---------------------------------------------------------------

    def top_pressure(self, p_dt) -> np.ndarray:
        """Pressure on the floe bottom (Pa, gauge), (ny, nx); 0 in open columns."""
        ctx = self.ctx
        g = ctx.grid
        cov = self.mask != 0
        p = ctx.density * ctx.gravity * (self.head + self.excess)
        if self.P is not None:
            p = p + ctx.density / p_dt * self.P.reshape(g.ny, g.nx, g.nz + 1)[..., -1]
        return np.where(cov, p, 0.0)

    def add_pressure(self, p, p_dt):
        """Add the lid's part to the non-hydrostatic pressure p (Pa, (nz + 1, ny, nx)) of the
        model: under ice p is relative to the still-water hydrostatic pressure, so the head's
        rho g H below the lid and the lid pressure on the top face."""
        if not np.any(self.mask):
            return
        ctx = self.ctx
        cov = self.mask != 0
        p[:-1] += np.where(cov, ctx.density * ctx.gravity * (self.head + self.excess),
                           0.0)[None]
        p[-1] = self.top_pressure(p_dt)

    def save(self) -> dict:
        return {"mask": self.mask.copy(), "head": self.head.copy(), "zb": self.zb.copy(),
                "P": None if self.P is None else self.P.copy(), "drag_work": self.drag_work,
                "excess": self.excess.copy(), "excess_rate": self.excess_rate.copy(),
                "t_ref": self._t_ref,
                "faces": None if self.island is None else self._faces(self._q0).copy(),
                "solver_state": None if self.solver is None else self.solver.save_state()}

    def restore(self, s: dict | None):
        """The state of ``save``; None: the state before any lid (all open, P = 0)."""
        if s is None:
            s = {"mask": 0, "head": 0.0, "zb": 0.0, "P": None, "drag_work": 0.0, "excess": 0.0,
                 "excess_rate": np.nan, "t_ref": None, "faces": None, "solver_state": None}
        self.mask[...] = s["mask"]
        self._mask_moved()
        self.head[...] = s["head"]
        self.zb[...] = s["zb"]
        if s["P"] is not None:
            self.P = s["P"].copy()
        elif self.solver is not None:
            self.P = np.zeros(self.solver.n)
        self.drag_work = float(s["drag_work"])
        self.excess[...] = s["excess"]
        self.excess_rate[...] = s.get("excess_rate", np.nan)  # nan: not known
        self._t_ref = s.get("t_ref")
        self._ex_stage = self.excess
        if self.solver is not None:
            self.solver.restore_state(s["solver_state"])
        self._depth(self.head, out=self.hmod)
        if s["faces"] is None:
            self.island = None
            self._uf = []
        else:
            if self.island is None or not np.array_equal(self.island.cov, self.mask != 0):
                self.island = EdgeIsland(self.ctx.grid, self.mask, self.ctx.codes)
            self._uf = [[self._q0, s["faces"].copy()]]

    def get_state(self) -> dict:
        """``save`` and what the next step reads before it sets it (velocities, impulse,
        drag), with the solver's full state (``PressureSolver.get_state``), for a checkpoint."""
        s = self.save()
        s.update(w=np.array(self.w), uobs=self.uobs.copy(), impulse=self.impulse.copy(),
                 drag_stress=self.drag_stress.copy(), drag_ks=self.drag_ks,
                 solver_state=None if self.solver is None else self.solver.get_state())
        return s

    def set_state(self, s: dict) -> None:
        solver_state = s["solver_state"]
        self.restore(dict(s, solver_state=None))
        if self.solver is not None:
            self.solver.set_state(solver_state)
        self.w = np.array(s["w"], dtype=np.float64)
        self.uobs[...] = s["uobs"]
        self.impulse[...] = s["impulse"]
        self.drag_stress[...] = s["drag_stress"]
        self.drag_ks = s["drag_ks"]

    # ---- the terms -----------------------------------------------------------------------

    def _split_head(self, p_dt):
        """Move the lid's solved pressure into the head the next step's explicit stage sees.

        The head's change is the solved lid pressure's top level over rho g (relative to the
        last stage's head, ``before_stage``); the new head is
        smoothed within the covered columns (1-2-1 along x and y, over covered neighbours
        only: the cell-centred projection does not see an odd-even mode of the head), and P
        is re-based by the change so that the lid pressure is unchanged. Returns P of the nz
        levels below the top."""
        ctx = self.ctx
        g = ctx.grid
        cov = self.mask != 0
        nl = g.nz + 1
        Pl = self.P.reshape(g.ny, g.nx, nl)
        ex = self._ex_stage
        tot = np.where(cov, ex + Pl[..., -1] / (p_dt * ctx.gravity), 0.0)
        c = cov.astype(float)
        tx, cx = self.x_halo(tot), self.x_halo(c)
        num = 2.0 * tot + tx[:, :-2] * cx[:, :-2] + tx[:, 2:] * cx[:, 2:]
        tot = np.where(cov, num / np.maximum(2.0 * c + cx[:, :-2] + cx[:, 2:], 1e-300), 0.0)
        for axis in ((0,) if g.has_y else ()):
            num = 2.0 * tot
            den = 2.0 * c
            sl_lo = [slice(None)] * 2
            sl_hi = [slice(None)] * 2
            sl_lo[axis] = slice(None, -1)
            sl_hi[axis] = slice(1, None)
            lo, hi = tuple(sl_lo), tuple(sl_hi)
            num[hi] += tot[lo] * c[lo]
            den[hi] += c[lo]
            num[lo] += tot[hi] * c[hi]
            den[lo] += c[hi]
            tot = np.where(cov, num / np.maximum(den, 1e-300), 0.0)
        change = tot - ex
        Pl -= np.where(cov, change * ctx.gravity * p_dt, 0.0)[..., None]
        self.P = Pl.reshape(-1)
        span = None if self._t_ref is None else self._t_stage - self._t_ref
        rate = (tot - self.excess) / span if span else np.zeros_like(tot)
        self.excess_rate[...] = np.where(cov & np.isfinite(self.excess_rate), rate,
                                         np.where(cov, 0.0, np.nan))
        self.excess[...] = tot
        self._ex_stage = self.excess
        self._t_ref = self._t_stage
        return np.ascontiguousarray(Pl[..., :-1]).ravel()

    @staticmethod
    def total(x) -> float:
        """x summed over the domain (a slab's share over the ranks, ``distributed.SlabLid``)."""
        return float(x)

    def _mask_moved(self):
        """After every change of the mask (``_apply``, ``restore``, ``detach``: on every rank
        of a slab decomposition at once): its halo and stencil cover, which on a slab take
        the neighbours' columns, once per change rather than at every projection."""
        self.mask_halo = self.x_halo(self.mask, wrap=True)
        self.cover = self.stencil_cover()

    def stencil_cover(self):
        """The cover (int8) of the neighbours -3 .. 3 that the velocity correction's gradient
        reads (``kernels_projection.correct``): (ny, nx + 6) along x, (ny + 6, nx) along y,
        through the correction's neighbour maps (mirrored at walls, wrapped when periodic);
        on a slab the neighbours' columns across its halo sides (``distributed.SlabLid``)."""
        ctx = self.ctx
        m = self.mask
        return np.ascontiguousarray(m[:, ctx.imap_x]), np.ascontiguousarray(m[ctx.imap_y, :])

    def x_halo(self, a: np.ndarray, wrap: bool = False) -> np.ndarray:
        """``a`` (ny, nx) with the columns across the x sides, (ny, nx + 2): the columns
        across a periodic side with ``wrap`` (the assembly's covered-neighbour test), else
        zero (the head's smoothing); on a slab its neighbours' (``distributed.SlabLid``)."""
        out = np.empty((a.shape[0], a.shape[1] + 2), dtype=a.dtype)
        out[:, 1:-1] = a
        out[:, 0] = a[:, -1] if wrap else 0
        out[:, -1] = a[:, 0] if wrap else 0
        return out

    def _edge_faces(self, axis: int) -> np.ndarray:
        """Faces normal to ``axis`` (0: x faces (ny, nx + 1), 1: y faces (ny + 1, nx)) with a
        covered column on either side. Faces on the domain boundary count only when it is
        periodic (the ghost column is then the column across it)."""
        codes = self.ctx.codes
        near = (self.mask != 0) if axis == 0 else (self.mask != 0).T.copy()
        lo, hi = (codes[0], codes[1]) if axis == 0 else (codes[2], codes[3])
        n = near.shape[1]
        edge = np.zeros((near.shape[0], n + 1), dtype=bool)
        edge[:, 1:-1] = near[:, 1:] | near[:, :-1]
        if lo == kernels.PERIODIC and hi == kernels.PERIODIC:
            edge[:, 0] = edge[:, n] = near[:, 0] | near[:, -1]
        return edge if axis == 0 else edge.T

    def _central(self, D, hf, U, V, W, axis, faces):
        """Central fluxes (Ma et al. 2012 eq 8 fluxes of the first-order face states) on the
        faces normal to ``axis`` next to a covered column (``_edge_faces``); ``faces``: the
        (D, normal, tangential, D w) flux arrays of that axis."""
        edge = self._edge_faces(axis)
        if not edge.any():
            return
        a, f = np.nonzero(edge) if axis == 0 else np.nonzero(edge.T)
        # a: the row along the other axis, f: the face index along this one
        N, T = (U, V) if axis == 0 else (V, U)
        kernels_lid.central_fluxes(D, hf, N, T, W, a, f, axis, NG, self.ctx.gravity, *faces)

    def _side_pressure(self, D, hf, Un, Vn, dt):
        """The hydrostatic push of a floe side on the open column A next to it (face between
        A and a covered column B, draft step d = hf_A - hf_B of the flux depth).

        The flux kernels' well-balanced hydrostatic terms (Ma et al. 2012 eq 8: the face flux
        g (eta^2 + 2 eta h_f) / 2 with the mean depth h_f of the two columns, and the bed-slope
        source g eta dh/dx by central differences) spread the step over both columns:
        linearised, A feels g eta_A (h + d / 2) / 2 through that face, where a vertical wall
        over the draft gives g eta_A (h + d) / 2 (the mean pressure on the opening h - d, A's
        own pressure g eta_A on the wall part d). The difference, g eta_A d / 4 (m^3/s^2, the
        same in every layer), is added to A; with the head split, eta_A is taken relative to
        B's explicit surface. The covered side's momentum goes through the projection."""
        ctx = self.ctx
        g = ctx.grid
        split = self._hf_split is not None
        for axis in ((0, 1) if g.has_y else (0,)):
            kernels_lid.side_pressure(D, hf, self.hmod, self.mask, Un if axis == 0 else Vn,
                                      axis, NG, ctx.gravity, dt, g.dx if axis == 0 else g.dy,
                                      split)

    def _drag(self, Dn, Un, Vn, dt, cov, weight):
        """Log-law drag of the floe bottom on the top layer (paper eq 6 and eq 9 in the x-y
        plane): tau = rho C_d |u - u_obs| (u - u_obs) (Pa), C_d = [kappa / ln(30 dz / K_s)]^2
        with dz the top layer's thickness (m), applied implicitly (the relative velocity decays
        as 1 / (1 + dt C_d |u_rel| / dz)); the stress on the ice goes to ``drag_stress``.

        ``drag_work`` (J) adds the kinetic energy the drag removes from the top layer in the
        ice's frame, sum 0.5 rho dz (|u_rel|^2 - |u_rel'|^2) dx dy over the covered cells
        (u_rel' after the update): tau . (u_rel + u_rel') / 2 dt dx dy, the rate
        tau . (u_top - u_ice) of eqs 6-9 at the mid-stage relative velocity, times the stage's
        Runge-Kutta ``weight``, so a step adds the scheme's quadrature over dt."""
        ctx = self.ctx
        g = ctx.grid
        energy = np.empty((g.ny, g.nx))
        kernels_lid.drag(Dn, Un, Vn, cov, self.uobs, g.dsig[g.nz - 1], self.drag_ks,
                         KAPPA, ctx.density, dt, g.has_y, NG, energy, self.drag_stress)
        self.drag_work += weight * float(np.sum(energy)) * g.dx * g.dy
