"""Numba kernel of the ice lid's explicit edge terms (``lid.Lid._central``): the central
fluxes on the faces next to a covered column. Its numpy twin is ``reference.central_fluxes``.

Arrays as in ``kernels.py``: D, hf (ny + 2 ng, nx + 2 ng), the momenta (nz, ny + 2 ng,
nx + 2 ng); the face-flux arrays (nz, ny, nx + 1) for x faces, (nz, ny + 1, nx) for y faces.
"""
from __future__ import annotations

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
        else:
            jl, il, jr, ir = cl, ca, cr, ca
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
            if axis == 0:
                fj, fi = a[e], f[e]
            else:
                fj, fi = f[e], a[e]
            FD[k, fj, fi] = 0.5 * (Dl * nl + Dr * nr)
            FN[k, fj, fi] = 0.5 * (Dl * nl * nl + pl + Dr * nr * nr + pr)
            FT[k, fj, fi] = 0.5 * (Dl * nl * tl + Dr * nr * tr)
            FW[k, fj, fi] = 0.5 * (Dl * nl * wl + Dr * nr * wr)
