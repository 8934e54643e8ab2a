"""Bouncing block (Orzech et al. 2018 section 3b(1)): heave period, peak ratios and energy budget of the coupled scenes,
and error against wall time for the small release against linear theory.

    python benchmarks/bouncing_block.py --ice-only     # rigid and lammps without water (~1 min)
    python benchmarks/bouncing_block.py --small        # resolution scan, small release (~12 min)
    python benchmarks/bouncing_block.py --small --only "0.833 m"   # the rows labelled so
    python benchmarks/bouncing_block.py --paper        # 0.2 m release, rigid and lammps (~20 min)
    python benchmarks/bouncing_block.py --forced       # forced heave, no coupling (~6 min)
    python benchmarks/bouncing_block.py --step         # forced heave against the wave step (~2 min)
    python benchmarks/bouncing_block.py --run H5 ...   # analyse finished runs (no simulation)

Every run goes through the CLI (``waveice run SCENE --set ...``) into a temporary folder (or
``--keep DIR``); the analysis is ``cases.reports.bouncing_block`` (heave_summary,
linear_reference, energy_budget; definitions in its docstring). Wall time: the run's
``wall_time_total`` attribute (this machine, shared with other jobs; one thread per solver).

Error against linear theory (``--small``): the run's heave summary beside the same summary of
linear theory's Cummins series sampled at the run's window times: period error
(T_run - T_lin) / T_lin, error of the first half-cycle ratio |a_1 / a_0| (the first trough
against the release), and of the second |a_2 / a_1| (first peak against first trough).
The rows of ``SMALL_ROWS`` vary cells (dx), sigma layers, the coupling window and, for the
lammps backend (``--lammps``), the element size D. ``rows()`` returns the table as a list of dicts for
``benchmarks/coupled_accuracy.py``.

Forced heave (``--forced``): the wave solver alone, the block as a prescribed-motion object
(``[[wave.nonhydrostatic.objects]]`` motion = "heave", amplitude 0.02 m) at linear theory's
natural period 3.7316 s, in the small scene's sponged tank, on its numerics (MUSCL-TVD,
SSP-RK2, 0.05 s steps): the coupled scene's fluid solve alone; the vertical force after the first
period is fitted by F0 + F_s sin(omega t) + F_c cos(omega t), and with z = A sin(omega t) and
F = F0 - C z - A33 z'' - B33 z' (C = rho g A_wp) the solver's A33 = (F_s / A + C) / omega^2 and
B33 = -F_c / (A omega), beside linear theory's (``wave_solver.analytic.heave``). This separates
the fluid solve's error from the coupling's. The force recorded at a window's end is the
window's mean lid force, so the fit is of the window means of 1, sin and cos.

Wave step (``--step``): the same forced heave at 5 m cells, 3 layers, on the lid scenes'
numerics (MUSCL-TVD, SSP-RK2), T = 5 s, with windows (= wave steps) of 0.1 .. 0.0125 s: the
order of the lid's time error in A33 and B33.
"""
from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cases.reports import bouncing_block as bb  # noqa: E402

def _cells(n: int) -> list[str]:
    """The overrides of an n x n grid over the 100 m tank."""
    return [f"grid.nx={n}", f"grid.ny={n}", f"grid.dx={100 / n!r}", f"grid.dy={100 / n!r}"]


SMALL = "configs/bouncing_block_small.toml"

