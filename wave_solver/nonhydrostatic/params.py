"""[wave.nonhydrostatic] scene schema (light module: no numba import).

Every key of the non-hydrostatic wave solver (Ma, Shi & Kirby 2012, "NHWAVE") is declared
here once, with unit, default and meaning. ``validate`` does the cross-checks that need the
whole scene (grid size, periodic pairs, wavemaker inside the domain...).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Optional

from coupler.config import param

SIDES = ("west", "east", "south", "north")


@dataclass(frozen=True, kw_only=True)
class ObjectParams:
    """[[wave.nonhydrostatic.objects]]: a rectangle in plan with a prescribed motion, a lid
    on the water for stand-alone validation without an ice process."""

    motion: str = param("fixed", choices=("fixed", "heave", "sway", "roll"),
                        doc="fixed; heave z_b = -draft + amplitude sin(2 pi t / period); "
                        "sway x + amplitude sin(2 pi t / period); roll about the y axis "
                        "through the centre by amplitude (rad) sin(2 pi t / period).")
    x0: float = param(unit="m", doc="West edge of the rectangle.")
    x1: float = param(unit="m", doc="East edge of the rectangle.")
    y0: Optional[float] = param(None, unit="m", doc="South edge (default: the whole "
                                "domain width).")
    y1: Optional[float] = param(None, unit="m", doc="North edge (default: the whole "
                                "domain width).")
    draft: float = param(unit="m", gt=0, doc="Draft d: the bottom at z = -d at rest.")
    amplitude: float = param(0.0, doc="Amplitude of the forced motion (m; rad for roll).")
    period: float = param(1.0, unit="s", gt=0, doc="Period of the forced motion.")


@dataclass(frozen=True, kw_only=True)
class NonhydrostaticParams:
    """[wave.nonhydrostatic]: the sigma-coordinate non-hydrostatic solver."""

    #: the ice fields the lid reads (``objects.IceLid``: the covered cells from z_t, z_b and
    #: the volume, z_b and the velocity); the implicit coupling's residual measures these
    ice_fields_read: ClassVar[tuple[str, ...]] = ("z_t", "z_b", "volume", "velocity")

    # --- vertical grid and numerics
    layers: int = param(10, gt=0, le=200, doc="Number of sigma layers.")
    stretch: float = param(0.0, ge=0, le=5, doc="Sigma stretching towards the surface: 0 "
                           "uniform layers; theta > 0 gives levels 1 - tanh(theta (1 - s)) / "
                           "tanh(theta), finer near the surface.")
    cfl: Optional[float] = param(None, gt=0, le=1.0, doc="Courant number of the adaptive "
                                 "step dt = cfl * min(dx / (abs(u) + sqrt(g D))) (default: "
                                 "1.0 with time_order = 4, 0.5 with 2 or 3).")
    dt_growth: float = param(1.05, ge=1.0, le=2.0, doc="Largest ratio of a step to the "
                             "previous one (dt = min(growth * dt_old, CFL dt, dt_max)).")
    time_order: int = param(4, choices=(2, 3, 4), doc="Runge-Kutta scheme, a pressure "
                            "projection in every stage: 4 the classical fourth-order scheme "
                            "(Kutta 1901; damps a resolved wave by (omega dt)^6 / 144 per "
                            "step), 2 SSP-RK2 (Heun), 3 SSP-RK3 (Shu & Osher 1988; damps by "
                            "(omega dt)^4 / 24 per step).")
    hydrostatic: bool = param(False, doc="Skip the non-hydrostatic pressure (shallow-water "
                              "momentum, w = 0).")
    reconstruction: str = param("weno5", choices=("weno5", "muscl"),
                                doc="Face values of the HLL fluxes: weno5 (WENO5-Z, Jiang & "
                                "Shu 1996 with the weights of Borges et al. 2008: fifth order "
                                "where the solution is smooth, the stencil adapting at fronts; "
                                "HLL's jump terms at a quarter weight) or muscl (MUSCL-TVD with "
                                "`limiter` and the full HLL flux, NHWAVE's scheme: it clips "
                                "every crest, which damps smooth waves at coarse resolution, "
                                "and is the most robust at steep and breaking fronts).")
    limiter: Optional[str] = param(None, choices=("vanleer", "koren", "minmod", "none"),
                                   doc="Slope limiter of reconstruction = 'muscl' (default "
                                   "vanleer): vanleer (van Leer 1977), koren (third-order "
                                   "kappa = 1/3 MUSCL with TVD bounds, Koren 1993), minmod, "
                                   "none (unlimited central slopes, for tests).")

    pressure_gradient: str = param("matched", choices=("matched", "wide"),
                                   doc="Horizontal pressure gradient of the velocity "
                                   "correction at the cell centres: 'matched' (six neighbours: "
                                   "its face average equals the Poisson equation's compact face "
                                   "difference to O(dx^6); under ice the 2 dx central one "
                                   "along an axis where the six cells cross a floe edge) or "
                                   "'wide' (2 dx central, as NHWAVE).")

    # --- pressure Poisson solve
    poisson_solver: str = param("auto", choices=("auto", "amg", "amg_line", "pyamg", "banded",
                                                 "direct"),
                                doc="amg: Krylov (BiCGStab) preconditioned by smoothed-"
                                "aggregation AMG (hierarchy from pyamg, cycles in numba); "
                                "amg_line: the same with vertical-line Gauss-Seidel on the "
                                "finest level where the columns are strongly coupled and an "
                                "initial guess from the last solutions (least residual); "
                                "pyamg: amg all in pyamg; banded: banded LU, the long axis "
                                "slowest, refined on for later matrices (needs an axis without "
                                "periodic sides; 2-D flumes and narrow strips); direct: sparse "
                                "LU (SuperLU); "
                                "auto: banded where its band (cells across the strip x levels "
                                "+ 1) is at most 32 wide, else amg_line.")
    poisson_tol: float = param(1e-8, gt=0, lt=1, doc="Relative residual of the pressure "
                               "solve, norm(b - A P) / norm(b) (the direct solve is exact); "
                               "1e-8 moves the surface of a 3-D standing wave by 1.5e-10 of its "
                               "amplitude against an exact solve (benchmarks/"
                               "README_wave.md).")
    poisson_maxiter: int = param(200, gt=0, doc="Krylov iterations per solve before the run "
                                 "stops with an error.")
    amg_rebuild: int = param(200, ge=1, doc="Solves between rebuilds of the AMG hierarchy "
                             "(the matrix changes only through D; an old hierarchy still "
                             "preconditions well). Also rebuilt when a solve needs more than "
                             "twice the iterations of the first solve after a rebuild.")
    threads: int = param(1, ge=0, doc="numba threads of the explicit kernels, the projection "
                         "and the 3-D pressure solve (0: all that numba starts with, "
                         "NUMBA_NUM_THREADS); a run gives the same bits on any count. One "
                         "thread is the default: on a shared machine each parallel region "
                         "waits for its slowest thread (benchmarks/README_parallel.md).")
    ranks: int = param(1, ge=1, doc="MPI ranks of the wave component (mpiexec -n ranks from "
                       "the mpich wheel; needs the `mpi` extra and petsc4py): the model in "
                       "slabs of x, the pressure solved over the ranks by PETSc (BiCGStab "
                       "with GAMG), each rank keeping its slab's state, rank 0 serving the "
                       "coordinator. No objects; each rank needs at least 4 columns. 1: the "
                       "serial model.")

    # --- bathymetry
    bathymetry: str = param("flat", choices=("flat", "profile", "file"),
                            doc="flat: grid.depth everywhere; profile: piecewise-linear "
                            "depth h(x) through `profile` points; file: `bathymetry_file`.")
    profile: list[list[float]] = param([], unit="m", doc="[[x, h], ...] points of the "
                                       "depth profile h(x) (bathymetry = 'profile'), x "
                                       "ascending; constant beyond the ends.")
    bathymetry_file: str = param("", doc="CSV of depth (m): two columns x,h (a profile "
                                 "h(x)) or ny rows of nx values; a relative path is taken "
                                 "from the scene file's folder.")

    # --- boundaries and sponges
    west: str = param("wall", choices=("wall", "periodic", "wavemaker"),
                      doc="Boundary at x = x0 (wavemaker: linear waves driven through the "
                      "boundary).")
    east: str = param("wall", choices=("wall", "periodic"), doc="Boundary at x = x1.")
    south: str = param("wall", choices=("wall", "periodic"), doc="Boundary at y = y0.")
    north: str = param("wall", choices=("wall", "periodic"), doc="Boundary at y = y1.")
    sponge_west: float = param(0.0, unit="m", ge=0, doc="Sponge width at the west side.")
    sponge_east: float = param(0.0, unit="m", ge=0, doc="Sponge width at the east side.")
    sponge_south: float = param(0.0, unit="m", ge=0, doc="Sponge width at the south side.")
    sponge_north: float = param(0.0, unit="m", ge=0, doc="Sponge width at the north side.")
    sponge_rate: float = param(0.0, unit="1/s", ge=0, doc="Largest damping rate of the "
                               "sponges (0: 2 pi / wave_period, or 2 s^-1 without a "
                               "wavemaker); the rate grows as the square of the distance "
                               "into the sponge.")

    # --- wavemaker
    wavemaker: str = param("none", choices=("none", "source", "boundary"),
                           doc="source: internal mass source function (Wei et al. 1999) on "
                           "the line x = wavemaker_x; boundary: linear waves through the west "
                           "side (west = 'wavemaker').")
    wave_height: float = param(0.0, unit="m", ge=0, doc="Height H of the generated waves.")
    wave_period: float = param(1.0, unit="s", gt=0, doc="Period T of the generated waves.")
    wave_direction: float = param(0.0, unit="deg", gt=-90, lt=90,
                                  doc="Direction of the generated waves, from +x.")
    wavemaker_x: float = param(0.0, unit="m", doc="x of the source line.")
    wavemaker_width: float = param(0.0, unit="m", ge=0, doc="Width parameter of the "
                                   "Gaussian source, exp(-((x - x_s) / width)^2); 0: a "
                                   "quarter wavelength.")
    wavemaker_ramp: float = param(0.0, unit="s", ge=0, doc="Ramp-up time of the wavemaker "
                                  "(tanh); 0: two wave periods.")

    # --- initial condition
    initial: str = param("still", choices=("still", "standing"),
                         doc="still: eta = 0; standing: eta = amplitude cos(k (x - x0)) at "
                         "rest.")
    initial_amplitude: float = param(0.0, unit="m", doc="Amplitude of the initial standing "
                                     "wave.")
    initial_wavelength: Optional[float] = param(None, unit="m", gt=0, doc="Wavelength of the "
                                                "initial standing wave (default: the grid "
                                                "length, one wavelength).")

    # --- ice and objects
    objects: list[ObjectParams] = param([], doc="Prescribed-motion objects "
                                        "([[wave.nonhydrostatic.objects]] tables); their "
                                        "force series go to /wave/object<i>.")
    drag: bool = param(True, doc="Log-law drag of the floe bottom on the water (paper eq 6, "
                       "eqs 7-9).")
    roughness: float = param(1e-3, unit="m", gt=0, doc="Roughness height K_s of the "
                             "log-law drag coefficient (eq 6).")

    # --- diagnostics
    gauges: list[list[float]] = param([], unit="m", doc="[[x, y, z], ...]: points recording "
                                      "eta (at x, y) and u, v, w, p, P_dyn (at z, still "
                                      "water at z = 0, z < 0 below).")
    energy_regions: list[list[float]] = param([], unit="m", doc="[[x_a, x_b, y_a, y_b], "
                                              "...]: regions whose wave energy per unit area "
                                              "(eq 15) is recorded.")
    snapshot_interval: float = param(0.0, unit="s", ge=0, doc="Interval of field snapshots "
                                     "(0: none): the surface elevation (/wave/snapshots: "
                                     "eta, covered, (time, ny, nx)) and the x-z transects; "
                                     "the wave step is shortened so that a window ends on "
                                     "each snapshot time.")
    snapshot_start: float = param(0.0, unit="s", ge=0, doc="Time of the first snapshot.")
    transects: list[float] = param([], unit="m", doc="y of the x-z transects recorded at "
                                   "each snapshot (/wave/transect<i>: z of the sigma faces, "
                                   "P_dyn = p + rho g eta (eq 14) on them, u and w at the "
                                   "layer centres, along the grid row nearest to y); need "
                                   "snapshot_interval > 0.")
    snapshot_volume: bool = param(False, doc="Also record the 3-D fields at each snapshot, "
                                  "on the sigma faces (/wave/snapshots: z, u, v, w, p, "
                                  "(time, sigma, ny, nx); velocities interpolated in sigma "
                                  "from the layer centres), shown on the moving sigma mesh by "
                                  "<run>.xmf in ParaView; needs snapshot_interval > 0.")

    def memory_bytes(self, scene) -> int:
        """Estimated memory (bytes) of the model at start-up: (110 + 5 layers) float64 per
        cell and layer level (the state, its Runge-Kutta stages, the sigma metrics and the
        Poisson matrix with its preconditioner, whose band grows with the layers), from the
        allocations traced at initialisation of 2-D and 3-D grids."""
        g = scene.grid
        return int(8 * g.nx * g.ny * (self.layers + 1) * (110 + 5 * self.layers))

    def validate(self, scene, key):
        self._validate_sides(scene, key)
        self._validate_bathymetry(scene, key)
        self._validate_records(scene, key)
        self._validate_sponges_and_objects(scene, key)
        if self.limiter is not None and self.reconstruction != "muscl":
            raise scene.error(f"{key}.limiter", "a slope limiter applies to reconstruction = "
                              "'muscl'", self.limiter, "no limiter, or reconstruction = "
                              "'muscl'")
        g = scene.grid
        if g.nx < 3:
            raise scene.error("grid.nx", "too few cells for the MUSCL stencil", g.nx,
                              "at least 3")
        self._validate_ranks(scene, key)

    def _validate_ranks(self, scene, key):
        if self.ranks == 1:
            return
        g = scene.grid
        if g.nx < 4 * self.ranks:
            raise scene.error(f"{key}.ranks", "slabs of fewer than 4 columns", self.ranks,
                              f"at most grid.nx / 4 = {g.nx // 4} ranks")
        if self.objects:
            raise scene.error(f"{key}.ranks", "objects over several wave ranks are not "
                              "available in the component", self.ranks, "1 with objects")

    def periodic_axes(self) -> set[str]:
        """Plan axes along which the wave domain is periodic: "x" (west = east =
        "periodic"), "y" (south = north = "periodic"); an ice backend's periodic ice is checked
        against them."""
        return {a for a, lo, hi in (("x", self.west, self.east), ("y", self.south, self.north))
                if lo == hi == "periodic"}

    def _validate_sides(self, scene, key):
        """Boundaries and wavemaker."""
        g = scene.grid
        for a, b in (("west", "east"), ("south", "north")):
            pa, pb = getattr(self, a), getattr(self, b)
            if (pa == "periodic") != (pb == "periodic"):
                raise scene.error(f"{key}.{a}", "periodic sides come in pairs", pa,
                                  f"'{b}' periodic too (it is '{pb}')")
        if self.wavemaker == "boundary" and self.west != "wavemaker":
            raise scene.error(f"{key}.west", "wavemaker = 'boundary' drives the west side",
                              self.west, "'wavemaker'")
        if self.west == "wavemaker" and self.wavemaker != "boundary":
            raise scene.error(f"{key}.wavemaker", "west = 'wavemaker' needs the boundary "
                              "wavemaker", self.wavemaker, "'boundary'")
        if self.wavemaker != "none" and self.wave_height <= 0:
            raise scene.error(f"{key}.wave_height", "a wavemaker needs a wave height",
                              self.wave_height, "a value above 0 m")
        if self.wavemaker == "source" and not (g.x0 < self.wavemaker_x < g.x1):
            raise scene.error(f"{key}.wavemaker_x", "source line outside the domain",
                              self.wavemaker_x, f"a value in {g.x0}..{g.x1} m")

    def _validate_bathymetry(self, scene, key):
        if self.bathymetry == "profile":
            pts = self.profile
            if len(pts) < 1 or any(len(p) != 2 for p in pts):
                raise scene.error(f"{key}.profile", "bad depth profile", pts,
                                  "a list of [x, h] points")
            xs = [p[0] for p in pts]
            if any(b <= a for a, b in zip(xs, xs[1:])):
                raise scene.error(f"{key}.profile", "profile x not ascending", xs,
                                  "strictly ascending x")
            if any(p[1] <= 0 for p in pts):
                raise scene.error(f"{key}.profile", "profile depth not positive", pts,
                                  "depths h > 0 m (no dry land)")
        if self.bathymetry == "file" and not self.bathymetry_file:
            raise scene.error(f"{key}.bathymetry_file", "missing for bathymetry = 'file'",
                              None, "a CSV path")

    def _validate_records(self, scene, key):
        """Gauges, energy regions, snapshots and transects."""
        g = scene.grid
        for i, gp in enumerate(self.gauges):
            if len(gp) != 3:
                raise scene.error(f"{key}.gauges.{i}", "a gauge is [x, y, z]", gp,
                                  "three numbers in m")
            x, y, z = gp
            if not (g.x0 <= x <= g.x1) or (g.ny > 1 and not (g.y0 <= y <= g.y1)):
                raise scene.error(f"{key}.gauges.{i}", "gauge outside the domain", gp,
                                  f"x in {g.x0}..{g.x1} m, y in {g.y0}..{g.y1} m")
        for i, r in enumerate(self.energy_regions):
            if len(r) != 4 or r[1] <= r[0] or r[3] < r[2]:
                raise scene.error(f"{key}.energy_regions.{i}", "bad region", r,
                                  "[x_a, x_b, y_a, y_b] with x_a < x_b, y_a <= y_b")
        if self.snapshot_volume and self.snapshot_interval <= 0:
            raise scene.error(f"{key}.snapshot_interval", "the 3-D fields are recorded at the "
                              "snapshots", self.snapshot_interval, "an interval above 0 s")
        if self.transects and self.snapshot_interval <= 0:
            raise scene.error(f"{key}.snapshot_interval", "transects are recorded at the "
                              "snapshots", self.snapshot_interval,
                              "an interval above 0 s")
        for i, y in enumerate(self.transects):
            if not (g.y0 <= y <= g.y1):
                raise scene.error(f"{key}.transects.{i}", "transect outside the domain", y,
                                  f"y in {g.y0}..{g.y1} m")
        if self.snapshot_interval > 0 and self.snapshot_start > scene.scene.duration:
            raise scene.error(f"{key}.snapshot_start", "first snapshot after the end of the "
                              "run", self.snapshot_start,
                              f"a time up to scene.duration = {scene.scene.duration} s")

    def _validate_sponges_and_objects(self, scene, key):
        g = scene.grid
        for side in SIDES:
            w = getattr(self, f"sponge_{side}")
            span = (g.x1 - g.x0) if side in ("west", "east") else (g.y1 - g.y0)
            if w >= span:
                raise scene.error(f"{key}.sponge_{side}", "sponge wider than the domain", w,
                                  f"a width below {span} m")
        for i, o in enumerate(self.objects):
            k = f"{key}.objects.{i}"
            if not (g.x0 <= o.x0 < o.x1 <= g.x1):
                raise scene.error(f"{k}.x0", "object outside the domain or empty", [o.x0, o.x1],
                                  f"x0 < x1 inside {g.x0}..{g.x1} m")
            if (o.y0 is None) != (o.y1 is None) or (o.y0 is not None and o.y1 <= o.y0):
                raise scene.error(f"{k}.y0", "give both y0 < y1 or neither", [o.y0, o.y1],
                                  "y0 < y1 (m)")
            if o.draft >= g.depth:
                raise scene.error(f"{k}.draft", "the object reaches the bed", o.draft,
                                  f"a draft below the depth {g.depth} m")
            if o.motion != "fixed" and o.amplitude == 0:
                raise scene.error(f"{k}.amplitude", f"motion '{o.motion}' needs an amplitude",
                                  o.amplitude, "a value other than 0")
        if self.objects and self.hydrostatic:
            raise scene.error(f"{key}.hydrostatic", "objects need the non-hydrostatic "
                              "pressure (the lid pressure is an unknown of its solve)", True,
                              "false")

    def sponge_rate_value(self) -> float:
        """The largest sponge damping rate (1/s) that applies."""
        if self.sponge_rate > 0:
            return self.sponge_rate
        return 2 * math.pi / self.wave_period if self.wavemaker != "none" else 2.0
