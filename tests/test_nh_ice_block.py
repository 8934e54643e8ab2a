"""Fixed surface-piercing block in a 2-D flume: K_r and K_t of the smoke scene against Mei &
Black (1969), the energy sum of a fixed body, the kB scan's error at the smoke resolution, and
their approach to the linear solution with resolution.

K_r and K_t at the block faces with the decay of the numerical waves fitted
(``cases/fixed_block_scene.py``); the floe sides are the staggered edge of ``lid_edge.py``.
Measured figures: benchmarks/README_coupled.md; the bounds below hold the present accuracy.
"""
from pathlib import Path

import pytest

from cases.fixed_block_scene import fixed_block_scene_text, kb_scan, run_fixed_block

ROOT = Path(__file__).resolve().parents[1]


def test_smoke_scene_reflects_and_transmits_near_the_linear_solution():
    """Smoke size (20 cells per L, 5 layers, 14 periods, kB = 1.257): K_r and K_t within 2 %
    of Mei & Black (measured -0.6 %, +0.8 %; without the corner factors of the floe sides
    +1.7 %, -4.1 %), and the fixed block keeps the energy, 0.99 < Kr^2 + Kt^2 < 1.005
    (measured 0.997)."""
    r = run_fixed_block(ROOT / "configs" / "fixed_block_2d_smoke.toml")
    assert r["Kr_analytic"] == pytest.approx(0.8105, abs=5e-4)
    assert abs(r["Kr"] / r["Kr_analytic"] - 1) < 0.02
    assert abs(r["Kt"] / r["Kt_analytic"] - 1) < 0.02
    assert 0.99 < r["energy"] < 1.005
    assert 0.0 < r["alpha"] < 0.01  # 1/m: the waves decay, slowly
    assert r["a_incident_record"] == pytest.approx(0.005, rel=0.1)  # the source makes H / 2


def test_kb_scan_at_smoke_resolution():
    """The kB scan (kB 0.63 .. 3.8) at 20 cells per L, 5 layers: normalised RMS error of K_r,
    K_t under 1 % (measured 0.58 %; without the corner factors of the floe sides 2.7 %) and
    0.995 < Kr^2 + Kt^2 < 1.008 at every kB (measured 0.998 .. 1.0051)."""
    rows, err = kb_scan(20, 5, periods=16.0, analyse=4.0)
    assert err < 0.01, err
    for r in rows:
        assert 0.995 < r["energy"] < 1.008, (r["kB"], r["energy"])


@pytest.mark.slow
def test_error_at_20_and_40_cells_per_wavelength():
    """20 and 40 cells per wavelength (5 layers, kB = 1.257): the error |(K_r, K_t) - Mei &
    Black| within 0.012 at both (measured 0.0066, 0.0086; without the corner factors of the
    floe sides 0.0275, 0.0096), K_t within 1.5 % at 40."""
    for cpl in (20, 40):
        r = run_fixed_block(text=fixed_block_scene_text(cells_per_wavelength=cpl, layers=5,
                                                        periods=16.0), analyse=4.0)
        err = ((r["Kr"] - r["Kr_analytic"]) ** 2 + (r["Kt"] - r["Kt_analytic"]) ** 2) ** 0.5
        assert err < 0.012, (cpl, err)
    assert abs(r["Kt"] / r["Kt_analytic"] - 1) < 0.015, (r["Kt"], r["Kt_analytic"])


def test_report_figures_of_the_smoke_run(tmp_path):
    """`waveice run` of the smoke scene, then `waveice report`: the fixed-block figures are
    drawn, and K_r, K_t from the scene's two gauge arrays (6 gauges each, the solver's own
    sample times) are near the full-record measurement's: K_r within 3 % and K_t within
    5.5 % of Mei & Black at the run's kB (measured +1.6 %, -4.1 %; every cell: +1.7 %,
    -4.1 %), the incident amplitude the source's H / 2 (measured 4.97 mm)."""
    import sys

    import h5py

    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import run_cli

    from cases.reports.fixed_block import coefficients

    out = tmp_path / "fb.h5"
    r = run_cli("run", ROOT / "configs" / "fixed_block_2d_smoke.toml", "--out", out,
                "--quiet", timeout=600)
    assert r.returncode == 0, r.stderr
    r = run_cli("report", out, "--outdir", tmp_path / "fig")
    assert r.returncode == 0, r.stderr
    for name in ("fixed_block_records.png", "fixed_block_coefficients.png"):
        assert (tmp_path / "fig" / name).stat().st_size > 5000
    with h5py.File(out, "r") as h5:
        c = coefficients(h5)
    assert c["kB"] == pytest.approx(1.2566, abs=1e-3)
    assert abs(c["Kr"] / c["Kr_analytic"] - 1) < 0.03
    assert abs(c["Kt"] / c["Kt_analytic"] - 1) < 0.055
    assert c["a_incident"] == pytest.approx(0.005, rel=0.05)