#: (label, scene file, overrides) of the small-release error-against-time scan
SMALL_ROWS = [
    ("5 m cells, 3 layers", SMALL, _cells(20) + ["wave.nonhydrostatic.layers=3"]),
    ("2.5 m cells, 3 layers", SMALL, ["wave.nonhydrostatic.layers=3"]),
    ("2.5 m cells, 5 layers", SMALL, []),
    ("2.5 m cells, 5 layers, 0.1 s windows", SMALL, ["time.dt_max=0.1"]),
    ("1.667 m cells, 5 layers", SMALL, _cells(60)),
    ("1.25 m cells, 5 layers", SMALL, _cells(80)),
    ("1 m cells, 5 layers", SMALL, _cells(100)),
    ("1 m cells, 5 layers, 0.025 s windows", SMALL, _cells(100) + ["time.dt_max=0.025"]),
    ("0.833 m cells, 5 layers", SMALL, _cells(120)),
    ("0.833 m cells, 5 layers, 0.025 s windows", SMALL, _cells(120) + ["time.dt_max=0.025"]),
    ("0.714 m cells, 5 layers", SMALL, _cells(140)),
]

#: lammps rows (element size D) of the same scan, 2.5 m cells and 5 layers
LAMMPS_ROWS = [
    ("lammps D = 0.5 m, 2.5 m cells, 5 layers", SMALL,
     ["ice.backend=lammps", "time.ice_dt=3.3e-4", "ice.lammps.diameter=0.5",
      "ice.lammps.youngs_modulus=1e8", "ice.lammps.sigma_c=1e12"]),
]

PAPER_ROWS = [
    ("rigid", "configs/bouncing_block_rigid.toml", []),
    ("lammps D = 0.5 m", "configs/bouncing_block.toml", []),
]

ICE_ONLY = """
[scene]
name = "bouncing_block_ice_only"
duration = {duration}
[time]
window = 0.05
ice_dt = {ice_dt}
[ice]
backend = "{backend}"
density = 920.0
[ice.lammps]
diameter = {diameter}
youngs_modulus = 1e8
sigma_c = 1e12
[[ice.floes]]
shape = "box"
center = [0.0, 0.0]
length = 10.0
width = 10.0
thickness = 1.0
offset_z = 0.05
"""


def run(scene: str, overrides, out: Path, timeout: float = 1500.0) -> tuple[int, str]:
    """``waveice run`` one scene; returns (exit code, last stderr line)."""
    cmd = ["waveice", "run", str(ROOT / scene) if not Path(scene).is_absolute() else scene,
           "--out", str(out), "--quiet", "--overwrite"]
    for o in overrides:
        cmd += ["--set", o]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return 124, f"timed out after {timeout:g} s"
    tail = (p.stderr.strip().splitlines() or [""])[-1]
    return p.returncode, tail


def analyse(path: Path, budget: bool = False) -> dict:
    """Heave summary of a finished run beside linear theory, wall time, iterations and (with
    ``budget``) the first bounce's energy budget."""
    with h5py.File(path, "r") as f:
        s = bb.heave_series(f)
        hs = bb.heave_summary(s["t"], s["a"])
        sc = bb.scene_of(f)
        depth = sc.get("grid", {}).get("depth", 5.0)
        lin = bb.linear_reference(s["release"], float(s["t"][-1]), s["t"],
                                  depth=depth)["summary"]
        square = bb.linear_reference(s["release"], float(s["t"][-1]), s["t"], depth=depth,
                                     square=True)
        sq = square["summary"]
        it = f["coupling/windows/iterations"][:] if "coupling/windows/iterations" in f \
            else np.zeros(1)
        fit = None
        if "ice/floes/heave_stiffness" in f:  # N/m, rho g A_wp
            C = float(f["ice/floes/heave_stiffness"][0])
            fit = {"run": bb.decay_coefficients(s["t"], s["a"], s["mass"], C,
                                                s["velocity"][:, 2]),
                   "square": bb.decay_coefficients(square["t"], square["a"], s["mass"], C)}
        out = {"run": hs, "linear": lin, "square": sq, "fit": fit,
               "wall": float(f.attrs.get("wall_time_total", np.nan)),
               "status": str(f.attrs.get("status", "?")), "t_end": float(s["t"][-1]),
               "iterations": float(it.mean()), "iterations_max": int(it.max()),
               "z_eq": s["z_eq"], "backend": sc["ice"]["backend"],
               "cells": int(f["wave"].attrs.get("cells", 0)) if "wave" in f else 0}
        if budget:
            try:
                out["budget"] = bb.energy_budget(f)
            except (KeyError, ValueError) as e:
                out["budget"] = {"error": str(e)}
    return out


