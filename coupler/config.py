"""Scene files: TOML parsed into typed, frozen config objects.

Every key of every section is declared once, here or in a backend's params module, with its
type, unit, default, bounds and a line of documentation (``schema.param``). Unknown keys, wrong types
and out-of-range values raise ``ConfigError`` naming the file, the dotted key, the value and what
was expected. ``--set dotted.key=value`` overrides are applied to the raw TOML before validation,
so they are checked exactly like file values.

Backend sections (``[wave.<backend>]``, ``[ice.<backend>]``) are declared in the backend's own
light params module (no numba or LAMMPS import), listed in ``BACKENDS``. A params class may define
``validate(self, scene, key)`` for cross-checks and, for ice backends, ``stable_dt(self, scene)``
(the stability limit of the DEM step computed from the scene alone) and
``heave_period(self, scene)`` (the shortest heave period of the floes, s: the time scale of the
window cap ``window_cap`` and of the implicit residual's floors). This module names no solver:
backends are import paths, loaded when a scene selects them.

Kept in one module (about 700 lines): it is the core sections' declarations, one block per
section, and the one loader that checks them; splitting it would scatter the schema.
"""
from __future__ import annotations

import dataclasses
import importlib
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from .errors import ConfigError
from .schema import build, coerce, ctx_error, describe, param

# --------------------------------------------------------------------------------------------
# backend registry: section class and backend class, by import path (imported lazily)

BACKENDS: dict[str, dict[str, tuple[str, str]]] = {
    "wave": {
        "linear": ("wave_solver.linear:LinearParams", "wave_solver.linear:LinearWaves"),
        "nonhydrostatic": ("wave_solver.nonhydrostatic.params:NonhydrostaticParams",
                           "wave_solver.nonhydrostatic.backend:NonhydrostaticWaves"),
    },
    "ice": {
        "rigid": ("ice_solver.rigid_params:RigidParams", "ice_solver.rigid:RigidIce"),
        "lammps": ("ice_solver.lammps.params:LammpsParams", "ice_solver.lammps.backend:LammpsIce"),
    },
}

#: backends with numba kernels -> the module giving ``notice()`` (the first-run line, None
#: when every kernel is in numba's cache) and ``warmup()`` (compile them all ahead)
COMPILED: dict[str, dict[str, str]] = {
    "wave": {"nonhydrostatic": "wave_solver.nonhydrostatic.kernels_cache"},
}

#: optional tables of the ice section whose schema lives with their builder
ICE_TABLES: dict[str, str] = {
    "field": "ice_solver.floe_fields:FieldParams",
}


#: backends whose component can run as several processes: "<component>.<backend>" -> the
#: launcher, an object with ``prefix(params) -> list[str]`` (the command-line prefix the
#: coordinator starts the component behind, [] for one process; ``params`` the backend's
#: table) and ``main(serve) -> int`` (run by every process of the component under that
#: prefix; ``serve(factory)`` serves the coordinator with the backend ``factory(scene)`` makes)
LAUNCHERS: dict[str, str] = {
    "ice.lammps": "ice_solver.lammps.mpi:MpiLauncher",
    "wave.nonhydrostatic": "wave_solver.nonhydrostatic.mpi:MpiLauncher",
}


def load_object(path: str):
    """Import ``"package.module:Name"``."""
    mod, _, name = path.partition(":")
    return getattr(importlib.import_module(mod), name)


def launcher(key: str):
    """The launcher registered as ``key`` ("<component>.<backend>", ``LAUNCHERS``)."""
    if key not in LAUNCHERS:
        raise ConfigError("no such launcher", key="--launcher", value=key,
                          expected="one of " + ", ".join(sorted(LAUNCHERS)))
    return load_object(LAUNCHERS[key])


def backend_launcher(scene, component: str):
    """(key, launcher) of the backend the scene selects for ``component``; launcher None
    when that backend registers none."""
    key = f"{component}.{getattr(scene, component).backend}"
    return key, (launcher(key) if key in LAUNCHERS else None)


