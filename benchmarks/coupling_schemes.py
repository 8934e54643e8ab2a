"""Implicit coupling: the accelerators side by side.

    python benchmarks/coupling_schemes.py               # both scenes (~4 min on this machine)
    python benchmarks/coupling_schemes.py --heave       # the 2-D heaving block only
    python benchmarks/coupling_schemes.py --light       # the light floe in waves only
    python benchmarks/coupling_schemes.py --duration 4  # a shorter heave record
    python benchmarks/coupling_schemes.py --three-d     # the 3-D smoke scenes (bouncing block, single floe)

Per case: passes (iterations) per window, mean and max; the largest residual reached (the
scaled residual of ``coupler.implicit.InterfaceScales``, dimensionless); wall time; and the
result (heave: period and successive-extreme ratios; light floe: the centre-of-mass height at
the end), so that the converged cases can be seen to agree.

Cases run in one process (``coupler.inprocess.LocalPair``: the coordinator's window driver
``implicit_window`` on the backends directly, no messages), one after the other in this run;
the default case is also run through the coordinator (`waveice run`: processes, ZeroMQ) to show
the same counts there and the cost of the exchange.

- heave: the 2-D block of ``coupled_accuracy.py --heave`` (10 m x 1 m, 920 kg/m^3, released
  0.05 m above equilibrium, dx = 0.5 m, 6 layers), tolerance 1e-5, 7 s by default (three
  extremes). "legacy" is the baseline: Aitken on the ice fields with the
  unscaled residual |x_out - x| / |x_in| (one norm over z_t, z_b, volume, velocity,
  acceleration).
- light: configs/extreme_light_floe_waves.toml (0.1 m, 100 kg/m^3 rigid floe, linear waves
  H = 1 m, T = 4 s; the linear backend's Froude-Krylov force with Wheeler stretching),
  tolerance 1e-6, as it is and with "footprint" patched in at run time (not in the library:
  the rigid backend binning and sharing by element footprint, ``ice_solver.binning``
  footprint=True / h=).
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from coupler.config import scene_from_text
from coupler.implicit import InterfaceScales
from coupler.inprocess import LocalPair
from coupler.errors import SimulationError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from coupled_accuracy import HEAVE_2D  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LIGHT = ROOT / "configs" / "extreme_light_floe_waves.toml"


class LegacyScales(InterfaceScales):
    """The baseline residual: |x_out - x| / |x_window start| over the whole unscaled
    ice vector (one quantity of 9 columns; scale = the RMS of the window's first guess)."""

    def __init__(self):
        super().__init__((("all", 9),), [1e-300])

    def observe(self, a):
        self.seen = self._rms(a)


def extremes(t, z, z_eq):
    """Times and displacements of the heave extremes above 0.1 mm."""
    a = z - z_eq
    ext = [i for i in range(1, a.size - 1) if abs(a[i]) >= abs(a[i - 1])
           and abs(a[i]) > abs(a[i + 1]) and abs(a[i]) > 1e-4]
    return t[ext], a[ext]


def heave_summary(t, z):
    te, ae = extremes(t, z, -920.0 / 1025.0 + 0.5)
    if te.size < 2:
        return f"{te.size} extremes"
    period = 2 * np.mean(np.diff(te))
    ratios = np.round(np.abs(ae[1:] / ae[:-1]), 3).tolist()
    return f"period {period:.3f} s, ratios {ratios}"


def _drive(pair, duration):
    start = time.perf_counter()
    try:
        pair.run(duration)
        msg = "completed"
    except SimulationError as e:
        msg = "stopped: " + str(e).split(";")[0]
    return pair, msg, time.perf_counter() - start


def row(name, pair, msg, wall, result):
    it = np.array(pair.iterations) if pair.iterations else np.zeros(1, int)
    res = max(pair.residuals) if pair.residuals else float("nan")
    print(f"| {name} | {len(pair.iterations)} | {it.mean():.2f} | {it.max()} | {res:.1e} | "
          f"{wall:.1f} | {result if msg == 'completed' else msg} |", flush=True)


def header():
    print("| case | windows | passes/window mean | max | residual reached | wall s | result |")
    print("|---|---|---|---|---|---|---|")


# ----------------------------------------------------------------------------- patches

@contextlib.contextmanager
def footprint():
    """The rigid backend bins and shares by element footprint."""
    import ice_solver.rigid as rigid
    from ice_solver import binning

    orig = rigid.RigidIce._fields, rigid.RigidIce.advance

    def _fields(self):
        rigid.bin_elements = functools.partial(binning.bin_elements, footprint=True)
        try:
            return orig[0](self)
        finally:
            rigid.bin_elements = binning.bin_elements

    def advance(self, *a):
        rigid.share_forces = lambda g, x, y, v, w: binning.share_forces(g, x, y, v, w, h=self.ph)
        try:
            return orig[1](self, *a)
        finally:
            rigid.share_forces = binning.share_forces

    rigid.RigidIce._fields, rigid.RigidIce.advance = _fields, advance
    try:
        yield
    finally:
        rigid.RigidIce._fields, rigid.RigidIce.advance = orig


# ----------------------------------------------------------------------------- scenes

def heave(duration):
    text = HEAVE_2D.format(scheme="implicit")
    print(f"\n2-D heaving block, {duration:g} s, tolerance 1e-5, max 60 passes\n")
    header()
    cases = [("iqn-ils, force (default)", 'coupling.accelerator="iqn-ils"', "force"),
             ("iqn-imvj, force", 'coupling.accelerator="iqn-imvj"', "force"),
             ("aitken, force", 'coupling.accelerator="aitken"', "force"),
             ("constant 0.5, force", 'coupling.accelerator="constant"', "force"),
             ("iqn-ils, ice fields", 'coupling.accelerator="iqn-ils"', "ice"),
             ("aitken, ice fields", 'coupling.accelerator="aitken"', "ice"),
             ("legacy: aitken, ice fields, unscaled", 'coupling.accelerator="aitken"', "legacy")]
    for name, acc, itf in cases:
        sets = [f"scene.duration={duration}", acc,
                f'coupling.interface="{"ice" if itf == "legacy" else itf}"']
        sc = scene_from_text(text, "<heave_2d>", sets)
        pair = LocalPair(sc)
        if itf == "legacy":
            pair.scales = LegacyScales()
        pair, msg, wall = _drive(pair, duration)
        s = pair.series("ice").get("floe0", {})
        result = heave_summary(s["t"], s["com_z"]) if "t" in s else ""
        row(name, pair, msg, wall, result)
    # the default through the coordinator
    import h5py

    with tempfile.TemporaryDirectory() as d:
        scene = Path(d) / "heave_2d.toml"
        scene.write_text(text)
        out = Path(d) / "heave_2d.h5"
        start = time.perf_counter()
        p = subprocess.run(["waveice", "run", str(scene), "--out", str(out), "--quiet",
                            "--set", f"scene.duration={duration}"], capture_output=True,
                           text=True)
        wall = time.perf_counter() - start
        with h5py.File(out) as f:
            it = f["coupling/windows/iterations"][:]
            res = f["coupling/windows/residual"][:]
            t, z = f["ice/floe0/time"][:], f["ice/floe0/com_z"][:]
    print(f"| iqn-ils, force, through the coordinator (exit {p.returncode}) | {it.size} | "
          f"{it.mean():.2f} | {it.max()} | {res.max():.1e} | {wall:.1f} | "
          f"{heave_summary(t, z)} |", flush=True)


def light():
    text = LIGHT.read_text()
    print("\nlight floe in linear waves (100 kg/m^3, 0.1 m), 4 s, tolerance 1e-6, max 60 "
          "passes\n")
    header()
    base = ['coupling.scheme="implicit"', "coupling.max_iterations=60"]
    cases = [("iqn-ils, force", "iqn-ils", "force", ()),
             ("aitken, force", "aitken", "force", ()),
             ("iqn-ils, ice fields", "iqn-ils", "ice", ()),
             ("constant 0.5, force", "constant", "force", ()),
             ("footprint: iqn-ils, force", "iqn-ils", "force", (footprint,)),
             ("footprint: iqn-ils, ice fields", "iqn-ils", "ice", (footprint,))]
    for name, acc, itf, patches in cases:
        sets = base + [f'coupling.accelerator="{acc}"', f'coupling.interface="{itf}"']
        sc = scene_from_text(text, str(LIGHT), sets)
        with contextlib.ExitStack() as stack:
            for p in patches:
                stack.enter_context(p())
            pair, msg, wall = _drive(LocalPair(sc), sc.scene.duration)
        s = pair.series("ice").get("floe0", {})
        result = (f"z_com(4 s) = {s['com'][-1, 2]:+.5f} m, x_com = {s['com'][-1, 0]:.4f} m"
                  if "com" in s else "")
        row(name, pair, msg, wall, result)


def three_d(duration):
    """iqn-ils / iqn-imvj / aitken on the force, and the legacy scheme, on the 3-D smoke
    scenes with their own tolerances (bouncing block rigid and lammps, single floe in
    waves)."""
    from coupler.config import load_scene

    for cfg in ("bouncing_block_rigid_smoke", "bouncing_block_smoke", "single_floe_waves_smoke"):
        path = ROOT / "configs" / f"{cfg}.toml"
        if not path.exists():
            continue
        sc0 = load_scene(path)
        print(f"\n{cfg}, {duration:g} s, tolerance {sc0.coupling.tolerance:g}\n")
        header()
        for name, sets in (("iqn-ils, force (default)", []),
                           ("iqn-imvj, force", ['coupling.accelerator="iqn-imvj"']),
                           ("aitken, force", ['coupling.accelerator="aitken"']),
                           ("legacy: aitken, ice fields, unscaled",
                            ['coupling.accelerator="aitken"', 'coupling.interface="ice"'])):
            sc = load_scene(path, [f"scene.duration={duration}"] + sets)
            pair = LocalPair(sc)
            if name.startswith("legacy"):
                pair.scales = LegacyScales()
            pair, msg, wall = _drive(pair, duration)
            z = pair.series("ice").get("floe0", {}).get("com_z")
            row(name, pair, msg, wall, f"z_com(end) = {z[-1]:+.5f} m" if z is not None else "")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--heave", action="store_true")
    ap.add_argument("--light", action="store_true")
    ap.add_argument("--three-d", action="store_true")
    ap.add_argument("--duration", type=float, default=None,
                    help="record (s): heave 7 by default, 3-D scenes 3")
    a = ap.parse_args(argv)
    if a.three_d:
        three_d(a.duration or 3.0)
        return
    both = not (a.heave or a.light)
    if a.heave or both:
        heave(a.duration or 7.0)
    if a.light or both:
        light()


if __name__ == "__main__":
    main()
