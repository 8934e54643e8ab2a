"""numba kernels of the pressure projection: the Poisson equation on the sigma faces and the
velocity correction (Ma, Shi & Kirby 2012, Ocean Modelling 43-44, eqs 19-26), with or without
an ice lid.

Layout as in ``kernels.py``; P = dt p / rho (m^2/s) has ``nl`` levels per column (flat index
col nl + m). Open water: nl = nz, faces m = 0 .. nz - 1 (p = 0 at the free surface m = nz).
With the ice lid (``lid.py``): nl = nz + 1; in open columns the top level's row is the identity
(P = 0 there), in covered columns (``lid[j, i] = 1``) the upper sigma level is the floe bottom
z_b and the top level is an unknown whose row is the continuity of the half dual cell between
the centre of layer nz - 1 and the lid, with the kinematic condition of the floe bottom (Orzech
et al. 2018 eq 5: w - u dz_b/dx - v dz_b/dy = dz_b/dt, ``wlid`` m/s, i.e. omega = 0) as its top
flux. With ``lid`` all zero the nz + 1 level system gives the nz level system's P and
correction (``tests/test_nh_ice.py``).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import INFLOW, PERIODIC, WALL, column


@njit(cache=True, inline="always")
def _slot(di, dj, dm):
    return (di + 1) * 9 + (dj + 1) * 3 + (dm + 1)


@njit(cache=True, inline="always")
def _column_slopes(Dn, h, jj, ii, dx, dy, has_y):
    """(D, dD/dx, dh/dx, dD/dy, dh/dy) at the column's centre, central differences."""
    Dxc = (Dn[jj, ii + 1] - Dn[jj, ii - 1]) / (2.0 * dx)
    hxc = (h[jj, ii + 1] - h[jj, ii - 1]) / (2.0 * dx)
    Dyc = 0.0
    hyc = 0.0
    if has_y:
        Dyc = (Dn[jj + 1, ii] - Dn[jj - 1, ii]) / (2.0 * dy)
        hyc = (h[jj + 1, ii] - h[jj - 1, ii]) / (2.0 * dy)
    return Dn[jj, ii], Dxc, hxc, Dyc, hyc


@njit(cache=True, inline="always")
def _gradient(P, c, k, top, matched, ds):
    """Horizontal gradient (1/m times P) at layer k's centre of the pressure averaged over the
    layer's faces k, k + 1 (the top one 0 unless ``top``), from the flat offsets
    ``c[0] .. c[6]`` of the neighbours -3 .. 3. ``matched``: (29/16 d1 / 2 - d2 / 4 + d3 / 32)
    / ds with d_n = p_n - p_-n, whose Fourier symbol 29/16 sin t - sin 2t / 2 + sin 3t / 16
    (t = k ds) is 2 tan(t / 2) to O(t^7): the symbol for which the face average of the
    cell-centre gradients (the corrected fluxes of the dual cells, whose predictor fluxes
    are face averages) equals the compact face difference (P_B - P_A) / ds of the pressure
    equation, so the projection leaves a divergence of O((k ds)^6) (the 2 ds central
    gradient, NHWAVE's: (k ds)^2 / 4)."""
    d1 = _layer_mean(P, c[4], k, top) - _layer_mean(P, c[2], k, top)
    if not matched:
        return d1 / (2.0 * ds)
    d2 = _layer_mean(P, c[5], k, top) - _layer_mean(P, c[1], k, top)
    d3 = _layer_mean(P, c[6], k, top) - _layer_mean(P, c[0], k, top)
    return (29.0 / 32.0 * d1 - 0.25 * d2 + d3 / 32.0) / ds


@njit(cache=True, inline="always")
def _layer_mean(P, c, k, top):
    """The mean of P on the faces k, k + 1 of the column at flat offset c (0 above the
    surface: ``top`` False)."""
    return 0.5 * (P[c + k] + (P[c + k + 1] if top else 0.0))


