"""The window rule: coupling windows and ice substeps in integer ticks.

The coupling interval is the wave model's step and the DEM subcycles inside it (Orzech et al.
2018, section 2c). ``clock.WindowRule`` holds the rule in ticks, ``window_rule`` makes it for a
scene:

* the window is the wave side's step: the step it proposes (adaptive, CFL-limited), rounded down
  to whole ticks and clamped to dt_min..dt_max, dt_max being ``time.dt_max`` or, in a coupled
  scene, the window cap (``config.window_cap``) where that is shorter; the last window ends
  exactly at the end of the run, and a window that would leave a last sliver shorter than
  dt_min is shortened so that the rest is shared by two windows. Scenes without a wave
  component use the fixed ``time.window``;
* the ice side runs ``n = ceil(window / dt_dem)`` substeps of ``window / n`` each, dt_dem the
  smaller of ``time.ice_dt`` and the backend's stability limit (a configured step above the
  limit is refused), so a substep never exceeds either.

``clock.Schedule`` hands out a rule's windows one by one, ``plan`` lists them for a sequence of
proposed steps. The coupling loop (over processes or in one process), the component runner (the
steps of a batched window) and `waveice check` all take their windows from here.
"""
from __future__ import annotations

from .clock import Schedule, Window, WindowRule
from .config import window_cap
from .errors import ConfigError


def dem_step(scene, stable_dt: float | None) -> float:
    """The DEM substep limit (s): min(time.ice_dt, stable_dt), ``stable_dt`` the ice backend's
    stability limit (None: ``time.ice_dt`` as configured). A configured step above the limit
    is refused (ConfigError naming time.ice_dt)."""
    ice_dt = scene.time.ice_dt
    if stable_dt is None:
        return ice_dt
    if ice_dt > stable_dt * (1 + 1e-9):
        raise ConfigError("DEM step above the stability limit", file=scene.file,
                          key="time.ice_dt", value=ice_dt,
                          expected=f"a value at most {stable_dt:.4g} s (the "
                          f"{scene.ice.backend} backend's limit from bond stiffness and "
                          f"element mass)")
    return min(ice_dt, stable_dt)


def window_rule(scene, stable_dt: float | None = None) -> WindowRule:
    """The window rule of ``scene`` (see the module docstring). ``stable_dt`` (s): the ice
    backend's stability limit of the DEM step: the backend's own at run time, the schema's
    estimate (``config.ice_dt_limit``) in `waveice check`."""
    t = scene.time
    cap = window_cap(scene)
    dt_max = min(t.dt_max, cap) if cap is not None else t.dt_max
    dem = dem_step(scene, stable_dt) if scene.has_ice else None
    return WindowRule.from_seconds(scene.scene.duration, t.dt_min, dt_max, dem,
                                   None if scene.has_wave else t.window)


def plan(rule: WindowRule, proposals) -> list[Window]:
    """All windows of a run for a sequence of proposed steps (s), or None for fixed windows;
    the last proposal is repeated when the sequence runs out."""
    s = Schedule(rule)
    out = []
    props = list(proposals) if proposals is not None else None
    while not s.done:
        p = None if props is None else props[min(len(out), len(props) - 1)]
        w = s.next(p)
        out.append(w)
        s.advance(w)
    return out
