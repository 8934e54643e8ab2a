"""Scattering of regular waves by a freely floating rigid rectangular floe (2-D: surge, heave,
pitch).

Linear potential flow as in `fixed_block` (Mei & Black 1969, J. Fluid Mech. 38, 499-511; Mei,
Stiassnie & Yue 2005, "Theory and Applications of Ocean Surface Waves", for the fixed body
and its motions): depth h (m), time factor e^{-i omega t}, z up from the still
water line. The floe is a rectangle of length L (m) and thickness t (m) of density rho_i,
uniform in y, over 0 < x < L, floating freely at its draft d = t rho_i / rho_w (or a draft the
caller gives, d = 0 for the thin-plate rigid floe). Its motions are surge xi_1 and heave xi_3
of the centre of mass G = (L/2, z_G), z_G = t/2 - d, and pitch xi_5 about G (a point (x, z) of
the floe moves by (xi_1 + (z - z_G) xi_5, xi_3 - (x - L/2) xi_5)).

Matched eigenfunction expansions, three regions: open water x < 0 and x > L (the orthonormal
depth modes Z_n of `dispersion.depth_modes`, n < M, each written e^{-+i k_n x} from the face it
leaves), and the water under the floe (depth c = h - d) with the Neumann modes G_m of
`dispersion.gap_overlaps` times e^{-lam_m x}, e^{lam_m (x - L)} (lam_m = m pi / c; the m = 0
mode constant plus linear in x), plus particular solutions for the moving bottom
(dphi/dz = U_3 - (x - L/2) U_5 on z = -d, U_j the velocities): phi_3 = (s^2 - x'^2) / (2 c) and
phi_5 = (x'^3 - 3 x' s^2) / (6 c) with s = z + h, x' = x - L/2 (harmonic, dphi/ds = 0 on the
bed). As in `fixed_block`, phi is continuous on the gap (projected on G_m) and dphi/dx is
continuous on the full depth (projected on Z_n), equal to the wall velocity U_1 + (z - z_G)
U_5 on the floe's ends. Equations of motion of the floating body (e.g. Mei et al. 2005):

    (-omega^2 M_jk + C_jk) xi_k = F_j = -i omega rho_w int phi n_j dS,   j, k in {1, 3, 5},

M = diag(m, m, I_G) (m = rho_i t L per unit width, I_G = m (L^2 + t^2) / 12 for d > 0 and
m L^2 / 12 for the thin plate), C_33 = rho_w g L, C_55 = rho_w g (L^3 / 12 + L d (z_B - z_G)),
z_B = -d / 2 (the metacentric stiffness about G), n_j the generalised normals out of the floe.

All regions and the equations are solved together (one dense system per frequency); the
result is the generalised scattering matrix in the same form as
`elastic_plate.scattering_matrix`, so that `floe_row` can cascade floes of either kind. Energy
is conserved to round-off for any truncation (tests); the number of gap modes follows
(h - d) / h as in `fixed_block`. With d = 0 the floe is the rigid limit of the thin elastic
plate (no surge, pitch inertia m L^2 / 12), which `elastic_plate` approaches as E grows.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from wave_solver.analytic.dispersion import depth_modes, gap_overlaps, mode_moments

__all__ = ["RigidFloe", "scattering_matrix", "reflection_transmission", "DEFAULT_MODES"]

DEFAULT_MODES = 80


class RigidFloe:
    """A rigid floe: length L (m), thickness t (m), density rho_i (kg/m^3) and draft (m;
    default floating, t rho_i / rho_w; 0 for the thin-plate rigid floe)."""

    def __init__(self, length: float, thickness: float, rho_i: float = 922.0,
                 draft: float | None = None):
        for name, v in (("length", length), ("thickness", thickness), ("rho_i", rho_i)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"rigid floe {name} must be finite and > 0, got {v!r}")
        if draft is not None and not (np.isfinite(draft) and draft >= 0):
            raise ValueError(f"rigid floe draft must be finite and >= 0 m, got {draft!r}")
        self.length, self.thickness, self.rho_i = float(length), float(thickness), float(rho_i)
        self._draft = None if draft is None else float(draft)

    def draft(self, rho_w: float = 1025.0) -> float:
        return self.thickness * self.rho_i / rho_w if self._draft is None else self._draft

    def __repr__(self):
        return (f"RigidFloe(length={self.length}, thickness={self.thickness}, "
                f"rho_i={self.rho_i}, draft={self._draft})")


class _Gap(NamedTuple):
    """The water under the floe (depth c, m): its Mg Neumann modes G_m and their integrals."""
    c: float
    Mg: int
    lam: np.ndarray       # m pi / c (1/m)
    eg: np.ndarray        # e^{-lam L}
    gnorm: np.ndarray     # normalisation of G_m (m^-1/2)
    Gc: np.ndarray        # G_m(c), on the floe's bottom
    ones_g: np.ndarray    # int_0^c G_m ds
    s2_g: np.ndarray      # int_0^c G_m s^2 ds
    Cg: np.ndarray        # (Mg, M) int_0^c G_m Z_n ds
    gap_mom: np.ndarray   # (3, M) int_0^c s^p Z_n ds
    wall_mom: np.ndarray  # (3, M) int_c^h s^p Z_n ds (zeros for the thin floe)


class _Layout(NamedTuple):
    """Column offsets of the unknowns A (M), B (M), P (Mg), Q (Mg), U (nd) and the heave and
    pitch positions among the motions."""
    iA: int
    iB: int
    iP: int
    iQ: int
    iU: int
    j3: int
    j5: int


def _gap_basis(k0, kn, kw, h: float, c: float, L: float, M: int, wall: bool) -> _Gap:
    """Gap modes and overlaps for the water of depth c (m) under a floe of length L (m)."""
    Mg = max(2, int(round(M * c / h)))
    Cg = gap_overlaps(k0, kn, h, c, Mg)
    lam = np.arange(Mg) * np.pi / c
    eg = np.exp(-lam * L)
    gnorm = np.where(np.arange(Mg) == 0, 1.0 / math.sqrt(c), math.sqrt(2.0 / c))
    Gc = gnorm * (-1.0) ** np.arange(Mg)
    ones_g = np.zeros(Mg)
    ones_g[0] = math.sqrt(c)
    s2_g = np.empty(Mg)
    s2_g[0] = c ** 2.5 / 3.0
    s2_g[1:] = gnorm[1:] * 2.0 * c * (-1.0) ** np.arange(1, Mg) / lam[1:] ** 2
    gap_mom = mode_moments(kw, h, 0.0, c)
    wall_mom = mode_moments(kw, h, c, h) if wall else np.zeros((3, M))
    return _Gap(c, Mg, lam, eg, gnorm, Gc, ones_g, s2_g, Cg, gap_mom, wall_mom)


def _body_matrices(floe: RigidFloe, d: float, zG: float, nd: int, j3: int, j5: int,
                   wall: bool, rho_w: float, g: float):
    """Mass (kg/m, kg m) and hydrostatic stiffness (N/m^2, N) matrices of the nd motions."""
    L, t = floe.length, floe.thickness
    mass = floe.rho_i * t * L
    inertia = mass * (L * L + (t * t if wall else 0.0)) / 12.0
    Mm = np.diag([mass] * (nd - 1) + [inertia])
    Cm = np.zeros((nd, nd))
    Cm[j3, j3] = rho_w * g * L
    Cm[j5, j5] = rho_w * g * (L ** 3 / 12.0 + L * d * (-0.5 * d - zG))
    return Mm, Cm


def _face_rows(K, rhs, r: int, sign: float, iw: int, inc_cols, gap: _Gap, lay: _Layout,
               ikw, b: float, h: float, zG: float, wall: bool) -> int:
    """Fill the matching rows of one face (sign -1 left, +1 right; x' = sign b) from row r:
    phi continuity on the gap (on G_m), then phi_x continuity on the full depth (on Z_n).
    Returns the next free row."""
    # gap traces (sign = -1 left, +1 right; x' = sign b):
    #   value on G_m:  m=0: P0 + sign Q0;  m>=1: left P + Q e, right P e + Q
    #   x-derivative on G_m: m=0: Q0 / b;  m>=1: left lam (-P + Q e), right lam (-P e + Q)
    #   particular value on G_m: U3 (s2_g - b^2 ones_g) / 2c + U5 sign b (b^2 ones_g - 3 s2_g)/6c
    #   particular x-derivative on Z_n: U3 (-sign b / c) mom0 + U5 (b^2 mom0 - mom2) / 2c
    Mg, M, c, eg, lam, Cg = gap.Mg, ikw.size, gap.c, gap.eg, gap.lam, gap.Cg
    iP, iQ, iU, j3, j5 = lay.iP, lay.iQ, lay.iU, lay.j3, lay.j5
    # phi continuity on the gap, projected on G_m: sum_n (out_n + inc_n) C[m, n] = gap
    K[r:r + Mg, iw:iw + M] = Cg
    rhs[r:r + Mg, inc_cols] = -Cg
    vp = np.ones(Mg)
    vq = np.where(np.arange(Mg) == 0, sign, 1.0)
    if sign < 0:
        vq[1:] = eg[1:]
    else:
        vp[1:] = eg[1:]
    K[r:r + Mg, iP:iP + Mg] = -np.diag(vp)
    K[r:r + Mg, iQ:iQ + Mg] = -np.diag(vq)
    K[r:r + Mg, iU + j3] = -(gap.s2_g - b * b * gap.ones_g) / (2.0 * c)
    K[r:r + Mg, iU + j5] = -sign * b * (b * b * gap.ones_g - 3.0 * gap.s2_g) / (6.0 * c)
    r += Mg
    # phi_x continuity on the full depth, projected on Z_n
    # water: left ik (inc - out), right ik (out - inc)
    K[r:r + M, iw:iw + M] = np.diag(ikw) * (1.0 if sign > 0 else -1.0)
    rhs[r:r + M, inc_cols] = np.diag(ikw) * (1.0 if sign > 0 else -1.0)
    dp = np.zeros(Mg)
    dq = np.zeros(Mg)
    dq[0] = 1.0 / b
    if sign < 0:
        dp[1:], dq[1:] = -lam[1:], lam[1:] * eg[1:]
    else:
        dp[1:], dq[1:] = -lam[1:] * eg[1:], lam[1:]
    K[r:r + M, iP:iP + Mg] = -(Cg * dp[:, None]).T
    K[r:r + M, iQ:iQ + Mg] = -(Cg * dq[:, None]).T
    K[r:r + M, iU + j3] = -(-sign * b / c) * gap.gap_mom[0]
    K[r:r + M, iU + j5] = -(b * b * gap.gap_mom[0] - gap.gap_mom[2]) / (2.0 * c)
    if wall:
        K[r:r + M, iU + 0] -= gap.wall_mom[0]
        K[r:r + M, iU + j5] -= gap.wall_mom[1] - (h + zG) * gap.wall_mom[0]
    return r + M


def _motion_rows(K, rhs, r: int, omega: float, Kd, gap: _Gap, lay: _Layout, M: int,
                 L: float, b: float, h: float, zG: float, wall: bool) -> None:
    """Fill the equations of motion from row r: (K_jk / rho_w) (i / omega) U_k
    + i omega int phi n_j dS = 0, Kd = (-omega^2 M + C) / rho_w (kg/m^3 per unit width)."""
    Mg, c, eg, lam, Gc = gap.Mg, gap.c, gap.eg, gap.lam, gap.Gc
    iA, iB, iP, iQ, iU, j3, j5 = lay
    nd = Kd.shape[0]
    K[r:r + nd, iU:iU + nd] = Kd * (1j / omega)
    io = 1j * omega
    # bottom s = c: n3 = -1, n5 = x'; phi_g(x, c)
    mexp = np.zeros(Mg)
    mexp[0] = L
    mexp[1:] = (1.0 - eg[1:]) / lam[1:]                  # int e^{-lam x}, int e^{lam (x-L)}
    I1 = np.zeros(Mg)
    l1 = lam[1:]
    I1[1:] = (1.0 - eg[1:]) / l1 ** 2 - L * eg[1:] / l1 - b * (1.0 - eg[1:]) / l1
    row3, row5 = r + j3, r + j5
    K[row3, iP:iP + Mg] += -io * Gc * mexp
    K[row3, iQ + 1:iQ + Mg] += -io * Gc[1:] * mexp[1:]
    K[row3, iU + j3] += -io * (b * c - b ** 3 / (3.0 * c))
    K[row5, iP + 1:iP + Mg] += io * Gc[1:] * I1[1:]
    K[row5, iQ + 1:iQ + Mg] += -io * Gc[1:] * I1[1:]
    K[row5, iQ] += io * Gc[0] * 2.0 * b * b / 3.0
    K[row5, iU + j5] += io * (2.0 * b ** 5 / 5.0 - 2.0 * b ** 3 * c * c) / (6.0 * c)
    if wall:
        # walls: left n1 = -1, n5 = -(s - h - zG), phi = sum (A + I) Z; right with + signs
        wall_mom = gap.wall_mom
        w5 = wall_mom[1] - (h + zG) * wall_mom[0]
        for sign, iw, inc_cols in ((-1.0, iA, slice(0, M)), (1.0, iB, slice(M, 2 * M))):
            K[r + 0, iw:iw + M] += io * sign * wall_mom[0]
            rhs[r + 0, inc_cols] -= io * sign * wall_mom[0]
            K[row5, iw:iw + M] += io * sign * w5
            rhs[row5, inc_cols] -= io * sign * w5


def _scaled_solve(K, rhs):
    """Solve K x = rhs with every row scaled by its largest coefficient."""
    scale = 1.0 / np.maximum(np.max(np.abs(K), axis=1), 1e-300)
    return np.linalg.solve(K * scale[:, None], rhs * scale[:, None])


def scattering_matrix(omega: float, h: float, floe: RigidFloe, n_modes: int = DEFAULT_MODES,
                      rho_w: float = 1025.0, g: float = 9.81, motions: bool = False):
    """Generalised scattering matrix S (2M x 2M, M = n_modes) of a freely floating rigid floe.

    Conventions as `elastic_plate.scattering_matrix`: orthonormal open-water modes, incoming
    [left, right] normalised at the face they arrive at (x = 0, x = L), outgoing [left, right]
    at the face they leave, out = S @ inc. With ``motions`` also returns the (ndof, 2M)
    complex displacement amplitudes (m, rad) per unit incoming mode amplitude (m^2/s of the
    potential; multiply by -i omega / g for per metre of surface elevation of a propagating
    mode normalised to 1 at the surface) and the list of the motions' names.
    """
    if not (np.isfinite(omega) and omega > 0 and np.isfinite(h) and h > 0):
        raise ValueError(f"omega and h must be finite and > 0, got {omega!r}, {h!r}")
    if int(n_modes) != n_modes or n_modes < 2:
        raise ValueError(f"n_modes must be an integer >= 2, got {n_modes!r}")
    d = floe.draft(rho_w)
    if not d < h:
        raise ValueError(f"floe draft {d!r} m must be below the depth h = {h!r} m")
    M = int(n_modes)
    L, t = floe.length, floe.thickness
    b = 0.5 * L
    k0, kn = depth_modes(omega, h, M, g)
    kw = np.concatenate([[k0], 1j * kn]).astype(np.complex128)
    wall = d > 0
    gap = _gap_basis(k0, kn, kw, h, h - d, L, M, wall)
    zG = 0.5 * t - d if wall else 0.0
    # motions: names and generalised wall velocity V_x(s) = U1 + (s - h - zG) U5
    dofs = ["surge", "heave", "pitch"] if wall else ["heave", "pitch"]
    nd = len(dofs)
    Mg = gap.Mg
    lay = _Layout(0, M, 2 * M, 2 * M + Mg, 2 * M + 2 * Mg, dofs.index("heave"),
                  dofs.index("pitch"))
    Mm, Cm = _body_matrices(floe, d, zG, nd, lay.j3, lay.j5, wall, rho_w, g)
    n = lay.iU + nd
    K = np.zeros((n, n), dtype=np.complex128)
    rhs = np.zeros((n, 2 * M), dtype=np.complex128)
    ikw = 1j * kw
    r = 0
    for sign, iw, inc_cols in ((-1.0, lay.iA, slice(0, M)), (1.0, lay.iB, slice(M, 2 * M))):
        r = _face_rows(K, rhs, r, sign, iw, inc_cols, gap, lay, ikw, b, h, zG, wall)
    Kd = (-omega ** 2 * Mm + Cm) / rho_w
    _motion_rows(K, rhs, r, omega, Kd, gap, lay, M, L, b, h, zG, wall)
    assert r + nd == n
    sol = _scaled_solve(K, rhs)
    S = sol[:2 * M]
    if motions:
        return S, sol[lay.iU:lay.iU + nd] * (1j / omega), dofs
    return S


def reflection_transmission(omega: float, h: float, floe: RigidFloe,
                            n_modes: int = DEFAULT_MODES, rho_w: float = 1025.0,
                            g: float = 9.81):
    """Complex (R, T) of the propagating wave incident from the left, R referred to the floe's
    left end and T to its right end; |R|^2 + |T|^2 = 1 (amplitude coefficients)."""
    S = scattering_matrix(omega, h, floe, n_modes, rho_w, g)
    M = S.shape[0] // 2
    return complex(S[0, 0]), complex(S[M, 0])
