"""The coupling loop: initialise the components, step the windows of the window rule, write
what comes back (Orzech et al. 2018, section 2c).

Each window [t0, t1] of the rule (``schedule.window_rule``) is the wave side's step:

* explicit (staggered): the wave advances t0 -> t1 with the ice fields of t0, then the ice
  advances t0 -> t1 in ``nsub`` substeps with the fresh wave fields of t1 (eta interpolated in
  time between t0 and t1, forces held);
* implicit: both components save their state; the window is repeated (restore) until the
  interface residual is under ``coupling.tolerance`` (``implicit.implicit_window``: the
  unknown, its scales and the accelerators live there; here the passes over messages);
* a single-component scene (wave only or ice only) has nothing to exchange between windows:
  the component gets many windows of the rule per message (a batch) and steps them exactly as
  they would come one per message, so its series are the same to the bit. A batch ends where
  the run ends, at a checkpoint time, or after a number of windows sized to about
  ``BATCH_WALL`` s of the component's compute: the coordinator's work per batch (the file's
  write and flush of every dataset, the round trip) is then a small share of the batch, while
  the progress bar, Ctrl-C and what a signalled or killed coordinator loses (the batch
  under way) keep a pace of about a second. Snapshot times need no batch end: the wave
  backend shortens its own step to land on them.

The loop knows its components only through an ``Exchange`` (``coupler.processes``: processes
over ZeroMQ; ``coupler.inprocess``: runners in this process) and writes to a sink with the
methods of ``output.RunWriter`` (``append_series``, ``append_row``, ``write_statics``,
``set_attrs``, ``flush``). Per window one row of ``coupling/windows``: t (its end, s), window
(s), substeps, steps (windows of the rule in it: 1 unless batched), iterations, residual,
bytes, exchange_seconds, wall and component_wall (s).
"""
from __future__ import annotations

import time

import numpy as np

from .clock import Window, to_seconds
from .config import coupling_scheme
from .fields import Grid, IceFields, WaveFields
from .implicit import InterfaceScales, implicit_window, make_accelerator
from .runner import unpack_prefixed, unpack_series
from .schedule import dem_step, window_rule

#: wall time (s) of component compute a batched window aims at
BATCH_WALL = 1.0


