"""Soft contact between rigid floes and with walls: the contact model of the `rigid` backend.

Geometry. A floe is a vertical slab: a convex polygon (a box is a 4-gon) or a disc in plan, of
thickness t, spanning z_c - t/2 .. z_c + t/2 about its centre of mass height z_c. Its plan
shape is the mid-plane polygon projected on the horizontal (tilt only foreshortens it; a disc
keeps its radius); the vertical extent ignores tilt. Two floes touch where their plans overlap
and their vertical extents overlap by h_c > 0. The plan overlap gives the normal n (horizontal)
and the depth delta by the separating-axis test (polygons: the edge normal of least
penetration, then the incident edge of the other polygon clipped to the reference edge, as in
rigid-body engines, e.g. Ericson 2005, "Real-Time Collision Detection", ch. 5); the one or two
clipped points of depth d_k act together as one contact of depth sum d_k^2 / sum d_k at their
d^2-weighted mean, so that the force changes continuously as a point enters or leaves. The
contact point is halfway through the overlap, at the middle of the vertical overlap. Walls are
vertical planes at the grid's edges.

Vertical contact (rafting). The separating-axis test is taken in 3-D over the two candidate
axes of slabs: the plan normal (depth delta) and the vertical (depth h_c). Where h_c < delta
(the floes overlap more in plan than vertically: one rides on the other) the vertical is the
axis of least penetration and the contact is vertical: normal +-z from the lower floe's centre
to the upper's (by z_c), depth h_c, at the middle of the plan overlap (the middle of both
shapes' common extent along the plan normal, at the plan contact point across it) and of the
vertical overlap (between the lower floe's top and the upper floe's bottom). Otherwise the
contact is the horizontal one above. Walls stay horizontal.

Force law (linear spring-dashpot with Coulomb friction, Cundall & Strack 1979, Geotechnique
29: 47-65; used for wave-driven floe collisions by Shen & Ackley 1991, Ann. Glaciol. 15, and
for pancake ice in waves by Hopkins & Shen 2001, Ann. Glaciol. 33):

    normal     F_n = k delta - gamma_n v_n,  k = E h_c,  gamma_n = 2 zeta sqrt(k m_eff)
    tangential F_t = -min(gamma_t |v_t|, mu max(F_n, 0)) v_t / |v_t|,  gamma_t = sqrt(k m_eff)

with v_n, v_t the normal and tangential parts of the relative velocity at the contact point
(translation and rotation of both floes), m_eff = m_a m_b / (m_a + m_b) (a wall: the floe's
mass), E (Pa) the ice's Young's modulus at the contact: the stiffness of an elastic slab
pressed over a contact of its own height h_c (the line-contact scaling of Johnson 1985,
"Contact Mechanics", section 5.6, order-one and logarithmic factors left out). A head-on
collision is then a damped oscillator over half its period: the normal restitution coefficient
is e = exp(-pi zeta / sqrt(1 - zeta^2)) (e.g. Schaefer, Dippel & Wolf 1996, J. Phys. I France
6: 5-20), independent of the impact speed since F_n is not clipped at zero (the dashpot may
pull briefly at the end of a contact), so zeta = -ln e / sqrt(pi^2 + ln^2 e) sets e. Friction
is the history-free, viscously regularised Coulomb law (Haff & Werner 1986, Powder Technol.
48: 239-245): sliding contacts carry mu F_n exactly. Equal and opposite forces act at one point,
so linear and angular momentum are conserved.

A vertical contact takes the same law along z with k = E min(delta, t_a, t_b) and depth h_c:
the force's magnitude E h_c delta, and the stored energy, are continuous where the axis
switches (h_c = delta); the cap at the thinner thickness keeps k below the E t that the stable
substep assumes, and k does not change with the vertical depth, so a vertical contact alone
is conservative. Friction then acts in the plan (v_t the relative velocity's horizontal part).

Stable substep: the contact period 2 pi sqrt(m / k) with k = E t and m the smallest effective
mass a contact of the floe can see, including the rotation it causes (``contact_period``). A
horizontal contact has k = E h_c <= E t; a vertical one k <= E min(t_a, t_b), but its
effective mass at a plan offset (x, y) tilts the floe (1/m + y^2 / I_x + x^2 / I_y), down
to 4/7 of the horizontal bound at a thin box's corner (3/5 at a thin disc's rim): its period
is then at least 3/4 of the bound, so a vertical collision takes about seven substeps or more
at the default fraction, far inside leapfrog's stability (dt < period / pi).

Broad phase: sweep and prune (sort the plan bounding boxes along one axis, keep the pairs
whose intervals overlap on both axes) over boxes grown by a skin, reused until some floe has
moved half the skin (a Verlet list, Verlet 1967); then a bounding-circle test. ``all_pairs``
is the brute-force reference it is checked and benchmarked against.

Periodic axes (``periods``: a plan axis of period L, m): a pair touches through its minimum
image (Allen & Tildesley 1987, "Computer Simulation of Liquids", section 1.5.2), the partner
b shifted by a whole number of periods to lie within L / 2 of a along the axis; that image is
unique for touching floes when L >= 2 (r_a + r_b) for their bounding radii r. The sweep runs
over the floes wrapped into the period and ghost copies, shifted by +-L, of those whose grown
box reaches within the largest grown half-size of an end; a ghost pair is kept as the pair of
the two real floes. The list holds pairs only (the image is found at each evaluation), so it
stays valid when a floe is wrapped, and the moves that trigger a rebuild are measured by their
minimum image too. The narrow phase and the force law work on a and the image of b; b's torque
arm is taken about its image's centre, so the forces stay equal and opposite at one point.

Kept in one module (about 650 lines): the geometry, the broad phase and the force law of one
contact model, which the rigid backend and its tests use together.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coupler.config import param
from coupler.errors import SimulationError

#: wall names and their (axis, outward sign) at the grid's edges
WALLS = {"xlo": (0, -1.0), "xhi": (0, 1.0), "ylo": (1, -1.0), "yhi": (1, 1.0)}

#: Verlet skin of the broad phase, as a fraction of the smallest floe's plan radius
SKIN_FRACTION = 0.25


def damping_ratio(e: float) -> float:
    """Damping ratio zeta of the linear spring-dashpot whose normal restitution is e:
    -ln e / sqrt(pi^2 + ln^2 e) (0 for e = 1)."""
    if not 0.0 < e <= 1.0:
        raise ValueError(f"restitution must be in (0, 1], got {e}")
    le = math.log(e)
    return -le / math.sqrt(math.pi ** 2 + le * le)


def restitution(zeta: float) -> float:
    """Normal restitution exp(-pi zeta / sqrt(1 - zeta^2)) of damping ratio zeta < 1."""
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))


def walls_param():
    """The ``walls`` scene key of a backend: names of the grid's edges that are walls."""
    return param([], doc="Rigid walls at the grid's edges that floes cannot cross: any of "
                 "xlo, xhi, ylo, yhi.")


