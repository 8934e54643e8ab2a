"""Floating ice and prescribed-motion objects as a lid on the water (Orzech et al. 2018 section
2a, eqs 5-9), and the fluid force on them per cell.

The lid (``lid.Lid``) is given to the model as ``source(t) -> (mask, z_b, dz_b/dt, u_obs)`` per
interior column (``Model.set_lid``). Two sources:

* ``ObjectLid``: rectangles in plan (x0..x1, y0..y1) of draft d with a prescribed motion
  (``[[wave.nonhydrostatic.objects]]``): fixed; heave z_b = -d + a sin(2 pi t / T); sway
  x -> x + a sin(2 pi t / T); roll about the y axis through the centre,
  z_b = -d + (x - x_c) tan(a sin(2 pi t / T)) (a in rad).
* ``IceLid``: the ice backend's per-cell ``IceFields`` of a window, z_b moved on with the
  cells' vertical velocity inside the window.

Floe sides (volume-fraction treatment): a column is covered when the ice volume in it
exceeds half of the cell volume between z_b and z_t (``IceFields.covered``); for an object,
when more than half of the cell's plan area lies inside the rectangle. The side of a floe is
therefore the cell face nearest to it; its horizontal pressure force is computed on that face
(``cell_forces``). In 3-D a swaying object therefore moves in whole cells (a column switches
between open and covered when half of it is crossed, with a jump in the force); in a 2-D flume
its footprint stays and its sides push the water (``ObjectLid.side_velocity``, linearised);
heave and roll keep the footprint.
"""
from __future__ import annotations

import math

import numpy as np


class ObjectLid:
    """The union of the prescribed-motion objects; ``motion(i, t)`` gives object i's
    displacement (m or rad) and its rate."""

    def __init__(self, grid, objects):
        self.grid = grid
        self.objects = list(objects)
        g = grid
        self.xf = g.x0 + np.arange(g.nx + 1) * g.dx
        self.yf = g.y0 + np.arange(g.ny + 1) * g.dy

    def _frac(self, a, b, faces, d):
        lo = np.clip(faces[:-1], a, b)
        hi = np.clip(faces[1:], a, b)
        return (hi - lo) / d

    def motion(self, o, t):
        if o.motion == "fixed":
            return 0.0, 0.0
        om = 2 * math.pi / o.period
        return o.amplitude * math.sin(om * t), o.amplitude * om * math.cos(om * t)

    def footprint(self, o, t):
        """Covered mask (ny, nx) of one object at time t. In a 2-D flume a swaying object's
        footprint stays (the linearised body condition: its sides' velocity is
        ``side_velocity``, taken by the lid's staggered edge, ``lid_edge``)."""
        g = self.grid
        s, _ = self.motion(o, t) if o.motion == "sway" and g.ny > 1 else (0.0, 0.0)
        fx = self._frac(o.x0 + s, o.x1 + s, self.xf, g.dx)
        if g.ny == 1 or o.y0 is None:
            fy = np.ones(g.ny)
        else:
            fy = self._frac(o.y0, o.y1, self.yf, g.dy)
        return (fy[:, None] * fx[None, :]) > 0.5

    def __call__(self, t):
        g = self.grid
        mask = np.zeros((g.ny, g.nx), dtype=np.int8)
        zb = np.zeros((g.ny, g.nx))
        wb = np.zeros((g.ny, g.nx))
        uo = np.zeros((g.ny, g.nx, 3))
        xc = g.xc()[None, :]
        for o in self.objects:
            f = self.footprint(o, t)
            s, sd = self.motion(o, t)
            z = np.full((g.ny, g.nx), -o.draft)
            w = np.zeros((g.ny, g.nx))
            if o.motion == "heave":
                z = z + s
                w = w + sd
                uo[f, 2] = sd
            elif o.motion == "sway":
                uo[f, 0] = sd
            elif o.motion == "roll":
                xm = 0.5 * (o.x0 + o.x1)
                tn = math.tan(s)
                z = z + (xc - xm) * tn
                w = w + (xc - xm) * sd / math.cos(s) ** 2
                uo[f, 2] = w[f]
            mask[f] = 1
            zb[f] = z[f]
            wb[f] = w[f]
        return mask, zb, wb, uo

    def side_velocity(self, t):
        """The objects' horizontal velocity on their sides in a 2-D flume, u = u0 + u1 z
        (m/s), as (ny, nx, 2) (u0, u1) per covered column: sway u = da/dt; 0 otherwise (roll
        tilts the bottom, the sides stay)."""
        g = self.grid
        out = np.zeros((g.ny, g.nx, 2))
        if g.ny > 1:
            return out
        for o in self.objects:
            if o.motion == "sway":
                out[self.footprint(o, t), 0] = self.motion(o, t)[1]
        return out

    def masks(self, t):
        return [self.footprint(o, t) for o in self.objects]


