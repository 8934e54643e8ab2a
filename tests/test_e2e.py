"""End-to-end runs through the real coordinator, components as separate OS processes over
ZeroMQ (ipc and tcp), and the faults: a component that raises, is killed or hangs, and
Ctrl-C. Each fault test checks the exit code, the message and that no component
process is left."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

from conftest import ROOT, alive, run_cli

COUPLED = textwrap.dedent("""
    [scene]
    name = "e2e"
    duration = 2.0
    [time]
    dt_max = 0.05
    ice_dt = 0.01
    [grid]
    nx = 16
    ny = 8
    dx = 1.0
    dy = 1.0
    depth = 5.0
    [wave]
    backend = "linear"
    [wave.linear]
    height = 0.2
    period = 4.0
    dt = 0.05
    [ice]
    backend = "rigid"
    [[ice.floes]]
    shape = "box"
    center = [8.0, 4.0]
    length = 2.0
    width = 2.0
    thickness = 0.5
    [output]
    record = "payloads"
""")


def write(tmp_path, text=COUPLED, name="scene.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def component_pids(h5path) -> list[int]:
    with h5py.File(h5path, "r") as f:
        return [int(f.attrs[k]) for k in f.attrs if k.startswith("pid_")]


def assert_no_orphans(h5path, wait=3.0):
    pids = component_pids(h5path)
    assert pids, "no component pid was recorded"
    deadline = time.monotonic() + wait
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in pids if alive(p)], "component processes left running"


@pytest.mark.parametrize("transport", ["ipc", "tcp"])
def test_coupled_run(tmp_path, transport):
    scene = write(tmp_path)
    out = tmp_path / "run.h5"
    r = run_cli("run", scene, "--out", out, "--quiet", "--set",
                f"components.transport=\"{transport}\"")
    assert r.returncode == 0, r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "completed"
        assert float(f.attrs["t_end"]) == pytest.approx(2.0)
        w = f["coupling/windows"]
        assert np.isclose(w["window"][:].sum(), 2.0, atol=1e-9)
        assert set(w["substeps"][:]) == {5}  # ceil(0.05 / 0.01)
        assert np.all(np.diff(w["time"][:]) > 0)
        com_z = f["ice/floe0/com_z"][:]
        assert np.all(np.isfinite(com_z)) and np.ptp(com_z) > 0.01  # it heaves in the waves
        assert f["ice/floe0/time"][-1] == pytest.approx(2.0)
        assert "scene" in f.attrs and f.attrs["git_revision"]
    assert_no_orphans(out)


def test_wave_only_scene_starts_no_ice_process(tmp_path):
    text = COUPLED.split("[ice]")[0] + "[output]\nrecord = \"headers\"\n"
    out = tmp_path / "w.h5"
    r = run_cli("run", write(tmp_path, text), "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    with h5py.File(out, "r") as f:
        assert list(f.attrs["components"]) == ["wave"]
        assert "pid_ice" not in f.attrs
        assert set(f["coupling/windows/substeps"][:]) == {0}


def test_replay_reproduces_bit_for_bit(tmp_path):
    scene = write(tmp_path)
    out = tmp_path / "run.h5"
    assert run_cli("run", scene, "--out", out, "--quiet").returncode == 0
    for comp in ("wave", "ice"):
        r = run_cli("replay", out, "--component", comp)
        assert r.returncode == 0, r.stderr
        assert "answers reproduced bit for bit" in r.stdout
        n, total = [int(x) for x in r.stdout.split(":")[1].split()[0:3:2]]
        assert n == total and n > 40
    # a tampered record is caught
    with h5py.File(out, "r+") as f:
        d = f["coupling/record/digest"]
        i = int(np.flatnonzero((f["coupling/record/peer"].asstr()[:] == "ice")
                               & (f["coupling/record/direction"].asstr()[:] == "from"))[5])
        d[i] = "0" * 32
    r = run_cli("replay", out, "--component", "ice")
    assert r.returncode == 1 and "differs" in r.stderr


@pytest.mark.parametrize("action,component,words", [
    ("raise", "ice", "injected fault in the ice backend"),
    ("raise", "wave", "injected fault in the wave backend"),
    ("kill", "ice", "killed by signal 9"),
    ("exit", "wave", "exited with code 9"),
    ("hang", "ice", "is hung: no heartbeat"),
])
def test_component_faults(tmp_path, action, component, words):
    scene = write(tmp_path)
    out = tmp_path / "run.h5"
    start = time.monotonic()
    r = run_cli("run", scene, "--out", out, "--quiet", "--set", "components.hang_timeout=2.0",
                env={"WAVEICE_TEST_FAULT": f"{component}:{action}:1.0"}, timeout=120)
    took = time.monotonic() - start
    assert r.returncode == 1, r.stderr
    assert words in r.stderr
    assert f"the {component} component" in r.stderr
    assert "t = 1" in r.stderr  # the simulated time of the failure
    if action == "raise":
        assert "traceback" in r.stderr and "RuntimeError" in r.stderr
    if action == "hang":
        assert took < 30
    with h5py.File(out, "r") as f:  # readable, status and completed windows kept
        assert f.attrs["status"] == "failed"
        assert words in f.attrs["error"]
        t = f["coupling/windows/time"][:]
        assert 0.9 < t[-1] <= 1.05
    assert_no_orphans(out)


def test_ctrl_c_clean_shutdown(tmp_path):
    scene = write(tmp_path, COUPLED.replace("duration = 2.0", "duration = 600.0"))
    out = tmp_path / "run.h5"
    env = dict(os.environ)
    env.pop("WAVEICE_TEST_FAULT", None)
    p = subprocess.Popen([sys.executable, "-m", "coupler.cli", "run", str(scene), "--out",
                          str(out), "--quiet"], cwd=ROOT, env=env, stderr=subprocess.PIPE,
                         text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        time.sleep(0.3)
        try:
            with h5py.File(f"{out}.part", "r", locking=False) as f:  # the file being written
                if "coupling/windows/time" in f and f["coupling/windows/time"].shape[0] > 5:
                    break
        except (OSError, KeyError):
            pass
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130, err
    assert "interrupted" in err
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "interrupted"
        assert f["coupling/windows/time"].shape[0] > 5
    assert_no_orphans(out)


def test_implicit_scheme_converges_and_matches_explicit(tmp_path):
    scene = write(tmp_path)
    runs = {}
    for scheme in ("explicit", "implicit"):
        out = tmp_path / f"{scheme}.h5"
        r = run_cli("run", scene, "--out", out, "--quiet", "--set",
                    f"coupling.scheme=\"{scheme}\"", "--set", "coupling.tolerance=1e-8")
        assert r.returncode == 0, r.stderr
        with h5py.File(out, "r") as f:
            runs[scheme] = (f["ice/floe0/com_z"][:], f["coupling/windows/iterations"][:],
                            f["coupling/windows/residual"][:])
    z_e, it_e, _ = runs["explicit"]
    z_i, it_i, res_i = runs["implicit"]
    assert set(it_e) == {1}
    assert it_i.min() >= 2 and it_i.max() <= 30  # repeated windows, converged
    assert np.all(res_i <= 1e-8)
    # Froude-Krylov forcing depends only weakly on the ice state: both schemes agree closely
    assert np.max(np.abs(z_i - z_e)) < 0.02 * np.ptp(z_e)


def test_implicit_too_many_iterations_is_a_clear_error(tmp_path):
    scene = write(tmp_path)
    out = tmp_path / "run.h5"
    r = run_cli("run", scene, "--out", out, "--quiet", "--set", "coupling.scheme=\"implicit\"",
                "--set", "coupling.tolerance=1e-15", "--set", "coupling.max_iterations=2")
    assert r.returncode == 1
    assert "did not converge in coupling.max_iterations = 2" in r.stderr
    assert_no_orphans(out)
