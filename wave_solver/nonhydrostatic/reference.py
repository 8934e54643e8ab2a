"""Plain-numpy twins of the numba kernels (``kernels.py``, ``kernels_projection.py``,
``kernels_lid.py``), written for clarity, not speed.

``tests/test_nh_kernels.py`` runs both on random states and compares them. The arrays and
conventions are those of ``kernels.py``.
"""
from __future__ import annotations

import numpy as np

from .kernels import INFLOW, LIM_KOREN, LIM_NONE, LIM_VANLEER, PERIODIC, WALL
from .kernels_weno import WENO_EPS


def slope(dm, dp, lim):
    dm = np.asarray(dm, dtype=float)
    dp = np.asarray(dp, dtype=float)
    if lim == LIM_NONE:
        return 0.5 * (dm + dp)
    same = dm * dp > 0
    if lim == LIM_VANLEER:
        with np.errstate(divide="ignore", invalid="ignore"):
            s = 2 * dm * dp / (dm + dp)
    elif lim == LIM_KOREN:
        s3 = (dm + 2 * dp) / 3
        b = 2 * np.minimum(abs(dm), abs(dp))
        s = np.clip(s3, -b, b)
    else:
        s = np.where(abs(dm) < abs(dp), dm, dp)
    return np.where(same, s, 0.0)


def hll(fl, fr, ql, qr, sl, sr, phi=1.0):
    mid = (sr * fl - sl * fr + phi * sl * sr * (qr - ql)) / (sr - sl)
    return np.where(sl >= 0, fl, np.where(sr <= 0, fr, mid))


def weno5_left(q0, q1, q2, q3, q4, eps):
    """Twin of ``kernels_weno.weno5_left``: the WENO5-Z value at the face between q2 and q3,
    side of q2, with the weights alpha_k = d_k (1 + (tau_5 / (beta_k + eps))^2)."""
    beta = [13 / 12 * (q0 - 2 * q1 + q2) ** 2 + (q0 - 4 * q1 + 3 * q2) ** 2 / 4,
            13 / 12 * (q1 - 2 * q2 + q3) ** 2 + (q1 - q3) ** 2 / 4,
            13 / 12 * (q2 - 2 * q3 + q4) ** 2 + (3 * q2 - 4 * q3 + q4) ** 2 / 4]
    tau = abs(beta[0] - beta[2])
    alpha = [dk * (1 + (tau / (b + eps)) ** 2) for dk, b in zip((0.1, 0.6, 0.3), beta)]
    p = [(2 * q0 - 7 * q1 + 11 * q2) / 6, (-q1 + 5 * q2 + 2 * q3) / 6,
         (2 * q2 + 5 * q3 - q4) / 6]
    return sum(a * c for a, c in zip(alpha, p)) / sum(alpha)


def fluxes_x(D, h, U, V, W, ng, nx, ny, grav, lim, bx_lo, bx_hi, phi=None, dx=1.0):
    """Twin of ``kernels.fluxes`` (MUSCL-TVD with limiter ``lim``) or, given ``phi``, of
    ``kernels_weno.fluxes`` with cell size ``dx`` (m) on the x faces: returns FD, FU, FV, FW
    (nz, ny, nx + 1)."""
    rows = slice(ng, ng + ny)
    Dr, hr = D[rows], h[rows]
    eta = Dr - hr
    u, v, w = (A[:, rows] / Dr[None] for A in (U, V, W))
    i1 = np.arange(nx + 1) + ng - 1
    hf = 0.5 * (hr[:, i1] + hr[:, i1 + 1])

    def states(q, eps):
        if phi is not None:
            c = [q[..., i1 + o] for o in range(-2, 4)]
            return weno5_left(*c[:5], eps), weno5_left(*c[:0:-1], eps)
        q0, q1, q2, q3 = (q[..., i1 + o] for o in (-1, 0, 1, 2))
        return q1 + 0.5 * slope(q1 - q0, q2 - q1, lim), q2 - 0.5 * slope(q3 - q2, q2 - q1, lim)

    ee = (WENO_EPS * dx) ** 2  # eps of eta (m^2) and of the velocities (m^2/s^2)
    ev = ee * grav / hf
    eL, eR = states(eta, ee)
    DL, DR = eL + hf, eR + hf
    nL, nR = states(u, ev)
    tL, tR = states(v, ev)
    wL, wR = states(w, ev)
    cL, cR = np.sqrt(grav * DL), np.sqrt(grav * DR)
    sl = np.minimum(nL - cL, nR - cR)
    sr = np.maximum(nL + cL, nR + cR)
    jump = 1.0 if phi is None else phi
    fD = hll(DL * nL, DR * nR, DL, DR, sl, sr, jump)
    pL = 0.5 * grav * (eL ** 2 + 2 * eL * hf)
    pR = 0.5 * grav * (eR ** 2 + 2 * eR * hf)
    fU = hll(DL * nL ** 2 + pL, DR * nR ** 2 + pR, DL * nL, DR * nR, sl, sr, jump)
    fV = hll(DL * nL * tL, DR * nR * tR, DL * tL, DR * tR, sl, sr, jump)
    fW = hll(DL * nL * wL, DR * nR * wR, DL * wL, DR * wR, sl, sr, jump)
    for side, code in ((0, bx_lo), (nx, bx_hi)):
        if code == WALL:
            fD[..., side] = fV[..., side] = fW[..., side] = 0.0
    if bx_lo == INFLOW:  # the ghost column's own flux
        gi = ng - 1
        dg = Dr[:, gi]
        ug, vg, wg = u[..., gi], v[..., gi], w[..., gi]
        eg = eta[:, gi]
        fD[..., 0] = dg * ug
        fU[..., 0] = dg * ug ** 2 + 0.5 * grav * (eg ** 2 + 2 * eg * hr[:, gi])
        fV[..., 0] = dg * ug * vg
        fW[..., 0] = dg * ug * wg
    return fD, fU, fV, fW


