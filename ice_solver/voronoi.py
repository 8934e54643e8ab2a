"""Element volumes from Voronoi cells clipped to the floe's solid, and buoyancy slab heights.

Orzech et al. 2018 section 2b: "a Voronoi tessellation technique is employed to delineate
element shapes and to compute volume, mass, and density", so that a floe built from a sphere
packing has the mass of solid ice of its bulk volume and floats at the solid-ice draft.

Volumes (``element_volumes``, m^3):

- ``"mirror"`` (exact; box, disc, ellipse and convex polygon floes): the solid is a vertical
  prism over a convex plan polygon (a disc or ellipse as the polygon of equal area with sides
  of at most D/2). Elements within ``MIRROR_MARGIN`` D of a face are mirrored across it and
  ``scipy.spatial.Voronoi`` (Qhull; Barber, Dobkin & Huhdanpaa 1996) tessellates elements and
  mirrors together: inside a convex solid each element's cell is its Voronoi cell clipped to
  the solid. A cell's volume is the sum over its ridges of area * |p_i - p_j| / 6; the volumes
  must sum to the solid's to 1e-6 (else ``VoronoiError``).
- ``"sample"`` (any shape, used for non-convex polygons): a jittered grid of
  ``samples_per_element`` points per element over the solid, each given to its nearest element
  (cKDTree), scaled to the exact solid volume.

Heights (``element_heights``, m): the buoyancy convention of ``ice_solver/buoyancy.py`` is a
vertical slab of height h centred on the element's z holding its volume V, submerged fraction
clip((eta - (z - h/2)) / h, 0, 1). The slabs' area profile rho(z) = sum_i V_i / h_i
[|z - z_i| < h_i / 2] (m^2) should be the solid's plan area A between z_b and z_t, so that the
floe floats at the solid-ice draft with the solid's waterplane (heave stiffness rho g A). Two
steps: (1) least squares (``_fit_heights``): multiplicative gradient steps on
J = integral (rho - A)^2 dz from the cells' vertical extents, h clamped to [0.4, 3] D; (2) the
top window (``top_window_heights``): a set of slabs ends at the top face and reaches below a
level a, all others end below a, with the set's area exactly A and its plan moments about the
mass centre zero (Newton, minimum norm, the volume above every level of the window kept), so
that rho = A from a to the top face; a light floe gets the mirror image at the bottom face, and
where no such window exists the least-squares heights stay. Figures: benchmarks/README_ice.md
("Floating").

Kept in one module (about 580 lines): the volumes and the heights are two steps of one
construction, the heights fitted to the volumes and cell extents the tessellation gives.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial import Voronoi, cKDTree

from . import shapes

#: elements within this many diameters of a face are mirrored across it
MIRROR_MARGIN = 2.5
#: ... and within this many diameters beyond the ends of a side
MIRROR_ALONG = 1.5


class VoronoiError(RuntimeError):
    """The clipped tessellation came out inconsistent (an unbounded cell, a volume mismatch)."""


# ---------------------------------------------------------------------------------- geometry


def clip_plan(floe, diameter: float) -> np.ndarray | None:
    """Convex ccw plan polygon (floe frame) to clip against, or None if the shape is not convex.
    A disc or ellipse becomes the n-gon of the same area (sides at most D/2)."""
    if floe.shape in ("disc", "ellipse"):
        a, b = shapes._semi_axes(floe)
        n = max(64, int(math.ceil(2 * math.pi * max(a, b) / (0.5 * diameter))))
        th = 2 * np.pi * np.arange(n) / n
        scale = math.sqrt(2 * math.pi / (n * math.sin(2 * math.pi / n)))  # equal area
        return np.column_stack([scale * a * np.cos(th), scale * b * np.sin(th)])
    v = shapes.local_polygon(floe)
    return v if shapes._is_convex(v) else None


def solid_volume(floe) -> float:
    """Bulk volume (m^3) of the floe's solid: plan area times thickness."""
    return shapes.plan_area(floe) * floe.thickness