class CouplingLoop:
    """Runs one scene's windows over ``exchange``, writing into ``sink`` (None: nothing is
    written). ``batch``: step a single-component scene many windows per message (the default);
    False steps it one window per message, as a coupled scene is stepped."""

    def __init__(self, scene, exchange, sink=None, batch: bool = True):
        self.scene = scene
        self.x = exchange
        self.sink = sink
        self.names = list(exchange.names)
        self.batched = batch and len(self.names) == 1
        self.batch_windows = 1  # windows of the rule asked for in the next batch
        self.t = 0  # ticks: end of the last completed window
        self.windows = 0  # completed windows
        self.grid: Grid | None = None
        self.rule = None
        self.dt_next = None  # s: the wave side's proposed step
        self.ice_fields = None
        self.wave_fields = None
        self.accel = self.scales = None  # implicit scheme
        self.checkpoints = None  # checkpoint.Checkpointer: window_end(loop), until(stop)

    # ---- initialisation ------------------------------------------------------------------

    def initialise(self) -> None:
        """``init`` to every component; the grid, the window rule, the initial fields."""
        s = self.scene
        init = {"scene_text": s.text, "scene_file": s.file, "overrides": list(s.overrides)}
        if "wave" in self.names:
            msg = self.x.request("wave", "init", 0, init, reply="ready")
            self.grid = Grid.from_arrays(msg.body["grid"], {"depth": msg.arrays["grid/depth"]})
            self.dt_next = float(msg.body["dt_next"])
            self._statics("wave", msg)
        elif s.grid is not None:
            g = s.grid
            self.grid = Grid(g.x0, g.y0, g.dx, g.dy, g.nx, g.ny,
                             np.full((g.ny, g.nx), g.depth))
        stable = None
        if "ice" in self.names:
            body, arrays = dict(init), {}
            if self.grid is not None:
                head, garr = self.grid.to_arrays()
                body["grid"] = head
                arrays["grid/depth"] = garr["depth"]
            msg = self.x.request("ice", "init", 0, body, arrays, reply="ready")
            stable = float(msg.body["stable_dt"])
            self.rule = window_rule(s, stable)  # refuses time.ice_dt above the limit
            self.ice_fields = IceFields.from_arrays(msg.arrays)
            self._statics("ice", msg)
        if self.rule is None:
            self.rule = window_rule(s)
        if coupling_scheme(s) == "implicit" and len(self.names) == 2:
            self.accel = make_accelerator(s.coupling)
            self.scales = InterfaceScales.for_scene(s, s.coupling.interface, self.ice_fields,
                                                    self.grid)
        if self.sink is not None:
            self.sink.set_attrs(components=self.names,
                                **{f"backend_{n}": getattr(s, n).backend for n in self.names})
            if stable is not None:
                self.sink.write_statics("ice", {"dt_dem": dem_step(s, stable)}, {})
            self.sink.flush()

    def _statics(self, name, msg):
        if self.sink is None:
            return
        self.sink.describe(name, msg.body.get("variables", {}))
        self.sink.write_statics(name, msg.body.get("attrs", {}),
                                unpack_prefixed(msg.arrays, "static/"))
        self.sink.append_series(name, unpack_series(msg.arrays))

    # ---- the windows -----------------------------------------------------------------------

    def run(self, until: int | None = None, progress=None) -> None:
        """Windows until the end of the run (or the first window end at or past tick
        ``until``); ``progress(t)`` (s) after each window."""
        stop = self.rule.end if until is None else min(until, self.rule.end)
        step = self._batch if self.batched else self._coupled
        ck = self.checkpoints
        while self.t < stop:
            x0, b0 = self.x.exchange_seconds, self.x.exchange_bytes
            w0 = time.perf_counter()
            try:
                win, series, steps, iters, residual = step(stop if ck is None else
                                                           ck.until(stop))
            except Exception as e:
                part = _completed_part(e, self.t, self.windows)
                if part is not None:  # a batch's windows done before the failure
                    self._write(*part, 1, 0.0, (x0, b0, w0))
                raise
            self._write(win, series, steps, iters, residual, (x0, b0, w0))
            if ck is not None:
                ck.window_end(self)
            if progress is not None:
                progress(to_seconds(self.t))

    def _write(self, win: Window, series: dict, steps: int, iters: int, residual: float,
               start: tuple) -> None:
        self.t = win.t1
        self.windows += 1
        if self.sink is None:
            return
        x0, b0, w0 = start
        for name, ser in series.items():
            self.sink.append_series(name, ser)
        self.sink.append_row("coupling/windows", {
            "t": to_seconds(win.t1), "window": to_seconds(win.ticks), "substeps": win.nsub,
            "steps": steps, "iterations": iters, "residual": residual,
            "bytes": self.x.exchange_bytes - b0,
            "exchange_seconds": self.x.exchange_seconds - x0,
            "wall": time.perf_counter() - w0, "component_wall": sum(self.x.wall.values())})
        self.sink.flush()

    def _batch(self, stop: int):
        """One message for many windows of a single-component scene (module docstring)."""
        name = self.names[0]
        batch = {"rule": self.rule.as_body(), "until": stop, "steps": self.batch_windows}
        if name == "wave":
            batch["proposed"] = self.dt_next
        wall0 = self.x.wall[name]
        msg = self.x.request(name, "advance", self.t, {"t0": self.t, "batch": batch})
        b = msg.body
        self.dt_next = b.get("dt_next")
        n = b["steps"]
        per = (self.x.wall[name] - wall0) / n
        grow = int(BATCH_WALL / per) if per > 0 else 4 * n
        self.batch_windows = max(1, min(4 * n, grow))
        win = Window(self.windows, self.t, msg.t, int(b["nsub"]))
        return win, {name: unpack_series(msg.arrays)}, n, 1, 0.0

    def _coupled(self, stop: int):
        """One window of the rule, explicit or implicit."""
        win = self.rule.window(self.t, self.dt_next if "wave" in self.names else None,
                               self.windows)
        implicit = self.accel is not None
        wave1, ice, wave_series, ice_series, iters, residual = \
            self._implicit(win) if implicit else self._explicit(win)
        self.wave_fields, self.ice_fields = wave1, ice
        return win, {"wave": wave_series, "ice": ice_series}, 1, iters, residual

    def _want(self, ice: IceFields | None) -> np.ndarray | None:
        if ice is None or self.grid is None or "ice" not in self.names:
            return None
        return self.grid.dilate(ice.cells, self.scene.coupling.halo)

    def _wave_step(self, win: Window, ice: IceFields | None, ice_t: int | None = None):
        """One wave pass over ``win`` with ``ice``, which holds at tick ``ice_t`` (None: the
        window's start, the explicit scheme; the implicit scheme passes the window's end)."""
        arrays = {}
        if ice is not None:
            arrays.update(ice.to_arrays())
        want = self._want(ice)
        if want is not None:
            arrays["want"] = want
        body = {"t0": win.t0, "t1": win.t1}
        if ice_t is not None:
            body["ice_t"] = ice_t
        if win.is_last(self.rule.end):
            body["last"] = True  # no step proposal needed after the run's last window
        msg = self.x.request("wave", "advance", win.t0, body, arrays)
        self.dt_next = msg.body.get("dt_next")
        return WaveFields.from_arrays(msg.arrays), unpack_series(msg.arrays)

    def _ice_step(self, win: Window, wave0, wave1):
        arrays = {}
        if wave0 is not None:
            arrays.update(wave0.to_arrays("wave0/"))
        if wave1 is not None:
            arrays.update(wave1.to_arrays("wave1/"))
        msg = self.x.request("ice", "advance", win.t0,
                             {"t0": win.t0, "t1": win.t1, "nsub": win.nsub}, arrays)
        return IceFields.from_arrays(msg.arrays), unpack_series(msg.arrays)

    def _explicit(self, win: Window):
        wave_series = ice_series = {}
        wave1 = None
        if "wave" in self.names:
            wave1, wave_series = self._wave_step(win, self.ice_fields)
        ice = self.ice_fields
        if "ice" in self.names:
            wave0 = self.wave_fields if self.wave_fields is not None else wave1
            ice, ice_series = self._ice_step(win, wave0, wave1)
        return wave1, ice, wave_series, ice_series, 1, 0.0

    def _implicit(self, win: Window):
        for n in self.names:
            self.x.request(n, "save", win.t0, {}, reply="ack")

        def restore():
            for n in self.names:
                self.x.request(n, "restore", win.t0, {}, reply="ack")

        return implicit_window(
            self.scene.coupling, self.accel, self.scales, self.ice_fields, self.wave_fields,
            lambda ice: self._wave_step(win, ice, win.t1),
            lambda w0, w1: self._ice_step(win, w0, w1), restore, to_seconds(win.t0),
            None if self.grid is None else self.grid.cell_area,
            to_seconds(win.ticks))

    # ---- end -------------------------------------------------------------------------------

    def finish(self) -> None:
        """``stop`` to every component; their final attributes and datasets to the sink."""
        for name in self.names:
            msg = self.x.request(name, "stop", self.t, {}, reply="final")
            if self.sink is not None:
                self.sink.write_statics(name, msg.body.get("attrs", {}),
                                        unpack_prefixed(msg.arrays, "static/"))


def _completed_part(e: Exception, t: int, index: int):
    """(window, series, steps) of the windows a failed batch completed, from the error reply
    the exception carries (``exchange.failure``), or None."""
    reply = getattr(e, "reply", None)
    done = reply.body.get("done") if reply is not None else None
    if not done:
        return None
    name = reply.body.get("component")
    return (Window(index, t, int(done["t1"]), int(done["nsub"])),
            {name: unpack_series(reply.arrays)}, int(done["steps"]))
