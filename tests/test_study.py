"""`waveice study`: the [study] table, its runs and twins, bad input, and the derived table of
the smoke slab study (K_r, K_t of section 3c(1) beside the paper and linear theory)."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from cases import study
from cases.study_analysis import breaking_stress, read_study
from conftest import CONFIGS, ROOT, alive, run_cli

SMOKE = CONFIGS / "floe_slab_smoke.toml"


def _scene(tmp_path, study_text: str, name="s.toml"):
    text = SMOKE.read_text().split("[study]")[0] + "[study]\n" + study_text
    p = tmp_path / name
    p.write_text(text)
    return p


def test_twin_text_drops_every_ice_table_and_the_study():
    t = study.twin_text(SMOKE.read_text())
    assert "[ice" not in t and "[study]" not in t and "keep_types" not in t
    assert "[wave.nonhydrostatic]" in t and "south = \"periodic\"" in t


def test_plan_product_zip_and_shared_twins(tmp_path):
    p = _scene(tmp_path, 'twin = true\nsweep = {"wave.nonhydrostatic.wave_period" = [6.0, 9.0],'
               ' "ice.density" = [900.0, 922.0]}\n')
    _, runs, out = study.plan(str(p), outdir=tmp_path / "o")
    twins = [r for r in runs if r.twin]
    assert len(runs) == 6 and len(twins) == 2          # an ice key needs no twin of its own
    assert {r.twin_name for r in runs if not r.twin} == {t.name for t in twins}
    assert all(not any(s.startswith("ice.") for s in t.overrides) for t in twins)
    p = _scene(tmp_path, 'combine = "zip"\nsweep = {"grid.dx" = [10.0, 5.0], "grid.nx" = [40, '
               '80]}\n')
    _, runs, _ = study.plan(str(p), outdir=tmp_path / "o")
    assert [r.values for r in runs] == [{"grid.dx": 10.0, "grid.nx": 40},
                                        {"grid.dx": 5.0, "grid.nx": 80}]


@pytest.mark.parametrize("text, key", [
    ('sweep = {"wave.nonhydrostatic.wave_period" = [6.0, -1.0]}\n',
     "study.sweep.wave.nonhydrostatic.wave_period"),
    ('sweep = {"grid.dx" = 5.0}\n', "study.sweep.grid.dx"),
    ('combine = "zip"\nsweep = {"grid.dx" = [10.0, 5.0], "grid.nx" = [40]}\n',
     "study.sweep.grid.nx"),
    ('twin = true\nanalysis = "slab"\nback_region = [0.0, 1.0, 0.0, 1.0]\n',
     "study.front_region"),
    ('analysis = "slab"\nfront_region = [1970.0, 2010.0, 1160.0, 1280.0]\n'
     'back_region = [2120.0, 2160.0, 1160.0, 1280.0]\n', "study.twin"),
    ('parallel = 0\n', "study.parallel"),
])
def test_bad_study_input_exits_2_naming_the_key(tmp_path, text, key):
    r = run_cli("study", _scene(tmp_path, text), "--outdir", tmp_path / "o")
    assert r.returncode == 2, r.stderr
    assert f"key '{key}'" in r.stderr and "s.toml" in r.stderr
    assert not (tmp_path / "o").exists()                 # checked before any run starts


def test_a_scene_without_study_is_refused(tmp_path):
    p = tmp_path / "n.toml"
    p.write_text(SMOKE.read_text().split("[study]")[0])
    r = run_cli("study", p)
    assert r.returncode == 2 and "key 'study'" in r.stderr


def test_breaking_stress_is_the_thin_plate_bending_of_the_wave():
    # E t k^2 a / (2 (1 - nu^2)): 1 GPa, 0.5 m, k = 0.5 1/m, a = 0.2 m, nu = 0 -> 12.5 MPa
    assert breaking_stress(1e9, 0.0, 0.5, 0.5, 0.2) == pytest.approx(12.5e6)
    assert breaking_stress(1e9, 0.3, 0.5, 0.5, 0.2) == pytest.approx(12.5e6 / 0.91)


def test_smoke_slab_study_writes_runs_and_the_derived_table(tmp_path):
    out = tmp_path / "st"
    r = run_cli("study", SMOKE, "--outdir", out, "--quiet", timeout=600)
    assert r.returncode == 0, r.stderr
    assert "Kr_lin" in r.stdout and "wall(s)" in r.stdout and "dKr_pap" in r.stdout
    attrs, cols = read_study(out / "study.h5")
    assert attrs["kind"] == "study" and attrs["analysis"] == "slab"
    assert cols["_runs"]["status"] == ["completed", "completed"]
    assert (out / "floe_slab_smoke_00.h5").exists() and (out / "floe_slab_smoke_twin00.h5"
                                                         ).exists()
    kr, kt_twin = cols["Kr"][0], cols["Kt_twin"][0]
    # the 91 m floe across 76 % of the strip reflects and blocks part of the 9 s waves
    assert 0.01 < kr < 1.0 and 0.05 < kt_twin < 1.0
    assert cols["Kr"][0] == pytest.approx(cols["Er"][0] / cols["Ei"][0])
    # Table 1 and Montiel et al. (2016) for T = 9 s, 1 type; linear theory of this floe
    assert cols["Kr_paper"][0] == 0.08 and cols["Kr_montiel"][0] == 0.04
    assert 0.05 < cols["Kr_linear"][0] < 0.2
    assert cols["err_Kr_linear"][0] == pytest.approx(kr - cols["Kr_linear"][0])
    with h5py.File(out / "floe_slab_smoke_00.h5", "r") as f:
        assert f["wave/energy/regions"].shape == (2, 4)
    rep = run_cli("report", out / "study.h5", "--outdir", tmp_path / "fig")
    assert rep.returncode == 0, rep.stderr
    assert "Table 1" in rep.stdout
    pngs = {p.name for p in (tmp_path / "fig").glob("*.png")}
    assert {"study_table1.png", "study_plan.png"} <= pngs
    assert np.isfinite(cols["wall"][0]) and cols["t_end"][0] == 34.0


def _fake_run(path, regions, t, E, t_end):
    with h5py.File(path, "w") as f:
        f.attrs.update(t_end=t_end, wall_time_total=2.0 * t_end)
        g = f.create_group("wave/energy")
        g["time"] = t
        g["E"] = E
        g["regions"] = np.asarray(regions, dtype=np.float64)


def test_pancake_analysis_gives_k_i_of_eqs_16_18_beside_rogers(tmp_path):
    from cases.references import rogers_ki
    from cases.study_analysis import analyse

    scene, runs, _ = study.plan(str(CONFIGS / "pancake_smoke.toml"), outdir=tmp_path)
    st = scene.study
    regions = [st.front_region, st.back_region]
    end = scene.scene.duration
    t = np.linspace(0.0, end, 301)
    wobble = 1.0 + 0.1 * np.sin(2 * np.pi * t / 6.6667)
    # twin: 4.0 -> 3.6 J/m^2 (numerical loss); run: 4.4 in front, 2.0 behind
    _fake_run(tmp_path / "twin.h5", regions, t, np.c_[4.0 * wobble, 3.6 * wobble], end)
    _fake_run(tmp_path / "run.h5", regions, t, np.c_[4.4 * wobble, 2.0 * wobble], end)
    twin, run = runs
    results = {twin.name: dict(file="twin.h5", status="completed", error="", wall=1.0),
               run.name: dict(file="run.h5", status="completed", error="", wall=3.0)}
    (row,) = analyse(scene, runs, results, tmp_path)
    assert "error" not in row, row.get("error")
    expect = 0.5 * np.log(4.4 / (2.0 + 4.0 - 3.6)) / 12.0      # eq 18, the loss added back
    assert row["k_i"] == pytest.approx(expect, rel=2e-3)
    assert row["Kr"] == pytest.approx(0.1, rel=1e-6) and row["numerical_loss"] == \
        pytest.approx(0.1, rel=1e-6)
    assert row["frequency"] == pytest.approx(0.15, rel=1e-4)
    assert row["k_i_over_rogers"] == pytest.approx(row["k_i"] / rogers_ki(row["frequency"]),
                                                   rel=1e-9)
    assert row["wall_per_simulated_s"] == pytest.approx(2.0) and row["twin_wall"] == 1.0
    from cases.reports.study import report
    from cases.study_analysis import write_study

    write_study(tmp_path / "study.h5", scene, runs, results, [row], 4.0)
    text = report(tmp_path / "study.h5", tmp_path / "fig")
    assert "ki/Rog" in text and (tmp_path / "fig" / "study_ki.png").stat().st_size > 5000


def test_smoke_breakup_study_breaks_the_floe_as_the_beam_strength_predicts(tmp_path):
    out = tmp_path / "br"
    r = run_cli("study", CONFIGS / "floe_breakup_smoke.toml", "--outdir", out, "--quiet",
                timeout=600)
    assert r.returncode == 0, r.stderr
    _, cols = read_study(out / "study.h5")
    # bending stress of a plate following the waves against the stated 50 kPa
    assert cols["bending_stress"][0] > 10 * cols["flexural_strength"][0]
    assert cols["flexural_strength"][0] == 5.0e4
    assert cols["broke"][0] == 1 and cols["breaking_check"] == ["agrees"]
    assert cols["new_fragments"][0] >= 2 and cols["bonds_broken"][0] > 0
    # fragments of the order of half a wavelength (9.8 m / 2)
    assert 0.2 < cols["fragment_over_half_wavelength"][0] < 3.0
    rep = run_cli("report", out / "study.h5", "--outdir", tmp_path / "fig")
    assert rep.returncode == 0, rep.stderr
    assert (tmp_path / "fig" / "study_fsd.png").stat().st_size > 5000


def test_a_slab_strip_without_a_whole_floe_is_refused_naming_the_key():
    from coupler.errors import ConfigError
    from ice_solver.floe_fields import FieldParams, generate

    assert len(generate(FieldParams(kind="slab", seed=23, keep_types=1,
                                    strip=[1160.0, 1280.0]))) == 1
    with pytest.raises(ConfigError, match=r"ice\.field\.strip.*no floe of the slab"):
        generate(FieldParams(kind="slab", seed=23, keep_types=1, strip=[1171.5, 1262.5]))


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (from /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find the runs")
def test_sigterm_to_a_study_stops_its_runs_and_keeps_the_study_file(tmp_path):
    """A SIGTERM to `waveice study --parallel 2` reaches its two running `waveice run`
    processes: they stop within seconds (no run outlives the study), the study exits 143 and
    still writes study.h5 with both runs' statuses."""
    p = _scene(tmp_path, "twin = true\n")
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "coupler.cli", "study", str(p), "--outdir",
                             str(out), "--parallel", "2", "--quiet", "--set",
                             "scene.duration=5000"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        runs = []
        while len(runs) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.5)
            runs = _children(proc.pid)
        assert len(runs) == 2, (runs, proc.poll())
        time.sleep(2.0)  # the runs' coordinators are up and have their signal handlers
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 128 + signal.SIGTERM, err
        t_end = time.monotonic() + 10
        while any(alive(r) for r in runs) and time.monotonic() < t_end:
            time.sleep(0.2)
        assert not any(alive(r) for r in runs)
    finally:
        if proc.poll() is None:
            proc.kill()
    with h5py.File(out / "study.h5", "r") as f:
        status = list(f["runs/status"].asstr()[:])
    assert len(status) == 2 and "completed" not in status, status