class IceLid:
    """Lid from the ice backend's ``IceFields`` of one window [t0, t1] (s).

    Explicit coupling (``t1`` None): the fields hold at t0 and the lid moves on from there at
    their vertical velocity, z_b(t) = z_b + w (t - t0). Implicit coupling (``t1`` given): the
    fields are the ice's answer for t1 and ``prev`` those it held at t0 (the last window's);
    the lid moves at the trapezoidal mean w = (w0 + w1) / 2 of the two fields' vertical
    velocities and reaches z_b1 at t1, z_b(t) = z_b1 - w (t1 - t), so the fluid sees the
    window's mean velocity (second order in the window). The velocities are used rather than
    the chord (z_b1 - z_b0) / (t1 - t0) because a bonded floe's binned z_b (its lowest
    element's extent in the cell) jumps when another element becomes the lowest. Holding the end velocity over the whole window instead
    leads the floe's motion by half a window, which through the added mass A33 acts as a
    negative damping A33 omega^2 (t1 - t0) / 2 (bouncing block smoke, 0.19 s windows: first
    half-cycle ratio 0.90 against 0.73 converged; with the mean velocity 0.80). Cells without
    a value at t0 go back from t1 at their own velocity.

    ``cover``: the covered cells to use (implicit coupling keeps one set for all passes of a
    window, so that the window's fixed-point map is continuous: a cell whose volume fraction
    crosses one half between passes would otherwise switch the lid on and off and stall the
    iteration, as on the drifting single floe, benchmarks/README_single_floe.md). Cells of
    ``cover`` the iterate has no ice in take ``prev``'s z_b carried to t1 at its velocity.
    """

    def __init__(self, grid, ice, t0, prev=None, t1=None, cover=None):
        g = grid
        self.grid = grid
        area = g.dx * g.dy
        self.t0 = float(t0)
        if cover is None:
            cov = ice.covered(area)
            self.cells = ice.cells[cov]
            self.zb0 = ice.z_b[cov].copy()
            self.vel = ice.velocity[cov].copy()
        else:
            self.cells = np.asarray(cover, dtype=np.int64)
            self.zb0 = np.zeros(self.cells.size)
            self.vel = np.zeros((self.cells.size, 3))
            keep = np.zeros(self.cells.size, dtype=bool)
            for src, shift in ((prev, True), (ice, False)):  # the iterate's values win
                if src is None or not src.cells.size:
                    continue
                pos = np.minimum(np.searchsorted(src.cells, self.cells), src.cells.size - 1)
                hit = src.cells[pos] == self.cells
                v = np.asarray(src.velocity)[pos[hit]]
                z = np.asarray(src.z_b)[pos[hit]]
                if shift:
                    z = z + v[:, 2] * (float(t1) - self.t0)
                self.zb0[hit], self.vel[hit] = z, v
                keep |= hit
            self.cells, self.zb0, self.vel = self.cells[keep], self.zb0[keep], self.vel[keep]
        if t1 is not None:
            dt = float(t1) - self.t0
            w = self.vel[:, 2]
            if prev is not None and prev.cells.size:
                pos = np.minimum(np.searchsorted(prev.cells, self.cells), prev.cells.size - 1)
                hit = prev.cells[pos] == self.cells
                w = np.where(hit, 0.5 * (w + np.asarray(prev.velocity)[pos, 2]), w)
            self.vel[:, 2] = w
            self.zb0 = self.zb0 - w * dt

    def __call__(self, t):
        g = self.grid
        mask = np.zeros(g.nx * g.ny, dtype=np.int8)
        zb = np.zeros(g.nx * g.ny)
        wb = np.zeros(g.nx * g.ny)
        uo = np.zeros((g.nx * g.ny, 3))
        mask[self.cells] = 1
        zb[self.cells] = self.zb0 + self.vel[:, 2] * (t - self.t0)
        wb[self.cells] = self.vel[:, 2]
        uo[self.cells] = self.vel
        return (mask.reshape(g.ny, g.nx), zb.reshape(g.ny, g.nx), wb.reshape(g.ny, g.nx),
                uo.reshape(g.ny, g.nx, 3))


