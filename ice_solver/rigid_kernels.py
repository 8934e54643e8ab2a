"""numba kernel of the rigid backend's substep (``rigid.RigidIce._forces``): the loads of every
quadrature point, summed over each floe, in one pass over the points.

A point k of floe f sits at p = X_f + R_f b_k (m). Its load is the wave force handed over for
the window (N, per point) plus its buoyancy rho_w g V_k f_sub, f_sub = clip((eta_k - (p_z -
h_k / 2)) / h_k, 0, 1) (``buoyancy.buoyancy_force``; paper section 2c), with eta_k linear in
time over the window. Per floe the kernel returns the force and the torque about the centre
of mass, r x F_k with r = R_f b_k, plus the yaw moment of the wave's horizontal force taken at
the cells' centres instead of the points (``rigid.RigidIce._forces``). The points of a floe are
contiguous (``starts``). It also reports the first point off the fluid grid, so that the
caller can stop the run naming it. ``rotate``: the substep's rotation of every floe.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def floe_loads(X, R, starts, rb, ph, pvol, e0, de, s, fwave, moment, has_moment, rho_g,
               bounds, check, F, T):
    """Force F and torque T (N, N m; (nf, 3), written) of each floe from its points.

    X (nf, 3) centres (m), R (nf, 3, 3) rotations, starts (nf + 1,) the first point of each
    floe, rb (Np, 3) body-frame offsets (m), ph / pvol (Np,) slab heights (m) and volumes
    (m^3), eta = e0 + s de (m) at each point, fwave (Np, 3) wave force (N), moment (Np,) the
    cells' yaw moment about the origin (N m; used where ``has_moment``), rho_g = rho_w g
    (N/m^3). ``bounds`` (x0, dx, nx, periodic_x, y0, dy, ny, periodic_y) of the grid, checked
    where ``check``: returns the first point outside it (-1 if none; a periodic axis holds
    every coordinate, a non-finite one is outside)."""
    bad = -1
    for f in range(X.shape[0]):
        fx = fy = fz = tx = ty = tz = mz = 0.0
        for k in range(starts[f], starts[f + 1]):
            rx = R[f, 0, 0] * rb[k, 0] + R[f, 0, 1] * rb[k, 1] + R[f, 0, 2] * rb[k, 2]
            ry = R[f, 1, 0] * rb[k, 0] + R[f, 1, 1] * rb[k, 1] + R[f, 1, 2] * rb[k, 2]
            rz = R[f, 2, 0] * rb[k, 0] + R[f, 2, 1] * rb[k, 1] + R[f, 2, 2] * rb[k, 2]
            px, py, pz = X[f, 0] + rx, X[f, 1] + ry, X[f, 2] + rz
            if check and bad < 0 and not (_inside(px, bounds[0], bounds[1], bounds[2],
                                                  bounds[3])
                                          and _inside(py, bounds[4], bounds[5], bounds[6],
                                                      bounds[7])):
                bad = k
            sub = (e0[k] + s * de[k] - (pz - 0.5 * ph[k])) / ph[k]
            sub = min(max(sub, 0.0), 1.0)
            ax, ay = fwave[k, 0], fwave[k, 1]
            az = fwave[k, 2] + rho_g * pvol[k] * sub
            fx += ax
            fy += ay
            fz += az
            tx += ry * az - rz * ay
            ty += rz * ax - rx * az
            tz += rx * ay - ry * ax
            if has_moment:
                mz += moment[k] - (px * ay - py * ax)
        F[f, 0], F[f, 1], F[f, 2] = fx, fy, fz
        T[f, 0], T[f, 1], T[f, 2] = tx, ty, tz + mz
    return bad


@njit(cache=True, inline="always")
def _inside(x, x0, dx, n, periodic):
    """Whether coordinate x (m) falls in one of the n cells of width dx from x0 (any finite x
    on a periodic axis), by the same floor as ``Grid.cell_of``."""
    if not math.isfinite(x):
        return False
    if periodic:
        return True
    i = math.floor((x - x0) / dx)
    return 0 <= i < n


@njit(cache=True)
def rotate(R, L, inertia, dt, out):
    """The rotations (nf, 3, 3) after a substep dt (s), written to ``out``: exp(dt [w_h]x) R,
    w_h the angular velocity (rad/s) at the half rotation R_h = R + dt/2 [w_0]x R (first
    order is enough for w_h), w = R I_b^-1 R^T L for angular momentum L (kg m^2/s, world
    frame) and principal body-frame inertia I_b (kg m^2); the exponential by Rodrigues'
    formula (``rigid._rotations``)."""
    w0 = np.empty(3)
    wh = np.empty(3)
    Rh = np.empty((3, 3))
    for f in range(R.shape[0]):
        _omega(R[f], L[f], inertia[f], w0)
        for j in range(3):  # column j of R_h: R e_j + dt/2 w_0 x (R e_j)
            cx, cy, cz = R[f, 0, j], R[f, 1, j], R[f, 2, j]
            Rh[0, j] = cx + 0.5 * dt * (w0[1] * cz - w0[2] * cy)
            Rh[1, j] = cy + 0.5 * dt * (w0[2] * cx - w0[0] * cz)
            Rh[2, j] = cz + 0.5 * dt * (w0[0] * cy - w0[1] * cx)
        _omega(Rh, L[f], inertia[f], wh)
        px, py, pz = dt * wh[0], dt * wh[1], dt * wh[2]
        th2 = px * px + py * py + pz * pz
        if th2 < 1e-12:
            c, a, b = 1.0 - 0.5 * th2, 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
        else:
            th = math.sqrt(th2)
            c, a, b = math.cos(th), math.sin(th) / th, (1.0 - math.cos(th)) / th2
        E = ((c + b * px * px, b * px * py - a * pz, b * px * pz + a * py),
             (b * py * px + a * pz, c + b * py * py, b * py * pz - a * px),
             (b * pz * px - a * py, b * pz * py + a * px, c + b * pz * pz))
        for i in range(3):
            for j in range(3):
                out[f, i, j] = E[i][0] * R[f, 0, j] + E[i][1] * R[f, 1, j] + E[i][2] * R[f, 2, j]


@njit(cache=True, inline="always")
def _omega(R, L, inertia, w):
    """w = R I_b^-1 R^T L (rad/s), written to w (3,)."""
    b0 = (R[0, 0] * L[0] + R[1, 0] * L[1] + R[2, 0] * L[2]) / inertia[0]
    b1 = (R[0, 1] * L[0] + R[1, 1] * L[1] + R[2, 1] * L[2]) / inertia[1]
    b2 = (R[0, 2] * L[0] + R[1, 2] * L[1] + R[2, 2] * L[2]) / inertia[2]
    for i in range(3):
        w[i] = R[i, 0] * b0 + R[i, 1] * b1 + R[i, 2] * b2