def update(D, h, U, V, W, FD, FU, FV, FW, dsig, src, gamma, dt, dx, grav, ng, nx, ny,
           central=False):
    """Twin of ``kernels.update`` for a 2-D flume (ny = 1 or no y fluxes): returns Dn, Un,
    Vn, Wn (interior) and seff."""
    sl = (slice(ng, ng + ny), slice(ng, ng + nx))
    d0 = D[sl]
    hc = h[sl]
    eta = d0 - hc
    hx = (h[sl[0], ng + 1:ng + nx + 1] - h[sl[0], ng - 1:ng + nx - 1]) / (2 * dx)
    div = (FD[..., 1:] - FD[..., :-1]) / dx
    tot = np.tensordot(dsig, div, axes=1)
    dtmp = d0 - dt * tot + dt * src
    relax = 1 / (1 + dt * gamma)
    dn = hc + (dtmp - hc) * relax
    seff = src + (dn - dtmp) / dt
    ddt = (dn - d0) / dt
    nz = dsig.size
    om = np.zeros((nz + 1,) + d0.shape)
    for k in range(nz - 1):
        om[k + 1] = om[k] - dsig[k] * (ddt + div[k] - seff)
    out = []
    for A, F, src_term in ((U, FU, grav * eta * hx), (V, FV, 0.0), (W, FW, 0.0)):
        a = A[(slice(None),) + sl]
        q = a / d0[None]
        vf = np.zeros((nz + 1,) + d0.shape)
        for k in range(nz - 1):
            wa = dsig[k + 1] / (dsig[k] + dsig[k + 1])  # linear in sigma to the interface
            face = wa * q[k] + (1 - wa) * q[k + 1] if central else \
                np.where(om[k + 1] > 0, q[k], q[k + 1])
            vf[k + 1] = om[k + 1] * face
        r = (F[..., 1:] - F[..., :-1]) / dx + (vf[1:] - vf[:-1]) / dsig[:, None, None] \
            - src_term
        out.append((a - dt * r) * relax)
    return dn, out[0], out[1], out[2], seff


def _grad(Pc, axis, n, lo, hi, d, matched):
    """Cell-centre gradient along ``axis`` with mirrored / wrapped neighbours: the 2 dx
    central one, or (matched) (29/16 d1 / 2 - d2 / 4 + d3 / 32) / dx with
    d_n = P_i+n - P_i-n."""
    i = np.arange(-3, n + 3)
    m = i.copy()
    if lo == PERIODIC:
        m[i < 0] = i[i < 0] % n
    else:
        m[i < 0] = np.minimum(-i[i < 0] - 1, n - 1)
    if hi == PERIODIC:
        m[i >= n] = i[i >= n] % n
    else:
        m[i >= n] = np.maximum(2 * n - 1 - i[i >= n], 0)
    take = lambda off: np.take(Pc, m[3 + off:3 + off + n], axis=axis)  # noqa: E731
    if matched:
        dn = [take(o) - take(-o) for o in (1, 2, 3)]
        return (29 / 32 * dn[0] - dn[1] / 4 + dn[2] / 32) / d
    return (take(1) - take(-1)) / (2 * d)