def _resolve_backend(kind: str):
    def resolve(obj, data, ctx, prefix):
        params = {}
        for name, (pcls, _) in BACKENDS[kind].items():
            if name in data and name != obj.backend:
                raise ctx_error(ctx, f"{prefix}.{name}", "a table for a backend the scene does "
                                 "not select", None, f"{prefix}.backend = \"{name}\" or no "
                                 f"[{prefix}.{name}] table")
            if name in data:
                params[name] = coerce(ctx, f"{prefix}.{name}", data[name], load_object(pcls), None)
        if obj.backend is not None and obj.backend not in params:
            params[obj.backend] = build(load_object(BACKENDS[kind][obj.backend][0]), {}, ctx,
                                        f"{prefix}.{obj.backend}")
        extra = {}
        if kind == "ice":
            for name, pcls in ICE_TABLES.items():
                if name in data:
                    extra[name] = coerce(ctx, f"{prefix}.{name}", data[name], load_object(pcls),
                                          None)
        return dataclasses.replace(obj, params=params.get(obj.backend), tables=extra) \
            if obj.backend is not None else dataclasses.replace(obj, tables=extra)
    return resolve


# --------------------------------------------------------------------------------------------
# core sections


@dataclass(frozen=True, kw_only=True)
class SceneInfo:
    name: str = param(doc="Scene name; the default output file is runs/<name>.h5.")
    duration: float = param(unit="s", gt=0, le=1e9, doc="Simulated time to run (at most "
                            "1e9 s: simulated time is counted in int64 nanosecond ticks).")
    description: str = param("", doc="Free text.")


@dataclass(frozen=True, kw_only=True)
class TimeParams:
    dt_min: float = param(1e-4, unit="s", gt=0, doc="Smallest coupling window (wave step); "
                          "a stable step below it stops the run.")
    dt_max: float = param(1.0, unit="s", gt=0, doc="Largest coupling window (wave step).")
    ice_dt: float = param(1e-5, unit="s", gt=0, doc="Configured DEM substep; the ice side uses "
                          "min(ice_dt, stable limit) and a value above the limit is refused.")
    window: float = param(1e-2, unit="s", gt=0, doc="Window length for scenes without a wave "
                          "component (ice only).")
    output_interval: float = param(0.0, unit="s", ge=0, doc="Interval of field snapshots "
                                   "(0: none). Time series are recorded every window.")


@dataclass(frozen=True, kw_only=True)
class GridParams:
    nx: int = param(unit="cells", gt=0, doc="Cells along x.")
    ny: int = param(1, unit="cells", gt=0, doc="Cells along y (1 for a 2-D vertical flume).")
    dx: float = param(unit="m", gt=0, doc="Cell size along x.")
    dy: float = param(1.0, unit="m", gt=0, doc="Cell size along y.")
    x0: float = param(0.0, unit="m", doc="x of the grid's left edge.")
    y0: float = param(0.0, unit="m", doc="y of the grid's front edge.")
    depth: float = param(unit="m", gt=0, doc="Still-water depth (flat bottom; a backend may "
                         "define bathymetry of its own).")

    @property
    def x1(self) -> float:
        return self.x0 + self.nx * self.dx

    @property
    def y1(self) -> float:
        return self.y0 + self.ny * self.dy


@dataclass(frozen=True, kw_only=True)
class WaterParams:
    density: float = param(1025.0, unit="kg/m^3", gt=0, doc="Sea-water density rho_w.")
    gravity: float = param(9.81, unit="m/s^2", gt=0, doc="Gravitational acceleration g.")