def cell_forces(model, p_lid=None, level=None) -> np.ndarray:
    """Fluid force (N) on the lid of each column, (ny, nx, 3), from the state of ``model``.

    z: the lid pressure times the cell area, p_lid dx dy (p_lid = rho g H, the full gauge
    pressure on the floe bottom: its hydrostatic and non-hydrostatic parts). x, y: the
    pressure on the floe sides, on the cell faces where the top of the water column steps
    (the top: z_b under ice, eta in open water): a face between columns a (west) and b
    (east) with tops z_a < z_b carries a wall z_a..z_b of a's ice, pushed by the mean of the
    two top pressures (p_lid under ice, 0 at a free surface) less the hydrostatic pressure
    rho g (e - z) of a's reference level e over the wall (up to e beside an open column):
    -[(mean) (z_b - z_a) - rho g ((e - z_a)^2 - max(e - z_b, 0)^2) / 2] dy, and
    symmetrically; plus the log-law drag stress on the floe bottom (eq 9) times the area.

    ``level`` None: e = 0, the still water. Its pressure over a body's whole wetted surface is
    the buoyancy, vertical (Archimedes), which the ice side applies, so the sides must not
    hold a horizontal part of it; that holds for a floe with walls all round, not for floes
    that share a covered region, whose inner sides lie inside the covered cells: in a level
    delta each edge of the region would carry rho g (d delta + delta^2 / 2) per metre (d
    the draft), pulling the edge floes apart in a trough. ``level`` (m, (ny, nx)): e of each
    covered column, the level its lid pressure stands for; the walls then carry only the
    level's step across the region's edge, and every face between two covered columns
    carries the level's difference over the depth their ice reaches below it,
    rho g (e_b - e_a) d_ab dy, half on each column: the horizontal Froude-Krylov force
    -rho g V grad(e) on the ice inside a region. Over a floe with walls all round the two
    give the same force to first order in the level (tests/test_nh_ice3d.py).
    Buoyancy is not subtracted here (see the backend's split). ``p_lid`` (ny, nx): the lid
    pressure to use (default the model's latest, ``Model.lid_pressure``; the backend passes
    the window mean, which holds the impulsive pressure of a change of the lid's velocity:
    the added-mass force).
    """
    g = model.grid
    F = np.zeros((g.ny, g.nx, 3))
    if model.lid is None:
        return F
    cov = model.lid.mask != 0
    A = g.dx * g.dy
    p = model.lid_pressure if p_lid is None else np.where(cov, p_lid, 0.0)
    F[..., 2] = p * A
    top = model.D[g.interior] - model.h[g.interior]
    pt = np.where(cov, p, 0.0)
    e = np.zeros_like(top) if level is None else np.where(cov, level, 0.0)
    half = 0.5 * model.rho * model.g
    # x faces between interior columns (west | east), then y faces (south | north) on the
    # transposed arrays
    _side_forces(F[..., 0], top, pt, e, cov, half, g.dy, level is not None)
    if g.has_y:
        _side_forces(F[..., 1].T, top.T, pt.T, e.T, cov.T, half, g.dx, level is not None)
    F[..., 0] += model.lid.drag_stress[..., 0] * A
    F[..., 1] += model.lid.drag_stress[..., 1] * A
    F[~cov] = 0.0
    return F


def _wall_rest(half, e, lo, hi, covered):
    """N/m: rho g (e - z) over a wall from lo up to hi (up to e beside an open column), the
    part below e (``half`` = rho g / 2)."""
    return half * (np.maximum(e - lo, 0.0) ** 2
                   - np.where(covered, np.maximum(e - hi, 0.0) ** 2, 0.0))


def _level_step(half, ea, eb, za, zb, both, with_level):
    """N/m: rho g (e_b - e_a) over the depth both columns' ice reaches below their mean level,
    on a face between two covered columns (the level's gradient over the ice that a shared
    covered region has no walls for); zero without a ``level`` (``with_level`` False)."""
    if not with_level:
        return 0.0
    d = np.maximum(0.5 * (ea + eb) - np.maximum(za, zb), 0.0)
    return np.where(both, 2.0 * half * (eb - ea) * d, 0.0)


def _side_forces(F, top, pt, e, cov, half, width, with_level):
    """Subtract in place from ``F`` (N, (rows, cols), one force component) the side forces of
    ``cell_forces`` on the faces between neighbouring columns along axis 1: ``top`` the
    columns' tops (m), ``pt`` their top pressures (Pa), ``e`` their reference levels (m),
    ``cov`` covered, ``width`` the faces' width (m). The deeper column's ice carries the wall;
    the level's step is shared half and half."""
    za, zb_ = top[:, :-1], top[:, 1:]
    pm = (zb_ - za) * 0.5 * (pt[:, :-1] + pt[:, 1:])
    lower = pm - _wall_rest(half, e[:, :-1], za, zb_, cov[:, 1:])
    upper = pm + _wall_rest(half, e[:, 1:], zb_, za, cov[:, :-1])
    F[:, :-1] -= np.where((za < zb_) & cov[:, :-1], lower * width, 0.0)
    F[:, 1:] -= np.where((za > zb_) & cov[:, 1:], upper * width, 0.0)
    step = _level_step(half, e[:, :-1], e[:, 1:], za, zb_, cov[:, :-1] & cov[:, 1:],
                       with_level) * width
    F[:, :-1] -= 0.5 * step
    F[:, 1:] -= 0.5 * step