def correction(Dn, h, P, sigc, dsig, ng, nx, ny, dx, dy, codes, matched=False):
    """Twin of ``kernels_projection.correct``: the changes (dU, dV, dW) (nz, ny, nx) that the
    pressure P (flat, sigma level fastest) makes to D u, D v, D w."""
    nz = sigc.size
    Pf = np.zeros((ny, nx, nz + 1))
    Pf[..., :nz] = P.reshape(ny, nx, nz)
    Pf = Pf.transpose(2, 0, 1)                                       # (nz+1, ny, nx)
    sl = (slice(ng, ng + ny), slice(ng, ng + nx))
    Dc = Dn[sl]
    Dx = (Dn[sl[0], ng + 1:ng + nx + 1] - Dn[sl[0], ng - 1:ng + nx - 1]) / (2 * dx)
    hx = (h[sl[0], ng + 1:ng + nx + 1] - h[sl[0], ng - 1:ng + nx - 1]) / (2 * dx)
    Pc = 0.5 * (Pf[:-1] + Pf[1:])
    dps = (Pf[1:] - Pf[:-1]) / dsig[:, None, None]
    zx = hx[None] - sigc[:, None, None] * Dx[None]
    dU = Dc[None] * _grad(Pc, 2, nx, codes[0], codes[1], dx, matched) + zx * dps
    dW = dps
    dV = np.zeros_like(dU)
    if ny > 1:
        Dy = (Dn[ng + 1:ng + ny + 1, sl[1]] - Dn[ng - 1:ng + ny - 1, sl[1]]) / (2 * dy)
        hy = (h[ng + 1:ng + ny + 1, sl[1]] - h[ng - 1:ng + ny - 1, sl[1]]) / (2 * dy)
        zy = hy[None] - sigc[:, None, None] * Dy[None]
        dV = Dc[None] * _grad(Pc, 1, ny, codes[2], codes[3], dy, matched) + zy * dps
    return dU, dV, dW


