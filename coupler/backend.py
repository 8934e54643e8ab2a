"""The interface every wave and ice backend implements.

A component process (``waveice component wave|ice``) builds one backend from the scene and the
runner (``coupler.runner``) turns protocol messages into these calls. Backends never see
sockets, ticks or HDF5: they get seconds and numpy arrays, and hand back fields and time
series. The coordinator writes the series into the run's HDF5 file under ``/wave`` or ``/ice``.

Time series: ``series()`` returns what was recorded since the previous call, as
``{group: {"t": (n,) seconds, name: (n, ...) values, ...}}``. A group may be nested with "/"
(for example ``"floe0"`` or ``"compression"``); it lands at ``/wave/<group>/<name>`` or
``/ice/<group>/<name>`` with its own ``t``. ``statics()`` (called once after ``initialize``)
and ``finish()`` return ``(attrs, datasets)``: attributes for the component's root group and
fixed datasets (gauge positions, a strength table, ...), each keyed by ``"group/name"``;
``variables()`` gives their units, names and dimensions (``coupler.cf``).
Attributes whose name ends in ``time_<what>_s`` hold wall-clock seconds: the exchange record
leaves them out of its digests, so that a replay (``coupler.record``) compares only what the
run computed.

Errors: raise ``ConfigError`` (coupler.errors) for bad scene input (the run exits 2) and
``SimulationError`` for a blow-up or other runtime failure (exit 1; give the simulated time,
cell or element index and cause in the message).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from .cf import Var
from .errors import SimulationError
from .fields import Grid, IceFields, WaveFields

Series = dict[str, dict[str, np.ndarray]]
Statics = tuple[dict[str, Any], dict[str, np.ndarray]]


class Backend(ABC):
    """Shared part of wave and ice backends."""

    def __init__(self, scene):
        #: the validated ``coupler.config.Scene``
        self.scene = scene

    def statics(self) -> Statics:
        """Attributes and fixed datasets known after ``initialize`` (default: none)."""
        return {}, {}

    def series(self) -> Series:
        """Time series recorded since the last call (default: none)."""
        return {}

    def variables(self) -> dict[str, Var]:
        """Units, names and dimensions of the series and fixed datasets, ``{"group/name":
        Var}`` with ``*`` patterns (``coupler.cf``); called once after ``statics``."""
        return {}

    def save(self) -> None:
        """Keep a copy of the full state (implicit coupling repeats a window from it)."""
        raise NotImplementedError(f"{type(self).__name__} cannot save its state")

    def restore(self) -> None:
        """Return to the state kept by the last ``save``; series recorded since are dropped."""
        raise NotImplementedError(f"{type(self).__name__} cannot restore its state")

    def get_state(self) -> dict:
        """The full state at a window end, for a checkpoint: a tree of dicts, lists, tuples,
        numpy arrays and scalars (``coupler.state``). The series already handed out are not
        part of it."""
        raise NotImplementedError(f"{type(self).__name__} cannot write a checkpoint")

    def set_state(self, state: dict) -> None:
        """Take ``state`` (from ``get_state()`` of a backend of the same scene) on a backend just
        ``initialize``d: the windows that follow are those the checkpointed backend would
        have stepped, bit for bit."""
        raise NotImplementedError(f"{type(self).__name__} cannot restart from a checkpoint")

    def finish(self) -> Statics:
        """Called once at the end of a run: final attributes and datasets (default: none)."""
        return {}, {}


class WaveBackend(Backend):
    """A wave solver. The coupling window is its step (Orzech et al. 2018, section 2c)."""

    @abstractmethod
    def initialize(self) -> Grid:
        """Set up the state at t = 0 and return the horizontal grid shared with the ice side."""

    @abstractmethod
    def propose_step(self) -> float:
        """The step (s) the solver wants next (CFL-limited, within scene.time.dt_min..dt_max).

        In a coupled run the coordinator makes this the next window, so ``advance`` takes one
        step. Raise ``SimulationError`` if the stable step falls below ``dt_min``.
        """

    @abstractmethod
    def advance(self, t0: float, t1: float, ice: IceFields | None,
                want: np.ndarray | None, ice_time: float | None = None) -> WaveFields | None:
        """Advance from t0 to t1 (s), exactly, taking as many internal steps as needed.

        ``ice``: the ice fields, ``None`` when the scene has no ice; ``ice_time`` (s): the
        time they hold: t0 (``None`` means t0: the explicit scheme hands over the ice of the
        window's start) or t1 (the implicit scheme's iterate: the ice side's answer, or a
        guess of it, for the window's end). ``want``: sorted flat cells whose ``WaveFields``
        the ice needs at t1 (``None``: return ``None``).
        """


class IceBackend(Backend):
    """An ice solver: floes as rigid bodies or bonded elements (Orzech et al. 2018, section 2b)."""

    #: a stop found at the end of a pass that a ``restore`` may still replace (``hold``)
    held_stop: str | None = None

    def hold(self, message: str, iterate: bool) -> None:
        """A stop found at the end of a pass: raised now, or, for ``iterate`` (a pass of an
        implicit window, which a ``restore`` may replace: its first pass after a cover switch
        lands far from the window's fixed point by construction), held until the pass is
        kept (``kept``). ``restore`` drops it (``held_stop = None``)."""
        if not iterate:
            raise SimulationError(message)
        self.held_stop = message

    def kept(self) -> None:
        """The last pass is kept (no ``restore`` since; called at the next ``save``,
        ``advance``, checkpoint and ``finish``): raise its held stop, if any."""
        if self.held_stop is not None:
            msg, self.held_stop = self.held_stop, None
            raise SimulationError(msg)

    @abstractmethod
    def initialize(self, grid: Grid | None) -> IceFields | None:
        """Set up floes at t = 0; return the binned fields at t = 0 (``None`` without a grid)."""

    @abstractmethod
    def stable_dt(self) -> float:
        """Largest stable substep (s), computed at start-up from stiffness and mass."""

    @abstractmethod
    def advance(self, t0: float, t1: float, nsub: int,
                wave0: WaveFields | None, wave1: WaveFields | None) -> IceFields | None:
        """Run ``nsub`` substeps of (t1 - t0) / nsub from t0 to t1 (s).

        ``wave0`` and ``wave1`` are the wave fields at t0 and t1 (``None`` in ice-only scenes:
        still water at z = 0, no fluid force). Buoyancy is recomputed every substep from each
        element's position and eta of its cell, interpolated linearly in time between wave0 and
        wave1; the fluid force of wave1 is held over the window and shared out to the elements
        of each cell by volume. Returns the binned fields at t1.
        """
