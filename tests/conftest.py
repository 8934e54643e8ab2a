"""Shared test fixtures: repository paths and a helper that runs the `waveice` CLI."""
from __future__ import annotations

import os

# Small dense solves are much slower with threaded OpenBLAS on a loaded machine
# (benchmarks/README_analytic.md); set before numpy is first imported (subprocesses inherit it).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
SHARED = ROOT.parent / "shared"


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not: read from /proc, without reaping)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is not a live process; reap-less check through /proc
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def run_cli(*args, env=None, timeout=300, cwd=None):
    """Run ``python -m coupler.cli ARGS``; returns the CompletedProcess (text)."""
    e = dict(os.environ)
    e.pop("WAVEICE_TEST_FAULT", None)
    if env:
        e.update(env)
    return subprocess.run([sys.executable, "-m", "coupler.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=e,
                          cwd=cwd or ROOT)


@pytest.fixture
def cli():
    return run_cli
