"""The coupled heave must not depend on the coupling window at first order.

Two window errors of the implicit scheme were found on the bouncing block (issue 5,
benchmarks/README_bouncing.md): the wave side subtracted the ice side's buoyancy at the
window's end instead of its window mean, and held the iterate's end velocity over the whole
window (a half-window lead that acts through the added mass). Both act as a negative heave
damping proportional to the window. Measured on the rigid smoke block (first half-cycle
ratio |a1 / a0|): before 1.06 at 0.19 s windows and 0.87 at 0.1 s; now 0.80 and 0.745 (0.73 at
0.05 and 0.025 s: second order).
"""
import subprocess
import sys

import h5py
import pytest

from coupler.report_scenes.bouncing_block import heave_series, heave_summary

SCENE = "configs/bouncing_block_rigid_smoke.toml"


def _first_ratio(tmp_path, window):
    out = tmp_path / f"w{window}.h5"
    r = subprocess.run([sys.executable, "-m", "coupler.cli", "run", SCENE, "--quiet",
                        "--set", f"time.dt_max={window}", "--set", "scene.duration=3.0",
                        "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    with h5py.File(out) as h:
        s = heave_series(h)
    summ = heave_summary(s["t"], s["a"])
    assert summ["half_cycle_ratios"].size >= 1, summ
    return float(summ["half_cycle_ratios"][0])


def test_heave_damping_converges_with_the_window(tmp_path):
    long_ = _first_ratio(tmp_path, 0.19)
    short = _first_ratio(tmp_path, 0.1)
    assert long_ < 0.86, long_                  # 1.06 before the fixes, 0.90 with one
    assert abs(long_ - short) < 0.08, (long_, short)   # 0.19 before, measured 0.058
