"""numba kernels of the pressure solvers ``amg`` and ``amg_line`` (``poisson.py``): sparse
products and Gauss-Seidel sweeps on a packed AMG hierarchy, vertical-line Gauss-Seidel, the
V-cycle and BiCGStab (van der Vorst 1992), the least-residual initial guess and helpers.

Threads (numba ``prange``): the products, vector updates and the finest level's smoothing run
in parallel, and their results do not depend on the number of threads: every output entry is
written by one iteration, dot products sum fixed chunks of ``CHUNK`` entries and then the chunk
sums in order, and the finest level's Gauss-Seidel is hybrid over fixed chunks of
``SWEEP_ROWS`` rows (``hybrid_gauss_seidel``), as is that of every coarse level of at least
``PARALLEL_ROWS`` rows; smaller levels and vectors stay on the calling thread.

Kept apart from ``poisson.py`` so that only ``kernels*.py`` modules import numba
(docs/architecture.md).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

#: entries per partial sum of ``_dot``: the summation order, whatever the thread count
CHUNK = 4096
#: rows per chunk of the finest level's hybrid Gauss-Seidel (whole blocks of a column)
SWEEP_ROWS = 2048
#: vectors shorter than this are handled on the calling thread (a parallel region costs more)
PARALLEL_ROWS = 4096


# ---------------------------------------------------------------------------------------------
# Krylov + algebraic multigrid (the hierarchy from pyamg, the cycles here)
#
# A hierarchy of L levels is packed into flat arrays: for level l the CSR rows of A_l lie in
# a_ptr[a_po[l] : a_po[l] + n_l + 1] (local offsets), its columns/values in a_ind/a_dat from
# a_no[l]; the same for the prolongation P_l (n_l x n_{l+1}) and restriction R_l
# (n_{l+1} x n_l) with p_*/r_*; vectors of level l in x/b/r work arrays from v_off[l]. The
# coarsest level is solved with the dense inverse ``cinv``.


@njit(cache=True, inline="always")
def _spmv_row(ptr, po, ind, dat, no, i, x, xo, y, yo, accumulate):
    s = 0.0
    for q in range(ptr[po + i], ptr[po + i + 1]):
        s += dat[no + q] * x[xo + ind[no + q]]
    if accumulate:
        y[yo + i] += s
    else:
        y[yo + i] = s


@njit(cache=True, parallel=True)
def _spmv(ptr, po, ind, dat, no, n, x, xo, y, yo, accumulate):
    """y = A x (or y += A x) for the packed CSR level; on threads from ``PARALLEL_ROWS``."""
    if n < PARALLEL_ROWS:
        for i in range(n):
            _spmv_row(ptr, po, ind, dat, no, i, x, xo, y, yo, accumulate)
    else:
        for i in prange(n):
            _spmv_row(ptr, po, ind, dat, no, i, x, xo, y, yo, accumulate)


@njit(cache=True)
def _gauss_seidel(ptr, po, ind, dat, no, diag, n, x, b, vo, forward, sweeps):
    for _ in range(sweeps):
        for step in range(n):
            i = step if forward else n - 1 - step
            s = b[vo + i]
            for q in range(ptr[po + i], ptr[po + i + 1]):
                s -= dat[no + q] * x[vo + ind[no + q]]
            x[vo + i] += s / diag[vo + i]


@njit(cache=True, parallel=True)
def csr_diagonal(ptr, po, ind, dat, no, n, diag, vo):
    """diag[vo + i] = A_ii of the packed level (0 where absent)."""
    for i in prange(n):
        d = 0.0
        for q in range(ptr[po + i], ptr[po + i + 1]):
            if ind[no + q] == i:
                d = dat[no + q]
        diag[vo + i] = d


# ---------------------------------------------------------------------------------------------
# amg_line: SA-AMG whose finest level is smoothed by vertical-line (column) Gauss-Seidel
#
# The unknowns of a column are contiguous (flat index col * nl + m) and the column's own
# entries of the operator are tridiagonal in m (offsets dm = -1, 0, 1; the mirrored neighbours
# of wall and inflow sides fold into the same three). Block Gauss-Seidel with these nl x nl
# blocks solves each column exactly (Thomas algorithm) with the neighbouring columns' latest
# values on the right side: a line relaxation, robust where the vertical coupling dominates
# (dx^2 / (2 dz^2) above about 1, the bouncing-block tank at dx = 2 m), as point smoothers are
# not (Trottenberg, Oosterlee & Schueller 2001, Multigrid, sections 5.1-5.2: line relaxation in
# the strongly coupled direction plus standard coarsening).


@njit(cache=True, parallel=True)
def line_factor(ptr, ind, dat, n, nl, sub, cp, w):
    """Thomas factors of every column's tridiagonal block of the CSR matrix (ptr, ind, dat):
    ``sub[r]`` the coupling of row r to r - 1, ``cp[r]`` the modified super-diagonal and
    ``w[r]`` the inverse modified pivot (``nl`` = 1: point blocks, w the inverse diagonal).
    Returns the first row whose pivot is not finite or zero to 1e-12 of its terms (-1 if
    none)."""
    ncol = n // nl
    bad = np.full(ncol, -1, dtype=np.int64)
    for c in prange(ncol):
        r0 = c * nl
        cprev = 0.0
        for m in range(nl):
            r = r0 + m
            a = 0.0
            b = 0.0
            up = 0.0
            for q in range(ptr[r], ptr[r + 1]):
                k = ind[q]
                if k == r:
                    b = dat[q]
                elif k == r - 1 and m > 0:
                    a = dat[q]
                elif k == r + 1 and m < nl - 1:
                    up = dat[q]
            piv = b - a * cprev
            if not np.isfinite(piv) or abs(piv) <= 1e-12 * (abs(b) + abs(a * cprev)):
                bad[c] = r
                break
            w[r] = 1.0 / piv
            sub[r] = a
            cprev = up * w[r]
            cp[r] = cprev
    for c in range(ncol):
        if bad[c] >= 0:
            return bad[c]
    return -1


@njit(cache=True, parallel=True)
def hybrid_gauss_seidel(ptr, po, ind, dat, no, n, nl, sub, cp, w, x, b, vo, xo, cb, forward):
    """One hybrid block Gauss-Seidel sweep (forward or backward) over the blocks of ``nl`` rows
    (columns, or single rows with ``nl`` = 1), each block solved exactly:
    x_c = B_c^-1 (b_c - sum over the other blocks of A_cd x_d). The blocks are cut into chunks
    of ``cb`` consecutive blocks, swept in parallel: Gauss-Seidel within a chunk, Jacobi
    between chunks (the other chunks' values from before the sweep, ``xo``), as in hypre's
    hybrid smoother (Baker, Falgout, Kolev & Yang 2011, SIAM J. Sci. Comput. 33). The chunks
    are fixed by ``cb``, not by the thread count, so the result is too. The level's rows,
    entries and vectors start at ``po``, ``no`` and ``vo`` of the packed arrays (x, b and
    the factors sub, cp, w; ``xo`` from 0)."""
    for i in prange(n):
        xo[i] = x[vo + i]
    nblk = n // nl
    nch = (nblk + cb - 1) // cb
    for c in prange(nch):
        b0 = c * cb
        b1 = min(nblk, b0 + cb)
        lo = b0 * nl
        hi = b1 * nl
        for step in range(b1 - b0):
            blk = b0 + step if forward else b1 - 1 - step
            r0 = blk * nl
            r1 = r0 + nl
            prev = 0.0
            for m in range(nl):  # forward elimination into x (only this chunk reads it now)
                r = r0 + m
                s = b[vo + r]
                for q in range(ptr[po + r], ptr[po + r + 1]):
                    k = ind[no + q]
                    if k < r0 or k >= r1:
                        s -= dat[no + q] * (x[vo + k] if lo <= k < hi else xo[k])
                if m > 0:
                    s -= sub[vo + r] * prev
                prev = s * w[vo + r]
                x[vo + r] = prev
            for m in range(nl - 2, -1, -1):
                r = vo + r0 + m
                x[r] = x[r] - cp[r] * x[r + 1]


@njit(cache=True, parallel=True)
def _fill(a, o, n, value):
    if n < PARALLEL_ROWS:
        a[o:o + n] = value
    else:
        for i in prange(n):
            a[o + i] = value


@njit(cache=True, parallel=True)
def _copy(src, so, dst, do, n):
    for i in prange(n):
        dst[do + i] = src[so + i]


@njit(cache=True)
def _smooth(l, n, a_ptr, a_po, a_ind, a_dat, a_no, diag, winv, nl, sub, cp, w, xs, bs, vo, xo,
            cb, forward):
    """One Gauss-Seidel sweep on level l: level 0 hybrid by blocks of ``nl`` rows in chunks of
    ``cb`` blocks (factors sub, cp, w); a coarse level of at least ``PARALLEL_ROWS`` rows
    hybrid by rows in chunks of ``SWEEP_ROWS`` (``winv``: inverse diagonals); smaller ones
    plain Gauss-Seidel on the calling thread."""
    if l == 0:
        hybrid_gauss_seidel(a_ptr, 0, a_ind, a_dat, 0, n[0], nl, sub, cp, w, xs, bs, 0, xo, cb,
                            forward)
    elif n[l] >= PARALLEL_ROWS:
        hybrid_gauss_seidel(a_ptr, a_po[l], a_ind, a_dat, a_no[l], n[l], 1, winv, winv, winv,
                            xs, bs, vo, xo, SWEEP_ROWS, forward)
    else:
        _gauss_seidel(a_ptr, a_po[l], a_ind, a_dat, a_no[l], diag, n[l], xs, bs, vo, forward,
                      1)


@njit(cache=True)
def vcycle(nlev, n, a_ptr, a_po, a_ind, a_dat, a_no, diag, winv, p_ptr, p_po, p_ind, p_dat,
           p_no, r_ptr, r_po, r_ind, r_dat, r_no, v_off, cinv, nl, sub, cp, w, cb, xo, rhs,
           out, xs, bs, rs, shortcut):
    """One V(1,1) cycle for A_0 out = rhs from out = 0: a forward Gauss-Seidel sweep before and
    a backward one after the coarse correction on every level (level 0: blocks of ``nl`` rows,
    vertical lines or single rows, in chunks of ``cb`` blocks, ``hybrid_gauss_seidel``), dense
    solve on the coarsest. ``shortcut``: level 0's residual after its sweep from zero as the
    couplings to the blocks that the sweep had not yet updated (``upper_residual``: about half
    the entries of a product with A, the same residual in exact arithmetic) instead of
    b - A x."""
    n0 = n[0]
    _copy(rhs, 0, bs, 0, n0)
    for l in range(nlev - 1):
        vo = v_off[l]
        _fill(xs, vo, n[l], 0.0)
        _smooth(l, n, a_ptr, a_po, a_ind, a_dat, a_no, diag, winv, nl, sub, cp, w, xs, bs, vo,
                xo, cb, True)
        if l == 0 and shortcut:
            upper_residual(a_ptr, a_ind, a_dat, n0, nl, cb, xs, rs)
        else:
            _spmv(a_ptr, a_po[l], a_ind, a_dat, a_no[l], n[l], xs, vo, rs, vo, False)
            _axpby(1.0, bs, -1.0, rs, rs, vo, n[l])
        _spmv(r_ptr, r_po[l], r_ind, r_dat, r_no[l], n[l + 1], rs, vo, bs, v_off[l + 1], False)
    lc = nlev - 1
    vc = v_off[lc]
    nc = n[lc]
    for i in range(nc):
        s = 0.0
        for j in range(nc):
            s += cinv[i, j] * bs[vc + j]
        xs[vc + i] = s
    for l in range(nlev - 2, -1, -1):
        vo = v_off[l]
        _spmv(p_ptr, p_po[l], p_ind, p_dat, p_no[l], n[l], xs, v_off[l + 1], xs, vo, True)
        _smooth(l, n, a_ptr, a_po, a_ind, a_dat, a_no, diag, winv, nl, sub, cp, w, xs, bs, vo,
                xo, cb, False)
    _copy(xs, 0, out, 0, n0)


@njit(cache=True, parallel=True)
def _axpby(a, x, b, y, out, o, n):
    """out[o + i] = a x[o + i] + b y[o + i]."""
    if n < PARALLEL_ROWS:
        for i in range(n):
            out[o + i] = a * x[o + i] + b * y[o + i]
    else:
        for i in prange(n):
            out[o + i] = a * x[o + i] + b * y[o + i]


@njit(cache=True, parallel=True)
def _dot(a, b):
    """sum a_i b_i, as the sum in order of the partial sums of ``CHUNK`` consecutive entries
    (the same bits on any number of threads)."""
    nch = (a.size + CHUNK - 1) // CHUNK
    if nch <= 1:
        s = 0.0
        for i in range(a.size):
            s += a[i] * b[i]
        return s
    part = np.empty(nch)
    for c in prange(nch):
        s = 0.0
        for i in range(c * CHUNK, min(a.size, (c + 1) * CHUNK)):
            s += a[i] * b[i]
        part[c] = s
    s = 0.0
    for c in range(nch):
        s += part[c]
    return s


@njit(cache=True, parallel=True)
def _bicg_update(x, r, p, v, y, z, s, t, alpha, omega, beta, which):
    """BiCGStab's vector updates, entry by entry: which 0: p = r + beta (p - omega v);
    1: s = r - alpha v; 2: x += alpha y + omega z, r = s - omega t; 3: x += alpha y."""
    for i in prange(x.size):
        if which == 0:
            p[i] = r[i] + beta * (p[i] - omega * v[i])
        elif which == 1:
            s[i] = r[i] - alpha * v[i]
        elif which == 2:
            x[i] += alpha * y[i] + omega * z[i]
            r[i] = s[i] - omega * t[i]
        else:
            x[i] += alpha * y[i]


@njit(cache=True)
def bicgstab(x, b, tol, maxiter, nlev, n, a_ptr, a_po, a_ind, a_dat, a_no, diag, winv, p_ptr,
             p_po, p_ind, p_dat, p_no, r_ptr, r_po, r_ind, r_dat, r_no, v_off, cinv, nl, sub, cp,
             w, cb, xo, xs, bs, rs, shortcut):
    """Right-preconditioned BiCGStab (van der Vorst 1992, SIAM J. Sci. Stat. Comput. 13) for
    A_0 x = b, one ``vcycle`` (blocks of ``nl`` rows in chunks of ``cb``, ``shortcut``) per
    preconditioning; x holds the initial guess and the result. Stops when
    |b - A x| < tol |b|. Returns (iterations, final relative residual, initial relative
    residual)."""
    m = n[0]
    r = np.empty(m)
    _spmv(a_ptr, a_po[0], a_ind, a_dat, a_no[0], m, x, 0, r, 0, False)
    _axpby(1.0, b, -1.0, r, r, 0, m)
    bn = math.sqrt(_dot(b, b))
    if bn == 0.0:
        _fill(x, 0, m, 0.0)
        return 0, 0.0, 0.0
    rel0 = math.sqrt(_dot(r, r)) / bn
    rel = rel0
    if rel < tol:
        return 0, rel, rel0
    rh = r.copy()
    p = np.zeros(m)
    v = np.zeros(m)
    y = np.empty(m)
    z = np.empty(m)
    s = np.empty(m)
    t = np.empty(m)
    rho = 1.0
    alpha = 1.0
    omega = 1.0
    for it in range(1, maxiter + 1):
        rho_new = _dot(rh, r)
        beta = (rho_new / rho) * (alpha / omega)
        rho = rho_new
        _bicg_update(x, r, p, v, y, z, s, t, alpha, omega, beta, 0)
        vcycle(nlev, n, a_ptr, a_po, a_ind, a_dat, a_no, diag, winv, p_ptr, p_po, p_ind, p_dat,
               p_no, r_ptr, r_po, r_ind, r_dat, r_no, v_off, cinv, nl, sub, cp, w, cb, xo, p, y,
               xs, bs, rs, shortcut)
        _spmv(a_ptr, a_po[0], a_ind, a_dat, a_no[0], m, y, 0, v, 0, False)
        alpha = rho / _dot(rh, v)
        _bicg_update(x, r, p, v, y, z, s, t, alpha, omega, beta, 1)
        sn = _dot(s, s)
        if math.sqrt(sn) / bn < tol:
            _bicg_update(x, r, p, v, y, z, s, t, alpha, omega, beta, 3)
            return it, math.sqrt(sn) / bn, rel0
        vcycle(nlev, n, a_ptr, a_po, a_ind, a_dat, a_no, diag, winv, p_ptr, p_po, p_ind, p_dat,
               p_no, r_ptr, r_po, r_ind, r_dat, r_no, v_off, cinv, nl, sub, cp, w, cb, xo, s, z,
               xs, bs, rs, shortcut)
        _spmv(a_ptr, a_po[0], a_ind, a_dat, a_no[0], m, z, 0, t, 0, False)
        tt = _dot(t, t)
        omega = _dot(t, s) / tt if tt > 0 else 0.0
        _bicg_update(x, r, p, v, y, z, s, t, alpha, omega, beta, 2)
        rel = math.sqrt(_dot(r, r)) / bn
        if not math.isfinite(rel) or rel < tol or omega == 0.0:
            return it, rel, rel0
    return maxiter, rel, rel0


@njit(cache=True, parallel=True)
def mr_guess(ptr, ind, dat, n, V, b, x):
    """x = V^T c minimising |b - A V^T c| (rows of V: previous solutions): the products A v_k
    in one pass over the matrix, then modified Gram-Schmidt (twice) on them, dropping those
    that are (numerically) in the span of the earlier ones. Returns the residual norm of x."""
    m = V.shape[0]
    Q = np.zeros((m, n))
    for i in prange(n):
        for q in range(ptr[i], ptr[i + 1]):
            a = dat[q]
            j = ind[q]
            for k in range(m):
                Q[k, i] += a * V[k, j]
    R = np.zeros((m, m))
    keep = np.zeros(m, dtype=np.bool_)
    for k in range(m):
        q = Q[k]
        nrm0 = math.sqrt(_dot(q, q))
        if nrm0 == 0.0:
            continue
        for _ in range(2):
            for j in range(k):
                if keep[j]:
                    c = _dot(Q[j], q)
                    R[j, k] += c
                    for i in prange(n):
                        q[i] -= c * Q[j, i]
        nrm = math.sqrt(_dot(q, q))
        if nrm < 1e-10 * nrm0:
            continue
        keep[k] = True
        R[k, k] = nrm
        for i in prange(n):
            q[i] /= nrm
    # c solves R c = Q^T b on the kept columns (back substitution)
    g = np.zeros(m)
    res = b.copy()
    for k in range(m):
        if keep[k]:
            g[k] = _dot(Q[k], b)
            for i in prange(n):
                res[i] -= g[k] * Q[k, i]
    c = np.zeros(m)
    for k in range(m - 1, -1, -1):
        if keep[k]:
            s = g[k]
            for j in range(k + 1, m):
                if keep[j]:
                    s -= R[k, j] * c[j]
            c[k] = s / R[k, k]
    for k in range(m):
        if c[k] != 0.0:
            for i in prange(n):
                x[i] += c[k] * V[k, i]
    return math.sqrt(_dot(res, res))


@njit(cache=True)
def parallel_to(x, y, rtol):
    """Whether x = s y for some s to within rtol |x| (y nonzero)."""
    yy = _dot(y, y)
    if yy == 0.0:
        return False
    sc = _dot(x, y) / yy
    e = 0.0
    for i in range(x.size):
        d = x[i] - sc * y[i]
        e += d * d
    return math.sqrt(e) <= rtol * math.sqrt(_dot(x, x))


@njit(cache=True)
def vertical_ratio(ptr, ind, dat, n, nl):
    """Strength of the vertical coupling: sum of |a_ij| over the off-diagonal entries within
    each column (i, j in the same column) over the sum of |a_ij| between different columns.
    It grows as dx^2 / dz^2 for the sigma Laplacian."""
    v = 0.0
    hz = 0.0
    for r in range(n):
        r0 = (r // nl) * nl
        for q in range(ptr[r], ptr[r + 1]):
            k = ind[q]
            if k == r:
                continue
            if r0 <= k < r0 + nl:
                v += abs(dat[q])
            else:
                hz += abs(dat[q])
    return v / hz if hz > 0 else np.inf


@njit(cache=True, parallel=True)
def upper_residual(ptr, ind, dat, n, bl, cb, x, r):
    """r = b - A x after one forward ``hybrid_gauss_seidel`` sweep from x = 0 with blocks of
    ``bl`` rows in chunks of ``cb`` blocks: r_i = -sum of a_ij x_j over the j in later blocks
    of the same chunk and in other chunks (the sweep saw them at zero; it zeroed the rest of
    each row's residual when it solved the row's block)."""
    for i in prange(n):
        bi = i // bl
        lo = (bi // cb) * cb * bl  # the first row of i's chunk
        hi = (bi + 1) * bl  # the first row past i's block
        s = 0.0
        for q in range(ptr[i], ptr[i + 1]):
            j = ind[q]
            if j >= hi or j < lo:  # a later block of the chunk, or another chunk
                s += dat[q] * x[j]
        r[i] = -s
