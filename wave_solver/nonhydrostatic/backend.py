"""The `nonhydrostatic` wave backend: the sigma-coordinate model behind coupler.backend.

Builds the model from a validated scene (``[grid]``, ``[time]``, ``[water]`` and
``[wave.nonhydrostatic]``), steps it window by window and records, at the end of every
window, the gauges (``/wave/gauges``: eta, u, v, w, p, p_dyn), the wave energy of the
regions (``/wave/energy``: E per region, eq 15) and the domain totals (``/wave/totals``: mass,
kinetic and potential energy); with objects (``[[wave.nonhydrostatic.objects]]``) their
force and displacement (``/wave/object<i>``); with ``snapshot_interval`` > 0 field snapshots
(``/wave/snapshots``: eta and the covered mask, (time, ny, nx); ``/wave/transect<i>``: the x-z
sections of ``transects``, see ``diagnostics.transect``), their coordinates as fixed datasets
(``snapshots/x``, ``snapshots/y``, ``transect<i>/x``, ``transect<i>/y``). Ice fields and objects become a lid on the
water (``Model.set_lid``, ``objects.py``); the force returned per cell is split from the ice
side's buoyancy as ``_fields`` states.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

from coupler.backend import WaveBackend
from coupler.cf import Var
from coupler.errors import ConfigError, SimulationError
from coupler.fields import Grid, IceFields, WaveFields

from . import diagnostics, forcing, kernels, objects
from .grid import SigmaGrid, depth_from_profile, depth_with_ghosts, read_bathymetry_file, \
    sigma_levels
from .model import Model

KEY = "wave.nonhydrostatic"
#: a window ending this close (s) before a snapshot time (whole ticks) records that snapshot
SNAP_TOL = 1e-6


def model_from_scene(scene, make=Model) -> Model:
    """The Model a scene describes, at t = 0 with its initial condition; ``make(grid, h,
    **keywords)`` builds it (``Model``, or a slab of it over MPI ranks)."""
    p = scene.wave.params
    gp = scene.grid
    g = SigmaGrid(gp.nx, gp.ny, p.layers, gp.dx, gp.dy, gp.x0, gp.y0,
                  sigma_levels(p.layers, p.stretch))
    xc, yc = g.xc(), g.yc()
    if p.bathymetry == "flat":
        h_int = np.full((gp.ny, gp.nx), gp.depth)
    elif p.bathymetry == "profile":
        h_int = np.broadcast_to(depth_from_profile(p.profile, xc), (gp.ny, gp.nx)).copy()
    else:
        path = Path(p.bathymetry_file)
        if not path.is_absolute():
            path = Path(scene.file).parent / path
        try:
            h_int = read_bathymetry_file(path, g)
        except (OSError, ValueError) as e:
            raise ConfigError(f"cannot read bathymetry: {e}", file=scene.file,
                              key=f"{KEY}.bathymetry_file", value=p.bathymetry_file) from None
    if np.any(h_int <= 0):
        raise ConfigError("bathymetry has dry or negative depth", file=scene.file,
                          key=f"{KEY}.bathymetry", value=float(h_int.min()),
                          expected="depths above 0 m everywhere")
    sides = (p.west, p.east, p.south, p.north)
    codes = tuple({"wall": kernels.WALL, "periodic": kernels.PERIODIC,
                   "wavemaker": kernels.INFLOW}[s] for s in sides)
    h = depth_with_ghosts(g, h_int, codes)
    grav = scene.water.gravity
    widths = {s: getattr(p, f"sponge_{s}") for s in ("west", "east", "south", "north")}
    sponge = forcing.sponge_rate(g, widths, p.sponge_rate_value()) \
        if any(w > 0 for w in widths.values()) else None
    wm = None
    h_ref = float(np.mean(h_int))
    if p.wavemaker == "source":
        i_s = int(np.clip(np.searchsorted(xc, p.wavemaker_x), 0, gp.nx - 1))
        wm = forcing.SourceWavemaker(g, height=p.wave_height, period_s=p.wave_period,
                                     direction_deg=p.wave_direction, x_s=p.wavemaker_x,
                                     width=p.wavemaker_width, ramp=p.wavemaker_ramp,
                                     depth=float(np.mean(h_int[:, i_s])), g=grav)
    elif p.wavemaker == "boundary":
        wm = forcing.BoundaryWavemaker(g, height=p.wave_height, period_s=p.wave_period,
                                       depth=float(np.mean(h_int[:, 0])), ramp=p.wavemaker_ramp,
                                       g=grav)
    m = make(g, h, gravity=grav, density=scene.water.density, boundaries=sides,
              reconstruction=p.reconstruction, limiter=p.limiter, cfl=p.cfl,
              dt_growth=p.dt_growth, dt_min=scene.time.dt_min,
              dt_max=scene.time.dt_max, time_order=p.time_order, hydrostatic=p.hydrostatic,
              poisson_solver=p.poisson_solver, poisson_tol=p.poisson_tol,
              poisson_maxiter=p.poisson_maxiter, amg_rebuild=p.amg_rebuild, sponge=sponge,
              wavemaker=wm, pressure_gradient=p.pressure_gradient, threads=p.threads if p.threads > 0 else kernels.config_threads())
    if p.initial == "standing":
        L = p.initial_wavelength or gp.nx * gp.dx
        k = 2 * math.pi / L
        eta = p.initial_amplitude * np.cos(k * (xc - gp.x0))
        m.set_surface(np.broadcast_to(eta, (gp.ny, gp.nx)).copy())
    m.h_ref = h_ref
    return m


def _this_window(by_time: dict, t0: float, t1: float, value) -> dict:
    """``by_time`` (window end time -> what was exchanged then) reduced to this window:
    ``value`` at t1, and the entry of t0 kept, so that a repeated (restored) window
    [t0, t1] finds the same start."""
    out = {round(t1, 9): value}
    if round(t0, 9) in by_time:
        out[round(t0, 9)] = by_time[round(t0, 9)]
    return out


def _replaced_source(t):
    """The lid source of a restored state whose ice the next window hands over again."""
    raise SimulationError(f"nonhydrostatic waves: the lid of a restored state was used at "
                          f"t = {t} s before the next window set its ice")


def _union(a, b):
    """A lid source covering the columns of both ``a`` and ``b`` (b wins where both)."""
    def src(t):
        ma, za, wa, ua = a(t)
        mb, zb, wb, ub = b(t)
        cb = mb != 0
        return (np.where(cb, mb, ma), np.where(cb, zb, za), np.where(cb, wb, wa),
                np.where(cb[..., None], ub, ua))
    return src


class NonhydrostaticWaves(WaveBackend):
    """Wave backend `nonhydrostatic` (Ma, Shi & Kirby 2012 numerics)."""

    #: the records' samplers (a backend over MPI ranks replaces them with collective ones)
    Gauges, Energy = diagnostics.Gauges, diagnostics.Energy

    def __init__(self, scene):
        super().__init__(scene)
        self.p = scene.wave.params
        self.model: Model | None = None
        self._rows: list[dict] = []
        self._snaps: list[dict] = []  # snapshot rows (only windows ending on a snapshot time)
        self._saved = None
        self._sent: dict = {}  # window end time (s) -> WaveFields sent then (see _fields)
        self._ice_at: dict = {}  # window end time (s) -> IceFields received for it (IceLid)
        self._cover = None  # (window start, covered cells) kept over an implicit window's passes
        self._snap_next = None  # time (s) of the next snapshot; None: no snapshots

    # ---- set-up --------------------------------------------------------------------------

    def new_model(self) -> Model:
        return model_from_scene(self.scene)

    def initialize(self) -> Grid:
        self.model = self.new_model()
        m = self.model
        self.gauges = self.Gauges(m, self.p.gauges)
        self.regions = [list(r) for r in self.p.energy_regions]
        self.energy = self.Energy(m, self.regions)
        self.object_lid = objects.ObjectLid(m.grid, self.p.objects) if self.p.objects else None
        self._ice_cells = np.zeros(0, dtype=np.int64)
        if self.object_lid is not None:
            m.set_lid(self.object_lid, self.p.roughness if self.p.drag else None)
        if self.p.snapshot_interval > 0:
            self._snap_next = float(self.p.snapshot_start)
            self._rows_j = [diagnostics.transect_row(m, y) for y in self.p.transects]
        self._record()
        gp = self.scene.grid
        return Grid(gp.x0, gp.y0, gp.dx, gp.dy, gp.nx, gp.ny,
                    m.h[m.grid.interior].copy())

    def statics(self):
        m = self.model
        attrs = {"layers": m.grid.nz, "cells": m.grid.cells,
                 "reconstruction": self.p.reconstruction, "limiter": self.p.limiter or "",
                 "time_order": m.order, "hydrostatic": bool(m.hydrostatic),
                 "poisson_solver": "none" if m.solver is None else m.solver.method,
                 "sigma_levels": m.grid.sigf.tolist()}
        ds = {}
        if len(self.gauges.points):
            ds["gauges/position"] = self.gauges.points.copy()
        if self.regions:
            ds["energy/regions"] = np.asarray(self.regions, dtype=np.float64)
        if self._snap_next is not None:
            g = m.grid
            ds["snapshots/x"] = g.xc().copy()
            ds["snapshots/y"] = g.yc().copy()
            if self.p.snapshot_volume:
                ds["snapshots/sigma"] = g.sigf.copy()
                shape = (g.nz + 1, g.ny, g.nx)
                ds["snapshots/mesh_x"] = np.broadcast_to(g.xc(), shape).copy()
                ds["snapshots/mesh_y"] = np.broadcast_to(g.yc()[:, None], shape).copy()
            for i, j in enumerate(self._rows_j):
                ds[f"transect{i}/x"] = g.xc().copy()
                ds[f"transect{i}/y"] = np.array([g.yc()[j]])
                ds[f"transect{i}/sigma"] = g.sigf.copy()
        return attrs, ds

    def variables(self):
        g, gz = ("time", "gauge"), ("gauge", "xyz")
        v = {
            "gauges/eta": Var("m", "surface elevation at the gauges", g,
                              "sea_surface_height_above_mean_sea_level", "position"),
            "gauges/u": Var("m s-1", "x velocity at the gauges", g, "sea_water_x_velocity",
                            "position"),
            "gauges/v": Var("m s-1", "y velocity at the gauges", g, "sea_water_y_velocity",
                            "position"),
            "gauges/w": Var("m s-1", "upward velocity at the gauges", g,
                            "upward_sea_water_velocity", "position"),
            "gauges/p": Var("Pa", "non-hydrostatic pressure at the gauges", g,
                            coordinates="position"),
            "gauges/p_dyn": Var("Pa", "dynamic pressure p + rho g eta at the gauges (eq 14)", g,
                                coordinates="position"),
            "gauges/position": Var("m", "gauge position x, y, z (z up from still water)", gz),
            "energy/E": Var("J m-2", "mean wave energy per unit area of the region (eq 15)",
                            ("time", "region")),
            "energy/regions": Var("m", "region bounds x_a, x_b, y_a, y_b", ("region", "bound")),
            "totals/mass": Var("kg", "water mass of the domain", ("time",)),
            "totals/kinetic": Var("J", "kinetic wave energy of the domain", ("time",)),
            "totals/potential": Var("J", "potential wave energy of the domain", ("time",)),
            "totals/drag_work": Var("J", "work of the floe-bottom drag on the water",
                                    ("time",)),
            "snapshots/x": Var("m", "x of the cell centres", ("x",)),
            "snapshots/y": Var("m", "y of the cell centres", ("y",)),
            "snapshots/eta": Var("m", "top of the water column: the free surface in open "
                                 "water, the floe or object bottom where covered",
                                 ("time", "y", "x")),
            "snapshots/covered": Var("1", "1 under ice or an object, 0 in open water",
                                     ("time", "y", "x")),
            "snapshots/sigma": Var("1", "sigma of the layer faces (0 bed, 1 surface; z = -h + "
                                   "sigma D, eq 3)", ("sigma",)),
            "snapshots/mesh_x": Var("m", "x of the sigma mesh nodes", ("sigma", "y", "x")),
            "snapshots/mesh_y": Var("m", "y of the sigma mesh nodes", ("sigma", "y", "x")),
            "snapshots/z": Var("m", "height of the sigma faces", ("time", "sigma", "y", "x")),
            "snapshots/u": Var("m s-1", "x velocity on the sigma faces",
                               ("time", "sigma", "y", "x"), "sea_water_x_velocity"),
            "snapshots/v": Var("m s-1", "y velocity on the sigma faces",
                               ("time", "sigma", "y", "x"), "sea_water_y_velocity"),
            "snapshots/w": Var("m s-1", "upward velocity on the sigma faces",
                               ("time", "sigma", "y", "x"), "upward_sea_water_velocity"),
            "snapshots/p": Var("Pa", "non-hydrostatic pressure on the sigma faces",
                               ("time", "sigma", "y", "x")),
            "transect*/x": Var("m", "x of the cell centres", ("x",)),
            "transect*/y": Var("m", "y of the transect's grid row", ("y",)),
            "transect*/sigma": Var("1", "sigma of the layer faces (0 bed, 1 surface; z = -h + "
                                   "sigma D, eq 3)", ("sigma",)),
            "transect*/z": Var("m", "height of the sigma faces", ("time", "sigma", "x")),
            "transect*/p_dyn": Var("Pa", "dynamic pressure p + rho g (D - h) on the sigma "
                                   "faces (eq 14)", ("time", "sigma", "x")),
            "transect*/u": Var("m s-1", "x velocity at the layer centres",
                               ("time", "layer", "x"), "sea_water_x_velocity"),
            "transect*/w": Var("m s-1", "upward velocity at the layer centres",
                               ("time", "layer", "x"), "upward_sea_water_velocity"),
            "transect*/covered": Var("1", "1 under ice or an object", ("time", "x")),
        }
        for i, o in enumerate(self.p.objects):
            unit = "rad" if o.motion == "roll" else "m"
            v[f"object{i}/force"] = Var("N", "fluid force on the object", ("time", "xyz"))
            v[f"object{i}/displacement"] = Var(unit, f"displacement of the {o.motion} motion",
                                               ("time",))
        return v

    # ---- stepping ------------------------------------------------------------------------

    def propose_step(self) -> float:
        """The model's step (CFL), shortened so that a window ends on the next snapshot
        time (halved when the step would leave a remainder shorter than itself, so that no
        sliver window follows)."""
        dt = self.model.propose_dt()
        if self._snap_next is not None:
            rest = self._snap_next - self.model.t
            dt_min = self.scene.time.dt_min
            if rest >= dt_min:
                if dt >= rest:
                    dt = rest
                elif dt > 0.5 * rest and 0.5 * rest >= dt_min:
                    dt = 0.5 * rest
        return dt

    def advance(self, t0, t1, ice: IceFields | None, want, ice_time=None):
        m = self.model
        if not t1 > t0:
            raise SimulationError(f"nonhydrostatic waves: window [{t0}, {t1}] s is empty or "
                                  "reversed")
        if abs(m.t - t0) > 1e-9 * max(1.0, abs(t0)):
            raise SimulationError(f"nonhydrostatic waves: window starts at t0 = {t0} s but the "
                                  f"solver is at t = {m.t} s")
        ice_lid = None
        if ice is not None and ice.cells.size:
            if m.hydrostatic:
                raise SimulationError("nonhydrostatic waves: floating ice needs the "
                                      "non-hydrostatic pressure (wave.nonhydrostatic."
                                      "hydrostatic = true)")
            k0 = round(t0, 9)
            if ice_time is not None and abs(ice_time - t1) <= 1e-9 * max(1.0, abs(t1)):
                # implicit iterate (fields of t1): the lid moves at the mean velocity of the ice
                # handed over at t0 (objects.IceLid)
                prev = self._ice_at.get(k0)
                if self._cover is None or self._cover[0] != k0:
                    # one covered set for every pass of the window: that of the ice at t0
                    # (the first pass's where there is none), objects.IceLid
                    ref = prev if prev is not None and prev.cells.size else ice
                    self._cover = (k0, ref.cells[ref.covered(m.grid.dx * m.grid.dy)])
                ice_lid = objects.IceLid(m.grid, ice, t0, prev, t1, cover=self._cover[1])
            else:
                ice_lid = objects.IceLid(m.grid, ice, t0)
            self._ice_at = _this_window(self._ice_at, t0, t1, ice)
        if ice_lid is not None or self.object_lid is not None:
            src = self.object_lid
            if ice_lid is not None:
                src = ice_lid if src is None else _union(src, ice_lid)
            if m.lid is None or m.lid.source is not src:
                m.set_lid(src, self.p.roughness if self.p.drag else None)
        elif m.lid is not None and m.lid.source is not None:
            m.set_lid(None)
        m.t = t0
        if m.lid is not None:
            m.lid.impulse[...] = 0.0
        m.advance_to(t1)
        self._p_lid_mean = None if m.lid is None else m.lid.impulse / (t1 - t0)
        self._record()
        if want is None:
            return None
        cells = np.asarray(want, dtype=np.int64)
        fields = self._fields(cells, ice, t0, t1)
        # what the ice side receives as wave1 now is its wave0 in the next window
        self._sent = _this_window(self._sent, t0, t1, fields)
        return fields

    def _fields(self, cells, ice, t0, t1):
        """eta and the fluid force of the cells asked for in the window [t0, t1] (s).

        The lid pressure is its mean over the window (``lid.Lid.impulse``), so that the
        impulsive pressure of a change of the lid's velocity at the window start (the
        added-mass force) reaches the ice. The split with the ice side: the ice adds the
        buoyancy rho g V_sub of its elements below the eta given here
        (``ice_solver.buoyancy``). Under ice eta is z_b + ``lid.head`` clipped into
        [z_b, z_t] of the cell: ``lid.head`` is -z_b of the lid's latest stage (the solved
        head is ``lid.excess``), so eta there is the still water level up to the lid's motion
        within that stage, and the ice side's part of the lid force is rho g (eta - z_b) dx dy;
        the force returned is the rest: the lid pressure force minus that (the lid pressure
        above the still water's: the wave's and the non-hydrostatic part), the
        horizontal pressure on the floe sides measured against the level the window-mean lid
        pressure stands for, z_b + p_lid / (rho g) clipped as eta (``objects.cell_forces``
        with ``level``: floes smaller than a cell share a covered region), and the drag. In open
        cells eta is the free surface and the force 0.

        The ice side holds the force over the next window and applies the buoyancy below an
        eta it interpolates linearly from the last window's eta (e0) to this one's (e1), at
        its own moving position, so over the window it adds on average
        rho g ((e0 + e1) / 2 - mean z_b) dx dy. That mean, not rho g (e1 - z_b1) dx dy, is
        what is subtracted from the window-mean lid force: with the end value the force kept
        rho g A (z_b1 - mean z_b) = rho g A w dt / 2, a force along the velocity, i.e. a
        negative heave damping rho g A dt / 2 that grows with the window. The lid moves
        linearly in a window (``objects.IceLid``) and ``lid.zb`` is its z_b1 at t1
        (``lid.Lid.end_step``), so mean z_b = z_b1 - w (t1 - t0) / 2.
        """
        m = self.model
        g = m.grid
        eta_all = m.eta.ravel().copy()
        force = np.zeros((cells.size, 3))
        lid = m.lid
        if lid is not None and lid.source is not None and np.any(lid.mask):
            cov = (lid.mask != 0).ravel()
            zb = lid.zb.ravel()
            zt = np.full_like(zb, np.inf)
            if ice is not None and ice.cells.size:
                zt[ice.cells] = ice.z_t
            e = np.clip(zb + lid.head.ravel(), zb, zt)
            lev = np.clip(zb + self._p_lid_mean.ravel() / (m.rho * m.g), zb, zt)
            F = objects.cell_forces(m, self._p_lid_mean,
                                    level=lev.reshape(g.ny, g.nx)).reshape(-1, 3)
            e0 = e.copy()
            prev = self._sent.get(round(t0, 9))
            if prev is not None and prev.cells.size:
                # the ice side's wave0: cells it lacked take e1 there too
                pos = np.minimum(np.searchsorted(prev.cells, np.arange(e.size)),
                                 prev.cells.size - 1)
                hit = prev.cells[pos] == np.arange(e.size)
                e0 = np.where(hit, np.asarray(prev.eta)[pos], e)
            zb_mean = zb - 0.5 * lid.w.ravel() * (t1 - t0)
            buoy = m.rho * m.g * (0.5 * (e0 + e) - zb_mean) * g.dx * g.dy
            F[:, 2] -= np.where(cov, buoy, 0.0)
            eta_all = np.where(cov, e, eta_all)
            force = F[cells]
        return WaveFields(cells=cells.copy(), eta=eta_all[cells], force=force)

    # ---- records -------------------------------------------------------------------------

    def _record(self):
        m = self.model
        row = {"t": m.t}
        if len(self.gauges.points):
            row["gauges"] = self.gauges.sample(m)
        energy, tot = self.energy.sample(m)
        if self.regions:
            row["energy"] = energy
        row["totals"] = dict(tot, drag_work=m.drag_work)  # J, lid.Lid._drag
        if self._snap_next is not None and m.t >= self._snap_next - SNAP_TOL:
            self._snapshot()
        if self.object_lid is not None:
            pm = getattr(self, "_p_lid_mean", None)
            F = objects.cell_forces(m, pm) if np.any(m.lid_mask) else np.zeros((m.grid.ny,
                                                                              m.grid.nx, 3))
            row["objects"] = []
            for o, f in zip(self.object_lid.objects, self.object_lid.masks(m.t)):
                s, _ = self.object_lid.motion(o, m.t)
                row["objects"].append((F[f].sum(axis=0), s))
        self._rows.append(row)

    def _snapshot(self):
        """Record the fields of a snapshot (a window ending on, or just past, its time)."""
        m = self.model
        self._snaps.append(dict(self._snapshot_fields(m), t=m.t))
        iv = self.p.snapshot_interval
        while self._snap_next <= m.t + SNAP_TOL:
            self._snap_next += iv

    def _snapshot_fields(self, m) -> dict:
        """eta, covered, the transects' fields and, with ``snapshot_volume``, the 3-D ones."""
        eta, cov = diagnostics.surface(m)
        snap = {"eta": eta, "covered": cov,
                "transects": [diagnostics.transect(m, j) for j in self._rows_j]}
        if self.p.snapshot_volume:
            snap.update(diagnostics.volume(m))
        return snap

    def _snapshot_series(self, out):
        snaps, self._snaps = self._snaps, []
        if not snaps:
            return
        t = np.array([s["t"] for s in snaps])
        out["snapshots"] = {"t": t, "eta": np.stack([s["eta"] for s in snaps]),
                            "covered": np.stack([s["covered"] for s in snaps])}
        if self.p.snapshot_volume:
            for name in diagnostics.VOLUME_NAMES:
                out["snapshots"][name] = np.stack([s[name] for s in snaps])
        for i in range(len(self._rows_j)):
            out[f"transect{i}"] = {"t": t}
            for name in diagnostics.TRANSECT_NAMES:
                out[f"transect{i}"][name] = np.stack([s["transects"][i][name] for s in snaps])

    def series(self):
        out = {}
        self._snapshot_series(out)
        if self._saved is not None:  # rows kept since the save are handed out: drop all
            self._saved = (self._saved[0], 0, 0, self._saved[3])
        if not self._rows:
            return out
        rows, self._rows = self._rows, []
        t = np.array([r["t"] for r in rows])
        if "gauges" in rows[0]:
            out["gauges"] = {"t": t}
            for name in diagnostics.Gauges.NAMES:
                out["gauges"][name] = np.vstack([r["gauges"][name] for r in rows])
        if "energy" in rows[0]:
            out["energy"] = {"t": t, "E": np.vstack([r["energy"] for r in rows])}
        out["totals"] = {"t": t}
        for name in ("mass", "kinetic", "potential", "drag_work"):
            out["totals"][name] = np.array([r["totals"][name] for r in rows])
        if "objects" in rows[0]:
            for i in range(len(rows[0]["objects"])):
                out[f"object{i}"] = {
                    "t": t, "force": np.vstack([r["objects"][i][0] for r in rows]),
                    "displacement": np.array([r["objects"][i][1] for r in rows])}
        return out

    def save(self):
        self._saved = (self.model.save(), len(self._rows), len(self._snaps), self._snap_next)

    def restore(self):
        if self._saved is None:
            raise SimulationError("nonhydrostatic waves: restore without a save")
        state, n, n_snap, snap_next = self._saved
        self.model.restore(copy.deepcopy(state))
        del self._rows[n:]
        del self._snaps[n_snap:]
        self._snap_next = snap_next

    def get_state(self):
        m = self.model
        source = None if m.lid is None or m.lid.source is None else \
            "objects" if m.lid.source is self.object_lid else "ice"
        return {"model": m.get_state(), "lid_source": source, "snap_next": self._snap_next,
                "p_lid_mean": getattr(self, "_p_lid_mean", None),
                "sent": {k: f.to_arrays() for k, f in self._sent.items()},
                "ice_at": {k: f.to_arrays() for k, f in self._ice_at.items()}}

    def set_state(self, state):
        m = self.model
        m.set_state(state["model"])
        if m.lid is not None:
            # the source the next window replaces (ice) or keeps (the objects)
            m.lid.source = {"objects": self.object_lid, "ice": _replaced_source,
                            None: None}[state["lid_source"]]
        self._snap_next = state["snap_next"]
        self._p_lid_mean = state["p_lid_mean"]
        self._sent = {k: WaveFields.from_arrays(a) for k, a in state["sent"].items()}
        self._ice_at = {k: IceFields.from_arrays(a) for k, a in state["ice_at"].items()}
        self._rows, self._snaps, self._saved, self._cover = [], [], None, None

    def finish(self):
        m = self.model
        attrs = {"steps": int(m.steps), "t_end": float(m.t),
                 "time_explicit_s": m.timers["explicit"], "time_poisson_s": m.timers["poisson"],
                 "time_total_s": m.timers["total"]}
        if m.solver is not None:
            for k, v in m.solver.stats().items():
                attrs[f"poisson_{k}"] = v
        lid_solver = None if m.lid is None else m.lid.solver
        if lid_solver is not None:  # the pressure solve with the ice lid (nz + 1 levels)
            attrs["poisson_lid_method"] = lid_solver.method
            for k, v in lid_solver.stats().items():
                attrs[f"poisson_lid_{k}"] = v
        return attrs, {}