@dataclass(frozen=True, kw_only=True)
class CouplingParams:
    scheme: str = param("explicit", choices=("explicit", "implicit", "auto"),
                        doc="explicit: staggered, one pass per window; implicit: the window is "
                        "repeated (save/restore) until the interface residual is under "
                        "tolerance; auto: explicit where the floes' largest heave added mass "
                        "is below their mass (A33 / M < 1, A33 = 4/3 rho_w a^3 of a disc of "
                        "the floe's plan area), else implicit.")
    tolerance: float = param(1e-6, gt=0, doc="Implicit scheme: the interface residual to reach: "
                             "the largest, over the interface quantities (ice: z_t, z_b, volume, "
                             "velocity, acceleration, those the wave backend reads; force: eta, "
                             "force), of the RMS change of "
                             "that quantity in one pass divided by its scale (the largest RMS it "
                             "has had in the run, at least the ice thickness L, L A_cell, L/T, "
                             "L/T^2, rho_w g L A_cell for z, volume, velocity, acceleration, "
                             "force; T the shortest heave period). Dimensionless.")
    max_iterations: int = param(30, gt=0, doc="Implicit scheme: iterations (coupled passes) per "
                                "window before the run stops with an error.")
    accelerator: str = param("iqn-ils", choices=("iqn-ils", "iqn-imvj", "aitken", "constant"),
                             doc="Implicit scheme: how the next guess is made from the passes "
                             "so far: iqn-ils (interface quasi-Newton, inverse Jacobian from "
                             "least squares, Degroote et al. 2009), iqn-imvj (the same with the "
                             "inverse Jacobian of past windows kept as a multi-vector update, "
                             "Lindner et al. 2015: fields of many floes), aitken (dynamic "
                             "under-relaxation, Kuettler & Wall 2008) or constant relaxation.")
    interface: str = param("force", choices=("ice", "force"),
                           doc="Implicit scheme: the unknown that is iterated: ice (the per-cell "
                           "ice fields handed to the wave side) or force (the wave fields eta and "
                           "force handed to the ice side).")
    relaxation: float = param(0.5, gt=0, le=1, doc="Implicit scheme: relaxation factor of the "
                              "first pass of a window without secant history (aitken: its start "
                              "value; constant: every pass).")
    reuse: int = param(8, unit="windows", ge=0, doc="iqn-ils: the secant pairs of this many past "
                       "windows are kept (on the same cells and covered cells) for the next "
                       "window's first update; iqn-imvj: the Jacobian updates of this many past "
                       "windows (on the cells they share with the window, where the cover is "
                       "the same). Only windows within 5 % of the window's length are reused.")
    filter: float = param(1e-2, ge=0, lt=1, doc="iqn-ils, iqn-imvj: QR filter; a secant column "
                          "whose part orthogonal to the newer columns is below this fraction of "
                          "its norm is dropped (near-dependent).")
    halo: int = param(2, unit="cells", ge=0, doc="Cells around the ice-covered ones whose wave "
                      "fields are sent to the ice.")
    window_fraction: float = param(0.1, ge=0, le=1, doc="Coupled scenes: windows are capped at "
                                   "this fraction of the shortest floe heave period 2 pi "
                                   "sqrt(rho_i t / (rho_w g)), which a held fluid force must "
                                   "resolve (longer windows make explicit coupling unstable); "
                                   "0 turns the cap off.")


@dataclass(frozen=True, kw_only=True)
class FloeParams:
    shape: str = param(choices=("box", "disc", "ellipse", "polygon"), doc="Plan shape.")
    center: list[float] = param(unit="m", length=2, doc="[x, y] of the centre in plan.")
    thickness: float = param(1.0, unit="m", gt=0, doc="Floe thickness.")
    length: Optional[float] = param(None, unit="m", gt=0, doc="box: side along x; ellipse: "
                                    "full axis along x.")
    width: Optional[float] = param(None, unit="m", gt=0, doc="box: side along y; ellipse: "
                                   "full axis along y.")
    radius: Optional[float] = param(None, unit="m", gt=0, doc="disc: radius.")
    vertices: Optional[list[list[float]]] = param(None, unit="m", doc="polygon: [[x, y], ...] "
                                                  "relative to center, counter-clockwise.")
    yaw: float = param(0.0, unit="deg", doc="Rotation about z, counter-clockwise.")
    offset_z: float = param(0.0, unit="m", doc="Release height above the floe's equilibrium "
                            "(floating) position.")
    density: Optional[float] = param(None, unit="kg/m^3", gt=0, doc="Ice density (default "
                                     "ice.density).")
    velocity: list[float] = param([0.0, 0.0, 0.0], unit="m/s", length=3,
                                  doc="Initial velocity [u, v, w].")

    def half_extent(self) -> float:
        """Radius (m) of a circle around ``center`` that holds the whole plan shape."""
        if self.shape == "box":
            return 0.5 * math.hypot(self.length, self.width)
        if self.shape == "disc":
            return self.radius
        if self.shape == "ellipse":
            return 0.5 * max(self.length, self.width)
        return max(math.hypot(*v) for v in self.vertices)


def _outline(f: FloeParams, n: int = 64):
    """The floe's plan outline as an (m, 2) array of vertices (m), yaw applied."""
    if f.shape == "box":
        a, b = 0.5 * f.length, 0.5 * f.width
        pts = [(-a, -b), (a, -b), (a, b), (-a, b)]
    elif f.shape == "polygon":
        pts = f.vertices
    else:
        a, b = (f.radius, f.radius) if f.shape == "disc" else (0.5 * f.length, 0.5 * f.width)
        th = [2 * math.pi * k / n for k in range(n)]
        pts = [(a * math.cos(t), b * math.sin(t)) for t in th]
    c, s = math.cos(math.radians(f.yaw)), math.sin(math.radians(f.yaw))
    return [(f.center[0] + c * x - s * y, f.center[1] + s * x + c * y) for x, y in pts]


