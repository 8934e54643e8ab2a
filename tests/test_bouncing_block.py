"""Bouncing block (Orzech et al. 2018 section 3b(1)): the smoke scenes through the CLI, their
heave analysis and report.

The smoke scenes are coarse (5 m cells, the 10 x 10 m block covers 2 x 2 of them, 3 sigma
layers, a 40 x 40 m tank): far from linear theory (first trough at 2.83 s against 1.95 s, first
half-cycle ratio 0.71 against 0.60; benchmarks/README_bouncing.md has the full-size scan). The
bands below hold the numbers measured at this size (with 0.05 s coupling windows, IQN-ILS
implicit coupling at tolerance 1e-4, the lid force with the window-mean buoyancy) so that a
regression shows:

- small release (0.05 m, sponges): first trough at 2.83 s, |a_1 / a_0| = 0.71, first peak
  at 5.70 s, |a_2 / a_1| = 0.70; energy budget of the first bounce closes to +4.4 %;
- 0.2 m release, walls, rigid: first trough at 2.82 s, |a_1 / a_0| = 0.71;
- lammps (D = 0.5 m) against rigid, same grid, 0.2 m release, 1.6 s: largest difference of
  the displacement 1.5 mm (0.7 % of the release; the elements' discrete buoyancy gives a 1 %
  longer hydrostatic period).
"""
from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from conftest import CONFIGS, run_cli
from cases.reports import bouncing_block as bb

RHO_I, RHO_W = 920.0, 1025.0
Z_EQ = -RHO_I / RHO_W + 0.5     # solid block's equilibrium centre height (m)


def _run(tmp_path_factory, name, *sets):
    out = tmp_path_factory.mktemp(name) / f"{name}.h5"
    args = ["run", CONFIGS / f"{name}.toml", "--out", out, "--quiet"]
    for s in sets:
        args += ["--set", s]
    p = run_cli(*args, timeout=400)
    assert p.returncode == 0, p.stderr[-2000:]
    return out


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    return _run(tmp_path_factory, "bouncing_block_small_smoke")


@pytest.fixture(scope="module")
def rigid(tmp_path_factory):
    return _run(tmp_path_factory, "bouncing_block_rigid_smoke")


@pytest.fixture(scope="module")
def lammps(tmp_path_factory):
    pytest.importorskip("lammps")
    return _run(tmp_path_factory, "bouncing_block_smoke")


# ------------------------------------------------------------------------- analysis alone
def test_extremes_recover_a_damped_oscillator_from_window_samples():
    """A damped cosine (T_d = 3.7 s, zeta = 0.2) sampled every 0.05 s: the parabola-refined
    extremes give the damped period within 0.2 % and the half-cycle ratio exp(-pi zeta /
    sqrt(1 - zeta^2)) within 0.5 %."""
    zeta, Td = 0.2, 3.7
    wd = 2 * math.pi / Td
    wn = wd / math.sqrt(1 - zeta ** 2)
    t = np.arange(0, 12.0, 0.05)
    a = 0.05 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    s = bb.heave_summary(t, a)
    assert s["period"] == pytest.approx(Td, rel=2e-3)
    expected = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert s["half_cycle_ratios"][1] == pytest.approx(expected, rel=5e-3)
    assert s["extreme_a"][0] < 0 < s["extreme_a"][1]


def test_decay_coefficients_recover_a_and_b_of_an_oscillator_from_window_samples():
    """(M + A) a'' + B a' + C a = 0 with the block's M, C and A = 250 t, B = 230 t/s, its exact
    decay and velocity sampled every 0.05 s: the fit gives A within 0.5 % and B within 2 %."""
    M, C, A, B = 92000.0, 1.0055e6, 2.5e5, 2.3e5
    m = M + A
    wn = math.sqrt(C / m)
    zeta = B / (2 * m * wn)
    wd = wn * math.sqrt(1 - zeta ** 2)
    t = np.arange(0, 8.0, 0.05)
    e = np.exp(-zeta * wn * t)
    a = 0.05 * e * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    v = -0.05 * e * (wn ** 2 / wd) * np.sin(wd * t)
    fit = bb.decay_coefficients(t, a, M, C, v)
    assert fit["A"] == pytest.approx(A, rel=5e-3)
    assert fit["B"] == pytest.approx(B, rel=2e-2)


