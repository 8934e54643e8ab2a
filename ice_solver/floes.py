"""Floes as sets of bonded elements: the element builder of the `lammps` backend (paper section 2b).

A floe (``coupler.config.FloeParams``) becomes a random close packing of nearly identical spheres
(``packing.py``) cut to its plan shape (``shapes.py``); each element's volume is its Voronoi cell
clipped to the floe's solid (``voronoi.py``), its mass ``rho_i * V`` (so the floe has the mass of
solid ice of its bulk volume; elements whose clipped cell is a sliver below ``MIN_CELL_VOLUME *
D^3`` are removed first), and its buoyancy slab height ``h`` is fitted so that the floe's
slabs reproduce the solid's volume per unit height, exactly on a window below the top face that
holds the floating water line (``voronoi.element_heights``: the floe floats at the solid's draft
with the solid's waterplane area; ``python -m ice_solver.floes`` prints the figures for the
paper's block, ``waterplane_table``). The floe is placed at its still-water
equilibrium: the water surface is z = 0, the solid's bottom at ``z = -thickness * rho_i / rho_w``,
then raised by ``floe.offset_z`` (m).

``build_all(scene, ...)`` builds the scene's ``[[ice.floes]]`` and the floes of its
``[ice.field]`` table, refusing (``ConfigError``) any two that overlap in plan at start.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from coupler.errors import ConfigError

from . import shapes, voronoi
from .packing import PackingError, random_close_packing

#: elements whose clipped Voronoi cell is below this many D^3 (slivers where a cut face passes
#: close to a centre) are removed and the cells recomputed, so every element has at least this
#: volume (the `lammps` backend's stable-step estimate relies on a lower bound of 0.5 D^3)
MIN_CELL_VOLUME = 0.55


@dataclass
class ElementSet:
    """The elements of one or more floes (SI units).

    Per element (N rows): ``positions`` (N, 3) m, ``diameters`` (N,) m (the packing spheres:
    contact and bond size), ``volumes`` (N,) m^3 (clipped Voronoi cells), ``heights`` (N,) m
    (buoyancy slab heights), ``masses`` (N,) kg, ``velocities`` (N, 3) m/s, ``floe_id`` (N,) int
    (index into the per-floe arrays). Per floe (F rows): ``floe_names`` (scene keys such as
    ``ice.floes.0`` or ``ice.field.12``), ``floe_volume`` (F,) m^3 (solid bulk volume),
    ``floe_area`` (F,) m^2 (plan area), ``floe_thickness`` (F,) m, ``floe_density`` (F,) kg/m^3.
    """

    positions: np.ndarray
    diameters: np.ndarray
    volumes: np.ndarray
    heights: np.ndarray
    masses: np.ndarray
    floe_id: np.ndarray
    velocities: np.ndarray
    floe_names: list[str] = field(default_factory=list)
    floe_volume: np.ndarray = field(default_factory=lambda: np.zeros(0))
    floe_area: np.ndarray = field(default_factory=lambda: np.zeros(0))
    floe_thickness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    floe_density: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return len(self.positions)

    @property
    def n_floes(self) -> int:
        return len(self.floe_names)

    def floe_mass(self) -> np.ndarray:
        """Summed element mass (kg) of each floe."""
        return np.bincount(self.floe_id, self.masses, self.n_floes)

    def select(self, k: int) -> "ElementSet":
        """The elements of floe ``k`` alone (floe_id 0)."""
        m = self.floe_id == k
        return ElementSet(self.positions[m], self.diameters[m], self.volumes[m],
                          self.heights[m], self.masses[m], np.zeros(int(m.sum()), dtype=np.int64),
                          self.velocities[m], [self.floe_names[k]], self.floe_volume[k:k + 1],
                          self.floe_area[k:k + 1], self.floe_thickness[k:k + 1],
                          self.floe_density[k:k + 1])

    @staticmethod
    def concatenate(sets: list["ElementSet"]) -> "ElementSet":
        """One set holding all elements of ``sets`` in order, floe ids renumbered."""
        if not sets:
            z = np.zeros(0)
            return ElementSet(np.zeros((0, 3)), z, z, z, z, np.zeros(0, np.int64),
                              np.zeros((0, 3)))
        ids, off = [], 0
        for s in sets:
            ids.append(np.asarray(s.floe_id, np.int64) + off)
            off += s.n_floes
        cat = np.concatenate
        return ElementSet(
            cat([s.positions for s in sets]), cat([s.diameters for s in sets]),
            cat([s.volumes for s in sets]), cat([s.heights for s in sets]),
            cat([s.masses for s in sets]), cat(ids), cat([s.velocities for s in sets]),
            [n for s in sets for n in s.floe_names], cat([s.floe_volume for s in sets]),
            cat([s.floe_area for s in sets]), cat([s.floe_thickness for s in sets]),
            cat([s.floe_density for s in sets]))


def _local_key(floe, diameter, spread, seed):
    verts = None if floe.vertices is None else tuple(map(tuple, floe.vertices))
    return (floe.shape, floe.length, floe.width, floe.radius, verts, floe.thickness, diameter,
            spread, seed)


def _build_local(floe, diameter, spread, seed, z_bottom, waterline=None):
    """Packing, volumes and heights of ``floe`` centred at (0, 0) with yaw 0; ``waterline``
    (m above the solid's bottom) the floating draft the slab heights are made exact around."""
    here = dataclasses.replace(floe, center=[0.0, 0.0], yaw=0.0)
    lp = shapes.local_polygon(here)
    lo = [float(lp[:, 0].min()), float(lp[:, 1].min()), z_bottom]
    hi = [float(lp[:, 0].max()), float(lp[:, 1].max()), z_bottom + floe.thickness]
    if floe.shape in ("disc", "ellipse"):  # the circumscribed polygon's box is a bit larger
        a, b = shapes._semi_axes(here)
        lo[:2], hi[:2] = [-a, -b], [a, b]
    plan = voronoi.clip_plan(here, diameter)
    if plan is not None and floe.shape in ("disc", "ellipse"):
        # keep the centres inside the polygon the Voronoi cells are clipped to (the n-gon of the
        # ellipse's area; it departs from the ellipse by less than 0.2 % of the radius)
        def inside(X, Y, Z):
            return shapes._in_polygon(plan, X, Y)
    else:
        def inside(X, Y, Z):
            return shapes.contains(here, X, Y)
    x, d = random_close_packing(lo, hi, diameter, spread, seed, inside=inside)
    if len(x) == 0:
        raise ValueError(f"no element of D = {diameter} m fits in the floe")
    for attempt in range(5):  # drop slivers at cut faces: their volume goes to the neighbours
        vol, zlo, zhi = voronoi.element_volumes(x, here, z_bottom, diameter=diameter,
                                                extents=True)
        small = vol < MIN_CELL_VOLUME * diameter ** 3
        if not np.any(small) or small.all() or attempt == 4:
            break
        x, d = x[~small], d[~small]
    h = voronoi.element_heights(x, vol, d, z_bottom, floe.thickness, start=zhi - zlo,
                                waterline=waterline)
    return x, d, vol, h


def build_floe(floe, diameter: float, spread: float = 0.05, seed: int = 0,
               rho_i: float = 920.0, rho_w: float = 1025.0, *, name: str = "floe",
               _cache: dict | None = None) -> ElementSet:
    """The elements of one floe, floating at its still-water equilibrium (water surface z = 0).

    ``diameter`` (m) and ``spread`` (relative) set the packing spheres, ``seed`` the packing;
    ``rho_i`` (kg/m^3) is used unless the floe sets its own ``density``; ``rho_w`` (kg/m^3) the
    water. Element mass = rho_i * clipped Voronoi volume; the solid's bottom at
    ``-thickness * rho_i / rho_w + floe.offset_z``; element velocities = ``floe.velocity``.
    """
    rho = floe.density if floe.density is not None else rho_i
    if rho >= rho_w:
        raise ValueError(f"floe {name}: ice density {rho} kg/m^3 is not below the water "
                         f"density {rho_w} kg/m^3; it would sink")
    z_bottom = -floe.thickness * rho / rho_w + floe.offset_z
    waterline = floe.thickness * rho / rho_w   # the floating draft the heights are made for
    key = _local_key(floe, diameter, spread, seed) + (waterline,)
    if _cache is not None and key in _cache:
        xl, d, vol, h, zb0 = _cache[key]
        xl = xl.copy()
        xl[:, 2] += z_bottom - zb0
    else:
        xl, d, vol, h = _build_local(floe, diameter, spread, seed, z_bottom, waterline)
        if _cache is not None:
            _cache[key] = (xl, d, vol, h, z_bottom)
    wx, wy = shapes.to_world(floe, xl[:, 0], xl[:, 1])
    pos = np.column_stack([wx, wy, xl[:, 2]])
    n = len(pos)
    return ElementSet(
        positions=pos, diameters=d.copy(), volumes=vol.copy(), heights=h.copy(),
        masses=rho * vol, floe_id=np.zeros(n, dtype=np.int64),
        velocities=np.tile(np.asarray(floe.velocity, float), (n, 1)), floe_names=[name],
        floe_volume=np.array([voronoi.solid_volume(floe)]),
        floe_area=np.array([shapes.plan_area(floe)]),
        floe_thickness=np.array([floe.thickness]), floe_density=np.array([rho]))


def scene_floes(scene) -> list[tuple[str, object]]:
    """(scene key, FloeParams) of every floe of the scene: ``[[ice.floes]]`` then the field."""
    out = [(f"ice.floes.{i}", f) for i, f in enumerate(scene.ice.floes)]
    params = scene.ice.tables.get("field") if scene.ice.tables else None
    if params is not None:
        from .floe_fields import generate
        out += [(f"ice.field.{i}", f) for i, f in enumerate(generate(params, scene))]
    return out


def check_overlaps(named, scene=None):
    """Raise ``ConfigError`` naming the first two floes (in scene-key order) whose plan shapes
    overlap. ``named``: list of (key, FloeParams)."""
    if len(named) < 2:
        return
    c = np.array([f.center for _, f in named], dtype=float)
    r = np.array([f.half_extent() for _, f in named])
    tree = cKDTree(c)
    pairs = tree.query_pairs(2 * float(r.max()), output_type="ndarray")
    if len(pairs) == 0:
        return
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    for i, j in pairs:
        if math.dist(c[i], c[j]) >= r[i] + r[j]:
            continue
        if shapes.overlaps(named[i][1], named[j][1]):
            msg = f"floes {named[i][0]} and {named[j][0]} overlap at start"
            exp = "floes whose plan shapes do not overlap"
            if scene is not None:
                raise scene.error(named[i][0], msg, named[i][1].center, exp)
            raise ConfigError(msg, key=named[i][0], value=named[i][1].center, expected=exp)


def build_all(scene, diameter: float, spread: float = 0.05, seed: int = 0) -> ElementSet:
    """The elements of every floe of ``scene`` (``[[ice.floes]]`` and ``[ice.field]``), floe k
    packed with seed ``seed + k``, except that floes of identical shape, size and thickness share
    one packing (moved and rotated; the field builders make many such floes). Floes that overlap
    in plan, or that no element fits in, raise ``ConfigError`` naming them."""
    named = scene_floes(scene)
    if not named:
        raise scene.error("ice.floes", "the scene has no floes to build", None,
                          "at least one [[ice.floes]] table or an [ice.field] table")
    check_overlaps(named, scene)
    rho_i, rho_w = scene.ice.density, scene.water.density
    cache: dict = {}
    first_seed: dict = {}
    sets = []
    for k, (key, f) in enumerate(named):
        seed_k = first_seed.setdefault(_local_key(f, diameter, spread, None), seed + k)
        try:
            s = build_floe(f, diameter, spread, seed_k, rho_i, rho_w, name=key, _cache=cache)
        except (ValueError, PackingError, voronoi.VoronoiError) as e:
            raise scene.error(key, f"cannot build this floe: {e}", None,
                              f"a floe at least one element (D = {diameter} m) thick and wide"
                              ) from None
        sets.append(s)
    return ElementSet.concatenate(sets)



def waterplane_table(diameters=(0.8, 0.65, 0.5, 0.4), spread: float = 0.05, seed: int = 1,
                     rho_i: float = 920.0, rho_w: float = 1025.0, g: float = 9.81) -> list[dict]:
    """The buoyancy slabs of the paper's 10 x 10 x 1 m block (packed as the `lammps` backend
    packs it) with the least-squares fit alone (``window=False``) and with the exact top window,
    per element size D (m): ``voronoi.slab_errors`` at each set's floating equilibrium, the
    draft error (m) and the discrete heave period 2 pi sqrt(M / (rho_w g C)) (s), C = rho_w g
    times the waterplane (what the backend's static ``/ice/floes/heave_period`` computes)."""
    from coupler.config import FloeParams  # noqa: PLC0415

    f = FloeParams(shape="box", center=[0.0, 0.0], length=10.0, width=10.0, thickness=1.0)
    rows = []
    for d in diameters:
        es = build_floe(f, d, spread, seed, rho_i, rho_w)
        zb = -f.thickness * rho_i / rho_w
        _, zlo, zhi = voronoi.element_volumes(es.positions, f, zb, diameter=d, extents=True)
        old = voronoi.element_heights(es.positions, es.volumes, es.diameters, zb, f.thickness,
                                      start=zhi - zlo, window=False)
        for name, h in (("fit", old), ("window", es.heights)):
            s = voronoi.equilibrium_shift(es.positions, es.volumes, h, es.masses, rho_w)
            draft = -(zb + s)                    # the solid's bottom below the water line
            r = voronoi.slab_errors(es.positions[:, 2] - zb, h, es.volumes, f.thickness, draft)
            r.update(D=d, heights=name, elements=len(es),
                     draft_error=float(draft - f.thickness * rho_i / rho_w),
                     period=2 * math.pi * math.sqrt(es.masses.sum() / (rho_w * g
                                                                       * r["waterplane"])))
            rows.append(r)
    return rows


if __name__ == "__main__":  # python -m ice_solver.floes: the table of benchmarks/README_ice.md
    print("| D m | elements | heights | waterplane m^2 | discrete period s | draft error mm | "
          "exact window m above bottom | L1 misplaced volume | max buoyancy error |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in waterplane_table():
        lo, hi = r["window"]
        win = f"{lo:.3f}-{hi:.3f}" if hi > lo else "none"
        print(f"| {r['D']} | {r['elements']} | {r['heights']} | {r['waterplane']:.3f} | "
              f"{r['period']:.4f} | {1000 * r['draft_error']:+.2f} | {win} | "
              f"{100 * r['l1']:.2f} % | {100 * r['volume_error']:.2f} % |")
