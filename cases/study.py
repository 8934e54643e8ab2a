"""`waveice study SCENE`: the runs a scene's ``[study]`` table declares, and their derived table.

A study is one scene plus a ``[study]`` table (``coupler.config.StudyParams``): a sweep over
scene keys (one run per value, or per combination), optionally each run's floe-free twin (the
scene without its ``[ice]`` tables, paper section 3c), and the analysis that turns the runs
into the paper's numbers. Every run writes its own HDF5 file into the study folder
(``<outdir>/<name>.h5``); ``study.h5`` there holds the run list, the derived table and the
references (``cases.study_analysis``). Runs go one after another, or ``parallel`` at a time,
each as its own ``waveice run`` (its own coordinator and component processes). A SIGTERM or
SIGHUP to the study is passed on to its running ``waveice run`` processes, which stop as a
run stops on that signal (their files kept); runs not yet started are not started, and the
study still writes ``study.h5`` with every run's status.

Bad study input is a ``ConfigError`` (exit 2) naming ``study.<key>``: a sweep that is not a
table of non-empty lists, lists of different lengths under ``combine = "zip"``, or a sweep
value the scene refuses (the scene's own message follows); every run is checked before the
first starts.
"""
from __future__ import annotations

import itertools
import re
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from coupler import api
from coupler.config import Scene, load_scene, scene_from_text
from coupler.errors import ConfigError

__all__ = ["RunSpec", "plan", "twin_text", "run_study", "main"]

_HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: its name, scene file, ``--set`` overrides, the sweep values it
    has, whether it is a floe-free twin, and (for a run with ice) its twin's name."""
    name: str
    scene_file: str
    overrides: tuple[str, ...]
    values: dict = field(default_factory=dict)
    twin: bool = False
    twin_name: str | None = None


def twin_text(text: str) -> str:
    """The scene text without its ``[ice]``, ``[ice.*]``, ``[[ice.*]]`` and ``[study]`` tables
    (line-based: a table runs from its header to the next header)."""
    out, skip = [], False
    for line in text.splitlines():
        m = _HEADER.match(line)
        if m:
            name = m.group(1).strip().strip('"')
            skip = name == "ice" or name.startswith("ice.") or name == "study"
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def _err(scene: Scene, key: str, message: str, value=None, expected=None) -> ConfigError:
    return ConfigError(message, file=scene.file, key=key, value=value, expected=expected)


def _combinations(scene: Scene) -> list[dict]:
    st = scene.study
    sweep = st.sweep
    if not isinstance(sweep, dict):
        raise _err(scene, "study.sweep", "wrong type", sweep,
                   'a table {"dotted.key" = [values, ...]}')
    for k, vals in sweep.items():
        if not isinstance(vals, list) or not vals:
            raise _err(scene, f"study.sweep.{k}", "not a non-empty list of values", vals,
                       "a list such as [6.0, 9.0]")
    if not sweep:
        return [{}]
    keys = list(sweep)
    if st.combine == "zip":
        n = {len(sweep[k]) for k in keys}
        if len(n) > 1:
            raise _err(scene, f"study.sweep.{keys[-1]}", "lists of different lengths under "
                       "combine = 'zip'", {k: len(sweep[k]) for k in keys},
                       "lists of one length")
        return [dict(zip(keys, vs)) for vs in zip(*(sweep[k] for k in keys))]
    return [dict(zip(keys, vs)) for vs in itertools.product(*(sweep[k] for k in keys))]


_toml = api._toml


def _regions_override(scene: Scene) -> list[str]:
    """``--set`` of the wave backend's energy regions with the study's front and back regions
    appended (where the analysis needs them)."""
    st = scene.study
    regions = [r for r in (st.front_region, st.back_region) if r is not None]
    if not regions or not scene.has_wave:
        return []
    key = f"wave.{scene.wave.backend}.energy_regions"
    have = [list(r) for r in getattr(scene.wave.params, "energy_regions", [])]
    return [f"{key}={_toml(have + [list(r) for r in regions])}"]


def plan(scene_file: str, overrides=(), outdir=None) -> tuple[Scene, list[RunSpec], Path]:
    """The validated scene, the runs of its study (twins first, each checked by loading it)
    and the study folder (default runs/<scene.scene.name>_study)."""
    scene = load_scene(scene_file, list(overrides))
    if scene.study is None:
        raise _err(scene, "study", "the scene has no [study] table", None,
                   "a [study] table (twin, sweep, analysis, ...)")
    st = scene.study
    if st.analysis in ("slab", "pancake"):
        for k in ("front_region", "back_region"):
            if getattr(st, k) is None:
                raise _err(scene, f"study.{k}", f"missing: analysis = {st.analysis!r} needs "
                           "the front and back regions", None, "[x_a, x_b, y_a, y_b] (m)")
        if not st.twin:
            raise _err(scene, "study.twin", f"analysis = {st.analysis!r} needs the floe-free "
                       "twin runs", False, "true")
        if not scene.has_ice:
            raise _err(scene, "ice.backend", "a slab or pancake study needs ice", None,
                       "an ice backend and floes")
    out = Path(outdir) if outdir else Path("runs") / f"{scene.scene.name}_study"
    base = tuple(overrides) + tuple(_regions_override(scene))
    runs: list[RunSpec] = []
    twins: dict[tuple, RunSpec] = {}
    twin_file = out / f"{scene.scene.name}_twin.toml"
    for i, combo in enumerate(_combinations(scene)):
        sets = tuple(f"{k}={_toml(v)}" for k, v in combo.items())
        name = f"{scene.scene.name}_{i:02d}"
        _check(scene, scene_file, base + sets, combo)
        twin_name = None
        if st.twin:
            tsets = tuple(s for s in base + sets if not s.startswith("ice."))
            if tsets not in twins:
                twins[tsets] = RunSpec(f"{scene.scene.name}_twin{len(twins):02d}", str(twin_file),
                                       tsets, {k: v for k, v in combo.items()
                                               if not k.startswith("ice.")}, twin=True)
            twin_name = twins[tsets].name
        runs.append(RunSpec(name, str(scene_file), base + sets, combo, twin_name=twin_name))
    if twins:
        text = twin_text(Path(scene_file).read_text())
        for t in twins.values():
            try:
                scene_from_text(text, f"{scene_file} (floe-free twin)", list(t.overrides))
            except ConfigError as e:
                raise _err(scene, "study.twin", f"the floe-free twin is refused: {e}") from None
    return scene, list(twins.values()) + runs, out


