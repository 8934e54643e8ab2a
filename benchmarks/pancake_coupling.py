"""Coupled pancakes at smoke size: passes per window of the implicit coupling, in one process.

Runs a scene (default ``lid_cost_rigid.toml``; ``lid_cost_lammps.toml`` for lammps pancakes)
through the coordinator's loop without processes (``coupler.inprocess.LocalPair``) for
``--duration`` s and prints the passes and residual of every window, or the error that stopped
the run, and the wall time. ``--set`` overrides scene keys, e.g. coupling.accelerator=aitken.
``--motion N``: also the floes' motion at about N window ends (largest |v_z|, mean v_z, largest
horizontal speed and angular speed over the floes of a rigid field, m/s and rad/s), to tell a
field that moves before the waves reach it from one whose iteration is slow.

    python benchmarks/pancake_coupling.py [SCENE] [--duration 0.5] [--set KEY=VALUE ...]
        [--motion 10]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the components run (coupler.processes)
sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from coupler.config import coupling_scheme, load_scene  # noqa: E402
from coupler.errors import WaveiceError  # noqa: E402
from coupler.inprocess import LocalPair  # noqa: E402


def main(argv=None):
    here = os.path.dirname(__file__)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default=os.path.join(here, "lid_cost_rigid.toml"))
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--motion", type=int, default=0, metavar="N")
    a = ap.parse_args(argv)
    sc = load_scene(a.scene, a.set)
    c = sc.coupling
    print(f"{os.path.basename(a.scene)}: scheme {coupling_scheme(sc)}, accelerator "
          f"{c.accelerator}, interface {c.interface}, tolerance {c.tolerance:g}; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    w0 = time.perf_counter()
    lp = LocalPair(sc)
    error = None
    try:
        lp.run(a.duration)
    except WaveiceError as e:
        error = str(e)
    print(f"reached t = {lp.t:.4g} s in {time.perf_counter() - w0:.1f} s wall; "
          f"{len(lp.iterations)} windows, passes {lp.iterations}")
    if error:
        print(f"stopped: {error}")
    if a.motion:
        motion(lp.series("ice"), a.motion)
    return 1 if error else 0


def motion(series: dict, rows: int):
    """The rigid floes' motion at about ``rows`` of the recorded window ends (a table)."""
    floes = sorted((k for k in series if k.startswith("floe")), key=lambda k: int(k[4:]))
    if not floes:
        print("no floe series (not a rigid field)")
        return
    t = series[floes[0]]["t"]
    v = np.stack([series[k]["velocity"] for k in floes])  # (floes, windows, 3), m/s
    w = np.stack([series[k]["angular_velocity"] for k in floes])  # rad/s
    print("| t (s) | max abs v_z (m/s) | mean v_z (m/s) | max horizontal speed (m/s) | "
          "max angular speed (rad/s) |")
    print("|---|---|---|---|---|")
    for j in range(0, t.size, max(1, t.size // rows)):
        print(f"| {t[j]:.3f} | {np.abs(v[:, j, 2]).max():.2e} | {v[:, j, 2].mean():+.2e} | "
              f"{np.hypot(v[:, j, 0], v[:, j, 1]).max():.2e} | "
              f"{np.linalg.norm(w[:, j], axis=1).max():.2e} |")


if __name__ == "__main__":
    sys.exit(main())