# ----------------------------------------------------------------------------------- volumes


def element_volumes(positions, floe, z_bottom: float = 0.0, *, diameter: float | None = None,
                    method: str = "auto", samples_per_element: int = 64, seed: int = 0,
                    extents: bool = False):
    """Volume (m^3) of each element's Voronoi cell clipped to the floe's solid.

    ``positions`` (N, 3) m, world coordinates; ``floe`` a ``FloeParams`` (plan shape, centre, yaw,
    thickness); the solid spans ``z_bottom .. z_bottom + floe.thickness``. ``diameter`` (m, the
    element size; default from the mean neighbour spacing) sets the mirror margin. ``method``:
    ``"mirror"`` (exact, convex shapes), ``"sample"`` (any shape), ``"auto"`` (mirror where the
    shape is convex). The volumes sum to the solid volume. With ``extents=True`` returns
    ``(volumes, z_low, z_high)``: also the lowest and highest z (m, world) of each clipped cell.
    """
    x = np.asarray(positions, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or len(x) == 0:
        raise ValueError(f"positions must be a non-empty (N, 3) array (got shape {x.shape})")
    if diameter is None:
        dd, _ = cKDTree(x).query(x, k=min(2, len(x)))
        diameter = float(np.median(dd[:, -1])) if len(x) > 1 else floe.thickness
    xl, yl = shapes.to_local(floe, x[:, 0], x[:, 1])
    local = np.column_stack([xl, yl, x[:, 2] - z_bottom])
    if method not in ("auto", "mirror", "sample"):
        raise ValueError(f"unknown Voronoi method {method!r}; expected auto, mirror or sample")
    plan = clip_plan(floe, diameter) if method != "sample" else None
    if method == "mirror" and plan is None:
        raise ValueError("the mirror method needs a convex floe shape (got a non-convex polygon)")
    if plan is not None:
        vol, zlo, zhi = _mirror_volumes(local, plan, floe.thickness, diameter)
    else:
        vol, zlo, zhi = _sampled_volumes(local, floe, samples_per_element, seed)
    return (vol, zlo + z_bottom, zhi + z_bottom) if extents else vol


def _mirror_points(p: np.ndarray, plan: np.ndarray, thickness: float, diameter: float):
    """The mirror images (list of (k, 3) arrays, floe frame) of the elements ``p`` near the
    solid's faces: across the bottom and top faces those within ``MIRROR_MARGIN`` D, across
    each side of the convex ccw ``plan`` those within ``MIRROR_MARGIN`` D of it and within
    ``MIRROR_ALONG`` D beyond its ends."""
    margin = MIRROR_MARGIN * diameter
    along_margin = MIRROR_ALONG * diameter
    mirrors = []
    for k, c in ((2, 0.0), (2, thickness)):  # bottom and top faces
        near = np.abs(p[:, k] - c) < margin
        q = p[near].copy()
        q[:, k] = 2 * c - q[:, k]
        mirrors.append(q)
    m = len(plan)
    for e in range(m):
        a, b = plan[e], plan[(e + 1) % m]
        t = b - a
        length = math.hypot(*t)
        t = t / length
        nrm = np.array([t[1], -t[0]])  # outward for a ccw polygon
        dist = (a - p[:, :2]) @ nrm  # >= 0 inside
        along = (p[:, :2] - a) @ t
        near = (dist < margin) & (along > -along_margin) & (along < length + along_margin)
        q = p[near].copy()
        q[:, :2] += 2 * dist[near, None] * nrm
        mirrors.append(q)
    return mirrors


def _mirror_volumes(p: np.ndarray, plan: np.ndarray, thickness: float, diameter: float):
    n = len(p)
    mirrors = _mirror_points(p, plan, thickness, diameter)
    m = len(plan)
    outside = np.zeros(n, bool)
    for e in range(m):
        a, b = plan[e], plan[(e + 1) % m]
        outside |= (b[0] - a[0]) * (p[:, 1] - a[1]) - (b[1] - a[1]) * (p[:, 0] - a[0]) < \
            -1e-12 * math.hypot(*(b - a))
    outside |= (p[:, 2] < 0) | (p[:, 2] > thickness)
    if np.any(outside):
        k = int(np.flatnonzero(outside)[0])
        raise VoronoiError(f"{int(outside.sum())} element(s) outside the floe solid (first: "
                           f"index {k}, floe-frame position {p[k].round(6).tolist()} m)")
    pts = np.vstack([p] + mirrors)
    vor = Voronoi(pts)
    rp = vor.ridge_points
    keep = (rp[:, 0] < n) | (rp[:, 1] < n)
    idx = np.flatnonzero(keep)
    rv = vor.ridge_vertices
    lens = np.fromiter((len(rv[i]) for i in idx), dtype=np.intp, count=len(idx))
    flat = np.fromiter(itertools.chain.from_iterable(rv[i] for i in idx), dtype=np.intp,
                       count=int(lens.sum()))
    if np.any(flat < 0):
        raise VoronoiError("an element's Voronoi cell is unbounded (an element outside the "
                           "floe solid, or too few mirror points)")
    rid = np.repeat(np.arange(len(idx)), lens)
    v = vor.vertices[flat]
    cnt = lens.astype(float)
    cen = np.column_stack([np.bincount(rid, v[:, k], len(idx)) for k in range(3)]) / cnt[:, None]
    pi_, pj_ = rp[idx, 0], rp[idx, 1]
    u = pts[pj_] - pts[pi_]
    dist = np.linalg.norm(u, axis=1)
    u /= dist[:, None]
    ref = np.where(np.abs(u[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    e1 = np.cross(u, ref)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(u, e1)
    r = v - cen[rid]
    ang = np.arctan2(np.einsum("ij,ij->i", r, e2[rid]), np.einsum("ij,ij->i", r, e1[rid]))
    order = np.lexsort((ang, rid))
    r = r[order]
    start = np.concatenate([[0], np.cumsum(lens)[:-1]])
    nxt = np.arange(len(r)) + 1
    last = start + lens - 1
    nxt[last] = start
    tri = 0.5 * np.linalg.norm(np.cross(r, r[nxt]), axis=1)
    area = np.bincount(rid, tri, len(idx))
    pyramid = area * dist / 6.0
    vol = np.bincount(pi_[pi_ < n], pyramid[pi_ < n], n) + np.bincount(pj_[pj_ < n],
                                                                         pyramid[pj_ < n], n)
    expect = 0.5 * abs(float(np.dot(plan[:, 0], np.roll(plan[:, 1], -1))
                             - np.dot(np.roll(plan[:, 0], -1), plan[:, 1]))) * thickness
    if abs(vol.sum() - expect) > 1e-6 * expect or np.any(vol <= 0):
        raise VoronoiError(f"clipped Voronoi volumes sum to {vol.sum():.6g} m^3, the solid is "
                           f"{expect:.6g} m^3 (an element outside the solid?)")
    zv = v[:, 2]
    zlo = np.full(n, np.inf)
    zhi = np.full(n, -np.inf)
    for side in (pi_, pj_):
        own = side[rid]
        ok = own < n
        np.minimum.at(zlo, own[ok], zv[ok])
        np.maximum.at(zhi, own[ok], zv[ok])
    return vol, zlo, zhi


def _sampled_volumes(p, floe, per_element, seed):
    n = len(p)
    t = floe.thickness
    area = shapes.plan_area(floe)
    lp = shapes.local_polygon(floe)
    xmin, ymin = lp.min(0)
    xmax, ymax = lp.max(0)
    target = per_element * n * (xmax - xmin) * (ymax - ymin) / area
    h = ((xmax - xmin) * (ymax - ymin) * t / target) ** (1 / 3)
    gx = np.arange(xmin + h / 2, xmax, h)
    gy = np.arange(ymin + h / 2, ymax, h)
    gz = np.arange(h / 2, t, h)
    rng = np.random.default_rng(seed)
    counts = np.zeros(n)
    zlo = np.full(n, np.inf)
    zhi = np.full(n, -np.inf)
    tree = cKDTree(p)
    for z0 in gz:  # one layer at a time keeps memory small
        X, Y = np.meshgrid(gx, gy, indexing="ij")
        X = X.ravel() + rng.uniform(-h / 2, h / 2, X.size)
        Y = Y.ravel() + rng.uniform(-h / 2, h / 2, Y.size)
        Z = np.clip(z0 + rng.uniform(-h / 2, h / 2, X.size), 0, t)
        wx, wy = shapes.to_world(floe, X, Y)
        ins = shapes.contains(floe, wx, wy)
        _, k = tree.query(np.column_stack([X[ins], Y[ins], Z[ins]]))
        counts += np.bincount(k, minlength=n)
        np.minimum.at(zlo, k, Z[ins])
        np.maximum.at(zhi, k, Z[ins])
    if np.any(counts == 0):
        raise VoronoiError("an element got no volume samples (raise samples_per_element)")
    return counts / counts.sum() * area * t, zlo, zhi


# ----------------------------------------------------------------------------------- heights


def slab_profile(z, heights, volumes, grid):
    """rho(z_g) = sum_i V_i / h_i over slabs covering grid point z_g (m^2)."""
    n = len(grid)
    a = np.clip(np.searchsorted(grid, z - heights / 2), 0, n)
    b = np.clip(np.searchsorted(grid, z + heights / 2), 0, n)
    w = volumes / heights
    return np.cumsum(np.bincount(a, w, n + 1) - np.bincount(b, w, n + 1))[:n]


def slab_errors(z, heights, volumes, thickness: float, waterline: float) -> dict:
    """How well slabs reproduce a vertical prism of thickness t and plan area A = sum V / t.

    ``z`` (N,) element heights above the solid's bottom (m), ``heights`` (N,) m, ``volumes``
    (N,) m^3, ``waterline`` (m above the bottom, e.g. the floating draft). Returns
    ``waterplane`` (m^2, sum V / h over the slabs that the water line cuts: the heave stiffness
    over rho_w g), ``window`` (lo, hi) (m, the levels around the water line between which the
    slabs' area is A to 1e-9), ``l1`` (integral |rho - A 1[0, t]| dz / V: the share of the
    volume put at wrong heights, twice counted) and ``volume_error`` (max over water lines
    eta of |sum V f_sub(eta) - A clip(eta, 0, t)| / V: the largest buoyancy error as a share
    of the full buoyancy)."""
    z = np.asarray(z, float)
    h = np.asarray(heights, float)
    vol = np.asarray(volumes, float)
    t = float(thickness)
    area = vol.sum() / t
    cut = (z - h / 2 < waterline) & (z + h / 2 > waterline)
    ends = np.unique(np.r_[z - h / 2, z + h / 2, 0.0, t])
    # the profile is constant between consecutive slab ends: evaluate it at the midpoints
    mid = 0.5 * (ends[1:] + ends[:-1])
    rho = slab_profile(z, h, vol, mid)
    target = np.where((mid > 0) & (mid < t), area, 0.0)
    l1 = float(np.sum(np.abs(rho - target) * np.diff(ends))) / vol.sum()
    # the submerged volume is piecewise linear: its error is largest at a slab end or a face
    sub = np.r_[0.0, np.cumsum(rho * np.diff(ends))]
    verr = float(np.max(np.abs(sub - area * np.clip(ends, 0.0, t)))) / vol.sum()
    good = np.abs(rho / area - 1) <= 1e-9
    k = int(np.clip(np.searchsorted(ends, waterline) - 1, 0, len(mid) - 1))
    lo_k = hi_k = k
    if good[k]:
        while lo_k > 0 and good[lo_k - 1]:
            lo_k -= 1
        while hi_k < len(mid) - 1 and good[hi_k + 1]:
            hi_k += 1
        window = (float(ends[lo_k]), float(ends[hi_k + 1]))
    else:
        window = (float(waterline), float(waterline))
    return {"waterplane": float(np.sum(vol[cut] / h[cut])), "window": window, "l1": l1,
            "volume_error": verr}


def element_heights(positions, volumes, diameters, z_bottom: float, thickness: float, *,
                    start=None, iterations: int = 100, step: float = 0.5, fit: bool = True,
                    window: bool = True, waterline: float | None = None):
    """Vertical slab height h (m) of each element for buoyancy (see the module docstring).

    ``positions`` (N, 3) m, ``volumes`` (N,) m^3 (clipped Voronoi), ``diameters`` (N,) m; the
    solid spans ``z_bottom .. z_bottom + thickness``. ``start`` (N,) m: the first guess (the
    cells' vertical extents z_high - z_low from ``element_volumes(..., extents=True)``; default
    D). With ``fit=False`` returns the first guess. With ``window=True`` (default) the fitted
    heights are then made exact on a window (``top_window_heights``) that holds ``waterline``
    (m above the solid's bottom: the floating draft, thickness * rho_i / rho_w): the top
    window (the only one tried without a water line), or the same construction mirrored
    (slabs ending at the bottom face, for a light floe), the nearer one first. Where neither
    can be built with the water line in it, the fitted heights are returned.
    """
    z = np.asarray(positions, float)[:, 2] - z_bottom
    vol = np.asarray(volumes, float)
    d = np.asarray(diameters, float)
    if len(z) != len(vol) or len(z) != len(d):
        raise ValueError(f"positions, volumes and diameters must have one row per element (got "
                         f"{len(z)}, {len(vol)}, {len(d)})")
    if not thickness > 0:
        raise ValueError(f"thickness must be positive (got {thickness!r} m)")
    if waterline is not None and not 0 < waterline < thickness:
        raise ValueError(f"waterline must be above the bottom and below the top face, 0 < "
                         f"waterline < {thickness!r} m (got {waterline!r} m)")
    lo, hi = 0.4 * d, 3.0 * d
    h = np.clip(np.asarray(start, float), lo, hi) if start is not None else d.copy()
    if not fit:
        return h
    h = _fit_heights(z, vol, d, thickness, h, lo, hi, np.ones(len(z), bool), iterations, step)
    if not window:
        return h
    xy = np.asarray(positions, float)[:, :2]
    # the top window (slabs ending at the top face: a floe of ice floats high) and its mirror
    # image (slabs ending at the bottom face: a light floe), the nearer to the water line first
    sides = (False, True) if waterline is None or waterline >= 0.5 * thickness else (True, False)
    for mirror in sides if waterline is not None else sides[:1]:
        zz = thickness - z if mirror else z
        out = top_window_heights(zz, vol, d, thickness, h, xy=xy, iterations=iterations,
                                 step=step)
        if out is not None and (waterline is None or (thickness - waterline if mirror
                                                       else waterline) >= out[1]):
            return out[0]
    return h


def _profile_grid(thickness, d):
    pad = 2 * float(d.max())
    ngrid = max(2001, int(40 * (thickness + 2 * pad) / float(d.min())))
    return np.linspace(-pad, thickness + pad, ngrid)


def _fit_heights(z, vol, d, thickness, h, lo, hi, free, iterations, step):
    """Multiplicative gradient steps on J = integral (rho - A_target)^2 dz (module docstring) for
    the elements ``free`` (bool mask); the others keep their heights. Bounds ``lo``, ``hi`` (m)."""
    area = vol.sum() / thickness
    grid = _profile_grid(thickness, d)
    ngrid = len(grid)
    dz = grid[1] - grid[0]
    target = np.where((grid >= 0) & (grid <= thickness), area, 0.0)
    h = h.copy()
    for _ in range(iterations):
        e = (slab_profile(z, h, vol, grid) - target) / area
        c = np.concatenate([[0.0], np.cumsum(e) * dz])
        a = np.clip(np.searchsorted(grid, z - h / 2), 0, ngrid - 1)
        b = np.clip(np.searchsorted(grid, z + h / 2), 0, ngrid - 1)
        mean = (c[b] - c[a]) / h
        g = 0.5 * (e[a] + e[b]) - mean
        h = np.where(free, np.clip(h * np.exp(-step * np.clip(g, -0.5, 0.5)), lo, hi), h)
    return h


def top_window_heights(z, volumes, diameters, thickness: float, h_fit, *, xy=None,
                       iterations: int = 100, step: float = 0.5):
    """Slab heights whose area profile is exactly the solid's plan area ``A = sum V / t`` on a
    window ``[a, t]`` below the top face (z measured from the solid's bottom, m), keeping every
    element's volume; ``(heights, a)`` or None where no such window exists.

    Why: a floating floe's heave stiffness is rho_w g times the slabs' area at the water line
    (the discrete waterplane), and a box floe of ice floats with the water line a tenth of its
    thickness below the top face; the least-squares fit of ``element_heights`` reproduces the
    area profile only to a few per cent there (10 x 10 x 1 m block: 73 to 98 m^2 of 100 m^2 at
    D = 0.8 to 0.4 m), each slab end inside the window being a step of V_i / h_i in the profile.
    Construction (our own; slabs centred on the elements, so an element at z_i whose slab ends
    at the top face has h_i = 2 (t - z_i) and area w0_i = V_i / h_i):

    1. The covering set C: slabs ending (nearly) at the top face, each reaching down to or
       below a; the others end at or below a. Elements within ``0.2 D`` above a must be in C
       (a shorter slab than 0.4 D is not allowed); a starts at the lowest level where those
       alone are not already above A (at least the highest element's top-anchored bottom
       2 z_max - t), and is raised by 0.05 t at a time (up to 0.2 t, not above 0.75 t) while
       the tops' spread of step 2 exceeds 0.1 % of t. C is completed with the highest other
       elements whose top-anchored slab is at most 3 D, then single additions, removals and
       swaps (``_trim_membership``) bring sum_C w0 near A and sum_C w0 (x, y) near 0 (x, y
       from the mass centre).
    2. The rest is taken up by moving the tops to t + u_i (``_top_offsets``: minimum-norm
       Newton steps) so that sum_C w_i = A (the profile is A on [a, min top]), sum_C w_i u_i
       = 0 (the volume above every level of the window, hence the floating draft, is the
       solid's), sum_C w_i (x_i, y_i) = 0 and sum_C w_i u_i (x_i, y_i) = 0 (the waterplane's
       and the dry volume's centroids over the mass centre: no heeling moment at any water
       line in the window; without them the window heights of a 1 x 1 x 1 m cube at D = 0.25
       m, whose metacentric height is 4 cm, heel it by 62 mrad at rest, the least-squares
       heights by 27 mrad; with them by 0).
    3. The other elements are refitted (``_fit_heights``) with their tops held at or below a.

    ``volumes`` (N,) m^3, ``diameters`` (N,) m, ``thickness`` t (m), ``h_fit`` (N,) m the fitted
    heights (the start of step 3), ``xy`` (N, 2) m the plan positions (without them the plan
    moments are not balanced).
    """
    z = np.asarray(z, float)
    vol = np.asarray(volumes, float)
    d = np.asarray(diameters, float)
    xy = None if xy is None else np.asarray(xy, float)
    t = float(thickness)
    n = len(z)
    if n == 0 or np.any(z >= t) or np.any(z <= 0):
        return None
    area = vol.sum() / t
    lo, hi = 0.4 * d, 3.0 * d
    w0 = vol / (2 * (t - z))               # area of an element's slab ending at the top face
    eligible = 2 * (t - z) <= hi
    rel = None if xy is None else (xy - np.average(xy, axis=0, weights=vol)) / math.sqrt(area)
    movable = z + 0.5 * lo                 # above this an element's slab cannot end below a
    best = _best_window(z, vol, w0, t, area, movable, eligible, rel)
    if best is None:
        return None
    inc, a, _, u = best
    c = np.flatnonzero(inc)
    h = np.asarray(h_fit, float).copy()
    h[c] = 2 * (t + u - z[c])
    a = max(a, float(np.max(z[c] - h[c] / 2)))  # C's bottoms at or below a
    h = _refit_below(z, vol, d, t, h, a, ~inc, lo, hi, iterations, step)
    return None if h is None else (h, a)


def _refit_below(z, vol, d, t, h, a, rest, lo, hi, iterations, step):
    """Step 3 of ``top_window_heights``: the heights ``h`` with the elements ``rest`` (bool
    mask, those outside the covering set) refitted (``_fit_heights``) with their tops at or
    below the window's bottom ``a``; None where one of them cannot have its shortest slab
    (``lo``) there."""
    if np.any(rest):
        cap = 2 * (a - z[rest])
        if np.any(cap < lo[rest] - 1e-12):
            return None
        hi_r = hi.copy()
        hi_r[rest] = np.minimum(hi[rest], cap)
        h[rest] = np.clip(h[rest], lo[rest], hi_r[rest])
        h = _fit_heights(z, vol, d, t, h, lo, hi_r, rest, iterations, step)
    return h


def _best_window(z, vol, w0, t, area, movable, eligible, rel):
    """Steps 1-2 of ``top_window_heights`` over the window bottoms tried: the window's bottom a
    is the lowest level where the elements that must cover it (``movable`` above a) are not
    already above A, then a few higher levels while the tops' spread is above 0.1 % t.
    ``_covering``'s answer with the least spread, or None."""
    a0 = 2 * float(z.max()) - t
    for cand in np.r_[a0, np.sort(movable[movable >= a0])]:
        if w0[movable > cand].sum() <= area:
            a0 = float(cand)
            break
    else:
        return None
    best = None
    for a in a0 + t * np.array([0.0, 0.05, 0.1, 0.15, 0.2]):
        if a > max(a0, 0.75 * t):
            break
        got = _covering(z, vol, w0, t, area, a, movable > a, eligible, rel)
        if got is not None and (best is None or got[2] < best[2]):
            best = got
        if best is not None and best[2] <= 1e-3 * t:
            break
    return best


def _covering(z, vol, w0, t, area, a, forced, eligible, rel):
    """Steps 1-2 of ``top_window_heights`` for a window bottom ``a``: (covering mask, a, spread
    of the tops max |u| in m, u of the covering elements) or None."""
    if not np.all(eligible[forced]):
        return None
    optional = np.flatnonzero(eligible & ~forced)
    optional = optional[np.argsort(-z[optional], kind="stable")]
    inc = forced.copy()
    need = area - w0[forced].sum()
    fill = np.cumsum(w0[optional])
    if len(optional) == 0 or fill[-1] < need:
        return None
    inc[optional[:int(np.searchsorted(fill, need)) + 1]] = True
    inc = _trim_membership(w0, inc, optional, area, rel)
    c = np.flatnonzero(inc)
    u = _top_offsets(z[c], vol[c], t, area, None if rel is None else rel[c])
    if u is None:
        return None
    return inc, a, float(np.max(np.abs(u))), u


def _trim_membership(w0, inc, optional, area, q=None, rounds: int = 60, chunk: int = 256):
    """Single additions, removals or swaps of ``optional`` elements that bring the covering
    set's area sum w0[inc] nearer ``area`` and, given ``q`` (N, k) plan coordinates (relative to
    the mass centre, scaled by the floe's size), its first moments sum w0 q nearer 0: each
    round the best single move on the squared residual, at most ``rounds`` rounds."""
    inc = inc.copy()
    a = (w0 / area)[:, None] * (np.ones((len(w0), 1)) if q is None
                                else np.column_stack([np.ones(len(w0)), q]))
    target = np.zeros(a.shape[1])
    target[0] = 1.0
    for _ in range(rounds):
        r = a[inc].sum(0) - target
        best, move = float(r @ r), None
        ins = optional[inc[optional]]
        out = optional[~inc[optional]]
        if len(out):
            e = np.sum((r + a[out]) ** 2, axis=1)
            m = int(np.argmin(e))
            if e[m] < best:
                best, move = float(e[m]), ((), (out[m],))
        if len(ins):
            e = np.sum((r - a[ins]) ** 2, axis=1)
            m = int(np.argmin(e))
            if e[m] < best:
                best, move = float(e[m]), ((ins[m],), ())
        for k0 in range(0, len(ins) if len(out) else 0, chunk):
            blk = ins[k0:k0 + chunk]
            e = np.sum((r[None, None, :] - a[blk][:, None, :] + a[out][None, :, :]) ** 2,
                       axis=2)
            m = np.unravel_index(int(np.argmin(e)), e.shape)
            if e[m] < best:
                best, move = float(e[m]), ((blk[m[0]],), (out[m[1]],))
        if move is None:
            break
        inc[list(move[0])] = False
        inc[list(move[1])] = True
    return inc


def _top_offsets(z, vol, t, area, xy=None, iterations: int = 60):
    """Top offsets u (m) of the covering slabs, w = V / (2 (t + u - z)), with sum w = area,
    sum w u = 0 and, given plan positions ``xy`` (relative to the floe's mass centre, in units
    of sqrt(area)), also
    sum w xy = 0 and sum w u xy = 0 (waterplane centroid and dry volume's centroid over the mass
    centre: no heeling moment at rest, no pitch from heave). Minimum-norm Newton steps
    u += -J^T (J J^T)^-1 g on the scaled constraints g; None if it does not converge or a slab
    would not reach above its centre."""
    rows = [np.ones_like(z)]
    if xy is not None:
        rows += [xy[:, 0], xy[:, 1]]
    q = np.array(rows)                              # (k, n) plan weights of the constraints
    u = np.zeros_like(z)
    for _ in range(iterations):
        half = t + u - z
        if np.any(half <= 0):
            return None
        w = vol / (2 * half)
        dw = -w / half
        g = np.r_[q @ w - np.r_[area, np.zeros(len(q) - 1)], q @ (w * u) / t] / area
        if np.max(np.abs(g)) <= 1e-13:
            return u
        jac = np.vstack([q * dw, q * (dw * u + w) / t]) / area
        step = np.linalg.lstsq(jac @ jac.T, g, rcond=None)[0]
        u = u - jac.T @ step
    return None


def equilibrium_shift(positions, volumes, heights, masses, rho_w: float, eta: float = 0.0):
    """Still-water equilibrium under the slab convention: the vertical shift ``s`` (m) to add to
    every element's z so that ``sum rho_w V f(z + s) = sum m`` (buoyancy = weight) with the water
    surface at ``eta`` (m); bisection to machine precision. Masses in kg, rho_w in kg/m^3."""
    z = np.asarray(positions, float)[:, 2]
    vol = np.asarray(volumes, float)
    h = np.asarray(heights, float)
    mass = float(np.sum(masses))
    if mass >= rho_w * vol.sum():
        raise ValueError(f"floe sinks: mass {mass:.6g} kg is at least the displaced mass "
                         f"{rho_w * vol.sum():.6g} kg of its whole volume")

    def excess(s):
        f = np.clip((eta - (z + s - h / 2)) / h, 0.0, 1.0)
        return rho_w * float(np.dot(vol, f)) - mass

    lo = eta - float(np.max(z + h / 2))  # everything submerged
    hi = eta - float(np.min(z - h / 2))  # everything dry
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if excess(mid) > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