def _inside(p, poly) -> bool:
    """Point ``p`` strictly inside polygon ``poly`` (even-odd rule)."""
    x, y = p
    inside = False
    for (x1, y1), (x2, y2) in zip(poly, poly[1:] + poly[:1]):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _cross(a, b, c, d) -> bool:
    """Segments ab and cd cross at an interior point of both (touching is not crossing)."""
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    return orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0


def _overlap(f: FloeParams, g: FloeParams) -> bool:
    """The plan shapes of two floes overlap (more than touching)."""
    if math.dist(f.center, g.center) >= f.half_extent() + g.half_extent():
        return False
    p, q = _outline(f), _outline(g)

    def shrunk(poly, c):  # vertices moved a hair towards the centre: touching is not inside
        return [(c[0] + (x - c[0]) * (1 - 1e-9), c[1] + (y - c[1]) * (1 - 1e-9)) for x, y in poly]
    if any(_inside(v, q) for v in shrunk(p, f.center)) or \
            any(_inside(v, p) for v in shrunk(q, g.center)):
        return True
    return any(_cross(a, b, c, d) for a, b in zip(p, p[1:] + p[:1])
               for c, d in zip(q, q[1:] + q[:1]))


def _validate_floe(f: FloeParams, ctx, key):
    need = {"box": ("length", "width"), "disc": ("radius",), "ellipse": ("length", "width"),
            "polygon": ("vertices",)}[f.shape]
    for n in need:
        if getattr(f, n) is None:
            raise ctx_error(ctx, f"{key}.{n}", f"missing for shape '{f.shape}'", None,
                             "a positive number" if n != "vertices" else "a list of [x, y]")
    if f.shape == "polygon":
        if len(f.vertices) < 3 or any(len(v) != 2 for v in f.vertices):
            raise ctx_error(ctx, f"{key}.vertices", "bad polygon", f.vertices,
                             "at least 3 vertices [x, y]")


@dataclass(frozen=True, kw_only=True)
class WaveSection:
    __dynamic_tables__ = tuple(BACKENDS["wave"])
    __resolve__ = staticmethod(_resolve_backend("wave"))
    backend: Optional[str] = param(None, choices=tuple(BACKENDS["wave"]),
                                   doc="Wave backend; leave out for a scene without waves "
                                   "(no wave process is started).")
    params: Any = field(default=None, metadata={"internal": True})
    tables: Any = field(default_factory=dict, metadata={"internal": True})


@dataclass(frozen=True, kw_only=True)
class IceSection:
    __dynamic_tables__ = tuple(BACKENDS["ice"]) + tuple(ICE_TABLES)
    __resolve__ = staticmethod(_resolve_backend("ice"))
    backend: Optional[str] = param(None, choices=tuple(BACKENDS["ice"]),
                                   doc="Ice backend; leave out for a wave-only scene (no ice "
                                   "process is started).")
    density: float = param(920.0, unit="kg/m^3", gt=0, doc="Ice density rho_i.")
    floes: list[FloeParams] = param([], doc="Explicit floes ([[ice.floes]] tables).")
    params: Any = field(default=None, metadata={"internal": True})
    tables: Any = field(default_factory=dict, metadata={"internal": True})


@dataclass(frozen=True, kw_only=True)
class OutputParams:
    path: Optional[str] = param(None, doc="HDF5 output file (default runs/<scene.name>.h5; "
                                "--out overrides).")
    record: str = param("headers", choices=("none", "headers", "payloads"),
                        doc="Exchange record: headers and digests, or full payloads (needed "
                        "for `waveice replay`).")
    flush_interval: float = param(0.0, unit="s", ge=0, doc="Wall time between writes of the "
                                  "buffered series to the file (0: every window, so that even "
                                  "a coordinator killed outright loses no completed window, at "
                                  "the cost of a write per dataset per window). Failures and "
                                  "signals always write every completed window first.")
    checkpoint_interval: float = param(0.0, unit="s", ge=0, doc="Simulated time between "
                                       "checkpoints (0: none): at the first window end past "
                                       "each multiple, the state of the coordinator and of "
                                       "every component goes to <out>.ckpt.h5 (the latest "
                                       "kept); `waveice run SCENE --restart CKPT` continues "
                                       "from it.")
    ice_snapshot_interval: float = param(0.0, unit="s", ge=0, doc="Interval of ice snapshots "
                                         "(0: none): lammps: every element's position, "
                                         "velocity, water force, floe, fragment and intact "
                                         "bonds (/ice/elements); rigid: the floe outlines "
                                         "(/ice/outlines); shown by <run>.ice.xmf in ParaView.")