def _check(scene: Scene, scene_file, sets, combo):
    try:
        load_scene(scene_file, list(sets))
    except ConfigError as e:
        bad = next((k for k in combo if e.key and (e.key == k or e.key.startswith(k))), None)
        key = f"study.sweep.{bad}" if bad else "study.sweep"
        raise _err(scene, key, f"the scene refuses the sweep value {combo}: {e}") from None


class _Children:
    """The study's running ``waveice run`` processes, and the signal that stops the study."""

    def __init__(self):
        self.lock = threading.Lock()
        self.live: set[subprocess.Popen] = set()
        self.stopped: int | None = None

    def forward(self, signum, _frame=None):
        with self.lock:
            self.stopped = signum
            live = list(self.live)
        for p in live:
            p.send_signal(signum)


_CHILDREN = _Children()
#: signals passed on to the running runs (``run_study``)
FORWARDED = (signal.SIGTERM, signal.SIGHUP)


def _execute(run: RunSpec, out: Path, quiet: bool, subprocess_run: bool) -> dict:
    path = out / f"{run.name}.h5"
    start = time.perf_counter()
    status, error = "completed", ""
    if subprocess_run:
        cmd = [sys.executable, "-m", "coupler.cli", "run", run.scene_file, "--out", str(path),
               "--quiet"] + [a for s in run.overrides for a in ("--set", s)]
        ch = _CHILDREN
        with ch.lock:
            p = None if ch.stopped is not None else subprocess.Popen(
                cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            if p is not None:
                ch.live.add(p)
        if p is None:
            return dict(name=run.name, file=path.name, status="not started",
                        error=f"the study was stopped by {signal.Signals(ch.stopped).name}",
                        wall=0.0)
        try:
            _, stderr = p.communicate()
        finally:
            with ch.lock:
                ch.live.discard(p)
        if p.returncode != 0:
            status, error = "failed", (stderr.strip().splitlines() or ["?"])[-1]
    else:
        try:
            api.run(run.scene_file, list(run.overrides), path, quiet=quiet)
        except api.RunFailed as e:
            status, error = "failed", str(e)
    return dict(name=run.name, file=path.name, status=status, error=error,
                wall=time.perf_counter() - start)


def run_study(scene_file: str, overrides=(), outdir=None, parallel: int | None = None,
              quiet: bool = True, log=print) -> Path:
    """Run every run of the study (twins first), analyse them and write ``study.h5``;
    returns its path. A failed run is recorded (status, error) and the others go on."""
    from .study_analysis import analyse, format_table, write_study

    scene, runs, out = plan(scene_file, overrides, outdir)
    out.mkdir(parents=True, exist_ok=True)
    twins = [r for r in runs if r.twin]
    if twins:
        Path(twins[0].scene_file).write_text(twin_text(Path(scene_file).read_text()))
    n = parallel or scene.study.parallel
    log(f"study {scene.scene.name}: {len(runs)} runs ({len(twins)} floe-free twins), "
        f"{n} at a time, into {out}")
    start = time.perf_counter()
    results = {}
    rest = [r for r in runs if not r.twin]
    if n == 1:
        for r in twins + rest:
            results[r.name] = _execute(r, out, quiet, False)
            _log_run(log, results[r.name])
    else:
        main = threading.current_thread() is threading.main_thread()
        _CHILDREN.stopped = None
        saved = [(sig, signal.signal(sig, _CHILDREN.forward)) for sig in FORWARDED] \
            if main else []
        try:
            with ThreadPoolExecutor(max_workers=n) as pool:
                for res in pool.map(lambda r: _execute(r, out, quiet, True), twins + rest):
                    results[res["name"]] = res
                    _log_run(log, res)
        finally:
            for sig, old in saved:
                signal.signal(sig, old)
    wall = time.perf_counter() - start
    table = analyse(scene, runs, results, out)
    path = write_study(out / "study.h5", scene, runs, results, table, wall)
    log(format_table(scene, table, wall))
    log(f"study file: {path}")
    return path


def _log_run(log, res):
    extra = f" ({res['error']})" if res["error"] else ""
    log(f"  {res['name']}: {res['status']} in {res['wall']:.1f} s wall{extra}")


def main(args) -> int:
    """`waveice study SCENE [--outdir DIR] [--parallel N] [--set KEY=VALUE ...]`."""
    path = run_study(args.scene, args.set, args.outdir, args.parallel, quiet=args.quiet)
    import h5py

    with h5py.File(path, "r") as f:
        failed = [n for n, s in zip(f["runs/name"].asstr()[:], f["runs/status"].asstr()[:])
                  if s != "completed"]
    if _CHILDREN.stopped is not None:  # as a shell reports a process a signal ended
        return 128 + int(_CHILDREN.stopped)
    return 1 if failed else 0