@njit(cache=True, inline="always")
def _level_weights(m, nz):
    """Weights of the levels m - 1, m, m + 1 in the horizontal pressure difference through
    the side of dual cell m: its predictor flux is the mean of the layers m - 1 and m (the
    bottom half cell m = 0: layer 0; the top half cell m = nz under a lid: layer nz - 1), and
    ``correct`` moves each layer by the gradient of the mean of its two faces, so the
    corrected flux sees (P_m-1 + 2 P_m + P_m+1) / 4 ((P_0 + P_1) / 2 at m = 0,
    (P_nz-1 + P_nz) / 2 at m = nz). With P_m alone the projection leaves a divergence of
    relative size (k dz)^2 / 4 per stage."""
    if m == 0:
        return 0.0, 0.5, 0.5
    if m == nz:
        return 0.5, 0.5, 0.0
    return 0.25, 0.5, 0.25


@njit(cache=True, inline="always")
def _level_stencil(m, nz, sigf, dsig, dsd, dtop):
    """(cm, c0, cp, dsm) of level m: d/dsigma at the level from the levels m - 1, m, m + 1
    (one-sided at the bed m = 0 and at the lid m = nz) and the dual cell's sigma extent."""
    if m == 0:
        return 0.0, -1.0 / sigf[1], 1.0 / sigf[1], dsd[0]
    if m == nz:
        return -1.0 / dsig[nz - 1], 1.0 / dsig[nz - 1], 0.0, dtop
    cp = 1.0 / (sigf[m + 1] - sigf[m - 1])
    return -cp, 0.0, cp, dsd[m]


@njit(cache=True, inline="always")
def _predictor_flux(U, V, m, nz, jj, ii, a_l, axis, sigc, dsd, dtop):
    """Predictor flux through the dual cell's side at level m: the integral of the linear
    interpolant of the normal component (D u along x, D v along y) between the layer centres,
    from the two columns a_l, a_l + 1 along ``axis``."""
    if axis == 0:
        A = U
        if m == 0:
            return sigc[0] * 0.5 * (A[0, jj, a_l] + A[0, jj, a_l + 1])
        if m == nz:
            return dtop * 0.5 * (A[nz - 1, jj, a_l] + A[nz - 1, jj, a_l + 1])
        return 0.25 * dsd[m] * (A[m - 1, jj, a_l] + A[m - 1, jj, a_l + 1]
                                + A[m, jj, a_l] + A[m, jj, a_l + 1])
    A = V
    if m == 0:
        return sigc[0] * 0.5 * (A[0, a_l, ii] + A[0, a_l + 1, ii])
    if m == nz:
        return dtop * 0.5 * (A[nz - 1, a_l, ii] + A[nz - 1, a_l + 1, ii])
    return 0.25 * dsd[m] * (A[m - 1, a_l, ii] + A[m - 1, a_l + 1, ii]
                            + A[m, a_l, ii] + A[m, a_l + 1, ii])


@njit(cache=True, inline="always")
def _inflow_flux(U, V, m, nz, jj, ii, gcol, axis, dsd, dsm):
    """The prescribed wave's flux through a driven side at level m, from its ghost column."""
    kk = nz - 1 if m == nz else m
    if axis == 0:
        A = U
        if m == 0 or m == nz:
            return dsm * A[kk, jj, gcol]
        return 0.5 * dsd[m] * (A[m - 1, jj, gcol] + A[m, jj, gcol])
    A = V
    if m == 0 or m == nz:
        return dsm * A[kk, gcol, ii]
    return 0.5 * dsd[m] * (A[m - 1, gcol, ii] + A[m, gcol, ii])


@njit(cache=True, inline="always")
def _side_code(axis, side, i, j, nx, ny, bx_lo, bx_hi, by_lo, by_hi):
    """Boundary code of the dual cell's side towards ``side`` (0: -, 1: +) along ``axis``:
    the domain side's code on the boundary, PERIODIC (an interior face) elsewhere."""
    if axis == 0:
        at_bnd = (side == 0 and i == 0) or (side == 1 and i == nx - 1)
        return (bx_lo if side == 0 else bx_hi) if at_bnd else PERIODIC
    at_bnd = (side == 0 and j == 0) or (side == 1 and j == ny - 1)
    return (by_lo if side == 0 else by_hi) if at_bnd else PERIODIC