@dataclass(frozen=True, kw_only=True)
class StudyParams:
    """[study]: the runs an experiment needs, run by `waveice study SCENE` (cases.study)."""

    twin: bool = param(False, doc="Also run the floe-free twin of every run (the scene "
                       "without its [ice] tables), against which K_r, K_t and the numerical "
                       "loss are measured (paper section 3c).")
    sweep: Any = param(factory=dict, doc="Table {\"dotted.key\" = [values, ...]}: one run per "
                       "value (per combination with several keys).")
    combine: str = param("product", choices=("product", "zip"), doc="Several sweep keys: "
                         "every combination (product) or the i-th values together (zip, "
                         "lists of one length).")
    analysis: str = param("none", choices=("none", "slab", "pancake", "breakup"),
                          doc="Derived quantities: slab (K_r, K_t of section 3c(1)), pancake "
                          "(k_i of eqs 16-18), breakup (fragments and the floe size "
                          "distribution), none (wall time and status only).")
    front_region: Optional[list[float]] = param(None, unit="m", length=4, doc="[x_a, x_b, "
                                                "y_a, y_b] of the region in front of the ice "
                                                "(eq 15; E_i, E_r, H_0).")
    back_region: Optional[list[float]] = param(None, unit="m", length=4, doc="[x_a, x_b, y_a, "
                                               "y_b] of the region behind the ice (E_t, H).")
    window: Optional[list[float]] = param(None, unit="s", length=2, doc="Averaging window "
                                          "[t0, t1] of the region energies (default: from the "
                                          "arrival of the waves at the back region plus "
                                          "settle_periods, whole periods to the end).")
    settle_periods: float = param(3.0, ge=0, doc="Periods after the wave front before the "
                                  "default averaging window opens.")
    distance: Optional[float] = param(None, unit="m", gt=0, doc="pancake: distance from the "
                                      "front region to the back region of k_i = ln(H_0 / H) / "
                                      "distance (default: the regions' centres' distance).")
    parallel: int = param(1, ge=1, le=16, doc="Runs at a time (each its own processes).")


@dataclass(frozen=True, kw_only=True)
class ComponentsParams:
    wave: str = param("local", choices=("local", "remote"), doc="local: the coordinator "
                      "starts the wave process; remote: it waits for `waveice component wave`.")
    ice: str = param("local", choices=("local", "remote"), doc="As `wave`, for the ice process.")
    transport: str = param("ipc", choices=("ipc", "tcp"), doc="ZeroMQ transport.")
    address: str = param("127.0.0.1", doc="tcp: interface the coordinator binds to.")
    port: int = param(0, ge=0, le=65535, doc="tcp: port the coordinator binds (0: any free "
                      "port).")
    heartbeat: float = param(0.5, unit="s", gt=0, doc="Heartbeat interval of every peer.")
    hang_timeout: float = param(5.0, unit="s", ge=1.0, doc="A peer silent this long is "
                                "declared dead or hung and the run stops (at least 1 s and two "
                                "heartbeats).")
    start_timeout: float = param(120.0, unit="s", gt=0, doc="How long a component may take "
                                 "to say hello, and then to initialise (build its model), "
                                 "before the run stops naming it; a first run adds its "
                                 "kernel compilation estimate, the initialisation a second "
                                 "per MB of the component's memory estimate.")
    window_timeout: float = param(0.0, unit="s", ge=0, doc="Longest wait for one advance "
                                  "(a window or a batch) before the run stops naming the "
                                  "component; 0: automatic, 20 times the slowest advance so "
                                  "far, at least 60 s (start_timeout, and a first run's "
                                  "compilation estimate, before the first).")
    authenticate: bool = param(True, doc="tcp: ZeroMQ CURVE keys (encryption, and only the "
                               "run's components admitted); off only on a loopback address.")
    keyfile: Optional[str] = param(None, doc="tcp: the coordinator.key written by `waveice "
                                   "keygen` (default: fresh keys per run, written beside the "
                                   "output for remote components).")


