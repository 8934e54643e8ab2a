"""The floe edge of a 2-D flume as a staggered island: face velocities at the pressure levels
on every x face of a row with a covered column, and a height-consistent coupling of the two
columns at the floe side.

Why: in the collocated scheme the face between an open column A and a covered column B
(the floe side, where the top of the water column steps by the draft in one cell) couples
the layers of A and B by their sigma index, and the cell-centred velocities cannot
represent the jump of the normal velocity at the wall part of that face; the energy lost
there does not fall with the cell size. SWASH, which reaches potential-flow accuracy for
fixed and moving bodies (Rijnsdorp & Zijlema 2016, Coastal Eng. 114, 119-136; Rijnsdorp et
al. 2022, arXiv 2204.04223), is staggered in x; here the x faces of the rows under a lid are
staggered too, and the velocity point at the floe side has the depth of the opening under the
body, so that the wall above the opening carries no flux, in the collocated sigma model of
Ma, Shi & Kirby (2012).

What (``lid.Lid`` builds it for the footprint of a 2-D flume): every face of the row (the
island S; a boundary column at a periodic or driven side stays collocated) carries the normal
velocity u_m (m/s) at the pressure levels m = 0..nz of the face's own layering (the face's
dual cells: between consecutive layer centres, half cells at the bed and at the top) as a
state of the Runge-Kutta stages. A face between two columns of the same kind has the mean
depth of the two and the model's sigma levels; the floe side has the depth of the opening,
D_B = z_b + h of the covered column, and B's levels. Per stage:

- explicit stage: the layer mass fluxes through those faces are D_f (u_k + u_{k+1}) / 2 (the
  layer mean of u); the face velocity is advanced by the hydrostatic gradient at constant
  height, u* = u - dt g (zeta_R - zeta_L) / dx, zeta = D - h_f the explicit stage's surface
  (the free surface in open water, the lid's pressure head under ice), and by central
  (energy-neutral) momentum advection;
- projection: on those faces the dual-cell fluxes are D_f dsig_m u*_m (no averaging of cell
  velocities); on the floe side B's dual cells m take the flux dsig_m D_B u_m and A's dual
  cells j the Galerkin share C_jm u_m, C_jm = int chi_m psi_j dz over the opening (chi_m:
  the face's dual cell, psi_j: the hat function of A's pressure level j, i.e. A's pressure
  interpolated linearly in z), with the adjoint gradient u_m -= (P_B,m - Pi_A,m) / dx,
  Pi_A,m = sum_j C_jm P_A,j / (D_B dsig_m): mass-conserving, symmetric, and consistent at the
  heights where the two columns meet. The face velocities are corrected with the same
  gradient the pressure matrix holds (an exact projection on those faces), so a covered
  column keeps D = z_b + h: on the aligned faces the difference of level m alone, which
  replaces the kernel's weighted mean of the levels m - 1, m, m + 1 (that one matches the
  collocated cells' layer-mean fluxes, ``kernels_projection._level_weights``).
- the corner: the fluxes of the stencil that meet the floe's bottom corner (the floe side's
  top face cell, the covered step column's top vertical flux, the open step column's
  vertical flux at the layer centre nearest the floe bottom) carry the factors of
  ``corner`` that make them exact on the corner's singular flow phi ~ r^(2/3) (the whole
  pressure gradient of those velocities: the predictor's head difference and the
  projection's; the matrix and the correction alike, so the projection stays exact;
  docs/corner_correction.md);
- the cell-centred velocities of S are the mean of their two faces' (per layer: the layer
  mean of the face profile, on the open side of a floe side its average over A's layer with
  zero on the wall part); the sigma slope of the step columns is taken one-sided, without
  the step.

Kept in one module (about 730 lines): one object, the island, whose face velocities and
geometry its fluxes, pressure rows and correction share.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .grid import NG
from . import corner, kernels_projection
from .kernels import WALL


def _hats(nodes, z):
    """Values (len(nodes), len(z)) of the hat functions through ``nodes`` at the points z
    (constant beyond the end nodes)."""
    eye = np.eye(len(nodes))
    return np.array([np.interp(z, nodes, e) for e in eye])


def box_hat_integrals(bounds, nodes, lo, hi):
    """C[j, q] = int_{[bounds_q, bounds_q+1] cap [lo, hi]} psi_j dz (m): psi_j the hat
    functions of ``nodes``; exact (Simpson on the linear pieces)."""
    pts = np.unique(np.concatenate([bounds, nodes, [lo, hi]]))
    pts = pts[(pts >= lo) & (pts <= hi)]
    a, b = pts[:-1], pts[1:]
    keep = b > a
    a, b = a[keep], b[keep]
    mid = 0.5 * (a + b)
    q = np.searchsorted(bounds, mid) - 1
    ok = (q >= 0) & (q < len(bounds) - 1)
    a, b, mid, q = a[ok], b[ok], mid[ok], q[ok]
    vals = (b - a)[None, :] / 6.0 * (_hats(nodes, a) + 4.0 * _hats(nodes, mid)
                                     + _hats(nodes, b))
    C = np.zeros((len(nodes), len(bounds) - 1))
    for col in range(q.size):
        C[:, q[col]] += vals[:, col]
    return C


def layer_box_overlaps(layer_bounds, bounds, lo, hi):
    """R[k, q] = |[layer_k] cap [bounds_q, bounds_q+1] cap [lo, hi]| / |layer_k|: the share of
    layer k covered by the face's dual cell q (within the face's range)."""
    nk = len(layer_bounds) - 1
    nb = len(bounds) - 1
    R = np.zeros((nk, nb))
    for k in range(nk):
        a0, a1 = layer_bounds[k], layer_bounds[k + 1]
        for q in range(nb):
            b0, b1 = max(bounds[q], lo), min(bounds[q + 1], hi)
            ov = min(a1, b1) - max(a0, b0)
            if ov > 0:
                R[k, q] = ov / (a1 - a0)
    return R


class _SystemChange:
    """A change of the lid pressure system being gathered (``EdgeIsland.poisson_terms``):
    matrix entries in the order they are added (duplicates summed), the right side's changes
    by row, and a right side vector of n rows for whole-array additions."""

    def __init__(self, nx, nl, n):
        self.nx, self.nl, self.n = nx, nl, n
        self.rows, self.cols, self.vals = [], [], []
        self.drhs = {}
        self.rhs = np.zeros(n)

    def rid(self, j, i, m):
        """Row of level m of column (j, i) (interior indices)."""
        return (j * self.nx + i) * self.nl + m

    def add(self, r, c, v):
        """Add v to the matrix entry (r, c)."""
        self.rows.append(r)
        self.cols.append(c)
        self.vals.append(v)

    def addr(self, r, v):
        """Add v to the right side's row r."""
        self.drhs[r] = self.drhs.get(r, 0.0) + v

    def result(self):
        """(the matrix change (sparse csr, n x n), the right side's change (n,))."""
        n = self.n
        dA = sp.coo_matrix((self.vals, (self.rows, self.cols)), shape=(n, n)).tocsr()
        for r, v in self.drhs.items():
            self.rhs[r] += v
        return dA, self.rhs