def _err(a, b):
    return (a - b) / b if (np.isfinite(a) and np.isfinite(b) and b != 0) else math.nan


def _ratio(hs, k):
    r = hs["half_cycle_ratios"]
    return float(r[k]) if r.size > k else math.nan


def _fit_text(r) -> str:
    """The free decay's fitted A (kg), B (kg/s) and their errors against the same fit of the
    square's linear series (``cases.reports.bouncing_block.decay_coefficients``)."""
    f = r.get("fit")
    if not f:
        return "-"
    run, sq = f["run"], f["square"]
    return (f"{run['A'] / 1e3:.0f} k ({100 * _err(run['A'], sq['A']):+.1f}%), "
            f"{run['B'] / 1e3:.0f} k ({100 * _err(run['B'], sq['B']):+.1f}%)")


def table_small(results) -> list[str]:
    lines = ["| run | cells | T s | T linear s | T error | a1/a0 | lin | a2/a1 | lin | "
             "error a1/a0 | error a2/a1 | errors vs square: T, a1/a0, a2/a1 | "
             "fit A, B vs square's fit | iterations | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, r in results:
        if "error" in r:
            lines.append(f"| {label} | - | {r['error']} ||||||||||||")
            continue
        h, lin, sq = r["run"], r["linear"], r["square"]
        lines.append(
            f"| {label} | {r['cells']} | {h['period']:.3f} | {lin['period']:.3f} | "
            f"{100 * _err(h['period'], lin['period']):+.1f}% | {_ratio(h, 0):.3f} | "
            f"{_ratio(lin, 0):.3f} | {_ratio(h, 1):.3f} | {_ratio(lin, 1):.3f} | "
            f"{100 * _err(_ratio(h, 0), _ratio(lin, 0)):+.1f}% | "
            f"{100 * _err(_ratio(h, 1), _ratio(lin, 1)):+.1f}% | "
            f"{100 * _err(h['period'], sq['period']):+.1f}%, "
            f"{100 * _err(_ratio(h, 0), _ratio(sq, 0)):+.1f}%, "
            f"{100 * _err(_ratio(h, 1), _ratio(sq, 1)):+.1f}% | {_fit_text(r)} | "
            f"{r['iterations']:.1f} | {r['wall']:.0f} |")
    return lines


def table_paper(results) -> list[str]:
    lines = ["| run | extremes t s | extremes a m | period s | half-cycle ratios | "
             "peak ratios | block lost kJ | fluid gained kJ | drag kJ | closure | "
             "iterations | wall s |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, r in results:
        if "error" in r:
            lines.append(f"| {label} | {r['error']} |||||||||||")
            continue
        h, b = r["run"], r.get("budget", {})
        if "error" in b or not b:
            bt = f"{b.get('error', '-')} |||"
        else:
            bt = (f"{b['block_loss'] / 1e3:.1f} | {b['fluid_gain'] / 1e3:.1f} | "
                  f"{b['drag'] / 1e3:.2f} | {100 * b['closure']:+.1f}% (t {b['t_a']:.2f}.."
                  f"{b['t_b']:.2f} s; inside {100 * b['imbalance_max']:.0f}%)")
        lines.append(
            f"| {label} | {' '.join(f'{x:.2f}' for x in h['extreme_t'][:5])} | "
            f"{' '.join(f'{x:+.3f}' for x in h['extreme_a'][:5])} | {h['period']:.3f} | "
            f"{' '.join(f'{x:.2f}' for x in h['half_cycle_ratios'][:5])} | "
            f"{' '.join(f'{x:.2f}' for x in h['peak_ratios'][:4])} | {bt} | "
            f"{r['iterations']:.1f} | {r['wall']:.0f} |")
    return lines


def scan(rows, workdir: Path, budget=False) -> list[tuple[str, dict]]:
    results = []
    for i, (label, scene, sets) in enumerate(rows):
        out = workdir / f"row{i}.h5"
        rc, tail = run(scene, sets, out)
        if rc != 0 and not out.exists():
            results.append((label, {"error": f"exit {rc}: {tail}"}))
            print(f"{label}: exit {rc}: {tail}", flush=True)
            continue
        r = analyse(out, budget)
        if rc != 0:
            label = f"{label} (exit {rc} at t = {r['t_end']:.2f} s: {tail[:80]})"
        results.append((label, r))
        print(f"{label}: done, wall {r['wall']:.0f} s", flush=True)
    return results


def rows(workdir: str | None = None, lammps: bool = False) -> list[dict]:
    """The small-release error-against-time rows as dicts (for coupled_accuracy.py):
    label, cells, period, period_linear, period_error, ratio1, ratio1_linear, ratio1_error,
    ratio2, ratio2_linear, ratio2_error, wall."""
    with tempfile.TemporaryDirectory() as d:
        res = scan(SMALL_ROWS + (LAMMPS_ROWS if lammps else []), Path(workdir or d))
    out = []
    for label, r in res:
        if "error" in r:
            out.append({"label": label, "error": r["error"]})
            continue
        h, lin = r["run"], r["linear"]
        out.append({"label": label, "cells": r["cells"], "period": h["period"],
                    "period_linear": lin["period"], "period_error": _err(h["period"],
                                                                         lin["period"]),
                    "ratio1": _ratio(h, 0), "ratio1_linear": _ratio(lin, 0),
                    "ratio1_error": _err(_ratio(h, 0), _ratio(lin, 0)),
                    "ratio2": _ratio(h, 1), "ratio2_linear": _ratio(lin, 1),
                    "ratio2_error": _err(_ratio(h, 1), _ratio(lin, 1)), "wall": r["wall"]})
    return out


def ice_only(workdir: Path):
    """Rigid and lammps blocks without water: period against 2 pi sqrt(M / (rho g A))."""
    from ice_solver.buoyancy import heave_period

    T = heave_period(1.0, 920.0, 1025.0, 9.81)
    print(f"ice only, released 0.05 m; solid hydrostatic period {T:.4f} s")
    print("| backend | D m | elements | discrete-buoyancy period s | measured period s | "
          "error vs 1.9005 s | wall s |")
    print("|---|---|---|---|---|---|---|")
    from ice_solver.lammps.params import LammpsParams

    cases = [("rigid", 0.5, 0.01)]
    for D in (0.8, 0.65, 0.5, 0.4):
        lp = LammpsParams(diameter=D, youngs_modulus=1e8, sigma_c=1e12)
        cases.append(("lammps", D, 0.98 * lp.dt_limit(lp.min_element_mass(920.0))))
    for backend, D, dt in cases:
        p = workdir / f"ice_{backend}_{D}.toml"
        p.write_text(ICE_ONLY.format(duration=8.0, ice_dt=dt, backend=backend, diameter=D))
        out = workdir / f"ice_{backend}_{D}.h5"
        rc, tail = run(str(p), [], out)
        if rc != 0:
            print(f"| {backend} | {D if backend == 'lammps' else '-'} | exit {rc}: {tail} |||||")
            continue
        with h5py.File(out) as f:
            s = bb.heave_series(f)
            te, ae = bb.extremes(s["t"], s["a"])
            Tm = float(np.mean(np.diff(te[0::2]))) if te.size > 2 else math.nan
            Td = float(f["ice/floes/heave_period"][0])
            n = int(f["ice"].attrs.get("elements", f["ice"].attrs.get("quadrature_points", 0)))
            print(f"| {backend} | {D if backend == 'lammps' else '-'} | {n} | {Td:.4f} | "
                  f"{Tm:.4f} | {100 * (Tm / T - 1):+.2f}% | "
                  f"{float(f.attrs['wall_time_total']):.0f} |", flush=True)


FORCED = """
[scene]
name = "forced_heave_block"
duration = {duration}
[time]
dt_max = 0.05
[grid]
nx = {n}
ny = {n}
dx = {dx!r}
dy = {dx!r}
depth = 5.0
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
reconstruction = "muscl"
time_order = 2
layers = {layers}
sponge_west = 20.0
sponge_east = 20.0
sponge_south = 20.0
sponge_north = 20.0
sponge_rate = 2.0
[[wave.nonhydrostatic.objects]]
motion = "heave"
x0 = 45.0
x1 = 55.0
y0 = 45.0
y1 = 55.0
draft = {draft!r}
amplitude = {amp!r}
period = {period!r}
"""

#: (cells per side, layers) of the forced-heave rows
FORCED_ROWS = [(20, 3), (40, 3), (40, 5), (60, 5), (80, 5), (100, 5), (120, 5)]


def forced(workdir: Path, rows=FORCED_ROWS, periods: float = 4.0):
    """Forced heave of the block at linear theory's natural frequency: the solver's A33, B33
    against linear theory (module docstring)."""
    from wave_solver.analytic.heave import bouncing_block_small, equal_area_radius, \
        heave_coefficients

    lin = bouncing_block_small()
    T, w = lin["period"], lin["omega_n"]
    d, C, amp = lin["d"], lin["C"], 0.02
    A_l, B_l = heave_coefficients(w, equal_area_radius(10.0, 10.0), d, 5.0)
    print(f"forced heave, amplitude {amp} m, period {T:.4f} s (omega {w:.4f} rad/s); linear "
          f"theory (equal-area cylinder) A33 {A_l:.0f} kg, B33 {B_l:.0f} kg/s")
    print("| cells | dx m | layers | A33 kg | A33 error | B33 kg/s | B33 error | wall s |")
    print("|---|---|---|---|---|---|---|---|")
    out = []
    for n, nz in rows:
        dx = 100.0 / n
        p = workdir / f"forced_{n}_{nz}.toml"
        p.write_text(FORCED.format(duration=periods * T, n=n, dx=dx, layers=nz, draft=d,
                                   amp=amp, period=T))
        h5 = workdir / f"forced_{n}_{nz}.h5"
        rc, tail = run(str(p), [], h5)
        if rc != 0:
            print(f"| {n} x {n} | {dx:.3g} | {nz} | exit {rc}: {tail} |||||")
            continue
        with h5py.File(h5) as f:
            t = f["wave/object0/time"][:]
            F = f["wave/object0/force"][:, 2]
            wall = float(f.attrs["wall_time_total"])
        A33, B33 = fit_heave(t, F, w, amp, C, T)
        out.append({"cells": n, "layers": nz, "A33": A33, "B33": B33, "wall": wall})
        print(f"| {n} x {n} | {dx:.3g} | {nz} | {A33:.0f} | {100 * (A33 / A_l - 1):+.1f}% | "
              f"{B33:.0f} | {100 * (B33 / B_l - 1):+.1f}% | {wall:.0f} |", flush=True)
    return out


def fit_heave(t, F, w, amp, C, t_start):
    """A33 (kg) and B33 (kg/s) of the forced heave z = amp sin(w t) from the window-mean
    vertical forces F (N) recorded at the window ends t (s; the first window starts at 0),
    fitted from t_start on: F = F0 - C z - A33 z'' - B33 z' averaged over each window."""
    t0 = np.concatenate([[0.0], t[:-1]])
    m = (t0 >= t_start - 1e-9) & (t > t0)
    a, b = t0[m], t[m]
    X = np.column_stack([np.ones(m.sum()), (np.cos(w * a) - np.cos(w * b)) / (w * (b - a)),
                         (np.sin(w * b) - np.sin(w * a)) / (w * (b - a))])
    c, *_ = np.linalg.lstsq(X, F[m], rcond=None)
    return (c[1] / amp + C) / w ** 2, -c[2] / (amp * w)


def step_scan(workdir: Path, steps=(0.1, 0.05, 0.025, 0.0125), T: float = 5.0):
    """Forced heave at 5 m cells against the wave step (module docstring): A33 and B33 per
    step, and the order of their change between successive halvings."""
    from wave_solver.analytic.heave import bouncing_block_small

    lin = bouncing_block_small()
    d, C, amp = lin["d"], lin["C"], 0.02
    w = 2 * math.pi / T
    print(f"forced heave at 5 m cells, MUSCL-TVD + SSP-RK2, amplitude {amp} m, period {T} s")
    print("| wave step s | A33 kg | B33 kg/s | wall s |")
    print("|---|---|---|---|")
    out = []
    for dt in steps:
        p = workdir / f"step_{dt}.toml"
        p.write_text(FORCED.format(duration=4.0 * T, n=20, dx=5.0, layers=3, draft=d,
                                   amp=amp, period=T))
        h5 = workdir / f"step_{dt}.h5"
        rc, tail = run(str(p), [f"time.dt_max={dt}"], h5)
        if rc != 0:
            print(f"| {dt} | exit {rc}: {tail} |||")
            continue
        with h5py.File(h5) as f:
            A33, B33 = fit_heave(f["wave/object0/time"][:], f["wave/object0/force"][:, 2], w,
                                 amp, C, T)
            wall = float(f.attrs["wall_time_total"])
        out.append({"dt": dt, "A33": A33, "B33": B33})
        print(f"| {dt} | {A33:.0f} | {B33:.0f} | {wall:.0f} |", flush=True)
    for key in ("A33", "B33"):
        v = [r[key] for r in out]
        orders = [math.log2(abs(v[i] - v[i + 1]) / abs(v[i + 1] - v[i + 2]))
                  for i in range(len(v) - 2) if v[i + 1] != v[i + 2]]
        print(f"{key}: order of the step error between halvings "
              f"{', '.join(f'{o:.2f}' for o in orders)}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ice-only", action="store_true")
    ap.add_argument("--small", action="store_true")
    ap.add_argument("--lammps", action="store_true", help="--small: add the lammps rows")
    ap.add_argument("--paper", action="store_true")
    ap.add_argument("--forced", action="store_true")
    ap.add_argument("--step", action="store_true", help="forced heave against the wave step")
    ap.add_argument("--run", nargs="+", help="analyse finished runs (HDF5) instead")
    ap.add_argument("--keep", help="folder for the runs' HDF5 files (default: temporary)")
    ap.add_argument("--only", nargs="+", metavar="TEXT",
                    help="--small: only the rows whose label contains one of these")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        work = Path(a.keep or d)
        work.mkdir(parents=True, exist_ok=True)
        if a.run:
            res = [(p, analyse(Path(p), budget=True)) for p in a.run]
            print("\n".join(table_paper(res)))
            print()
            print("\n".join(table_small(res)))
        if a.ice_only:
            ice_only(work)
        if a.forced:
            forced(work)
        if a.step:
            step_scan(work)
        if a.small:
            sel = [r for r in SMALL_ROWS + (LAMMPS_ROWS if a.lammps else [])
                   if not a.only or any(o in r[0] for o in a.only)]
            res = scan(sel, work)
            print("small release (0.05 m), against linear theory (Cummins, Yeung 1981):")
            print("\n".join(table_small(res)))
        if a.paper:
            res = scan(PAPER_ROWS, work, budget=True)
            print("paper case (0.2 m release, walls):")
            print("\n".join(table_paper(res)))


if __name__ == "__main__":
    main()