@njit(cache=True, inline="always")
def _covered(lid, j, i, nx):
    """Whether column (j, i) (i in -1 .. nx) is covered: ``lid`` (ny, nx) wraps in x; a lid
    of (ny, nx + 2) holds the columns -1 and nx (a slab's neighbours across its sides)."""
    if lid.shape[1] == nx + 2:
        return lid[j, i + 1] != 0
    return lid[j, i % nx] != 0


@njit(cache=True, inline="always")
def _side_terms(coef, div, m, nl, axis, side, code, i, j, ng, nx, ny, Dn, h, U, V, lid, sigf,
                sigc, dsd, dsm, dtop, cm, c0, cp, dx, dy):
    """The side of the dual cell (i, j, m) towards ``side`` (0: -, 1: +) along ``axis``, of
    boundary ``code``: the predictor flux D u through it corrected by
    D (dP/dx + sigma_x dP/dsigma) with compact differences, the horizontal one of the levels
    as ``_level_weights`` combines them (coefficients into ``coef``);
    returns div plus the predictor flux. On a face between an open and a covered column (a
    floe side, where the column top steps by the draft d in one cell) the sigma-slope term is
    left out: it is a first-order step over the vertical offset sigma_m d of the two columns'
    level m, which does not shrink with the cell size."""
    if code == WALL:
        return div
    nz = sigc.shape[0]
    ii = i + ng
    jj = j + ng
    s = -1.0 if side == 0 else 1.0
    if axis == 0:
        a_l = ii - 1 if side == 0 else ii
        dA, dB = Dn[jj, a_l], Dn[jj, a_l + 1]
        hA, hB = h[jj, a_l], h[jj, a_l + 1]
        ds = dx
    else:
        a_l = jj - 1 if side == 0 else jj
        dA, dB = Dn[a_l, ii], Dn[a_l + 1, ii]
        hA, hB = h[a_l, ii], h[a_l + 1, ii]
        ds = dy
    if code == INFLOW:
        gcol = a_l if side == 0 else a_l + 1
        return div + s * _inflow_flux(U, V, m, nz, jj, ii, gcol, axis, dsd, dsm) / ds
    div += s * _predictor_flux(U, V, m, nz, jj, ii, a_l, axis, sigc, dsd, dtop) / ds
    on_step = False
    if nl > nz and code == PERIODIC:  # the lid's system: is the neighbour covered too?
        if axis == 0:
            nb_cov = _covered(lid, j, i - 1 if side == 0 else i + 1, nx)
        else:
            nb_cov = _covered(lid, (j - 1 if side == 0 else j + 1) % ny, i, nx)
        on_step = _covered(lid, j, i, nx) != nb_cov
    df = 0.5 * (dA + dB)
    gradD = (dB - dA) / ds
    gradh = (hB - hA) / ds
    fac = s * dsm * df / ds
    dL = -1 if side == 0 else 0
    sxf = (gradh - sigf[m] * gradD) / df
    cross = 0.0 if on_step else 0.5 * fac * sxf
    wm, w0, wp = _level_weights(m, nz)
    for which in range(2):
        d = dL + which
        di = d if axis == 0 else 0
        dj = d if axis == 1 else 0
        sg = (fac / ds) * (1.0 if which == 1 else -1.0)
        coef[_slot(di, dj, -1)] += wm * sg
        coef[_slot(di, dj, 0)] += w0 * sg
        if m + 1 < nl:
            coef[_slot(di, dj, 1)] += wp * sg
        if m >= 1:
            coef[_slot(di, dj, -1)] += cross * cm
        coef[_slot(di, dj, 0)] += cross * c0
        if m + 1 < nl:
            coef[_slot(di, dj, 1)] += cross * cp
    return div