@dataclass(frozen=True, kw_only=True)
class SceneSpec:
    scene: SceneInfo = param(doc="")
    time: TimeParams = param(factory=TimeParams)
    grid: Optional[GridParams] = param(None)
    water: WaterParams = param(factory=WaterParams)
    coupling: CouplingParams = param(factory=CouplingParams)
    wave: WaveSection = param(factory=WaveSection)
    ice: IceSection = param(factory=IceSection)
    output: OutputParams = param(factory=OutputParams)
    components: ComponentsParams = param(factory=ComponentsParams)
    study: Optional[StudyParams] = param(None)


@dataclass(frozen=True, kw_only=True)
class Scene:
    """A validated scene: the typed sections plus where they came from (the file, its text and
    the ``--set`` overrides applied to it)."""

    file: str
    text: str
    raw: dict
    spec: SceneSpec
    overrides: tuple[str, ...] = ()

    def __getattr__(self, name):  # scene.time, scene.grid, ... forward to the spec
        if name in ("file", "text", "raw", "spec", "overrides"):
            raise AttributeError(name)
        return getattr(self.spec, name)

    @property
    def has_wave(self) -> bool:
        return self.spec.wave.backend is not None

    @property
    def has_ice(self) -> bool:
        return self.spec.ice.backend is not None

    def needed_components(self) -> list[str]:
        """The components this scene needs, in start order."""
        return [c for c, on in (("wave", self.has_wave), ("ice", self.has_ice)) if on]

    def error(self, key: str, message: str, value=None, expected=None) -> ConfigError:
        """A ConfigError for this scene's file (for backends' own checks)."""
        return ConfigError(message, file=self.file, key=key, value=value, expected=expected)


# --------------------------------------------------------------------------------------------
# loading