def check_walls(scene, key: str, walls) -> None:
    """Scene check of a backend's ``walls`` list: known names, and a [grid] to stand on."""
    for i, w in enumerate(walls):
        if w not in WALLS:
            raise scene.error(f"{key}.{i}", "unknown wall", w, "one of " + ", ".join(WALLS))
    if walls and scene.grid is None:
        raise scene.error(key, "walls need a [grid] table (they stand at its edges)", walls,
                          "a scene with [grid]")


def wall_positions(grid, walls) -> dict[str, float]:
    """{name: coordinate (m)} of the named walls at the edges of ``grid`` (``GridParams``)."""
    edge = {"xlo": grid.x0, "xhi": grid.x1, "ylo": grid.y0, "yhi": grid.y1}
    return {w: float(edge[w]) for w in walls}


def slab_inertia(shape: str, mass: float, t: float, length=None, width=None, radius=None):
    """Principal moments of inertia (kg m^2) about x, y, z of a uniform box (length along x,
    width along y) or disc of thickness t."""
    if shape == "box":
        return np.array([mass / 12 * (width ** 2 + t * t), mass / 12 * (length ** 2 + t * t),
                         mass / 12 * (length ** 2 + width ** 2)])
    i_h = mass * (3 * radius ** 2 + t * t) / 12
    return np.array([i_h, i_h, mass * radius ** 2 / 2])


