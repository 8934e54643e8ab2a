"""Numba kernels of the ice lid's explicit terms: the central fluxes on the faces next to a
covered column (``lid.Lid._central``), the floe side's hydrostatic push on the open column
beside it (``lid.Lid._side_pressure``) and the floe bottom's drag on the top layer
(``lid.Lid._drag``). Their numpy twins are in ``reference.py``.

Arrays as in ``kernels.py``: D, hf (ny + 2 ng, nx + 2 ng), the momenta (nz, ny + 2 ng,
nx + 2 ng); the face-flux arrays (nz, ny, nx + 1) for x faces, (nz, ny + 1, nx) for y faces.
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def central_fluxes(D, hf, N, T, W, a, f, axis, ng, grav, FD, FN, FT, FW):
    """Central fluxes (Ma et al. 2012 eq 8 fluxes of the first-order face states) on the faces
    ``f[e]`` (index along ``axis``, 0: x, 1: y) of the rows ``a[e]`` (along the other axis),
    between the cells f - 1 and f: the face depth hfc is the mean of the two flux depths hf
    (m), each side's D = eta + hfc (eta = D - hf), pressure g (eta^2 + 2 eta hfc) / 2; ``N``
    the momentum normal to the faces, ``T`` the tangential one, ``W`` = D w. Writes the mass
    (m^2/s), normal, tangential and vertical momentum fluxes into FD, FN, FT, FW."""
    nz = N.shape[0]
    for e in range(a.size):
        ca = a[e] + ng
        cl = f[e] - 1 + ng
        cr = f[e] + ng
        if axis == 0:
            jl, il, jr, ir = ca, cl, ca, cr
            fj, fi = a[e], f[e]
        else:
            jl, il, jr, ir = cl, ca, cr, ca
            fj, fi = f[e], a[e]
        hl = hf[jl, il]
        hr = hf[jr, ir]
        dl = D[jl, il]
        dr = D[jr, ir]
        hfc = 0.5 * (hl + hr)
        el = dl - hl
        er = dr - hr
        Dl = el + hfc
        Dr = er + hfc
        pl = 0.5 * grav * (el * el + 2 * el * hfc)
        pr = 0.5 * grav * (er * er + 2 * er * hfc)
        for k in range(nz):
            nl = N[k, jl, il] / dl
            nr = N[k, jr, ir] / dr
            tl = T[k, jl, il] / dl
            tr = T[k, jr, ir] / dr
            wl = W[k, jl, il] / dl
            wr = W[k, jr, ir] / dr
            FD[k, fj, fi] = 0.5 * (Dl * nl + Dr * nr)
            FN[k, fj, fi] = 0.5 * (Dl * nl * nl + pl + Dr * nr * nr + pr)
            FT[k, fj, fi] = 0.5 * (Dl * nl * tl + Dr * nr * tr)
            FW[k, fj, fi] = 0.5 * (Dl * nl * wl + Dr * nr * wr)


@njit(cache=True)
def side_pressure(D, hf, hmod, cov, A, axis, ng, grav, dt, ds, split):
    """The floe side's hydrostatic push on the open column a next to a covered column b
    (``lid.Lid._side_pressure``), along ``axis`` (0: x, A = D u; 1: y, A = D v): every layer
    of a gets -s dt g eta_a (hmod_a - hmod_b) / (4 ds) (s = +1 with b after a along the
    axis, -1 before), eta_a = D - hf of a, less b's (the lid's head) when ``split``. The
    faces with the open column first are done before the others, as in the twin. ``cov``
    (ny, nx) interior columns; the rest with ghosts."""
    ny, nx = cov.shape
    nz = A.shape[0]
    n_along = nx if axis == 0 else ny
    n_across = ny if axis == 0 else nx
    for s in (1.0, -1.0):
        for r in range(n_across):
            for f in range(n_along - 1):
                if axis == 0:
                    c0, c1 = cov[r, f] != 0, cov[r, f + 1] != 0
                else:
                    c0, c1 = cov[f, r] != 0, cov[f + 1, r] != 0
                if s > 0 and not (not c0 and c1):
                    continue
                if s < 0 and not (c0 and not c1):
                    continue
                fa, fb = (f, f + 1) if s > 0 else (f + 1, f)
                if axis == 0:
                    ja, ia, jb, ib = r + ng, fa + ng, r + ng, fb + ng
                else:
                    ja, ia, jb, ib = fa + ng, r + ng, fb + ng, r + ng
                eta_a = D[ja, ia] - hf[ja, ia]
                step = hmod[ja, ia] - hmod[jb, ib]
                if split:
                    eta_a = eta_a - (D[jb, ib] - hf[jb, ib])
                inc = -s * dt * (0.25 * grav * eta_a * step) / ds
                for k in range(nz):
                    A[k, ja, ia] += inc


@njit(cache=True)
def drag(Dn, Un, Vn, cov, uobs, dsig_top, ks, kappa, rho, dt, has_y, ng, energy, stress):
    """Log-law drag of the floe bottom on the top layer of the covered columns ``cov``
    (``lid.Lid._drag``, paper eqs 6 and 9): C_d = [kappa / ln(30 dz / K_s)]^2, dz = dsig_top D
    (m); the relative velocity to the ice ``uobs`` (m/s) decays by fac = 1 / (1 + dt C_d
    |u_rel| / dz); u (and v when ``has_y``) of the top layer are updated in place. Writes the
    kinetic energy removed per area, 0.5 rho dz (|u_rel|^2 - |u_rel'|^2) (J/m^2), into
    ``energy`` and the stress on the ice rho C_d |u_rel| u_rel fac (Pa) into ``stress``
    (ny, nx, 2); 0 in open columns."""
    ny, nx = cov.shape
    k = Un.shape[0] - 1
    for j in range(ny):
        for i in range(nx):
            if cov[j, i] == 0:
                energy[j, i] = 0.0
                stress[j, i, 0] = 0.0
                stress[j, i, 1] = 0.0
                continue
            jj, ii = j + ng, i + ng
            D = Dn[jj, ii]
            dz = dsig_top * D
            cd = (kappa / math.log(max(30.0 * dz / ks, 1.0 + 1e-9))) ** 2
            ur = Un[k, jj, ii] / D - uobs[j, i, 0]
            vr = Vn[k, jj, ii] / D - uobs[j, i, 1]
            sp = math.hypot(ur, vr)
            fac = 1.0 / (1.0 + dt * cd * sp / dz)
            if has_y:
                lost = (ur * ur + vr * vr) * (1.0 - fac * fac)
            else:  # only u is updated in 2-D
                lost = ur * ur * (1.0 - fac * fac)
            energy[j, i] = 0.5 * rho * dz * lost
            stress[j, i, 0] = rho * cd * sp * ur * fac
            stress[j, i, 1] = rho * cd * sp * vr * fac
            Un[k, jj, ii] = (uobs[j, i, 0] + ur * fac) * D
            if has_y:
                Vn[k, jj, ii] = (uobs[j, i, 1] + vr * fac) * D
