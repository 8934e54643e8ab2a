"""The ``[ice.rigid]`` scene keys and what the scene alone decides for the `rigid` backend
(``ice_solver.rigid``): the stable substep, the memory estimate and each floe's quadrature
lattice in plan. Light to import: the scene check loads it without the backend.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coupler.config import FloeParams, param

from . import contact
from .buoyancy import added_mass_ratio, heave_period, shortest_heave_period

#: plan axes that ``periodic`` accepts
PERIODIC_AXES = ("y",)

#: bytes per quadrature point and per floe (measured peak RSS of one floe of 3.2e5 to 2e6
#: points, with its footprint pairs, and of 400 floes of 128 points, after an
#: initialisation and a window)
POINT_BYTES = 540
FLOE_BYTES = 24 * 1024


@dataclass(frozen=True, kw_only=True)
class RigidParams:
    """[ice.rigid]: rigid 6-DOF floes (see ``ice_solver.rigid``)."""

    damping_linear: float = param(0.0, unit="1/s", ge=0, doc="Linear damping rate c_lin: "
                                  "force -c_lin M v, torque -c_lin I omega.")
    damping_quadratic: float = param(0.0, unit="1/m", ge=0, doc="Quadratic damping c_quad: "
                                     "a force c_quad M v^2 against the velocity v.")
    points_per_side: int = param(0, unit="points", ge=0, doc="Quadrature points along the "
                                 "floe's longer plan side (0: automatic, about two per fluid "
                                 "cell, 4..48; 8 without a grid).")
    layers: int = param(2, unit="points", gt=0, doc="Quadrature points through the thickness.")
    dt_fraction: float = param(0.02, gt=0, le=0.3, doc="Stable substep as a fraction of the "
                               "shortest heave natural period 2 pi sqrt(M / (rho_w g A)).")
    contact_modulus: float = param(1.0e9, unit="Pa", gt=0, doc="Young's modulus E of the ice "
                                   "at floe-floe and floe-wall contacts: normal stiffness "
                                   "k = E h_c, h_c (m) the contact's height (the default is "
                                   "ice.lammps.youngs_modulus's).")
    restitution: float = param(0.5, gt=0, le=1, doc="Normal restitution coefficient e of a "
                               "collision (ratio of separation to approach speed, head on); "
                               "sets the contact dashpot (an assumed default: ice collisions "
                               "crush and dissipate).")
    friction: float = param(0.3, ge=0, doc="Coulomb friction coefficient mu of contacts (the "
                            "default is ice.lammps.contact_friction's).")
    walls: list[str] = contact.walls_param()
    periodic: list[str] = param([], doc="Plan axes along which the ice is periodic with the "
                                "grid's length (m) as period, as a wave domain periodic there "
                                "(south = north = \"periodic\"): a floe leaving at the grid's "
                                "high edge comes in at its low edge, and floes touch across it "
                                "(minimum image); only \"y\". Needs a [grid] and no walls on "
                                "that axis; the period must be at least twice the sum of the two "
                                "largest floes' bounding radii.")
    contact_dt_fraction: float = param(0.05, gt=0, le=0.15, doc="Stable substep as a fraction "
                                       "of the shortest contact period 2 pi sqrt(m_c / (E t)) "
                                       "(m_c the least effective mass at a contact, rotation "
                                       "included); applies when floes can touch (two floes or "
                                       "a wall).")
    max_overlap: float = param(0.5, gt=0, doc="A contact deeper than this fraction of the "
                               "thinner floe's thickness stops the run (floes driven through "
                               "each other, sideways or from above).")
    ke_jump: float = param(1.0e3, gt=1, doc="A window whose kinetic energy grows by more than "
                           "this factor (above a floor: every floe at 1 cm/s + 0.1 g window) "
                           "stops the run (in implicit coupling, once its pass is kept).")

    def validate(self, scene, key):
        for i, f in enumerate(scene.ice.floes):  # an [ice.field] makes boxes and discs
            if f.shape not in ("box", "disc"):
                raise scene.error(f"ice.floes.{i}.shape", "shape not supported by the rigid "
                                  "ice backend", f.shape, "'box' or 'disc'")
        contact.check_walls(scene, f"{key}.walls", self.walls)
        self._check_periodic(scene, key)

    def _check_periodic(self, scene, key):
        """``periodic``: known axes ("y"), a [grid] to take the period from, no wall on a
        periodic axis (a wall there would stand inside the periodic ice), and a wave domain
        periodic there too where the wave backend says (``periodic_axes``)."""
        for i, axis in enumerate(self.periodic):
            if axis not in PERIODIC_AXES:
                raise scene.error(f"{key}.periodic.{i}", "unknown periodic axis", axis,
                                  "one of " + ", ".join(PERIODIC_AXES))
        if not self.periodic:
            return
        if scene.grid is None:
            raise scene.error(f"{key}.periodic", "periodic ice needs a [grid] table (its "
                              "length is the period)", self.periodic, "a scene with [grid]")
        for w in self.walls:
            if "xy"[contact.WALLS[w][0]] in self.periodic:
                raise scene.error(f"{key}.walls", f"wall {w} on the periodic axis "
                                  f"{'xy'[contact.WALLS[w][0]]} (ice.rigid.periodic)",
                                  self.walls, "no ylo or yhi wall with periodic = [\"y\"]")
        wave_axes = getattr(scene.wave.params, "periodic_axes", None) if scene.has_wave else None
        if wave_axes is not None:
            across = [a for a in self.periodic if a not in wave_axes()]
            if across:
                raise scene.error(f"{key}.periodic", f"periodic ice across {across[0]} over a "
                                  f"wave domain that is not periodic across {across[0]}",
                                  self.periodic, f"a wave backend periodic across {across[0]}, "
                                  "or no periodic ice")

    def periods(self, grid) -> list[tuple[int, float, float]]:
        """The periodic axes as [(axis index, low edge (m), period (m))] of ``grid``
        (``GridParams`` or ``Grid``)."""
        out = []
        for axis in self.periodic:
            k = "xy".index(axis)
            lo = grid.x0 if k == 0 else grid.y0
            out.append((k, float(lo), float((grid.nx * grid.dx) if k == 0
                                            else (grid.ny * grid.dy))))
        return out

    def stable_dt(self, scene) -> float | None:
        """dt_fraction of the shortest heave natural period of the scene's floes, and, where
        floes can touch, contact_dt_fraction of the shortest contact period (s)."""
        floes = _smallest_floes(scene)
        rho = [f.density or scene.ice.density for f in floes]
        periods = [heave_period(f.thickness, r, scene.water.density, scene.water.gravity)
                   for f, r in zip(floes, rho)]
        if not periods:
            return None
        dt = self.dt_fraction * min(periods)
        if _floe_count(scene) > 1 or self.walls:
            pair = _floe_count(scene) > 1
            dt = min(dt, self.contact_dt_fraction * min(
                _contact_period(f, r, self.contact_modulus, pair) for f, r in zip(floes, rho)))
        return dt

    def stable_dt_cause(self, scene) -> str:
        """What sets ``stable_dt`` (the heave or the contact period), for the refusal of a
        larger time.ice_dt."""
        floes = _smallest_floes(scene)
        rho = [f.density or scene.ice.density for f in floes]
        heave = self.dt_fraction * min(heave_period(f.thickness, r, scene.water.density,
                                                    scene.water.gravity)
                                       for f, r in zip(floes, rho))
        if self.stable_dt(scene) < heave:
            return (f"the limit from the rigid contact stiffness: ice.rigid.contact_dt_fraction "
                    f"= {self.contact_dt_fraction:g} of the shortest contact period with "
                    f"ice.rigid.contact_modulus = {self.contact_modulus:g} Pa")
        return (f"the limit from the heave period: ice.rigid.dt_fraction = "
                f"{self.dt_fraction:g} of the shortest heave period "
                f"{heave / self.dt_fraction:.3g} s")

    def memory(self, scene) -> dict[str, float]:
        """The memory estimate of the ice component (``memory_bytes``) and its parts: ``floes``,
        ``points`` (quadrature points, ``plan_points`` times the layers), ``bytes``:
        POINT_BYTES per point (its body and world coordinates, volume, slab height, cell, its
        footprint's cell pairs, and the per-substep buoyancy, force and torque temporaries) and FLOE_BYTES per floe (its
        state, inertia, contact pairs and Verlet list, series)."""
        from .floes import scene_floes  # noqa: PLC0415  (a field is generated)

        floes = [f for _, f in scene_floes(scene)]
        points = self.layers * sum(plan_count(self, scene.grid, f) for f in floes)
        return {"floes": len(floes), "points": points,
                "bytes": POINT_BYTES * points + FLOE_BYTES * len(floes)}

    def memory_bytes(self, scene) -> int:
        """Estimated peak memory (bytes) of the ice component (``memory``), above the
        process's libraries."""
        return int(self.memory(scene)["bytes"])

    #: the key a too-large estimate names, and what to change
    memory_key = ("ice.rigid.points_per_side", "fewer quadrature points, or fewer floes")

    def heave_period(self, scene) -> float | None:
        """The shortest heave period of the scene's floes (s), ``buoyancy.heave_period``."""
        return shortest_heave_period(scene)

    def added_mass_ratio(self, scene) -> float | None:
        """The largest heave added mass over mass of the scene's floes,
        ``buoyancy.added_mass_ratio``."""
        return added_mass_ratio(scene)