def parse_value(text: str):
    """A --set value as TOML (number, bool, string, list), else the plain string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _index(node: list, p: str, file: str, key: str) -> int:
    """List index ``p`` of ``key`` (0 .. len - 1; no negative indices)."""
    if not p.isdigit() or int(p) >= len(node):
        raise ConfigError("no such list element", file=file, key=key, value=p,
                          expected=f"an index 0 .. {len(node) - 1}" if node else
                          "an existing element (the list is empty)")
    return int(p)


def apply_override(raw: dict, assignment: str, file: str):
    """One ``--set dotted.key=value`` into the raw scene; ConfigError for a missing key, an
    index that is not an element, or a key that goes through a value."""
    key, eq, text = assignment.partition("=")
    key = key.strip()
    if not eq or not key or any(not p.strip() for p in key.split(".")):
        raise ConfigError("bad --set", file=file, key=assignment or "--set",
                          expected="dotted.key=value with a non-empty key")
    parts = key.split(".")
    node = raw
    for i, p in enumerate(parts[:-1]):
        here = ".".join(parts[:i + 1])
        if isinstance(node, list):
            node = node[_index(node, p, file, key)]
            continue
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}
        if not isinstance(nxt, (dict, list)):
            raise ConfigError(f"'{here}' is a value, not a table", file=file, key=key,
                              value=nxt, expected=f"a key of a table, e.g. --set {here}=...")
        node = nxt
    last = parts[-1]
    if isinstance(node, list):
        node[_index(node, last, file, key)] = parse_value(text)
    else:
        node[last] = parse_value(text)


def load_scene(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> Scene:
    """Read, override and validate a scene file; raises ConfigError (exit 2) on bad input."""
    path = Path(path)
    file = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as e:
        raise ConfigError(f"cannot read scene file: {e.strerror}", file=file) from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"not UTF-8 text (byte {e.start})", file=file,
                          expected="a TOML scene file") from None
    return scene_from_text(text, file, overrides)


def scene_from_text(text: str, file: str = "<scene>", overrides=()) -> Scene:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"not valid TOML: {e}", file=file) from None
    for o in overrides:
        apply_override(raw, o, file)
    ctx = {"file": file}
    spec = build(SceneSpec, raw, ctx, "")
    scene = Scene(file=file, text=text, raw=raw, spec=spec, overrides=tuple(overrides))
    _cross_checks(scene, ctx)
    return scene


def _cross_checks(scene: Scene, ctx):
    s = scene.spec
    t = s.time
    if t.dt_min > t.dt_max:
        raise ctx_error(ctx, "time.dt_min", "above time.dt_max", t.dt_min,
                         f"a value at most dt_max = {t.dt_max} s")
    c = s.components
    if c.transport == "tcp" and not c.authenticate:
        from .security import is_loopback

        if not is_loopback(c.address):
            raise ctx_error(ctx, "components.address", "a non-loopback address without "
                             "authentication", c.address, "127.0.0.1, or components."
                             "authenticate = true (CURVE keys)")
    if c.heartbeat > 0.5 * c.hang_timeout:
        raise ctx_error(ctx, "components.heartbeat", "too long for components.hang_timeout",
                         c.heartbeat, f"at most half of hang_timeout = {c.hang_timeout} s (two "
                         "heartbeats per timeout)")
    if s.wave.backend is not None and s.grid is None:
        raise ctx_error(ctx, "grid", "missing: a wave backend needs a [grid] table", None,
                         "a [grid] table with nx, dx and depth")
    for i, f in enumerate(s.ice.floes):
        key = f"ice.floes.{i}"
        _validate_floe(f, ctx, key)
        g = s.grid
        if g is not None:
            r = f.half_extent()
            x, y = f.center
            inside_x = g.x0 <= x - r and x + r <= g.x1
            inside_y = g.ny == 1 or (g.y0 <= y - r and y + r <= g.y1)
            if g.ny == 1:  # a 2-D flume: only the centre needs to be inside across y
                inside_y = g.y0 <= y <= g.y1
            if "y" in getattr(s.ice.params, "periodic", ()):  # ice periodic across y: the
                inside_y = g.y0 <= y < g.y1                  # centre in the period
            if not (inside_x and inside_y):
                raise ctx_error(ctx, f"{key}.center", "floe outside the domain", f.center,
                                 f"a floe inside x {g.x0}..{g.x1} m, y {g.y0}..{g.y1} m "
                                 f"(its plan radius is {r:g} m)")
        if f.thickness >= (s.grid.depth if s.grid else math.inf):
            raise ctx_error(ctx, f"{key}.thickness", "floe thicker than the water is deep",
                             f.thickness, f"a value below grid.depth = {s.grid.depth} m")
    for i, f in enumerate(s.ice.floes):
        for j in range(i):
            o = s.ice.floes[j]
            if abs(f.offset_z - o.offset_z) < 0.5 * (f.thickness + o.thickness) \
                    and _overlap(o, f):  # (a floe released above another may overlap it)
                raise ctx_error(ctx, f"ice.floes.{i}.center", f"floe {i} overlaps floe {j}: "
                                 f"floes ice.floes.{j} and ice.floes.{i} overlap at start",
                                 f.center, "floes apart in plan (they may touch) or one "
                                 "released above the other")
    if s.ice.backend is not None and not s.ice.floes and "field" not in s.ice.tables \
            and not getattr(s.ice.params, "builds_own_floes", False):
        raise ctx_error(ctx, "ice.floes", "an ice backend is set but the scene has no floes",
                         None, "at least one [[ice.floes]] table or an [ice.field] table")
    fieldp = s.ice.tables.get("field")
    if fieldp is not None and hasattr(fieldp, "validate"):
        fieldp.validate(scene, "ice.field")
    for section in (s.wave, s.ice):
        p = section.params
        if p is not None and hasattr(p, "validate"):
            p.validate(scene, f"{'wave' if section is s.wave else 'ice'}.{section.backend}")
    cap = window_cap(scene)
    if cap is not None and cap < t.dt_min:
        raise ctx_error(ctx, "coupling.window_fraction", "window cap below time.dt_min", cap,
                         f"a cap of at least dt_min = {t.dt_min:g} s: the floes' shortest heave "
                         f"period is {shortest_heave_period(scene):.4g} s")
    _check_memory(scene, ctx)
    if s.ice.params is not None and hasattr(s.ice.params, "stable_dt"):
        limit = s.ice.params.stable_dt(scene)
        if limit is not None and t.ice_dt > limit:
            why = s.ice.params.stable_dt_cause(scene) if hasattr(
                s.ice.params, "stable_dt_cause") else "the ice backend's stability limit"
            raise ctx_error(ctx, "time.ice_dt", "DEM step above the stability limit", t.ice_dt,
                             f"a value at most {limit:.3g} s ({why})")


def machine_memory() -> int:
    """Physical memory of this machine (bytes)."""
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def memory_estimates(scene: Scene) -> dict[str, int | None]:
    """Estimated peak memory (bytes) of each component: its backend params'
    ``memory_bytes(scene)``, None for a backend without one (nothing scene-sized to hold)."""
    out = {}
    for n in scene.needed_components():
        p = getattr(scene.spec, n).params
        out[n] = p.memory_bytes(scene) if p is not None and hasattr(p, "memory_bytes") else None
    return out


def _check_memory(scene: Scene, ctx) -> None:
    """Refuse a scene whose local components together would need more than this machine's
    memory, naming the key of the largest one (its params' ``memory_key``; the grid's for
    the wave side)."""
    total = machine_memory()
    est = {n: b for n, b in memory_estimates(scene).items()
           if b is not None and getattr(scene.components, n) == "local"}
    if not est or sum(est.values()) <= total:
        return
    n = max(est, key=est.get)
    parts = ", ".join(f"{k} {b / 2**30:.3g} GiB" for k, b in est.items())
    key, advice = getattr(getattr(scene.spec, n).params, "memory_key",
                          ("grid", "a smaller grid (grid.nx, grid.ny, the layers)"))
    g = scene.spec.grid
    value = f"{g.nx} x {g.ny} cells" if key == "grid" and g else None
    raise ctx_error(ctx, key, f"the components would need about {sum(est.values()) / 2**30:.3g}"
                    f" GiB ({parts}), more than this machine's {total / 2**30:.3g} GiB; the "
                    f"{n} component the most", value, advice)


def shortest_heave_period(scene: Scene) -> float | None:
    """The shortest heave period (s) of the scene's floes as the ice backend's params compute it
    (their ``heave_period(scene)``); None without ice or for a backend that defines none."""
    p = scene.spec.ice.params
    return p.heave_period(scene) if p is not None and hasattr(p, "heave_period") else None


def added_mass_ratio(scene: Scene) -> float | None:
    """The largest heave added mass over mass of the scene's floes as the ice backend's
    params compute it (their ``added_mass_ratio(scene)``); None without ice or for a backend
    that defines none."""
    p = scene.spec.ice.params
    return p.added_mass_ratio(scene) if p is not None and hasattr(p, "added_mass_ratio") \
        else None


def coupling_scheme(scene: Scene) -> str:
    """The scheme a coupled scene runs: coupling.scheme, with "auto" resolved to explicit
    where ``added_mass_ratio`` is below 1 (or unknown) and implicit above: a staggered
    scheme holding the fluid force over a window is unstable where the added mass exceeds
    the body's mass (Causin, Gerbeau & Nobile 2005, Comput. Methods Appl. Mech. Engrg. 194)."""
    scheme = scene.spec.coupling.scheme
    if scheme != "auto":
        return scheme
    mu = added_mass_ratio(scene)
    return "implicit" if mu is not None and mu >= 1.0 else "explicit"