def test_linear_reference_is_the_cummins_decay_of_the_readme():
    """Linear theory scaled to a 0.2 m release and sampled at 0.05 s: first trough at
    1.95 s at -0.602 of the release, first peak at 3.84 s (benchmarks/README_analytic.md)."""
    r = bb.linear_reference(0.2, 6.0, np.arange(0, 6.0, 0.05))["summary"]
    assert r["extreme_t"][0] == pytest.approx(1.954, abs=0.01)
    assert r["extreme_a"][0] / 0.2 == pytest.approx(-0.602, abs=0.003)
    assert r["extreme_t"][1] == pytest.approx(3.841, abs=0.01)


# ------------------------------------------------------------------------- smoke scenes
def test_small_release_heave_and_energy_budget(small):
    """Small release: com_z recorded per window; first trough later than the hydrostatic half
    period (added mass) and within the measured band; the decay is damped; the first bounce's
    energy budget closes within 8 %."""
    with h5py.File(small) as f:
        assert "ice/floe0/com_z" in f
        s = bb.heave_series(f)
        assert s["t"].size == f["coupling/windows/window"].size + 1
        assert s["z_eq"] == pytest.approx(Z_EQ, abs=1e-12)
        assert s["release"] == pytest.approx(0.05, abs=1e-9)
        h = bb.heave_summary(s["t"], s["a"])
        b = bb.energy_budget(f)
    t1, t2 = h["extreme_t"][:2]
    r1, r2 = h["half_cycle_ratios"][:2]
    assert t1 > 1.5 * 1.9005 / 2          # added mass lengthens the half period
    assert t1 == pytest.approx(2.83, abs=0.15)
    assert t2 == pytest.approx(5.70, abs=0.25)
    assert 0.60 < r1 < 0.75  # measured 0.705, linear theory of the square about 0.58
    assert 0.58 < r2 < 0.73  # measured 0.701
    assert b["block_loss"] > 0 and b["fluid_gain"] > 0
    assert abs(b["closure"]) < 0.08, b


def test_large_release_rigid_first_trough(rigid):
    """0.2 m release (walls): the first trough within the measured band; the block is
    damped (|a_1| < a_0)."""
    with h5py.File(rigid) as f:
        s = bb.heave_series(f)
    h = bb.heave_summary(s["t"], s["a"])
    assert h["extreme_t"][0] == pytest.approx(2.82, abs=0.15)
    assert 0.61 < h["half_cycle_ratios"][0] < 0.76  # measured 0.713


def test_lammps_agrees_with_rigid(lammps, rigid):
    """The bonded-element block follows the rigid one: the lammps series carries com_z, its
    release is the elements' (floes/equilibrium_z within 2 mm of the solid's: the draft is
    exact since the slab heights' waterplane fit, ice_solver/voronoi.py, and the element
    masses' centre sits 0.95 mm from the solid's centroid; 2.4 mm off before), and the
    displacements differ by less than 2 % of the release over the first 1.6 s."""
    with h5py.File(lammps) as f:
        assert "ice/floe0/com_z" in f and "ice/floe0/velocity" in f
        lm = bb.heave_series(f)
        assert f["ice"].attrs["bonds_broken"] == 0
    with h5py.File(rigid) as f:
        rg = bb.heave_series(f)
    assert lm["z_eq"] == pytest.approx(Z_EQ, abs=2e-3)
    assert lm["release"] == pytest.approx(0.2, abs=1e-3)
    ar = np.interp(lm["t"], rg["t"], rg["a"])
    assert np.abs(lm["a"] - ar).max() < 0.02 * 0.2


def test_report_draws_the_scene_figures(small, tmp_path):
    """`waveice report` on the small-release run writes the com_z and energy figures."""
    p = run_cli("report", small, "--outdir", tmp_path, timeout=200)
    assert p.returncode == 0, p.stderr[-2000:]
    for name in ("bouncing_block_com_z.png", "bouncing_block_energy.png"):
        f = tmp_path / name
        assert f.exists() and f.stat().st_size > 10_000, name