def points_per_side(p: RigidParams, grid, f) -> int:
    """Quadrature points along the floe's longer plan side (``points_per_side``; automatic:
    about two per fluid cell of ``grid``, 4..48, or 8 without a grid)."""
    if p.points_per_side > 0:
        return p.points_per_side
    if grid is None:
        return 8
    span = max(f.length, f.width) if f.shape == "box" else 2 * f.radius
    target = 0.5 * min(grid.dx, grid.dy)
    return int(min(48, max(4, math.ceil(span / target))))


def _lattice(p: RigidParams, grid, f) -> tuple[np.ndarray, np.ndarray]:
    """The x and y cell centres (m) of the floe's plan lattice (``plan_points``)."""
    n = points_per_side(p, grid, f)
    if f.shape == "box":
        lx, ly = f.length, f.width
        nx = n if lx >= ly else max(1, round(n * lx / ly))
        ny = n if ly >= lx else max(1, round(n * ly / lx))
        return (-0.5 * lx + (np.arange(nx) + 0.5) * lx / nx,
                -0.5 * ly + (np.arange(ny) + 0.5) * ly / ny)
    xs = -f.radius + (np.arange(n) + 0.5) * 2 * f.radius / n
    return xs, xs


def plan_count(p: RigidParams, grid, f) -> int:
    """How many points ``plan_points`` gives, without making them."""
    xs, ys = _lattice(p, grid, f)
    if f.shape == "box":
        return xs.size * ys.size
    x2 = f.radius * f.radius - xs * xs  # per column: the ys with y^2 <= r^2 - x^2
    inside = np.where(x2 >= 0, np.sqrt(np.maximum(x2, 0.0)), -1.0)
    return int(np.sum(np.searchsorted(ys, inside, side="right")
                      - np.searchsorted(ys, -inside, side="left")))