@njit(cache=True, inline="always")
def _vertical_terms(coef, div, m, nl, jj, ii, U, V, W, Dc, Dxc, hxc, Dyc, hyc, sigc, dsig,
                    dx, dy, has_y, wtop):
    """The dual cell's faces at the layer centres m (above) and m - 1 (below): the sigma
    velocity omega_s = (W + U Z_x + V Z_y) / D with Z = grad h - sigma grad D, corrected with
    the cell-centre gradient; at the lid (m = nz) the top face carries ``wtop`` (m/s).
    Returns div with the fluxes."""
    nz = sigc.shape[0]
    for face in range(2):
        if face == 0:
            if m == nz:  # the floe bottom: the kinematic condition
                div += wtop
                continue
            kc = m
            sb = 1.0
        else:
            if m == 0:
                break
            kc = m - 1
            sb = -1.0
        zx = hxc - sigc[kc] * Dxc
        zy = hyc - sigc[kc] * Dyc
        div += sb * (W[kc, jj, ii] + zx * U[kc, jj, ii] + zy * V[kc, jj, ii]) / Dc
        c1 = sb * (1.0 + zx * zx + zy * zy) / (dsig[kc] * Dc)
        lo = kc - m
        hi = lo + 1
        top = kc + 1 < nl
        coef[_slot(0, 0, lo)] -= c1
        if top:
            coef[_slot(0, 0, hi)] += c1
        gx = sb * zx / (4.0 * dx)
        coef[_slot(1, 0, lo)] += gx
        coef[_slot(-1, 0, lo)] -= gx
        if top:
            coef[_slot(1, 0, hi)] += gx
            coef[_slot(-1, 0, hi)] -= gx
        if has_y:
            gy = sb * zy / (4.0 * dy)
            coef[_slot(0, 1, lo)] += gy
            coef[_slot(0, -1, lo)] -= gy
            if top:
                coef[_slot(0, 1, hi)] += gy
                coef[_slot(0, -1, hi)] -= gy
    return div


@njit(cache=True, inline="always")
def _store_row(row, coef, slot_pos, data):
    """The row's entries of the positive operator -A into ``data``."""
    for q in range(27):
        p = slot_pos[row, q]
        if p >= 0:
            data[p] = 0.0
    for q in range(27):
        p = slot_pos[row, q]
        if p >= 0:
            data[p] -= coef[q]


@njit(cache=True, parallel=True)
def assemble_poisson(Dn, h, U, V, W, seff, lid, wlid, sigf, sigc, dsig, dsd, ng, nx, ny, dx,
                     dy, has_y, bx_lo, bx_hi, by_lo, by_hi, nl, slot_pos, data, rhs):
    """Matrix values and right side of the pressure equation (Ma et al. 2012 eq 26, in the
    flux form of ``kernels``) for P (m^2/s) on ``nl`` levels per column (module docstring).

    Row (i, j, m) is the continuity of the dual cell between the cell centres m - 1 and m
    (the bottom half cell for m = 0, the top half cell under a lid for m = nz): horizontal
    fluxes D u through its sides (``_side_terms``), vertical fluxes omega_s at the cell centres
    (``_vertical_terms``), less the mass source ``seff`` (m/s). Stored as the positive operator
    -A; ``slot_pos`` maps each of the 27 offsets (di, dj, dm) of a row to its entry in
    ``data`` (-1: none). ``lid``: the covered mask (ny, nx), or (ny, nx + 2) with the columns
    across the x sides (``_covered``)."""
    nz = sigc.shape[0]
    dtop = 1.0 - sigc[nz - 1]
    for col in prange(nx * ny):
        coef = np.zeros(27)
        j, i, jj, ii = column(col, nx, ng)
        covered = _covered(lid, j, i, nx)
        Dc, Dxc, hxc, Dyc, hyc = _column_slopes(Dn, h, jj, ii, dx, dy, has_y)
        for m in range(nl):
            row = col * nl + m
            for q in range(27):
                coef[q] = 0.0
            if m == nz and not covered:  # free surface: P = 0
                coef[_slot(0, 0, 0)] = -1.0
                rhs[row] = 0.0
                _store_row(row, coef, slot_pos, data)
                continue
            cm, c0, cp, dsm = _level_stencil(m, nz, sigf, dsig, dsd, dtop)
            div = 0.0
            for axis in range(2):
                if axis == 1 and not has_y:
                    break
                for side in range(2):
                    code = _side_code(axis, side, i, j, nx, ny, bx_lo, bx_hi, by_lo, by_hi)
                    div = _side_terms(coef, div, m, nl, axis, side, code, i, j, ng, nx, ny, Dn,
                                      h, U, V, lid, sigf, sigc, dsd, dsm, dtop, cm, c0, cp, dx,
                                      dy)
            div = _vertical_terms(coef, div, m, nl, jj, ii, U, V, W, Dc, Dxc, hxc, Dyc, hyc,
                                  sigc, dsig, dx, dy, has_y, wlid[j, i])
            div -= seff[j, i] * dsm
            rhs[row] = -div
            _store_row(row, coef, slot_pos, data)