def dual_divergence(Dn, h, U, V, W, seff, P, sigf, sigc, dsig, dsd, ng, nx, ny, dx, dy,
                    codes):
    """Residual of the dual-cell continuity (the rows of
    ``kernels_projection.assemble_poisson``) after the correction by P, computed directly:
    horizontal fluxes at the sigma faces from the face-averaged U and the compact face gradient
    of P (of its levels as the layer means of the correction combine them), vertical fluxes omega_s at the cell centres from the corrected cell velocities.
    Returns (ny, nx, nz) flattened like P; zero for the P that the solver returns."""
    nz = sigc.size
    Pf = np.zeros((ny, nx, nz + 1))
    Pf[..., :nz] = P.reshape(ny, nx, nz)
    Pf = Pf.transpose(2, 0, 1)
    sl = (slice(ng, ng + ny), slice(ng, ng + nx))
    Dc = Dn[sl]
    res = np.zeros((nz, ny, nx))
    # P_sigma at the faces m = 0..nz-1 of every column
    Ps = np.zeros((nz, ny, nx))
    Ps[0] = (Pf[1] - Pf[0]) / sigf[1]
    for m in range(1, nz):
        Ps[m] = (Pf[m + 1] - Pf[m - 1]) / (sigf[m + 1] - sigf[m - 1])
    # x sides: face f lies between interior cells a = f - 1 and b = f
    if codes[0] == PERIODIC:
        faces = [(f, f - 1, f % nx, False) for f in range(1, nx + 1)]
    else:
        faces = [(f, f - 1, f, False) for f in range(1, nx)]
        if codes[0] == INFLOW:
            faces.append((0, -1, 0, True))
        if codes[1] == INFLOW:
            faces.append((nx, nx - 1, nx, True))
    for f, a, b, inflow in faces:
        ga, gb = ng + f - 1, ng + f
        DA, DB = Dn[sl[0], ga], Dn[sl[0], gb]
        df = 0.5 * (DA + DB)
        gD = (DB - DA) / dx
        gh = (h[sl[0], gb] - h[sl[0], ga]) / dx
        for m in range(nz):
            if inflow:  # the prescribed flux of the ghost column
                gc = ga if f == 0 else gb
                flux = sigc[0] * U[0, sl[0], gc] if m == 0 else \
                    0.5 * dsd[m] * (U[m - 1, sl[0], gc] + U[m, sl[0], gc])
            elif m == 0:
                flux = sigc[0] * 0.5 * (U[0, sl[0], ga] + U[0, sl[0], gb])
            else:
                flux = 0.25 * dsd[m] * (U[m - 1, sl[0], ga] + U[m - 1, sl[0], gb]
                                        + U[m, sl[0], ga] + U[m, sl[0], gb])
            if not inflow:
                sx = (gh - sigf[m] * gD) / df
                # the levels of the face difference as the layer means of the correction
                # combine them: 1/4, 1/2, 1/4 (1/2, 1/2 at m = 0; P = 0 at the surface)
                wts = (0.0, 0.5, 0.5) if m == 0 else (0.25, 0.5, 0.25)
                dP = sum(wt * (Pf[mm][:, b] - Pf[mm][:, a]) for wt, mm in
                         zip(wts, (m - 1, m, m + 1)) if wt > 0)
                flux = flux - dsd[m] * df * (dP / dx + sx * 0.5 * (Ps[m][:, a] + Ps[m][:, b]))
            if 0 <= a < nx:
                res[m][:, a] += flux / dx
            if 0 <= b < nx:
                res[m][:, b] -= flux / dx
    if ny > 1:
        raise NotImplementedError("the numpy twin covers 2-D flumes (ny = 1)")
    dU, dV, dW = correction(Dn, h, P, sigc, dsig, ng, nx, ny, dx, dy, codes)
    Uc = U[(slice(None),) + sl] - dU
    Wc = W[(slice(None),) + sl] - dW
    Dx = (Dn[sl[0], ng + 1:ng + nx + 1] - Dn[sl[0], ng - 1:ng + nx - 1]) / (2 * dx)
    hx = (h[sl[0], ng + 1:ng + nx + 1] - h[sl[0], ng - 1:ng + nx - 1]) / (2 * dx)
    om = (Wc + (hx[None] - sigc[:, None, None] * Dx[None]) * Uc) / Dc[None]
    for m in range(nz):
        res[m] += om[m]
        if m >= 1:
            res[m] -= om[m - 1]
        res[m] -= seff * dsd[m]
    return res.transpose(1, 2, 0).ravel()


def cfl_time_scale(D, U, ng, nx, ny, dx, grav):
    """Twin of ``kernels.cfl_scan`` (x only): min dx / (|u| + sqrt(g D)) (s)."""
    sl = (slice(ng, ng + ny), slice(ng, ng + nx))
    d = D[sl]
    u = abs(U[(slice(None),) + sl]) / d[None]
    return float((dx / (u + np.sqrt(grav * d)[None])).min())


def gauges(D, h, U, V, W, P, rows, cols, weights, z, sigc, sigf, ng):
    """Twin of ``kernels_records.gauges``: (5, n) eta, u, v, w, p, by ``np.interp``."""
    n = weights.shape[0]
    out = np.zeros((5, n))
    for g in range(n):
        for c in range(4):
            wt = weights[g, c]
            if wt == 0.0:
                continue
            jj, ii = rows[g, c] + ng, cols[g, c] + ng
            d, hc = D[jj, ii], h[jj, ii]
            s = np.clip((z[g] + hc) / d, 0.0, 1.0)
            out[0, g] += wt * (d - hc)
            for r, arr in ((1, U), (2, V), (3, W)):
                out[r, g] += wt * np.interp(s, sigc, arr[:, jj, ii] / d)
            if P.shape[0]:
                out[4, g] += wt * np.interp(s, sigf, P[:, rows[g, c], cols[g, c]])
    return out


def column_energy(D, h, U, V, W, dsig, rho, grav, ng, nx, ny):
    """Twin of ``kernels_records.column_energy``: (ke, pe) (ny, nx), J/m^2."""
    sl = (slice(None), slice(ng, ng + ny), slice(ng, ng + nx))
    Di = D[sl[1:]]
    q2 = (U[sl] ** 2 + V[sl] ** 2 + W[sl] ** 2) / Di[None]
    ke = 0.5 * rho * np.tensordot(dsig, q2, axes=1)
    eta = Di - h[sl[1:]]
    return ke, 0.5 * rho * grav * eta * eta