def plan_points(p: RigidParams, grid, f) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame x, y (m) of the floe's quadrature points in plan: the cell centres of an
    nx x ny lattice of the box, or those of an n x n lattice inside the disc."""
    xs, ys = _lattice(p, grid, f)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    gx, gy = gx.ravel(), gy.ravel()
    if f.shape == "disc":
        keep = gx * gx + gy * gy <= f.radius * f.radius
        gx, gy = gx[keep], gy[keep]
    return gx, gy


def _floe_count(scene) -> int:
    """Floes of the scene; a field counts as many."""
    return len(scene.ice.floes) + (2 if scene.ice.tables.get("field") is not None else 0)


def _smallest_floes(scene) -> list:
    """The scene's [[ice.floes]] and, for an [ice.field], its smallest floe (the field's
    shortest heave and contact periods; a slab's smallest kept type) without building the
    field."""
    out = list(scene.ice.floes)
    fp = scene.ice.tables.get("field")
    if fp is not None:
        t = float(fp.get("thickness"))
        if fp.kind == "slab":
            kept = fp.type_sizes()[-fp.keep_types:] if fp.keep_types else fp.type_sizes()
            a = float(kept[0])
            out.append(FloeParams(shape="box", center=[0.0, 0.0], length=a, width=a,
                                  thickness=t, density=fp.density))
        else:
            out.append(FloeParams(shape="disc", center=[0.0, 0.0], radius=0.5 * fp.diameter_min,
                                  thickness=t, density=fp.density))
    return out


def _mass_inertia(f, rho):
    """Mass (kg), principal inertia (kg m^2) and plan area (m^2) of a box or disc floe."""
    t = f.thickness
    area = f.length * f.width if f.shape == "box" else math.pi * f.radius ** 2
    mass = rho * area * t
    return mass, contact.slab_inertia(f.shape, mass, t, f.length, f.width, f.radius), area


def _contact_period(f, rho, modulus, pair) -> float:
    mass, inertia, _ = _mass_inertia(f, rho)
    return contact.contact_period(modulus, f.thickness, mass, inertia, f.half_extent(), pair)
