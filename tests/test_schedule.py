"""Integer-tick windows and substeps: the window rule of coupler.schedule."""
from __future__ import annotations

import pytest

from coupler.clock import substeps, to_seconds, to_ticks
from coupler.errors import SimulationError
from coupler.clock import WindowRule
from coupler.schedule import plan


def test_exact_sequence_of_windows_and_substeps():
    # the wave proposes 0.3, 0.25, 0.4 (clamped to dt_max 0.35) and then 0.2 s; DEM step 0.07 s
    w = plan(WindowRule.from_seconds(1.0, dt_min=0.01, dt_max=0.35, dt_dem=0.07),
             [0.3, 0.25, 0.4, 0.2])
    got = [(to_seconds(x.t0), to_seconds(x.t1), x.nsub) for x in w]
    assert got == [(0.0, 0.3, 5), (0.3, 0.55, 4), (0.55, 0.9, 5), (0.9, 1.0, 2)]
    # windows tile the run exactly, in ticks
    assert w[0].t0 == 0 and w[-1].t1 == to_ticks(1.0)
    assert all(a.t1 == b.t0 for a, b in zip(w, w[1:]))


def test_no_drift_over_many_windows():
    w = plan(WindowRule.from_seconds(10.0, dt_min=1e-4, dt_max=1.0, dt_dem=1e-5), [1e-4])
    assert len(w) == 100_000
    assert w[-1].t1 == to_ticks(10.0)
    assert {x.nsub for x in w} == {10}


def test_substep_never_above_dem_step():
    for window, dt in [(1000, 3), (999, 1000), (1, 1), (10**9, 10**4 + 1)]:
        n = substeps(window, dt)
        assert window / n <= dt and (n == 1 or window / (n - 1) > dt)


def test_fixed_windows_for_ice_only():
    w = plan(WindowRule.from_seconds(0.05, dt_min=1e-4, dt_max=1.0, dt_dem=1e-3,
                                     fixed_window=0.02), None)
    assert [x.nsub for x in w] == [20, 20, 10]


def test_step_below_minimum_is_an_error():
    with pytest.raises(SimulationError, match="below time.dt_min"):
        plan(WindowRule.from_seconds(1.0, dt_min=1e-4, dt_max=1.0), [0.5, 1e-5])


def test_no_sliver_window_at_the_end():
    # 1.0 s in 0.3 s steps would end with a 0.1 s window; with dt_min 0.15 s that sliver is
    # avoided by sharing the last 0.4 s between two windows
    w = plan(WindowRule.from_seconds(1.0, dt_min=0.15, dt_max=1.0), [0.3])
    got = [round(to_seconds(x.ticks), 9) for x in w]
    assert got == [0.3, 0.3, 0.2, 0.2]
    assert all(to_seconds(x.ticks) >= 0.15 for x in w)
    # when halves would be below dt_min the rest is taken whole
    w = plan(WindowRule.from_seconds(0.65, dt_min=0.06, dt_max=1.0), [0.3])
    assert [round(to_seconds(x.ticks), 9) for x in w] == [0.3, 0.175, 0.175]
    assert w[-1].is_last(to_ticks(0.65)) and not w[0].is_last(to_ticks(0.65))
    w = plan(WindowRule.from_seconds(0.13, dt_min=0.07, dt_max=1.0), [0.1])
    assert [round(to_seconds(x.ticks), 9) for x in w] == [0.13]