def window_cap(scene: Scene) -> float | None:
    """The coupling-window cap of a coupled scene (s): coupling.window_fraction of the shortest
    floe heave period; None when there is no cap."""
    s = scene.spec
    if not (scene.has_wave and scene.has_ice) or s.coupling.window_fraction <= 0:
        return None
    period = shortest_heave_period(scene)
    return None if period is None else s.coupling.window_fraction * period


def ice_dt_limit(scene: Scene) -> float | None:
    """Stability limit of the DEM step from the scene alone, or None."""
    p = scene.spec.ice.params
    return p.stable_dt(scene) if p is not None and hasattr(p, "stable_dt") else None


def describe_all(markdown: bool = True) -> str:
    """Every scene key (core sections and every backend table) as a Markdown table."""
    rows = describe(SceneSpec)
    for kind, backends in BACKENDS.items():
        for name, (pcls, _) in backends.items():
            try:
                rows += describe(load_object(pcls), f"{kind}.{name}")
            except ImportError as e:  # a backend module that does not import is named, not hidden
                rows.append((f"{kind}.{name}", "-", "-", "-", f"(schema unavailable: {e})"))
    for name, pcls in ICE_TABLES.items():
        rows += describe(load_object(pcls), f"ice.{name}")
    out = ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
    for key, tp, unit, default, doc in rows:
        out.append(f"| `{key}` | {tp} | {unit} | {default} | {doc.strip()} |")
    return "\n".join(out)