def central_fluxes(D, hf, N, T, W, a, f, axis, ng, grav, FD, FN, FT, FW):
    """Twin of ``kernels_lid.central_fluxes``: the lid edge's central fluxes on the faces f of
    the rows a (``axis`` 0: x faces, 1: y faces), written into FD, FN, FT, FW."""
    ca = a + ng
    cl, cr = f - 1 + ng, f + ng
    if axis == 0:
        def at(arr, c):
            return arr[..., ca, c]
        face = (slice(None), a, f)
    else:
        def at(arr, c):
            return arr[..., c, ca]
        face = (slice(None), f, a)
    hl, hr = at(hf, cl), at(hf, cr)
    dl, dr = at(D, cl), at(D, cr)
    hfc = 0.5 * (hl + hr)
    el, er = dl - hl, dr - hr
    Dl, Dr = el + hfc, er + hfc
    pl = 0.5 * grav * (el * el + 2 * el * hfc)
    pr = 0.5 * grav * (er * er + 2 * er * hfc)
    nl, nr = at(N, cl) / dl, at(N, cr) / dr
    tl, tr = at(T, cl) / dl, at(T, cr) / dr
    wl, wr = at(W, cl) / dl, at(W, cr) / dr
    FD[face] = 0.5 * (Dl * nl + Dr * nr)
    FN[face] = 0.5 * (Dl * nl * nl + pl + Dr * nr * nr + pr)
    FT[face] = 0.5 * (Dl * nl * tl + Dr * nr * tr)
    FW[face] = 0.5 * (Dl * nl * wl + Dr * nr * wr)


def side_pressure(D, hf, hmod, cov, A, axis, ng, grav, dt, ds, split):
    """Twin of ``kernels_lid.side_pressure``: the floe side's push on the open columns next to
    the covered ones ``cov`` along ``axis``, added to A."""
    ny, nx = cov.shape
    inner = (slice(ng, ng + ny), slice(ng, ng + nx))
    c = (cov != 0) if axis == 0 else (cov != 0).T
    hfi = hf[inner] if axis == 0 else hf[inner].T
    hmi = hmod[inner] if axis == 0 else hmod[inner].T
    Di = D[inner] if axis == 0 else D[inner].T
    for sel, s, ia, ib in ((~c[:, :-1] & c[:, 1:], 1.0, 0, 1),
                           (c[:, :-1] & ~c[:, 1:], -1.0, 1, 0)):
        r, f = np.nonzero(sel)
        fa, fb = f + ia, f + ib
        eta_a = Di[r, fa] - hfi[r, fa]
        step = hmi[r, fa] - hmi[r, fb]
        if split:
            eta_a = eta_a - (Di[r, fb] - hfi[r, fb])
        inc = -s * dt * (0.25 * grav * eta_a * step) / ds
        if axis == 0:
            A[:, r + ng, fa + ng] += inc[None]
        else:
            A[:, fa + ng, r + ng] += inc[None]


def drag(Dn, Un, Vn, cov, uobs, dsig_top, ks, kappa, rho, dt, has_y, ng, energy, stress):
    """Twin of ``kernels_lid.drag``: the floe bottom's log-law drag on the top layer of the
    covered columns, in place, with the energy removed per area and the stress on the ice."""
    ny, nx = cov.shape
    cov = cov != 0
    k = Un.shape[0] - 1
    inner = (slice(ng, ng + ny), slice(ng, ng + nx))
    sl = (k,) + inner
    D = Dn[inner]
    dz = dsig_top * D
    cd = (kappa / np.log(np.maximum(30.0 * dz / ks, 1.0 + 1e-9))) ** 2
    ur = Un[sl] / D - uobs[..., 0]
    vr = Vn[sl] / D - uobs[..., 1]
    sp = np.hypot(ur, vr)
    fac = np.where(cov, 1.0 / (1.0 + dt * cd * sp / dz), 1.0)
    if has_y:
        lost = (ur * ur + vr * vr) * (1.0 - fac * fac)
    else:
        lost = ur * ur * (1.0 - fac * fac)
    energy[...] = np.where(cov, 0.5 * rho * dz * lost, 0.0)
    stress[..., 0] = np.where(cov, rho * cd * sp * ur * fac, 0.0)
    stress[..., 1] = np.where(cov, rho * cd * sp * vr * fac, 0.0)
    Un[sl] = np.where(cov, (uobs[..., 0] + ur * fac) * D, Un[sl])
    if has_y:
        Vn[sl] = np.where(cov, (uobs[..., 1] + vr * fac) * D, Vn[sl])