def contact_period(modulus: float, thickness: float, mass: float, inertia, plan_radius: float,
                   pair: bool = True) -> float:
    """Lower bound (s) of the period 2 pi sqrt(m_c / k) of a contact of this floe, k = E t:
    m_c is the effective mass at a contact point up to ``plan_radius`` (m) from the axis and
    t / 2 off the centre height, 1 / m_c = 1/m + R^2 / I_z + (t/2)^2 / min(I_x, I_y) (a
    horizontal impulse there), halved for a contact with another floe (``pair``: its partner's
    k and 1/m_c are no larger than those of the floe with the larger t / m_c)."""
    ix, iy, iz = inertia
    inv = 1.0 / mass + plan_radius ** 2 / iz + (0.5 * thickness) ** 2 / min(ix, iy)
    m_c = 1.0 / inv / (2.0 if pair else 1.0)
    return 2 * math.pi * math.sqrt(m_c / (modulus * thickness))


# ------------------------------------------------------------------------------ broad phase


def all_pairs(n: int) -> np.ndarray:
    """Every pair (i < j) of n floes, (n (n-1) / 2, 2): the brute-force broad phase."""
    i, j = np.triu_indices(n, 1)
    return np.column_stack([i, j]).astype(np.int64)


def minimum_image(d: np.ndarray, periods) -> np.ndarray:
    """Shift (same shape as ``d``, m) that takes the plan separations ``d`` (n, 2) m to their
    minimum image along each periodic axis of ``periods`` [(axis, lo, L)]: -L round(d / L)."""
    sh = np.zeros_like(d)
    for axis, _, length in periods:
        sh[:, axis] = -length * np.round(d[:, axis] / length)
    return sh


def wrap(c: np.ndarray, lo: float, length: float) -> np.ndarray:
    """Coordinates ``c`` (m) mapped into the period lo .. lo + L: lo + mod(c - lo, L), where
    round-off at the top end gives lo (non-finite values stay non-finite)."""
    w = lo + np.mod(c - lo, length)
    return np.where(w - lo >= length, lo, w)


def wrap_points(pts: np.ndarray, periods) -> np.ndarray:
    """Points (n, >= 2) m with their coordinate on each periodic axis of ``periods``
    [(axis, lo, L)] mapped into the period (``wrap``): a copy, or ``pts`` itself without
    periodic axes."""
    if not periods:
        return pts
    out = pts.copy()
    for axis, lo, length in periods:
        out[:, axis] = wrap(pts[:, axis], lo, length)
    return out


def periodic_sweep_pairs(xy: np.ndarray, g: np.ndarray, periods) -> np.ndarray:
    """Pairs (i < j, lexicographic) of floes at plan centres ``xy`` (n, 2) m whose boxes of
    half-size ``g`` (n,) m overlap in some periodic image (``periods`` [(axis, lo, L)]):
    ``sweep_pairs`` over the floes wrapped into the period and their ghosts."""
    n = len(xy)
    pos = wrap_points(xy, periods)
    owner = np.arange(n)
    reach = float(g.max())
    for axis, lo, length in periods:
        c = pos[:, axis]
        parts_p, parts_o = [pos], [owner]
        for sel, shift in ((c - g[owner] <= lo + reach, length),
                           (c + g[owner] >= lo + length - reach, -length)):
            ghost = pos[sel].copy()
            ghost[:, axis] += shift
            parts_p.append(ghost)
            parts_o.append(owner[sel])
        pos, owner = np.concatenate(parts_p), np.concatenate(parts_o)
    gg = g[owner][:, None]
    p = sweep_pairs(pos - gg, pos + gg)
    if len(p) == 0:
        return p
    p = np.sort(owner[p], axis=1)
    p = p[p[:, 0] != p[:, 1]]
    return np.unique(p, axis=0).astype(np.int64).reshape(-1, 2)


