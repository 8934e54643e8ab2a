"""Component side: turns protocol messages into backend calls.

``serve(endpoint, component)`` is what ``waveice component wave|ice --coordinator ADDR`` runs:
connect a ``Link`` (DEALER) to the coordinator's hub, say hello, build the backend from the
scene text sent in ``init``, then answer ``advance``/``save``/``restore``/``checkpoint``/``resume``/``stop`` until stopped.
Any exception is sent to the coordinator as an ``error`` message with the traceback and the
simulated time, and the process exits non-zero. The conversation is in docs/architecture.md.

An ``advance`` is one coupling window (``t0``, ``t1``, and ``nsub`` for the ice), or, in a
single-component scene, a batch of windows (``batch``: the window rule, ``until``, ``steps``,
the wave's last ``proposed`` step): the runner takes the windows of the rule
(``schedule.WindowRule``) one after the other, exactly as the coordinator would, until
``until`` or ``steps`` windows, and replies once with the series of all of them. An error
inside a batch carries the series of the windows completed before it (body ``done``).

Array naming in messages: interface fields as ``ice/<name>``, ``wave/<name>`` (``wave0/``,
``wave1/`` for the ice side's window ends), time series as ``series/<group>/<name>``, fixed
datasets as ``static/<group>/<name>``, the grid depth as ``grid/depth``, requested cells as
``want``.
"""
from __future__ import annotations

import os
import socket
import sys
import time
import traceback

import numpy as np

from .clock import to_seconds
from .config import BACKENDS, load_object, scene_from_text
from .errors import ConfigError, WaveiceError
from .fields import Grid, IceFields, WaveFields
from .protocol import PROTOCOL_VERSION
from .clock import Schedule, WindowRule
from .state import pack as pack_state
from .state import unpack as unpack_state


def make_backend(scene, component: str):
    """Instantiate the scene's backend for ``component`` ('wave' or 'ice')."""
    section = getattr(scene, component)
    if section.backend is None:
        raise ConfigError(f"the scene has no {component} backend", file=scene.file,
                          key=f"{component}.backend")
    cls = load_object(BACKENDS[component][section.backend][1])
    return cls(scene)


