"""Integer-tick simulated time.

Simulated time is kept as an integer number of ticks so that windows and substeps add up
exactly, with no floating-point drift over millions of steps (the habit of ESMF and mosaik).
One tick is ``TICK`` seconds (1 ns); an int64 holds 292 years of ticks.

The windows cut from it (``Window``, ``WindowRule``, ``Schedule``) live here too, so that the
component side, which steps a batch of windows itself, and the coordinator share one rule in
ticks; what the rule is for a scene is ``coupler.schedule``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .errors import SimulationError

TICK = 1e-9
"""Length of one tick in seconds."""

TICKS_PER_SECOND = 1_000_000_000


def to_ticks(seconds: float) -> int:
    """Seconds -> nearest whole tick (int)."""
    return int(round(float(seconds) * TICKS_PER_SECOND))


def to_seconds(ticks: int) -> float:
    """Ticks -> seconds (float)."""
    return ticks / TICKS_PER_SECOND


def substeps(window_ticks: int, dt_ticks: int) -> int:
    """Number of ice substeps for a window: ``ceil(window / dt)``, at least 1.

    The ice side then runs ``n`` substeps of ``window / n`` each, which is never above ``dt``.
    """
    if window_ticks <= 0 or dt_ticks <= 0:
        raise ValueError(f"window ({window_ticks}) and dt ({dt_ticks}) must be positive ticks")
    return max(1, -(-window_ticks // dt_ticks))


def floor_ticks(seconds: float) -> int:
    """Seconds -> ticks, rounded down (used when a step must not exceed a limit)."""
    return int(math.floor(float(seconds) * TICKS_PER_SECOND + 1e-6))


@dataclass(frozen=True)
class Window:
    index: int
    t0: int  # ticks
    t1: int  # ticks
    nsub: int  # ice substeps (0 when there is no ice)

    @property
    def ticks(self) -> int:
        return self.t1 - self.t0

    def is_last(self, end: int) -> bool:
        return self.t1 >= end


@dataclass(frozen=True)
class WindowRule:
    """The window rule in ticks: the run's ``end``, the window bounds ``dt_min`` .. ``dt_max``,
    the DEM step ``dt_dem`` (None without ice) and the ``fixed`` window of a scene without waves
    (None with waves)."""

    end: int
    dt_min: int
    dt_max: int
    dt_dem: int | None = None
    fixed: int | None = None

    @classmethod
    def from_seconds(cls, duration: float, dt_min: float, dt_max: float,
                     dt_dem: float | None = None, fixed_window: float | None = None):
        """The rule from seconds; limits (dt_max, dt_dem) round down to whole ticks."""
        dem = floor_ticks(dt_dem) if dt_dem is not None else None
        if dem is not None and dem <= 0:
            raise SimulationError(f"DEM step {dt_dem} s is below one tick")
        return cls(to_ticks(duration), to_ticks(dt_min), floor_ticks(dt_max), dem,
                   to_ticks(fixed_window) if fixed_window is not None else None)

    def as_body(self) -> dict:
        """The rule as a message body value (plain ints)."""
        return asdict(self)

    @classmethod
    def from_body(cls, body: dict) -> "WindowRule":
        return cls(**body)

    def window(self, t: int, proposed: float | None = None, index: int = 0) -> Window:
        """The window that starts at tick ``t``, given the wave side's proposed step (s), or
        the fixed window when ``proposed`` is None."""
        if t >= self.end:
            raise StopIteration("schedule finished")
        if proposed is None:
            if self.fixed is None:
                raise ValueError("no proposed step and no fixed window")
            w = self.fixed
        else:
            w = floor_ticks(proposed)
            if w < self.dt_min:
                raise SimulationError(
                    f"wave step {proposed:.3e} s proposed at t = {t * 1e-9:.6g} s is below "
                    f"time.dt_min = {self.dt_min * 1e-9:.3e} s")
            w = min(w, self.dt_max)
        rem = self.end - t
        if rem - w < self.dt_min and rem > w:
            # the window after this one would be a sliver below dt_min (which a wave solver
            # capping its step growth would then be stuck near): share the rest in two, or take
            # it whole when halves would be below dt_min (the wave side subdivides internally)
            w = rem // 2 if rem // 2 >= self.dt_min else rem
        w = min(w, rem)
        nsub = substeps(w, self.dt_dem) if self.dt_dem is not None else 0
        return Window(index, t, t + w, nsub)


class Schedule:
    """Hands out the windows of a rule one by one, from tick ``t``."""

    def __init__(self, rule: WindowRule, t: int = 0, index: int = 0):
        self.rule = rule
        self.end = rule.end
        self.t = t
        self.index = index

    @property
    def done(self) -> bool:
        return self.t >= self.end

    def next(self, proposed: float | None = None) -> Window:
        """The next window, given the wave side's proposed step (s) or the fixed window."""
        return self.rule.window(self.t, proposed, self.index)

    def advance(self, win: Window) -> None:
        """Mark ``win`` as completed."""
        self.t = win.t1
        self.index += 1