def sweep_pairs(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Pairs (i < j, lexicographic) whose boxes lo..hi (n, 2) overlap: sweep and prune along
    the axis of larger spread, then the other axis."""
    n = len(lo)
    if n < 2:
        return np.zeros((0, 2), np.int64)
    a = int(np.ptp(lo[:, 1]) > np.ptp(lo[:, 0]))
    b = 1 - a
    order = np.argsort(lo[:, a], kind="stable")
    los, his = lo[order, a], hi[order, a]
    end = np.searchsorted(los, his, side="right")
    cnt = np.maximum(end - np.arange(n) - 1, 0)
    total = int(cnt.sum())
    if total == 0:
        return np.zeros((0, 2), np.int64)
    k = np.repeat(np.arange(n), cnt)
    start = np.cumsum(cnt) - cnt
    m = k + 1 + np.arange(total) - np.repeat(start, cnt)
    i, j = order[k], order[m]
    keep = (lo[j, b] <= hi[i, b]) & (lo[i, b] <= hi[j, b])
    p = np.sort(np.column_stack([i[keep], j[keep]]), axis=1)
    return p[np.lexsort((p[:, 1], p[:, 0]))].astype(np.int64)


# ------------------------------------------------------------------------------ narrow phase


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross without its overhead)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _dot(a, b):
    """Dot product over the last axis (length 2) of broadcast arrays."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _edges(V):
    """Edge vectors, lengths and outward unit normals of counter-clockwise polygons (P, K, 2)."""
    E = np.roll(V, -1, axis=1) - V
    L = np.hypot(E[..., 0], E[..., 1])
    N = np.stack([E[..., 1], -E[..., 0]], axis=-1) / L[..., None]
    return E, L, N


def _face_separation(A, NA, B):
    """Largest over A's edges k of min over B's vertices of (b - a_k) . n_k, and that k."""
    d = _dot(B[:, None, :, :], NA[:, :, None, :]) - _dot(A, NA)[..., None]
    s = d.min(axis=2)
    k = s.argmax(axis=1)
    return s[np.arange(len(s)), k], k


def _extent(disc: bool, V, c, r, n):
    """Interval (lo, hi) (m) of the plan shapes along the unit vectors n (P, 2): polygons V
    (P, K, 2), or discs of centres c (P, 2) and radii r (P,) where ``disc``."""
    if disc:
        s = _dot(c, n)
        return s - r, s + r
    s = _dot(V, n[:, None, :])
    return s.min(axis=1), s.max(axis=1)


def polygon_polygon(A: np.ndarray, B: np.ndarray):
    """Contacts of convex counter-clockwise polygons A[p] and B[p] (P, K, 2), m.

    Returns (hit (P,) bool, n (P, 2) unit normal from A to B, depth (P,) m, point (P, 2) m)."""
    P, K = A.shape[:2]
    rows = np.arange(P)
    _, _, NA = _edges(A)
    _, _, NB = _edges(B)
    fA, kA = _face_separation(A, NA, B)
    fB, kB = _face_separation(B, NB, A)
    hit = (fA < 0) & (fB < 0)
    refA = fA >= fB
    sel = refA[:, None, None]
    Rv, Iv = np.where(sel, A, B), np.where(sel, B, A)
    RN, IN = np.where(sel, NA, NB), np.where(sel, NB, NA)
    kR = np.where(refA, kA, kB)
    fR = np.where(refA, fA, fB)
    n = RN[rows, kR]
    r1, r2 = Rv[rows, kR], Rv[rows, (kR + 1) % K]
    Lr = np.hypot(*(r2 - r1).T)
    t = (r2 - r1) / Lr[:, None]
    mI = _dot(IN, n[:, None, :]).argmin(axis=1)
    i1, i2 = Iv[rows, mI], Iv[rows, (mI + 1) % K]
    u1 = _dot(i1 - r1, t)
    u2 = _dot(i2 - r1, t)
    du = u2 - u1
    flat = np.abs(du) < 1e-12 * np.maximum(Lr, 1e-300)
    safe = np.where(flat, 1.0, du)
    sa, sb = -u1 / safe, (Lr - u1) / safe
    slo = np.where(flat, 0.0, np.maximum(0.0, np.minimum(sa, sb)))
    shi = np.where(flat, 1.0, np.minimum(1.0, np.maximum(sa, sb)))
    empty = (slo > shi) | (flat & ((u1 < 0) | (u1 > Lr)))
    seg = i2 - i1
    c1 = i1 + slo[:, None] * seg
    c2 = i1 + shi[:, None] * seg
    w1 = np.where(empty, 0.0, np.maximum(-_dot(c1 - r1, n), 0.0))
    w2 = np.where(empty, 0.0, np.maximum(-_dot(c2 - r1, n), 0.0))
    sw = w1 + w2
    sw2 = w1 * w1 + w2 * w2
    ok = sw > 0
    depth = np.where(ok, sw2 / np.where(ok, sw, 1.0), -fR)
    pt = np.where(ok[:, None], (w1[:, None] ** 2 * c1 + w2[:, None] ** 2 * c2)
                  / np.where(ok, sw2, 1.0)[:, None], 0.0)
    # no clipped point below the reference edge: the incident polygon's deepest vertex
    dv = _dot(Iv, n[:, None, :]) - _dot(r1, n)[:, None]
    deep = Iv[rows, dv.argmin(axis=1)]
    pt = np.where(ok[:, None], pt, deep)
    pt = pt + 0.5 * depth[:, None] * n      # halfway through the overlap
    n_ab = np.where(refA[:, None], n, -n)
    return hit, n_ab, np.where(hit, depth, 0.0), pt


def disc_disc(ca, ra, cb, rb):
    """Contacts of discs (centres (P, 2) m, radii (P,) m): (hit, n from a to b, depth,
    point)."""
    d = cb - ca
    dist = np.hypot(d[:, 0], d[:, 1])
    depth = ra + rb - dist
    hit = depth > 0
    n = np.where(dist[:, None] > 0, d / np.where(dist > 0, dist, 1.0)[:, None],
                 np.array([1.0, 0.0]))
    pt = ca + n * (ra - 0.5 * depth)[:, None]
    return hit, n, np.where(hit, depth, 0.0), pt


def polygon_disc(V, c, r):
    """Contacts of convex polygons V (P, K, 2) with discs (c (P, 2), r (P,)): (hit, n from
    the polygon to the disc, depth, point)."""
    P = len(V)
    rows = np.arange(P)
    E, L, N = _edges(V)
    rel = c[:, None, :] - V
    s = np.clip(_dot(rel, E) / (L * L), 0.0, 1.0)
    q = V + s[..., None] * E
    dv = c[:, None, :] - q
    dist = np.hypot(dv[..., 0], dv[..., 1])
    sd = _dot(rel, N)
    inside = np.all(sd <= 0, axis=1)
    ko = dist.argmin(axis=1)
    ki = sd.argmax(axis=1)
    do = dist[rows, ko]
    n_out = dv[rows, ko] / np.where(do > 0, do, 1.0)[:, None]
    n = np.where(inside[:, None], N[rows, ki], n_out)
    depth = np.where(inside, r - sd[rows, ki], r - do)
    qk = np.where(inside[:, None], c - sd[rows, ki][:, None] * N[rows, ki], q[rows, ko])
    hit = depth > 0
    pt = 0.5 * (qk + c - r[:, None] * n)
    return hit, n, np.where(hit, depth, 0.0), pt


def polygon_wall(V, axis: int, sign: float, pos: float):
    """Contacts of polygons V (P, K, 2) with the wall ``sign * x[axis] = sign * pos`` (outward
    normal m along ``axis``): (hit, n from the wall into the domain, depth, point)."""
    d = sign * (V[..., axis] - pos)
    w = np.maximum(d, 0.0)
    sw, sw2 = w.sum(axis=1), (w * w).sum(axis=1)
    hit = sw > 0
    depth = np.where(hit, sw2 / np.where(hit, sw, 1.0), 0.0)
    pt = np.einsum("pk,pkd->pd", w * w, V) / np.where(hit, sw2, 1.0)[:, None]
    n = np.zeros((len(V), 2))
    n[:, axis] = -sign
    pt = pt + 0.5 * depth[:, None] * n
    return hit, n, depth, pt


def disc_wall(c, r, axis: int, sign: float, pos: float):
    """Contacts of discs with a wall (as ``polygon_wall``)."""
    depth = sign * (c[:, axis] - pos) + r
    hit = depth > 0
    n = np.zeros((len(c), 2))
    n[:, axis] = -sign
    pt = c - n * (r - 0.5 * depth)[:, None]
    return hit, n, np.where(hit, depth, 0.0), pt


# ------------------------------------------------------------------------------ the model


@dataclass
class ContactStats:
    """Contacts active at the last evaluation, and since the counters were last reset the
    energy (J) dissipated by the contact dashpots and friction and the contacts begun (pairs
    touching at an accounting evaluation, ``dt`` > 0, that did not touch at the previous
    one)."""

    count: int = 0
    dissipated: float = 0.0
    onsets: int = 0


class Contacts:
    """Contact forces between floes and with walls (see the module docstring).

    Per floe: ``polygons`` (nf, K, 2) plan vertices (m, body frame, counter-clockwise; rows of
    discs unused), ``is_disc`` (nf,), ``radius`` (nf,) m (discs), ``bound`` (nf,) m (plan
    bounding radius), ``thickness`` (nf,) m, ``mass`` (nf,) kg; ``walls`` {name: coordinate};
    ``modulus`` E (Pa), ``restitution`` e, ``friction`` mu; ``max_overlap``: a contact deeper
    than this fraction of the thinner floe's thickness stops the run; ``names`` (scene keys,
    for messages); ``broad``: "sweep" (default) or "all" (the brute-force reference);
    ``periods``: periodic plan axes [(axis, lo, L)] (m), contacts through the minimum image.
    """

    def __init__(self, polygons, is_disc, radius, bound, thickness, mass, *, walls=None,
                 modulus: float, restitution: float, friction: float, max_overlap: float,
                 names=None, broad: str = "sweep", periods=()):
        if broad not in ("sweep", "all"):
            raise ValueError(f"broad phase must be 'sweep' or 'all', got {broad!r}")
        self.poly = np.asarray(polygons, dtype=np.float64)
        self.is_disc = np.asarray(is_disc, dtype=bool)
        self.radius = np.asarray(radius, dtype=np.float64)
        self.bound = np.asarray(bound, dtype=np.float64)
        self.t = np.asarray(thickness, dtype=np.float64)
        self.mass = np.asarray(mass, dtype=np.float64)
        self.nf = len(self.mass)
        self.walls = [(name, *WALLS[name], float(pos)) for name, pos in (walls or {}).items()]
        self.E, self.mu, self.max_overlap = float(modulus), float(friction), float(max_overlap)
        self.zeta = damping_ratio(restitution)
        self.names = list(names) if names is not None else [str(i) for i in range(self.nf)]
        self.broad = broad
        self.periods = [(int(a), float(lo), float(length)) for a, lo, length in periods]
        self.skin = SKIN_FRACTION * float(self.bound.min()) if self.nf else 0.0
        self._built = None
        self._cand = np.zeros((0, 2), np.int64)
        self.stats = ContactStats()
        self.pairs = np.zeros(0, np.int64)   # keys of the pairs touching at the last accounting

    @property
    def active(self) -> bool:
        """Whether any contact is possible (two floes or a wall)."""
        return self.nf > 1 or bool(self.walls)

    # ------------------------------------------------------------------ broad phase
    def candidates(self, xy: np.ndarray) -> np.ndarray:
        """Floe pairs (i < j) that may touch: the Verlet list of the sweep (or every pair)."""
        if self.nf < 2:
            return np.zeros((0, 2), np.int64)
        if self.broad == "all":
            return all_pairs(self.nf)
        if self._built is None or np.max(np.abs(self._moved(xy))) > 0.5 * self.skin:
            g = self.bound + 0.5 * self.skin
            if self.periods:
                self._cand = periodic_sweep_pairs(xy, g, self.periods)
            else:
                self._cand = sweep_pairs(xy - g[:, None], xy + g[:, None])
            self._built = xy.copy()
        return self._cand

    def _moved(self, xy):
        """Plan moves (m) since the list was built; on a periodic axis the minimum image, so
        that a floe wrapped into the period has not moved."""
        d = xy - self._built
        return d + minimum_image(d, self.periods) if self.periods else d

    def reset(self):
        """Forget the Verlet list (after the state jumped, e.g. a restore)."""
        self._built = None

    # ------------------------------------------------------------------ narrow phase
    def plan_polygons(self, X, R) -> np.ndarray:
        """World plan vertices (nf, K, 2) of the polygon floes: the mid-plane projected."""
        vx, vy = self.poly[..., 0], self.poly[..., 1]
        x = X[:, None, 0] + R[:, None, 0, 0] * vx + R[:, None, 0, 1] * vy
        y = X[:, None, 1] + R[:, None, 1, 0] * vx + R[:, None, 1, 1] * vy
        return np.stack([x, y], axis=-1)

    def geometry(self, X, R):
        """Every contact: (a, b, n, depth, point, k); a = -1 - w for wall w; n (P, 3) the unit
        normal from a to b (horizontal, or +-z for a vertical contact), depth (m), point (P, 3)
        m, k the spring stiffness (N/m)."""
        return self._geometry(X, R)[:6]

    def _geometry(self, X, R):
        """``geometry`` and, last, the plan shift (m) of b's image per contact (zeros without
        periodic axes): the point lies between a and b shifted by it."""
        xy = X[:, :2]
        V = self.plan_polygons(X, R) if not np.all(self.is_disc) else None
        bot, top = X[:, 2] - 0.5 * self.t, X[:, 2] + 0.5 * self.t
        out = []
        pairs = self.candidates(xy)
        if len(pairs):
            i, j = pairs[:, 0], pairs[:, 1]
            d = xy[j] - xy[i]
            shift = None
            if self.periods:
                shift = minimum_image(d, self.periods)
                d = d + shift
            near = (np.hypot(d[:, 0], d[:, 1]) < self.bound[i] + self.bound[j])
            h = np.minimum(top[i], top[j]) - np.maximum(bot[i], bot[j])
            near &= h > 0
            i, j = i[near], j[near]
            shift = shift[near] if shift is not None else None
            di, dj = self.is_disc[i], self.is_disc[j]
            for mask, kind in (((~di) & (~dj), "pp"), (di & dj, "dd"), ((~di) & dj, "pd"),
                               (di & (~dj), "dp")):
                if not np.any(mask):
                    continue
                a, b = i[mask], j[mask]
                cb, Vb = xy[b], (V[b] if V is not None else None)
                sh = np.zeros((len(a), 2)) if shift is None else shift[mask]
                if shift is not None:
                    cb = cb + sh
                    Vb = Vb + sh[:, None, :] if Vb is not None else None
                if kind == "pp":
                    hit, n, dep, pt = polygon_polygon(V[a], Vb)
                elif kind == "dd":
                    hit, n, dep, pt = disc_disc(xy[a], self.radius[a], cb, self.radius[b])
                elif kind == "pd":
                    hit, n, dep, pt = polygon_disc(V[a], cb, self.radius[b])
                else:  # disc a, polygon b: the normal from b to a, reversed
                    hit, n, dep, pt = polygon_disc(Vb, xy[a], self.radius[a])
                    n = -n
                lo_a, hi_a = _extent(kind[0] == "d", V[a] if kind[0] == "p" else None,
                                     xy[a], self.radius[a], n)
                lo_b, hi_b = _extent(kind[1] == "d", Vb, cb, self.radius[b], n)
                mid = 0.5 * (np.maximum(lo_a, lo_b) + np.minimum(hi_a, hi_b)) - _dot(pt, n)
                ptv = pt + mid[:, None] * n
                out.append((a[hit], b[hit], n[hit], dep[hit], pt[hit], sh[hit], ptv[hit]))
        self._wall_contacts(xy, V, out)
        if not out:
            z = np.zeros(0)
            return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), z,
                    np.zeros((0, 3)), z, np.zeros((0, 2)))
        a, b, n2, dep, pt, sh, ptv = (np.concatenate([o[k] for o in out]) for k in range(7))
        order = np.lexsort((b, a))      # a canonical order: the sums do not depend on history
        a, b, n2, dep, pt, sh, ptv = (v[order] for v in (a, b, n2, dep, pt, sh, ptv))
        wall = a < 0
        aa = np.where(wall, b, a)
        hi_ = np.where(wall, top[b], np.minimum(top[aa], top[b]))
        lo_ = np.where(wall, bot[b], np.maximum(bot[aa], bot[b]))
        h = hi_ - lo_
        n = np.column_stack([n2, np.zeros(len(a))])
        k = self.E * h
        vert = (~wall) & (h < dep)      # the vertical is the axis of least penetration
        if np.any(vert):
            up = np.where(X[b, 2] >= X[aa, 2], 1.0, -1.0)
            tmin = np.minimum(self.t[aa], self.t[b])
            n[vert] = 0.0
            n[vert, 2] = up[vert]
            k[vert] = self.E * np.minimum(dep, tmin)[vert]
            dep = np.where(vert, h, dep)
            pt = np.where(vert[:, None], ptv, pt)
        return a, b, n, dep, np.column_stack([pt, 0.5 * (hi_ + lo_)]), k, sh

    def _wall_contacts(self, xy, V, out):
        """Append the floe-wall contacts at plan centres ``xy`` (m) and plan polygons ``V`` to
        ``out`` in ``_geometry``'s form: (wall code -1 - w, floe, plan normal, depth (m),
        plan point (m), zero shift, the same point)."""
        for w, (name, axis, sign, pos) in enumerate(self.walls):
            reach = sign * (xy[:, axis] - pos) + self.bound > 0
            f = np.flatnonzero(reach)
            if f.size == 0:
                continue
            disc = self.is_disc[f]
            for sel, is_d in ((f[~disc], False), (f[disc], True)):
                if sel.size == 0:
                    continue
                if is_d:
                    hit, n, dep, pt = disc_wall(xy[sel], self.radius[sel], axis, sign, pos)
                else:
                    hit, n, dep, pt = polygon_wall(V[sel], axis, sign, pos)
                a = np.full(int(hit.sum()), -1 - w)
                out.append((a, sel[hit], n[hit], dep[hit], pt[hit], np.zeros((len(a), 2)),
                            pt[hit]))

    def _check_depth(self, a, b, n, dep, t):
        wall = a < 0
        tmin = np.where(wall, self.t[b], np.minimum(self.t[np.where(wall, b, a)], self.t[b]))
        over = dep > self.max_overlap * tmin
        if not np.any(over):
            return
        k = int(np.flatnonzero(over)[np.argmax((dep / tmin)[over])])
        fb = int(b[k])
        if a[k] < 0:
            wall_name = self.walls[-1 - int(a[k])][0]
            what = (f"floe {fb} ({self.names[fb]}) is pushed {dep[k]:.4g} m into the wall "
                    f"{wall_name}")
        else:
            fa = int(a[k])
            what = (f"floes {fa} ({self.names[fa]}) and {fb} ({self.names[fb]}) overlap by "
                    f"{dep[k]:.4g} m" + (" vertically" if n[k, 2] else ""))
        raise SimulationError(
            f"rigid ice at t = {t:.6g} s: {what}, more than ice.rigid.max_overlap = "
            f"{self.max_overlap:g} of the thickness {tmin[k]:g} m: a floe driven through "
            f"another (sideways or from above), which the soft contact does not represent")

    # ------------------------------------------------------------------ forces
    def forces(self, X, R, V, W, t: float = 0.0, dt: float = 0.0):
        """Contact forces (N) and torques (N m, about each centre of mass) on every floe,
        (nf, 3) each, at positions X (nf, 3) m, orientations R (nf, 3, 3), velocities V
        (nf, 3) m/s and angular velocities W (nf, 3) rad/s. ``t`` (s) names the time in
        errors; ``dt`` (s) weights the dissipated power added to ``stats``."""
        F = np.zeros((self.nf, 3))
        T = np.zeros((self.nf, 3))
        a, b, n, dep, p, k, sh = self._geometry(X, R)
        self.stats.count = int(len(a))
        if dt:
            keys = (a + len(self.walls)) * self.nf + b
            self.stats.onsets += int(np.count_nonzero(~np.isin(keys, self.pairs)))
            self.pairs = keys
        if len(a) == 0:
            return F, T
        self._check_depth(a, b, n, dep, t)
        wall = a < 0
        aa = np.where(wall, 0, a)
        rb = p - X[b]
        if self.periods:   # b's arm about the centre of its image
            rb[:, :2] -= sh
        vb = V[b] + cross(W[b], rb)
        ra = np.where(wall[:, None], 0.0, p - X[aa])
        va = np.where(wall[:, None], 0.0, V[aa] + cross(W[aa], ra))
        vrel = vb - va
        vn = vrel[:, 0] * n[:, 0] + vrel[:, 1] * n[:, 1] + vrel[:, 2] * n[:, 2]
        mb = self.mass[b]
        m_eff = np.where(wall, mb, mb * self.mass[aa] / (mb + self.mass[aa]))
        root = np.sqrt(k * m_eff)
        fn = k * dep - 2.0 * self.zeta * root * vn
        vt = vrel - vn[:, None] * n
        st = np.sqrt(np.sum(vt * vt, axis=1))
        ft = np.minimum(root * st, self.mu * np.maximum(fn, 0.0))
        ut = vt / np.where(st > 0, st, 1.0)[:, None]
        f = fn[:, None] * n - ft[:, None] * ut
        np.add.at(F, b, f)
        np.add.at(T, b, cross(rb, f))
        inner = ~wall
        np.add.at(F, a[inner], -f[inner])
        np.add.at(T, a[inner], -cross(ra[inner], f[inner]))
        if dt:
            power = 2.0 * self.zeta * root * vn * vn + ft * st
            self.stats.dissipated += dt * float(power.sum())
        return F, T

    def elastic_energy(self, X, R) -> float:
        """Energy (J) stored in the contact springs, sum of k d^2 / 2 over the contacts (d the
        depth along the contact's normal, horizontal or vertical)."""
        a, b, n, dep, p, k = self.geometry(X, R)
        return float(0.5 * np.sum(k * dep * dep))