class EdgeIsland:
    """Geometry and operators of the island of one lid footprint (``mask`` (ny, nx) covered
    columns); see the module docstring. x faces f = 1..nx - 1 (between interior cells f - 1
    and f) in each row j."""

    def __init__(self, grid, mask, codes):
        g = grid
        if g.has_y:
            raise NotImplementedError("the staggered floe edge (lid_edge.EdgeIsland) is for "
                                      "2-D flumes (ny = 1)")
        self.g = g
        nz = g.nz
        self.nz = nz
        cov = np.asarray(mask) != 0
        self.cov = cov
        # the whole row of a covered column; a wall closes the island's boundary face (zero
        # velocity), at a periodic or driven boundary the boundary column stays collocated
        S = np.repeat(np.any(cov, axis=1, keepdims=True), g.nx, axis=1)
        for side, col in ((codes[0], 0), (codes[1], g.nx - 1)):
            if side != WALL:
                if np.any(cov[:, col]) or (g.nx > 2 and np.any(cov[:, col + (1 if col == 0
                                                                              else -1)])):
                    raise ValueError("ice or an object within one cell of a periodic or "
                                     "driven x boundary")
                S[:, col] = False
        self.S = S
        fj, ff = np.nonzero(S[:, :-1] | S[:, 1:])
        ff = ff + 1  # face index between cells ff - 1 and ff
        self.fj, self.ff = fj, ff
        self.n = fj.size
        self.iL, self.iR = ff - 1, ff
        cL, cR = cov[fj, ff - 1], cov[fj, ff]
        self.step = cL != cR
        self.cov_face = cL & cR  # both covered
        self.step_cov_right = self.step & cR
        # faces of each island cell
        self.cells = np.argwhere(S)  # (j, i)
        fidx = -np.ones((g.ny, g.nx + 1), dtype=np.int64)
        fidx[fj, ff] = np.arange(self.n)
        self.fidx = fidx
        self.cell_index = -np.ones((g.ny, g.nx), dtype=np.int64)
        self.cell_index[self.cells[:, 0], self.cells[:, 1]] = np.arange(len(self.cells))
        self.cell_left = fidx[self.cells[:, 0], self.cells[:, 1]]
        self.cell_right = fidx[self.cells[:, 0], self.cells[:, 1] + 1]
        # cell_left/right -1: the island cell's face is the domain's wall
        # sigma geometry
        self.dsl = np.append(g.dsd, 1.0 - g.sigc[-1])  # dual-cell extent of level m
        self.bnd = np.concatenate([[0.0], g.sigc, [1.0]])  # dual-cell bounds (sigma)
        self.outside = np.argwhere(~S & ~cov)  # collocated cells of the island's rows
        # step-adjacent cells: sigma slope one-sided
        stepcell = np.zeros_like(cov)
        stepE = np.zeros_like(cov)
        stepW = np.zeros_like(cov)
        st = self.step
        stepE[fj[st], self.iL[st]] = True
        stepW[fj[st], self.iR[st]] = True
        stepcell = stepE | stepW
        self.slope_cells = np.argwhere(stepcell)
        self.stepE, self.stepW = stepE, stepW
        self._wcache = {}
        # the faces beyond each face's two cells (-1: the cell is outside the island,
        # -2: a wall)
        nbl = np.full(self.n, -1, dtype=np.int64)
        nbr = np.full(self.n, -1, dtype=np.int64)
        cl = self.cell_index[fj, self.iL]
        cr = self.cell_index[fj, self.iR]
        inl, inr = cl >= 0, cr >= 0
        nbl[inl] = np.where(self.cell_left[cl[inl]] >= 0, self.cell_left[cl[inl]], -2)
        nbr[inr] = np.where(self.cell_right[cr[inr]] >= 0, self.cell_right[cr[inr]], -2)
        self.nb_left, self.nb_right = nbl, nbr

    # ---- geometry of a state ----------------------------------------------------------------

    def face_depth(self, D):
        """D_f (n,) m: the mean of the two columns, the covered one's on a floe side."""
        j = self.fj + NG
        dL = D[j, self.iL + NG]
        dR = D[j, self.iR + NG]
        out = 0.5 * (dL + dR)
        st = self.step
        out[st] = np.where(self.step_cov_right[st], dR[st], dL[st])
        return out

    def _step_weights(self, D, h, q):
        """(C_open (nz + 1 levels, nz + 1 face cells), R (nz layers, nz + 1), open cell i)
        of the floe-side face q: the Galerkin weights of the open column's levels and the
        layer shares used for its cell velocity (cached for the columns' present depths)."""
        g = self.g
        j = self.fj[q] + NG
        if self.step_cov_right[q]:
            io, ic = self.iL[q], self.iR[q]
        else:
            io, ic = self.iR[q], self.iL[q]
        hb = h[j, ic + NG]
        Dc = D[j, ic + NG]
        Do = D[j, io + NG]
        ho = h[j, io + NG]
        key = (Dc, Do, hb, ho)
        hit = self._wcache.get(q)
        if hit is not None and hit[0] == key:
            return hit[1]
        zf = -hb + self.bnd * Dc  # the face's dual-cell bounds (m)
        lo, hi = -hb, -hb + Dc
        nodes = -ho + g.sigf * Do  # the open column's pressure levels
        C = box_hat_integrals(zf, nodes, lo, hi)
        R = layer_box_overlaps(-ho + g.sigf * Do, zf, lo, hi)
        fac = np.ones(self.nz + 1)
        fac[self.nz] = self._corner_factor(zf - hi, nodes - hi, (-hb + g.sigf * Dc)[-1] - hi,
                                           C[:, self.nz])
        self._wcache[q] = (key, (C, R, io, fac))
        return C, R, io, fac

    def _corner_factor(self, zf, nodes, ztop, c_top):
        """f of the floe side's top dual cell, the face cell that ends at the body's corner
        (``corner``: exact on the corner's singular flow): its flux delta (Pi_A - P_B) / dx
        with P_B the covered column's top level (on the floe bottom) and Pi_A the open
        column's pressure averaged over the cell (its Galerkin weights ``c_top``). Heights
        (m) about the corner; the covered column at X = -dx / 2, the open one at dx / 2."""
        dx = self.g.dx
        top = len(zf) - 2
        stencil = (float(c_top @ corner.phi(0.5 * dx, nodes))
                   - (zf[top + 1] - zf[top]) * float(corner.phi(-0.5 * dx, ztop))) / dx
        return corner.factor((0.0, zf[top]), (0.0, zf[top + 1]), stencil)

    def corner_layers(self, D, h):
        """[(j, i, k, f, z_x)]: the vertical fluxes next to each floe side's corner, through the
        centre of layer k of a step column (the covered column's top layer, and the open
        column's layer whose centre is nearest the floe bottom z_b, below its surface layer),
        with their corner factors f (``corner``; the flux over the column's width dx at the
        layer centre's height, from the column's levels k, k + 1) and the one-sided sigma
        slope z_x of ``poisson_terms``. A column with a floe side on both faces keeps f = 1
        (its layer meets two corners)."""
        g = self.g
        nz, dx = self.nz, g.dx
        out = []
        for q in np.nonzero(self.step)[0]:
            j = self.fj[q]
            jj = j + NG
            if self.step_cov_right[q]:
                io, ic = self.iL[q], self.iR[q]
            else:
                io, ic = self.iR[q], self.iL[q]
            zc = -h[jj, ic + NG] + D[jj, ic + NG]  # the corner's height (m)
            for i, xc in ((ic, -0.5 * dx), (io, 0.5 * dx)):
                if self.stepE[j, i] and self.stepW[j, i]:
                    continue
                ii = i + NG
                Dc = D[jj, ii]
                lev = -h[jj, ii] + g.sigf * Dc - zc  # the levels about the corner
                mid = 0.5 * (lev[:-1] + lev[1:])
                k = nz - 1 if i == ic else int(np.argmin(np.abs(mid[:nz - 1])))
                a, b = (xc + 0.5 * dx, mid[k]), (xc - 0.5 * dx, mid[k])  # flux +z
                st = (corner.phi(xc, lev[k + 1]) - corner.phi(xc, lev[k])) * dx / (
                    lev[k + 1] - lev[k])
                hx, dDx = self._step_slopes(D, h, j, i)
                zx = hx - g.sigc[k] * dDx
                out.append((j, i, k, corner.factor(a, b, float(st)), zx))
        return out

    def _step_slopes(self, D, h, j, i):
        """(h_x, D_x) of step column (j, i) (interior indices): the still depth's central
        slope and the depth's one-sided slope, away from its floe side (0 with a floe side on
        both faces), the parts of the one-sided sigma slope z_x = h_x - sigma D_x."""
        jj, ii = j + NG, i + NG
        dx = self.g.dx
        e, w = self.stepE[j, i], self.stepW[j, i]
        if e and w:
            dDx = 0.0
        elif e:
            dDx = (D[jj, ii] - D[jj, ii - 1]) / dx
        else:
            dDx = (D[jj, ii + 1] - D[jj, ii]) / dx
        return (h[jj, ii + 1] - h[jj, ii - 1]) / (2.0 * dx), dDx

    def correct_vertical(self, Dn, h, P, W):
        """W (m/s) of the corner layers (``corner_layers``) after the kernel's correction: the
        extra (f - 1) (1 + z_x^2) dP/dsigma that the matrix's corner terms hold."""
        g = self.g
        nl = self.nz + 1
        Pl = P.reshape(g.ny, g.nx, nl)
        for j, i, k, f, zx in self.corner_layers(Dn, h):
            dps = (Pl[j, i, k + 1] - Pl[j, i, k]) / g.dsig[k]
            W[k, j + NG, i + NG] -= (f - 1.0) * (1.0 + zx * zx) * dps

    def corner_factors(self, D, h):
        """(n, nz + 1): f of each face cell (``_corner_factor`` on the floe sides' top
        cells, 1 elsewhere): the conductance of its pressure gradient."""
        out = np.ones((self.n, self.nz + 1))
        for q in np.nonzero(self.step)[0]:
            out[q] = self._step_weights(D, h, q)[3]
        return out

    # ---- explicit stage ----------------------------------------------------------------------

    def mass_fluxes(self, u, D, FD):
        """Layer mass fluxes D_f (u_k + u_{k+1}) / 2 (m^2/s) of the island faces into FD
        (nz, ny, nx + 1)."""
        Df = self.face_depth(D)
        FD[:, self.fj, self.ff] = (Df[:, None] * 0.5 * (u[:, :-1] + u[:, 1:])).T

    def predict(self, u, D, hf, dt, gamma, grav, du_adv, h):
        """u* = (u + du_adv - dt g f (zeta_R - zeta_L) / dx) / (1 + dt gamma_f), zeta = D - hf
        (m), gamma the sponge rate (1/s), f the face cells' corner factors
        (``corner_factors``, h the still-water depth, m: the whole pressure's gradient takes
        them); du_adv (n, nz + 1): the advective increment at the face levels
        (``advection``)."""
        j = self.fj + NG
        zl = D[j, self.iL + NG] - hf[j, self.iL + NG]
        zr = D[j, self.iR + NG] - hf[j, self.iR + NG]
        gf = 0.5 * (gamma[self.fj, self.iL] + gamma[self.fj, self.iR])
        un = u - (dt * grav * (zr - zl) / self.g.dx)[:, None] * self.corner_factors(D, h)
        un = un + du_adv
        return un / (1.0 + dt * gf)[:, None]

    def _neighbour_levels(self, u, U, D):
        """The level velocities beyond each face's two cells, (left, right) (n, nz + 1):
        the next island face, the cell's own velocity interpolated to the levels where it is
        outside the island, zero at a wall."""
        nz = self.nz
        out = []
        for nb, cell in ((self.nb_left, self.iL), (self.nb_right, self.iR)):
            v = np.zeros_like(u)
            ok = nb >= 0
            v[ok] = u[nb[ok]]
            ext = nb == -1
            if np.any(ext):
                jj = self.fj[ext] + NG
                ii = cell[ext] + NG
                t = (U[:, jj, ii] / D[jj, ii][None, :]).T
                v[ext, 0] = t[:, 0]
                v[ext, nz] = t[:, -1]
                v[ext, 1:nz] = 0.5 * (t[:, :-1] + t[:, 1:])
            out.append(v)
        return out

    def advection(self, u, U, D, FD, dt):
        """Momentum advection of the face velocities over a stage, -dt (u du/dx + (omega / D)
        du/dsigma) at the levels, from the flux form on the face's control volume (half of
        each neighbouring column times the dual cell) with central (energy-neutral) fluxes
        minus u times its continuity: horizontal (D u)_c (u_beyond - u) / (2 dx D_f) at the
        two column centres, vertical omega_c (u_{m+1} - u_m) / (2 dsig_m D_f) at the dual
        cell's top and bottom, omega (m/s) from the layer continuity of the mass fluxes FD
        (nz, ny, nx + 1) of the stage, averaged over the two columns."""
        g = self.g
        nz, dx = self.nz, g.dx
        uLn, uRn = self._neighbour_levels(u, U, D)
        jj = self.fj + NG
        DL, DR = D[jj, self.iL + NG], D[jj, self.iR + NG]
        Df = self.face_depth(D)
        # horizontal: the level mass flux at each column centre times the velocity difference
        cL = DL[:, None] * 0.5 * (uLn + u)
        cR = DR[:, None] * 0.5 * (u + uRn)
        th = (cL * (u - uLn) + cR * (uRn - u)) / (2.0 * dx * Df[:, None])
        # vertical: omega at the layer centres of the two columns
        dv = (FD[:, :, 1:] - FD[:, :, :-1]) / dx  # (nz, ny, nx)
        ddt = -np.tensordot(g.dsig, dv, axes=(0, 0))
        om = np.zeros((nz + 1,) + ddt.shape)
        for k in range(nz):
            om[k + 1] = om[k] - g.dsig[k] * (ddt + dv[k])
        omc = 0.5 * (om[:-1] + om[1:])  # at the layer centres (nz, ny, nx)
        ofc = 0.5 * (omc[:, self.fj, self.iL] + omc[:, self.fj, self.iR]).T  # (n, nz)
        tv = np.zeros_like(u)
        du_up = u[:, 1:] - u[:, :-1]  # between levels m and m + 1 (n, nz)
        # top of dual cell m is layer centre m (m < nz), bottom is layer centre m - 1 (m > 0)
        tv[:, :nz] += ofc * du_up / 2.0
        tv[:, 1:] += ofc * du_up / 2.0
        tv /= (self.dsl[None, :] * Df[:, None])
        return -dt * (th + tv)

    def add_top_increment(self, u, du):
        """Add a change du (m/s, (ny, nx)) of the cells' top-layer velocity (the floe-bottom
        drag) to the faces in place: each face's top level gets twice the mean of its two
        cells' change, so that its top layer's mean changes by that mean and the layers
        below keep theirs."""
        nz = self.nz
        u[:, nz] += du[self.fj, self.iL] + du[self.fj, self.iR]

    def cell_velocities(self, u, D, h, U):
        """U = D u of the island cells from their faces (layer means; zero on the wall part of
        a floe side, seen from the open column)."""
        lay = 0.5 * (u[:, :-1] + u[:, 1:])  # (n, nz): layer means in the face's own layers
        lay = np.vstack([lay, np.zeros((1, self.nz))])  # row -1: a wall
        left, right = self.cell_left.copy(), self.cell_right.copy()
        acc = lay[left] + lay[right]
        for q in np.nonzero(self.step)[0]:
            C, R, io, _ = self._step_weights(D, h, q)
            j = self.fj[q]
            c = self.cell_index[j, io]
            acc[c] += R @ u[q] - lay[q]
        jj = self.cells[:, 0] + NG
        ii = self.cells[:, 1] + NG
        U[:, jj, ii] = (D[jj, ii][:, None] * 0.5 * acc).T

    def initial_velocities(self, U, D, h):
        """Face velocities at the levels from the cell velocities (when a footprint appears):
        the mean of the two columns' layer velocities, interpolated to the face's levels."""
        g = self.g
        nz = self.nz
        u = np.zeros((self.n, nz + 1))
        for q in range(self.n):
            j = self.fj[q] + NG
            vals = []
            for i in (self.iL[q], self.iR[q]):
                ii = i + NG
                prof = U[:, j, ii] / D[j, ii]
                vals.append(np.interp(g.sigf, g.sigc, prof))
            u[q] = 0.5 * (vals[0] + vals[1])
        return u

    # ---- moving floe sides -----------------------------------------------------------------

    def wall_fluxes(self, D, h, side):
        """The flux (m^2/s, +x) the moving wall part of each floe side pushes into the open
        column: [(face, open cell, sigma_open, z0, z1, u0, u1)] with the wall z0 (the floe
        bottom) .. z1 = 0 (the still-water level) and its normal velocity u0 + u1 z (m/s;
        ``side`` (ny, nx, 2) per covered column, the body's horizontal velocity on its sides).
        Linearised body condition (as the linear radiation problem): the sides stay at the
        footprint's faces and the wall reaches the still-water level on both, so that a
        rigid body's sides push as much water as they draw. sigma_open = +1 when the open
        column is west of the face."""
        out = []
        for q in np.nonzero(self.step)[0]:
            j = self.fj[q]
            if self.step_cov_right[q]:
                io, ic, so = self.iL[q], self.iR[q], 1.0
            else:
                io, ic, so = self.iR[q], self.iL[q], -1.0
            u0, u1 = side[j, ic]
            if u0 == 0.0 and u1 == 0.0:
                continue
            z0 = -h[j + NG, ic + NG] + D[j + NG, ic + NG]
            z1 = 0.0
            if z1 > z0:
                out.append((q, io, so, z0, z1, u0, u1))
        return out

    def wall_sources(self, walls, src):
        """Add the wall fluxes to the mass source src (ny, nx) (m/s) of the open columns
        (-sigma_open Q / dx)."""
        dx = self.g.dx
        for q, io, so, z0, z1, u0, u1 in walls:
            Q = u0 * (z1 - z0) + 0.5 * u1 * (z1 * z1 - z0 * z0)
            src[self.fj[q], io] -= so * Q / dx

    def wall_poisson(self, walls, Dn, h, rhs):
        """The open column's dual cells m get the wall flux through their own height range,
        instead of the source's share dsig_m of it (``kernels_projection`` spreads a mass
        source uniformly): rhs change in place."""
        g = self.g
        nz, nl, dx = self.nz, self.nz + 1, g.dx
        for q, io, so, z0, z1, u0, u1 in walls:
            j = self.fj[q]
            Do, ho = Dn[j + NG, io + NG], h[j + NG, io + NG]
            zb = -ho + self.bnd * Do  # the open column's dual-cell bounds
            Q = u0 * (z1 - z0) + 0.5 * u1 * (z1 * z1 - z0 * z0)
            for m in range(nz):
                a, b = max(zb[m], z0), min(zb[m + 1], z1)
                F = 0.0 if b <= a else u0 * (b - a) + 0.5 * u1 * (b * b - a * a)
                dsm = g.dsd[m]
                rhs[(j * g.nx + io) * nl + m] += -so * F / dx + so * Q * dsm / dx

    # ---- projection --------------------------------------------------------------------------

    def _levels(self, m):
        g = self.g
        nz = self.nz
        if m == 0:
            return 0.0, -1.0 / g.sigf[1], 1.0 / g.sigf[1]
        if m == nz:
            return -1.0 / g.dsig[nz - 1], 1.0 / g.dsig[nz - 1], 0.0
        cp = 1.0 / (g.sigf[m + 1] - g.sigf[m - 1])
        return -cp, 0.0, cp

    def _kernel_weights(self, m):
        """[(level, weight)] of the horizontal pressure difference in the kernel's row of
        dual cell m (``kernels_projection._level_weights``; levels 0..nz)."""
        w = kernels_projection._level_weights(m, self.nz)
        return [(m + o, wo) for o, wo in zip((-1, 0, 1), w) if wo != 0.0]

    def poisson_terms(self, u, Dn, h, Un, Wn):
        """The island's change of the lid pressure system (``kernels_projection``, -A P = rhs
        with P on nz + 1 levels per column): (the matrix change (sparse), the right side's
        change), to be added to the kernel's matrix and right side: the kernel's predictor
        fluxes and horizontal pressure differences through the island faces replaced by
        those of the face velocities (module docstring). Un must hold the island cells'
        predictor velocities (``cell_velocities`` of u*)."""
        g = self.g
        nl = self.nz + 1
        acc = _SystemChange(g.nx, nl, g.nx * g.ny * nl)
        Df = self.face_depth(Dn)
        self._aligned_terms(acc, u, Un, Df)
        for q in np.nonzero(self.step)[0]:
            self._step_face_terms(acc, q, u, Dn, h, Un, Df)
        self._slope_terms(acc, Dn, h, Un)
        self._corner_terms(acc, Dn, h)
        return acc.result()

    def _aligned_terms(self, acc, u, Un, Df):
        """The aligned faces' terms into ``acc``: the predictor flux of the face velocities
        u (m/s) instead of the kernel's (from the cell velocities Un), and the horizontal
        pressure differences of level m alone instead of the kernel's weighted mean; Df
        the faces' depths (m)."""
        g = self.g
        nz, nl, dx = self.nz, self.nz + 1, g.dx
        nx = g.nx
        rid, add = acc.rid, acc.add
        dtop = 1.0 - g.sigc[-1]
        al = np.nonzero(~self.step)[0]
        if not al.size:
            return
        jj = self.fj[al] + NG
        UL = Un[:, jj, self.iL[al] + NG]  # (nz, na)
        UR = Un[:, jj, self.iR[al] + NG]
        ker = np.empty((al.size, nl))
        ker[:, 0] = g.sigc[0] * 0.5 * (UL[0] + UR[0])
        ker[:, nz] = dtop * 0.5 * (UL[nz - 1] + UR[nz - 1])
        if nz > 1:
            ker[:, 1:nz] = 0.25 * g.dsd[None, 1:] * (UL[:-1] + UR[:-1] + UL[1:]
                                                      + UR[1:]).T
        new = Df[al, None] * self.dsl[None, :] * u[al]
        ok = np.ones((al.size, nl), bool)
        ok[:, nz] = self.cov_face[al]
        diff = np.where(ok, (new - ker) / dx, 0.0)
        for i_arr, sgn in ((self.iL[al], 1.0), (self.iR[al], -1.0)):
            base = ((self.fj[al] * nx + i_arr) * nl)[:, None] + np.arange(nl)[None, :]
            np.add.at(acc.rhs, base.ravel(), (-sgn * diff).ravel())
        # the face velocities take the gradient of level m alone (``correct``), the
        # kernel's rows the levels' weighted mean: its horizontal terms replaced
        for q in al:
            j = self.fj[q]
            mtop = nz if self.cov_face[q] else nz - 1
            for i, s in ((self.iL[q], 1.0), (self.iR[q], -1.0)):
                for m in range(mtop + 1):
                    fac = s * self.dsl[m] * Df[q] / dx
                    for lev, w in self._kernel_weights(m):
                        dw = (1.0 if lev == m else 0.0) - w
                        if dw != 0.0:
                            add(rid(j, i, m), rid(j, self.iL[q], lev), dw * fac / dx)
                            add(rid(j, i, m), rid(j, self.iR[q], lev), -dw * fac / dx)

    def _step_face_terms(self, acc, q, u, Dn, h, Un, Df):
        """The terms of floe side q into ``acc``: the kernel's predictor flux and pressure
        coupling of the two columns (by sigma index, at their mean depth) removed, and the
        Galerkin coupling of the face velocities u (m/s) added (module docstring); Df the
        faces' depths (m)."""
        g = self.g
        nz, nl, dx = self.nz, self.nz + 1, g.dx
        rid, add, addr = acc.rid, acc.add, acc.addr
        dtop = 1.0 - g.sigc[-1]
        j = self.fj[q]
        jj = j + NG
        iL, iR = self.iL[q], self.iR[q]
        UL, UR = Un[:, jj, iL + NG], Un[:, jj, iR + NG]
        # the kernel's predictor flux of dual cell m at this face (from cell velocities)
        def fst_ker(m):
            if m == 0:
                return g.sigc[0] * 0.5 * (UL[0] + UR[0])
            if m == nz:
                return dtop * 0.5 * (UL[nz - 1] + UR[nz - 1])
            return 0.25 * g.dsd[m] * (UL[m - 1] + UR[m - 1] + UL[m] + UR[m])
        # floe side: remove the kernel's terms (sigma-index coupling, mean depth)
        df = 0.5 * (Dn[jj, iL + NG] + Dn[jj, iR + NG])
        for i, s in ((iL, 1.0), (iR, -1.0)):
            mtop = nz if self.cov[j, i] else nz - 1
            for m in range(mtop + 1):
                dsm = dtop if m == nz else g.dsd[m]
                fac = s * dsm * df / dx
                r = rid(j, i, m)
                addr(r, s * fst_ker(m) / dx)
                for lev, w in self._kernel_weights(m):
                    add(r, rid(j, iL, lev), -w * fac / dx)
                    add(r, rid(j, iR, lev), w * fac / dx)
        # and add the Galerkin coupling (module docstring)
        C, R, io, fac = self._step_weights(Dn, h, q)
        ic = iR if io == iL else iL
        delta = Df[q] * self.dsl  # heights of the face's dual cells (m)
        sides = {}
        sides[ic] = (np.eye(nl) * delta[None, :], nl)  # covered: aligned, levels 0..nz
        sides[io] = (C, nz)  # open: levels 0..nz-1 (P = 0 at the surface)
        sgn = {iL: (1.0, -1.0), iR: (-1.0, 1.0)}  # (s: outflow sign, sigma: gradient)
        for X, (CX, nX) in sides.items():
            sX = sgn[X][0]
            for m in range(nX):
                r = rid(j, X, m)
                addr(r, -sX * float(CX[m] @ u[q]) / dx)
                for Y, (CY, nY) in sides.items():
                    sigY = sgn[Y][1]
                    w = (CX[m][None, :] * CY[:nY] * fac[None, :]
                         / delta[None, :]).sum(axis=1)
                    for mp in range(nY):
                        if w[mp] != 0.0:
                            add(r, rid(j, Y, mp), -sX * sigY * w[mp] / dx ** 2)

    def _slope_terms(self, acc, Dn, h, Un):
        """The one-sided sigma slope of the step columns (``_step_slopes``) into ``acc``: the
        change of their dual cells' vertical fluxes from the kernel's central slope (their
        predictor part from the cell velocities Un (m/s), and the pressure coupling)."""
        g = self.g
        nz, dx = self.nz, g.dx
        rid, add, addr = acc.rid, acc.add, acc.addr
        for j, i in self.slope_cells:
            jj, ii = j + NG, i + NG
            Dc = Dn[jj, ii]
            dx_old = (Dn[jj, ii + 1] - Dn[jj, ii - 1]) / (2.0 * dx)
            hx, dx_new = self._step_slopes(Dn, h, j, i)
            covered = self.cov[j, i]
            mtop = nz if covered else nz - 1
            for m in range(mtop + 1):
                r = rid(j, i, m)
                for face in range(2):
                    if face == 0:
                        if covered and m == nz:
                            continue
                        kc, sb = m, 1.0
                    else:
                        if m == 0:
                            continue
                        kc, sb = m - 1, -1.0
                    zo = hx - g.sigc[kc] * dx_old
                    zn = hx - g.sigc[kc] * dx_new
                    addr(r, -sb * (zn - zo) * Un[kc, jj, ii] / Dc)
                    dc1 = sb * ((1.0 + zn * zn) - (1.0 + zo * zo)) / (g.dsig[kc] * Dc)
                    add(r, rid(j, i, kc), dc1)
                    add(r, rid(j, i, kc + 1), -dc1)
                    dgx = sb * (zn - zo) / (4.0 * dx)
                    for lev in (kc, kc + 1):
                        add(r, rid(j, i + 1, lev), -dgx)
                        add(r, rid(j, i - 1, lev), dgx)

    def _corner_terms(self, acc, Dn, h):
        """The vertical fluxes next to the corners (``corner_layers``) into ``acc``: f - 1
        times the kernel's conductance."""
        g = self.g
        nz = self.nz
        rid, add = acc.rid, acc.add
        for j, i, k, f, zx in self.corner_layers(Dn, h):
            Dc = Dn[j + NG, i + NG]
            c1 = (f - 1.0) * (1.0 + zx * zx) / (g.dsig[k] * Dc)
            covered = self.cov[j, i]
            for m, sb in ((k, 1.0), (k + 1, -1.0)):
                if m == nz and not covered:
                    continue  # the open column's surface row: P = 0
                add(rid(j, i, m), rid(j, i, k), sb * c1)
                add(rid(j, i, m), rid(j, i, k + 1), -sb * c1)

    def correct(self, u, Dn, h, P):
        """Face velocities after the projection: u - (the gradient the matrix holds)."""
        g = self.g
        nz, nl, dx = self.nz, self.nz + 1, g.dx
        nx = g.nx
        Pl = P.reshape(g.ny, nx, nl)
        out = u.copy()
        Df = self.face_depth(Dn)
        al = np.nonzero(~self.step)[0]
        if al.size:
            jj = self.fj[al] + NG
            PL = Pl[self.fj[al], self.iL[al]]  # (na, nl)
            PR = Pl[self.fj[al], self.iR[al]]
            gD = (Dn[jj, self.iR[al] + NG] - Dn[jj, self.iL[al] + NG]) / dx
            gh = (h[jj, self.iR[al] + NG] - h[jj, self.iL[al] + NG]) / dx
            Ps = PL + PR
            vs = np.zeros_like(Ps)
            for m in range(nl):
                cm, c0, cp = self._levels(m)
                vs[:, m] = c0 * Ps[:, m]
                if m >= 1:
                    vs[:, m] += cm * Ps[:, m - 1]
                if m + 1 < nl:
                    vs[:, m] += cp * Ps[:, m + 1]
            sxf = (gh[:, None] - g.sigf[None, :] * gD[:, None]) / Df[al, None]
            out[al] -= (PR - PL) / dx + 0.5 * sxf * vs
        for q in np.nonzero(self.step)[0]:
            j = self.fj[q]
            jj = j + NG
            iL, iR = self.iL[q], self.iR[q]
            C, R, io, fac = self._step_weights(Dn, h, q)
            delta = Df[q] * self.dsl
            Po = Pl[j, io].copy()
            Po[nz] = 0.0
            pio = (C.T @ Po) / delta  # the open column's pressure seen by each face cell
            ic = iR if io == iL else iL
            pic = Pl[j, ic]
            if io == iL:
                out[q] -= fac * (pic - pio) / dx
            else:
                out[q] -= fac * (pio - pic) / dx
        return out