@njit(cache=True, parallel=True)
def correct(Dn, h, P, sigc, dsig, ng, nx, ny, dx, dy, has_y, imap_x, imap_y, Un, Vn, Wn,
            matched, nl, cover_x, cover_y):
    """Velocity correction of the projection at the cell centres (Ma et al. 2012 eqs 19-21):
    D u -= D (dP/dx + sigma_x dP/dsigma), D w -= dP/dsigma, with P = dt p / rho on ``nl``
    levels per column (nl = nz: P = 0 at the surface level nz). ``imap_x[i + 3]`` is the
    interior column used for the neighbour i (i = -3 .. nx + 2): mirrored at walls, wrapped
    when periodic. The horizontal gradient is ``_gradient``'s (``matched`` or the 2 dx
    central one).

    Under a lid (nl > nz) ``cover_x[j, i + 3 + o]`` and ``cover_y[j + 3 + o, i]`` (int8) say
    whether the neighbour o = -3 .. 3 of column (j, i) that the gradient reads is covered.
    Where the six-neighbour stencil along an axis reads both covered and open columns, the
    gradient along that axis is the 2 dx central one: the matched gradient's face averages
    equal the compact face differences of the pressure equation only for a pressure smooth
    along the stencil, and across a floe edge the top level steps from the lid pressure at
    z_b to the free surface's P = 0; there its wider stencil moves the columns next to the
    edge by the lid pressure of columns up to three cells away (Ma et al. 2012 eq 19 uses the
    central one everywhere)."""
    nz = sigc.shape[0]
    lid = nl > nz and matched
    for col in prange(nx * ny):
        j, i, jj, ii = column(col, nx, ng)
        Dc, Dxc, hxc, Dyc, hyc = _column_slopes(Dn, h, jj, ii, dx, dy, has_y)
        cx = np.empty(7, dtype=np.int64)  # flat offsets of the neighbours -3 .. 3
        cy = np.empty(7, dtype=np.int64)
        for o in range(7):
            cx[o] = (j * nx + imap_x[i + o]) * nl
            cy[o] = (imap_y[j + o] * nx + i) * nl if has_y else 0
        c0 = col * nl
        mx = matched
        my = matched
        if lid:
            for o in range(7):
                if cover_x[j, i + o] != cover_x[j, i + 3]:
                    mx = False
                if has_y and cover_y[j + o, i] != cover_y[j + 3, i]:
                    my = False
        for k in range(nz):
            top = k + 1 < nl
            p_lo = P[c0 + k]
            p_hi = P[c0 + k + 1] if top else 0.0
            dps = (p_hi - p_lo) / dsig[k]
            gx = _gradient(P, cx, k, top, mx, dx)
            zx = hxc - sigc[k] * Dxc
            Un[k, jj, ii] -= Dc * gx + zx * dps
            Wn[k, jj, ii] -= dps
            if has_y:
                gy = _gradient(P, cy, k, top, my, dy)
                zy = hyc - sigc[k] * Dyc
                Vn[k, jj, ii] -= Dc * gy + zy * dps