def plain(v):
    """Make a value msgpack-able (numpy scalars and arrays to Python numbers and lists)."""
    if isinstance(v, dict):
        return {str(k): plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def pack_series(series) -> dict[str, np.ndarray]:
    out = {}
    for group, cols in (series or {}).items():
        for name, vals in cols.items():
            out[f"series/{group}/{name}"] = np.ascontiguousarray(vals)
    return out


def unpack_prefixed(arrays: dict, prefix: str) -> dict[str, np.ndarray]:
    n = len(prefix)
    return {k[n:]: v for k, v in arrays.items() if k.startswith(prefix)}


def merge_series(chunks) -> dict[str, dict[str, np.ndarray]]:
    """Successive ``series()`` results as one: each group's columns concatenated along time."""
    if len(chunks) == 1:
        return chunks[0]
    out: dict = {}
    for ch in chunks:
        for g, d in ch.items():
            tgt = out.setdefault(g, {})
            for k, v in d.items():
                tgt.setdefault(k, []).append(np.asarray(v))
    return {g: {k: np.concatenate(v) for k, v in d.items()} for g, d in out.items()}


def series_until(series, t: float) -> dict[str, dict[str, np.ndarray]]:
    """The rows of ``series()`` recorded at or before t (s): those of a batch's completed
    windows when a later window failed part-way."""
    out = {}
    for g, cols in series.items():
        if "t" not in cols:
            out[g] = cols
            continue
        keep = np.asarray(cols["t"]) <= t + 1e-9 * max(1.0, abs(t))
        out[g] = {k: np.asarray(v)[keep] for k, v in cols.items()}
    return out


def unpack_series(arrays: dict) -> dict[str, dict[str, np.ndarray]]:
    out: dict[str, dict[str, np.ndarray]] = {}
    for key, v in unpack_prefixed(arrays, "series/").items():
        group, _, name = key.rpartition("/")
        out.setdefault(group, {})[name] = v
    return out


class FaultInjection:
    """Test hook: ``WAVEICE_TEST_FAULT=<component>:<action>:<t>`` makes that component fail at
    the first window starting at or after simulated time t (s), or with t = ``hello`` /
    ``init`` during its start-up (before its hello / at the start of ``init``). Actions: ``raise`` (an
    exception, reported to the coordinator), ``exit`` (the process dies at once with code 9),
    ``kill`` (SIGKILL to itself), ``hang`` (SIGSTOP to itself: no heartbeats any more),
    ``stall`` (the main thread sleeps for ever while the heartbeat thread lives), ``nan`` (a
    NaN in the first array of its reply). Used by the fault tests; unset in normal runs."""

    ACTIONS = ("raise", "exit", "kill", "hang", "stall", "nan")

    def __init__(self, component: str, action: str, t: float):
        if action not in self.ACTIONS:
            raise ValueError(f"WAVEICE_TEST_FAULT action {action!r}: expected one of "
                             f"{', '.join(self.ACTIONS)}")
        self.component, self.action, self.t = component, action, t

    @classmethod
    def from_env(cls):
        spec = os.environ.get("WAVEICE_TEST_FAULT")
        if not spec:
            return None
        comp, action, t = spec.split(":")
        return cls(comp, action, t if t in cls.PHASES else float(t))

    #: start-up phases a fault can hit instead of a simulated time
    PHASES = ("hello", "init")

    def maybe(self, component: str, t0):
        """Fire at window start ``t0`` (s), or at start-up phase ``t0`` (``PHASES``)."""
        if component != self.component or isinstance(t0, str) != isinstance(self.t, str) \
                or (t0 != self.t if isinstance(t0, str) else t0 < self.t):
            return
        import signal

        # the wall clock of the fault, for the detection times of benchmarks/reliability.py
        print(f"waveice test fault: {self.action} at wall {time.time():.6f} (pid "
              f"{os.getpid()})", file=sys.stderr, flush=True)

        if self.action == "raise":
            at = f"its {t0}" if isinstance(t0, str) else f"t = {t0:g} s"
            raise RuntimeError(f"injected fault in the {component} backend at {at}")
        if self.action == "exit":
            os._exit(9)
        if self.action == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        if self.action == "stall":
            while True:
                time.sleep(3600)
        if self.action == "hang":
            os.kill(os.getpid(), signal.SIGSTOP)

    def spoil(self, component: str, t0: float, arrays: dict) -> None:
        """``nan``: a NaN in the first float array of the reply (an incoming-field check)."""
        if self.action != "nan" or component != self.component or isinstance(self.t, str) \
                or t0 < self.t:
            return
        for k, v in arrays.items():
            if not k.startswith("series/") and np.issubdtype(np.asarray(v).dtype, np.floating) \
                    and np.size(v):
                v = np.array(v, dtype=float)
                v.flat[0] = np.nan
                arrays[k] = v
                return


class Runner:
    """The message loop of one component, over any object with ``send`` and ``recv``."""

    def __init__(self, link, component: str, factory=None):
        if component not in ("wave", "ice"):
            raise ValueError(f"component must be 'wave' or 'ice', not {component!r}")
        self.link = link
        self.component = component
        self.factory = factory or (lambda scene: make_backend(scene, component))
        self.backend = None
        self.t = 0
        self.wall = 0.0
        self.fault = FaultInjection.from_env()
        self._done = None  # the completed windows of the batch under way: [t1, nsub, count]

    # -- handlers: each returns (kind, t, body, arrays) of the reply -----------------------

    def _init(self, msg):
        b = msg.body
        if self.fault is not None:
            self.fault.maybe(self.component, "init")
        scene = scene_from_text(b["scene_text"], b.get("scene_file", "<scene>"),
                                b.get("overrides", ()))
        self.backend = self.factory(scene)
        body = {"component": self.component, "backend": getattr(scene, self.component).backend}
        arrays = {}
        if self.component == "wave":
            grid = self.backend.initialize()
            head, garr = grid.to_arrays()
            body["grid"] = head
            arrays["grid/depth"] = garr["depth"]
            body["dt_next"] = float(self.backend.propose_step())
        else:
            grid = Grid.from_arrays(b["grid"], {"depth": msg.arrays["grid/depth"]}) \
                if b.get("grid") else None
            fields = self.backend.initialize(grid)
            body["stable_dt"] = float(self.backend.stable_dt())
            if fields is not None:
                arrays.update(fields.to_arrays())
        attrs, datasets = self.backend.statics()
        body["attrs"] = plain(attrs)
        body["variables"] = {k: v.plain() for k, v in self.backend.variables().items()}
        arrays.update({f"static/{k}": np.ascontiguousarray(v) for k, v in datasets.items()})
        arrays.update(pack_series(self.backend.series()))  # rows recorded at t = 0
        return "ready", msg.t, body, arrays

    def _window(self, t0: int, t1: int, nsub: int, arrays: dict, ice_t=None):
        """One window [t0, t1] (ticks) of the backend: returns its output fields or None."""
        self.t = t0
        s0, s1 = to_seconds(t0), to_seconds(t1)
        if self.fault is not None:
            self.fault.maybe(self.component, s0)
        if self.component == "wave":
            ice = IceFields.from_arrays(arrays)
            want = np.asarray(arrays["want"], dtype=np.int64) if "want" in arrays else None
            ice_time = to_seconds(ice_t) if ice_t is not None else None
            return self.backend.advance(s0, s1, ice, want, ice_time=ice_time)
        return self.backend.advance(s0, s1, nsub, WaveFields.from_arrays(arrays, "wave0/"),
                                    WaveFields.from_arrays(arrays, "wave1/"))

    def _advance(self, msg):
        b = msg.body
        if "batch" in b:
            return self._batch(b)
        out = self._window(b["t0"], b["t1"], int(b.get("nsub", 0)), msg.arrays, b.get("ice_t"))
        body = {}
        if self.component == "wave" and not b.get("last"):
            body["dt_next"] = float(self.backend.propose_step())
        arrays = out.to_arrays() if out is not None else {}
        if self.fault is not None:
            self.fault.spoil(self.component, to_seconds(b["t0"]), arrays)
        arrays.update(pack_series(self.backend.series()))
        return "result", b["t1"], body, arrays

    def _batch(self, b):
        """Windows of the rule from ``t0`` until ``until`` or ``steps`` windows (a
        single-component scene: no fields in or out, the same windows as one per message)."""
        batch = b["batch"]
        sched = Schedule(WindowRule.from_body(batch["rule"]), b["t0"])
        proposed = batch.get("proposed")
        wave = self.component == "wave"
        self._done = done = [b["t0"], 0, 0]
        while done[2] < batch["steps"] and sched.t < batch["until"] and not sched.done:
            win = sched.next(proposed if wave else None)
            self._window(win.t0, win.t1, win.nsub, {})
            sched.advance(win)
            done[0], done[1], done[2] = win.t1, done[1] + win.nsub, done[2] + 1
            if wave and not sched.done:
                proposed = float(self.backend.propose_step())
        self._done = None
        body = {"steps": done[2], "nsub": done[1]}
        if wave and not sched.done:
            body["dt_next"] = proposed
        return "result", done[0], body, pack_series(self.backend.series())

    def _save(self, msg):
        self.backend.save()
        return "ack", msg.t, {"op": "save"}, {}

    def _restore(self, msg):
        self.backend.restore()
        return "ack", msg.t, {"op": "restore"}, {}

    def _checkpoint(self, msg):
        """The backend's full state (``Backend.get_state``) as a ``state`` reply."""
        tree, arrays = pack_state(self.backend.get_state())
        return "state", msg.t, {"state": tree}, arrays

    def _resume(self, msg):
        """Take the state of a checkpoint (``Backend.set_state``), after ``init``."""
        self.backend.set_state(unpack_state(msg.body["state"], msg.arrays))
        return "ack", msg.t, {"op": "resume"}, {}

    def _stop(self, msg):
        attrs, datasets = self.backend.finish() if self.backend is not None else ({}, {})
        arrays = {f"static/{k}": np.ascontiguousarray(v) for k, v in datasets.items()}
        return "final", msg.t, {"attrs": plain(attrs)}, arrays

    HANDLERS = {"init": _init, "advance": _advance, "save": _save, "restore": _restore,
                "checkpoint": _checkpoint, "resume": _resume, "stop": _stop}

    # -- loop -----------------------------------------------------------------------------

    def hello(self):
        body = {"component": self.component, "pid": os.getpid(),
                "host": socket.gethostname(), "v": PROTOCOL_VERSION}
        if getattr(self.link, "token", None):
            body["token"] = self.link.token  # the role's proof (coupler.security)
        self.link.send("hello", 0, body)

    def handle(self, msg):
        """Answer one message: returns (kind, t, body, arrays) of the reply."""
        handler = self.HANDLERS.get(msg.kind)
        if handler is None:
            raise WaveiceError(f"{self.component} component got an unexpected "
                               f"'{msg.kind}' message")
        self.t = msg.t
        start = time.perf_counter()
        try:
            kind, t, body, arrays = handler(self, msg)
        finally:
            self.wall += time.perf_counter() - start
        body["wall"] = self.wall
        return kind, t, body, arrays

    def error_reply(self, e: BaseException):
        """The ``error`` reply (kind, t, body, arrays) for exception ``e`` raised by ``handle``:
        message, traceback, exit code, simulated time; inside a batch also the windows
        completed before it (body ``done``: t1, steps, nsub; their series as arrays)."""
        code = e.exit_code if isinstance(e, WaveiceError) else 1
        body = {"message": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc(),
                "exit_code": code, "component": self.component}
        arrays = {}
        if self._done is not None and self._done[2]:
            t1, nsub, steps = self._done
            body["done"] = {"t1": t1, "steps": steps, "nsub": nsub}
            arrays = pack_series(series_until(self.backend.series(), to_seconds(t1)))
        self._done = None
        return "error", self.t, body, arrays

    def loop(self, recv_timeout: float | None = None) -> int:
        """Serve until ``stop``; returns the process exit code."""
        if self.fault is not None:
            self.fault.maybe(self.component, "hello")
        self.hello()
        while True:
            try:
                msg = self.link.recv(recv_timeout or 1.0)
            except TimeoutError:
                if recv_timeout:
                    raise
                continue  # the link's watchdog ends the process if the coordinator is gone
            try:
                kind, t, body, arrays = self.handle(msg)
            except Exception as e:  # noqa: BLE001 - every failure goes to the coordinator
                kind, t, body, arrays = self.error_reply(e)
                self.link.send(kind, t, body, arrays)
                return body["exit_code"]
            self.link.send(kind, t, body, arrays)
            if kind == "final":
                return 0


def serve(endpoint: str, component: str, *, factory=None, heartbeat: float = 0.5,
          hang_timeout: float = 5.0, name: str | None = None,
          connect_timeout: float | None = None, credentials=None) -> int:
    """Run one component against the coordinator at ``endpoint``; returns the exit code.

    ``connect_timeout`` (s): how long to wait for the coordinator's first answer (default
    ``hang_timeout``: a component the coordinator started itself finds it at once).
    """
    from .transport import Link

    link = Link(endpoint, name or component, heartbeat=heartbeat, hang_timeout=hang_timeout,
                connect_timeout=connect_timeout, credentials=credentials)
    try:
        return Runner(link, component, factory).loop()
    except KeyboardInterrupt:
        return 130
    finally:
        try:
            link.close()
        except Exception:  # noqa: BLE001
            pass
        sys.stdout.flush()
