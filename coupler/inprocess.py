"""A scene's components in this process: the coordinator's coupling loop without processes.

``InProcess`` is an ``Exchange`` whose components are ``runner.Runner`` objects in this
process: each message is encoded and decoded as on the wire (``coupler.protocol``: the
component sees read-only arrays, as over ZeroMQ) and handed to the runner's ``handle``; an
exception in a component is raised here as it was raised there, with the component's
``error`` reply on it (``reply``, as ``exchange.failure`` gives). ``LocalPair`` drives a
scene's components through ``loop.CouplingLoop`` over it into a ``MemorySink``: the real loop,
for tests and benchmarks of the schemes and accelerators without processes.
"""
from __future__ import annotations

from .clock import to_seconds, to_ticks
from .errors import ProtocolError
from .exchange import Exchange
from .loop import CouplingLoop
from .protocol import decode, encode
from .runner import Runner, merge_series


class InProcess(Exchange):
    """Components ``names`` as runners in this process (``factories``: {name: factory(scene)}
    to build a backend other than the scene's)."""

    def __init__(self, names, factories=None, record=None):
        super().__init__(names, record)
        factories = factories or {}
        self.runners = {n: Runner(None, n, factories.get(n)) for n in self.names}
        self._replies = {}

    def _send(self, name, kind, t, body, arrays):
        frames = encode(kind, t, body, arrays)
        runner = self.runners[name]
        try:
            reply = runner.handle(decode(frames))
        except Exception as e:
            e.reply = decode(encode(*runner.error_reply(e)))
            raise
        self._replies[name] = decode(encode(*reply))
        return frames

    def _receive(self, name, reply):
        msg = self._replies.pop(name)
        if msg.kind != reply:
            raise ProtocolError(f"expected '{reply}' from the {name} component, got "
                                f"'{msg.kind}'")
        return msg


class MemorySink:
    """What the loop writes, kept in memory: each component's series (``series``: the chunks
    in order; ``merged(name)`` joins them), the rows of each table (``rows``), the statics
    and the root attributes."""

    def __init__(self):
        self.series: dict[str, list] = {}
        self.rows: dict[str, list[dict]] = {}
        self.statics: dict[str, dict] = {}
        self.attrs: dict = {}

    def append_series(self, root, series):
        self.series.setdefault(root, []).append(series)

    def append_row(self, path, row):
        self.rows.setdefault(path, []).append(dict(row))

    def describe(self, root, variables):
        """Units and names are the file's business."""

    def write_statics(self, root, attrs, datasets):
        self.statics.setdefault(root, {}).update(attrs)
        self.statics[root].update(datasets)

    def set_attrs(self, **attrs):
        self.attrs.update(attrs)

    def flush(self, force: bool = False):
        """Nothing to write."""

    def merged(self, root) -> dict:
        return merge_series(self.series.get(root, [])) if self.series.get(root) else {}


class LocalPair:
    """A scene's components in this process, stepped by the coordinator's loop
    (``CouplingLoop``, the scene's scheme) over ``InProcess``; ``batch`` as for the loop.

    After ``run(duration)``: ``iterations``, ``residuals`` and ``wall`` (s) per window, ``t``
    (s), and ``series("ice" | "wave")``: the component's series, every window joined.
    ``scales`` (the implicit residual's ``InterfaceScales``) may be replaced before ``run``.
    """

    def __init__(self, scene, batch: bool = True):
        self.scene = scene
        self.exchange = InProcess(scene.needed_components())
        self.sink = MemorySink()
        self.loop = CouplingLoop(scene, self.exchange, self.sink, batch=batch)
        self.loop.initialise()

    @property
    def scales(self):
        return self.loop.scales

    @scales.setter
    def scales(self, value):
        self.loop.scales = value

    @property
    def t(self) -> float:
        return to_seconds(self.loop.t)

    def column(self, key: str) -> list:
        """Column ``key`` of the ``coupling/windows`` rows, one value per window."""
        return [r[key] for r in self.sink.rows.get("coupling/windows", [])]

    @property
    def iterations(self) -> list[int]:
        return self.column("iterations")

    @property
    def residuals(self) -> list[float]:
        return self.column("residual")

    @property
    def wall(self) -> list[float]:
        return self.column("wall")

    def backend(self, name: str):
        """The backend object of component ``name``."""
        return self.exchange.runners[name].backend

    def series(self, name: str) -> dict:
        """{group: {key: array}} of component ``name``, the windows concatenated."""
        return self.sink.merged(name)

    def run(self, duration: float | None = None) -> "LocalPair":
        """Windows until the first window end at or past ``duration`` (s; default: the
        scene's end). The windows are the scene's: a run in pieces takes the same windows as
        a run whole, and a ``duration`` short of ``scene.duration`` does not cut the last
        window (the coordinator ends a run exactly at ``scene.duration``)."""
        self.loop.run(None if duration is None else to_ticks(duration))
        return self
