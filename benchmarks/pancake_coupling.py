"""Coupled pancakes at smoke size: passes per window of the implicit coupling, in one process.

Runs a scene (default ``lid_cost_rigid.toml``; ``lid_cost_lammps.toml`` for lammps pancakes)
through the coordinator's loop without processes (``coupler.inprocess.LocalPair``) for
``--duration`` s and prints the passes and residual of every window, or the error that stopped
the run, and the wall time. ``--set`` overrides scene keys, e.g. coupling.accelerator=aitken.
``--motion N``: also the floes' motion at about N window ends (largest |v_z|, mean v_z, largest
horizontal speed and angular speed over the floes of a rigid field, m/s and rad/s), to tell a
field that moves before the waves reach it from one whose iteration is slow.
``--jacobian T``: at the first window from T s, the Jacobian of one coupled pass (the map from
the ice fields handed to the wave side to those the ice side returns, in the residual's scaled
metric, on the columns the residual measures) by forward differences, one pass per unknown,
and its largest eigenvalues: a Gauss-Seidel pass diverges along each eigenvalue beyond 1 in
modulus, a scalar relaxation serves a spread of them badly, and a quasi-Newton method needs
about one pass per eigenvalue where the map is linear (its nonlinearity is printed too).

    python benchmarks/pancake_coupling.py [SCENE] [--duration 0.5] [--set KEY=VALUE ...]
        [--motion 10] [--jacobian 1.0]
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
    ap.add_argument("--duration", type=float, default=0.5,
                    help="run to the first window end at or past this time (s)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--motion", type=int, default=0, metavar="N")
    ap.add_argument("--jacobian", type=float, default=None, metavar="T")
    a = ap.parse_args(argv)
    sc = load_scene(a.scene, a.set)
    c = sc.coupling
    print(f"{os.path.basename(a.scene)}: scheme {coupling_scheme(sc)}, accelerator "
          f"{c.accelerator}, interface {c.interface}, tolerance {c.tolerance:g}; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if a.jacobian is not None:
        jacobian_at(a.jacobian)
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


def jacobian_at(t_from: float):
    """Have the coordinator's loop print the pass Jacobian of its first window from
    ``t_from`` s (``pass_jacobian``) before running that window."""
    import coupler.loop as loop  # noqa: PLC0415
    from coupler import implicit  # noqa: PLC0415

    window = loop.implicit_window
    done = []

    def instrumented(c, accel, scales, ice0, wave_prev, wave_step, ice_step, restore, t0,
                     *rest):
        if t0 >= t_from and not done and c.interface == "ice":
            done.append(t0)
            pass_jacobian(implicit, scales, ice0, wave_prev, wave_step, ice_step, restore, t0)
        return window(c, accel, scales, ice0, wave_prev, wave_step, ice_step, restore, t0,
                      *rest)

    loop.implicit_window = instrumented


def pass_jacobian(implicit, scales, ice0, wave_prev, wave_step, ice_step, restore, t0,
                  step=1e-4):
    """Forward-difference Jacobian of one pass at the window's first guess ``ice0``."""
    cells = np.asarray(ice0.cells, dtype=np.int64)
    layout = implicit.ICE_LAYOUT
    x0 = implicit.interface_matrix(ice0, cells, layout)
    scales.observe(x0)
    cs = scales.columns(scales.scales())
    slices, _ = implicit._slices(layout)
    use = np.concatenate([np.arange(sl.start, sl.stop) for (name, _), sl in zip(layout, slices)
                          if name in scales.measured])

    def one_pass(x):
        wave1, _ = wave_step(implicit.ice_from_matrix(x, cells))
        ice, _ = ice_step(wave_prev if wave_prev is not None else wave1, wave1)
        restore()
        return implicit.interface_matrix(ice, cells, layout)[:, use] / cs[use]

    g0 = one_pass(x0)
    n = cells.size * use.size
    J = np.zeros((n, n))
    w0 = time.perf_counter()
    for k in range(n):
        i, j = divmod(k, use.size)
        x = x0.copy()
        x[i, use[j]] += step * cs[use[j]]
        J[:, k] = (one_pass(x) - g0).ravel() / step
    x = x0.copy()
    x[0, use[-1]] += 10 * step * cs[use[-1]]
    nonlinear = np.abs((one_pass(x) - g0).ravel() / (10 * step) - J[:, use.size - 1]).max()
    ev = np.linalg.eigvals(J)
    ev = ev[np.argsort(-np.abs(ev))]
    print(f"pass Jacobian at t0 = {t0:.4g} s: {n} unknowns ({cells.size} cells x {use.size} "
          f"columns), {n + 1} passes in {time.perf_counter() - w0:.1f} s; eigenvalues beyond "
          f"1 in modulus: {int(np.sum(np.abs(ev) > 1))}, beyond 0.1: "
          f"{int(np.sum(np.abs(ev) > 0.1))}; largest: "
          + ", ".join(f"{e.real:.3g}{e.imag:+.2g}j" if abs(e.imag) > 1e-9 else f"{e.real:.3g}"
                      for e in ev[:12])
          + f"; nonlinearity (a 10x step, largest change of a column) {nonlinear:.2g}")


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
