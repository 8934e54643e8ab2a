"""The ice lid's cost against open water on the same grid, many floes at once, in one run.

A pancake field (``[ice.field]``, discs of 1-2 m, 0.2 m thick, 60 % cover) on a 3-D grid of
1.5 m cells, 4 layers, a source wavemaker and sponges. The rigid backend builds the floes and
bins them into per-cell ice fields (``bin_elements``), which the wave backend turns into the
lid (``objects.IceLid``) window by window, as in a coupled run. Three wave models step the
same windows, interleaved window by window so that a changing machine load hits them alike:

* ``open``: no ice;
* ``lid, fixed``: the field where it was built;
* ``lid, drifting``: the field carried along x at ``--drift`` m/s, so that floes enter and
  leave cells every few windows (the covered mask changes, the per-cell z_b and volume with it).

Reported per model: wall and process CPU time of the wave side (the backend's ``advance``,
lid set-up and per-cell forces included; one numba thread, so CPU time is the model's own
work, less hit by other processes on a shared machine than wall time), the wall time's split
into explicit and pressure parts, the lid solver's BiCGStab iterations per solve and AMG
set-ups, and the ratios to open water. The ice side is not stepped (its cost is the ice
backend's, not the lid's). ``--solvers``: the three models for each pressure solver named
(``wave.nonhydrostatic.poisson_solver``), all interleaved, each against its own open water
and the first solver's.

    python benchmarks/lid_cost.py [--windows 120] [--window 0.05] [--nx 48] [--ny 16]
        [--solvers auto banded amg_line]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the components run (coupler.processes)
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np  # noqa: E402

from coupler.config import scene_from_text  # noqa: E402
from ice_solver.binning import bin_elements  # noqa: E402
from ice_solver.rigid import RigidIce  # noqa: E402
from wave_solver.nonhydrostatic.backend import NonhydrostaticWaves  # noqa: E402

SCENE = """
[scene]
name = "lid_cost"
duration = 100.0
[time]
ice_dt = 1e-4
[grid]
nx = {nx}
ny = {ny}
dx = 1.5
dy = 1.5
depth = 10.0
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
layers = 4
wavemaker = "source"
wave_height = 0.3
wave_period = 4.0
wavemaker_x = 10.0
wavemaker_ramp = 2.0
sponge_west = 6.0
sponge_east = 10.0
poisson_tol = 1e-6
poisson_solver = "{solver}"
[ice]
backend = "rigid"
density = 920.0
[ice.field]
kind = "pancake"
x_start = 25.0
x_end = {x_end}
y_start = 1.0
y_end = {y_end}
"""


class Field:
    """The rigid backend's quadrature points of the field, binned at a drift offset."""

    def __init__(self, scene, grid):
        self.ice = RigidIce(scene)
        self.first = self.ice.initialize(grid)
        self.grid = grid
        s = self.ice.state
        _, self.pts = self.ice._points(s["X"], s["R"])

    def fields(self, shift: float, speed: float):
        p = self.pts
        vel = np.zeros((p.shape[0], 3))
        vel[:, 0] = speed
        return bin_elements(self.grid, p[:, 0] + shift, p[:, 1], p[:, 2], self.ice.ph,
                            self.ice.pvol, vel, np.zeros_like(vel))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=120)
    ap.add_argument("--window", type=float, default=0.05, help="window length (s)")
    ap.add_argument("--nx", type=int, default=48)
    ap.add_argument("--ny", type=int, default=16)
    ap.add_argument("--drift", type=float, default=0.3, help="drift speed (m/s)")
    ap.add_argument("--solvers", nargs="+", default=["auto"], metavar="NAME",
                    help="pressure solvers (wave.nonhydrostatic.poisson_solver)")
    a = ap.parse_args(argv)
    scenes = {solver: scene_from_text(SCENE.format(nx=a.nx, ny=a.ny, x_end=1.5 * a.nx * 0.75,
                                                   y_end=1.5 * a.ny - 1.0, solver=solver),
                                      "<lid_cost>") for solver in a.solvers}
    sc = scenes[a.solvers[0]]
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} "
          f"{load[2]:.2f} (shared)")
    kinds = ("open", "lid, fixed", "lid, drifting")
    models = {(solver, kind): NonhydrostaticWaves(scenes[solver])
              for solver in a.solvers for kind in kinds}
    grid = None
    for m in models.values():
        grid = m.initialize()
    field = Field(sc, grid)
    f0 = field.first
    ncov = int(f0.covered(grid.dx * grid.dy).sum())
    print(f"grid {a.nx} x {a.ny} x 4 layers, dx 1.5 m; {field.ice.nf} pancakes, {ncov} covered "
          f"cells of {grid.ncells}; {a.windows} windows of {a.window} s, drift {a.drift} m/s")
    wall = dict.fromkeys(models, 0.0)
    cpu = dict.fromkeys(models, 0.0)
    switched = 0
    prev = f0.cells[f0.covered(grid.dx * grid.dy)]
    # the first window of each model compiles nothing new (numba cache) but builds the lid's
    # solver: timed, as a run pays it
    for k in range(a.windows):
        t0, t1 = k * a.window, (k + 1) * a.window
        drift = field.fields(a.drift * t0, a.drift)
        cov = drift.cells[drift.covered(grid.dx * grid.dy)]
        switched += np.setxor1d(cov, prev).size
        prev = cov
        for (solver, kind), m in models.items():
            ice = None if kind == "open" else (f0 if kind == "lid, fixed" else drift)
            w0, c0 = time.perf_counter(), time.process_time()
            m.advance(t0, t1, ice, None if ice is None else ice.cells)
            wall[solver, kind] += time.perf_counter() - w0
            cpu[solver, kind] += time.process_time() - c0
    print(f"cells switching between open and covered (drifting field): {switched} over the run")
    print()
    first = a.solvers[0]
    print(f"| solver (method) | model | wall (s) | vs open | CPU (s) | CPU vs open | CPU vs "
          f"{first} | explicit (s) | pressure (s) | steps | lid solver its/solve | AMG set-ups "
          "| set-up (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (solver, kind), m in models.items():
        mod = m.model
        ps = mod.lid.solver if mod.lid is not None else mod.solver
        s = ps.stats()
        print(f"| {solver} ({ps.method}) | {kind} | {wall[solver, kind]:.2f} | "
              f"{wall[solver, kind] / wall[solver, 'open']:.2f} | {cpu[solver, kind]:.2f} | "
              f"{cpu[solver, kind] / cpu[solver, 'open']:.2f} | "
              f"{cpu[solver, kind] / cpu[first, kind]:.2f} | {mod.timers['explicit']:.2f} | "
              f"{mod.timers['poisson']:.2f} | {mod.steps} | {s['iterations_per_solve']:.2f} | "
              f"{s['amg_setups']} | {s['time_setup_s']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
