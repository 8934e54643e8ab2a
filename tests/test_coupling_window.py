"""The coupled heave must not depend on the coupling window at first order.

Two window errors would show here as a negative heave damping proportional to the window:
the wave side subtracting the ice side's buoyancy at the window's end (or at a lid one step
ahead of it) instead of its window mean, and holding the iterate's end velocity over the
whole window (a half-window lead that acts through the added mass). The check is the first
half-cycle ratio |a1 / a0| of the rigid smoke block at three windows
(benchmarks/README_bouncing.md). A run takes one wave step per window, so the wave solver's
own time step changes with it: the lid's heave damping has a step error of order above one
(with the step held inside the windows the ratio does not change with the window), so the
ratio rises as the window shrinks, by less at each halving; a negative window damping would
reverse that order.
"""
import subprocess
import sys

import h5py
import pytest

from cases.reports.bouncing_block import heave_series, heave_summary
from test_nh_ice import flume  # the 2-D lid test flume (6 m, 0.1 m cells, 1 m deep)

SCENE = "configs/bouncing_block_rigid_smoke.toml"


def _first_ratio(tmp_path, window):
    out = tmp_path / f"w{window}.h5"
    r = subprocess.run([sys.executable, "-m", "coupler.cli", "run", SCENE, "--quiet",
                        "--set", f"time.dt_max={window}", "--set", "scene.duration=3.0",
                        "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    with h5py.File(out) as h:
        s = heave_series(h)
    summ = heave_summary(s["t"], s["a"])
    assert summ["half_cycle_ratios"].size >= 1, summ
    return float(summ["half_cycle_ratios"][0])


def test_heave_damping_converges_with_the_window(tmp_path):
    r = [_first_ratio(tmp_path, w) for w in (0.19, 0.1, 0.05)]
    # measured 0.641, 0.684, 0.713; the wave step held at 0.025 s: 0.730, 0.730, 0.729
    assert r[0] < r[1] < r[2] < 0.86, r  # a window error shows as a ratio near or above 0.9
    # the step error shrinks faster than dt: a first-order error keeps the two differences
    # equal; measured 0.70 of the first
    assert r[2] - r[1] < 0.85 * (r[1] - r[0]), r


def _slab(frac_last, w=0.0):
    """A slab z_b = -0.3, z_t = 0.03 m over cells 20..29, cell 29 filled to ``frac_last``."""
    import numpy as np

    from coupler.fields import IceFields

    cells = np.arange(20, 30)
    vol = np.full(cells.size, 0.33 * 0.1)
    vol[-1] *= frac_last
    vel = np.zeros((cells.size, 3))
    vel[:, 2] = w
    return IceFields(cells=cells, z_t=np.full(cells.size, 0.03), z_b=np.full(cells.size, -0.3),
                     volume=vol, velocity=vel, acceleration=np.zeros((cells.size, 3)))


def test_implicit_passes_of_a_window_keep_one_covered_set():
    """Passes of one implicit window (ice_time = t1) whose iterates put an edge cell's ice
    volume just below and just above half the cell keep the covered set of the ice at t0, so
    the window's map stays continuous: the two passes' forces differ by little, not by a
    column's lid switching on (the single-floe stall)."""
    import numpy as np

    b = flume(layers=4)
    want = np.arange(15, 35)
    b.advance(0.0, 0.05, _slab(1.0), want)          # the ice at t = 0.05 s: cell 29 covered
    b.save()
    f_lo = b.advance(0.05, 0.1, _slab(0.49, w=0.01), want, ice_time=0.1)
    mask_lo = b.model.lid_mask.copy()
    b.restore()
    f_hi = b.advance(0.05, 0.1, _slab(0.51, w=0.01), want, ice_time=0.1)
    assert np.array_equal(mask_lo, b.model.lid_mask)
    assert mask_lo[0, 29] != 0
    scale = np.abs(f_hi.force[:, 2]).max()
    assert scale > 0
    assert np.abs(f_hi.force - f_lo.force).max() < 1e-6 * max(scale, 1.0)
    # the explicit scheme decides the cover from the fields it is given
    b.restore()
    b.advance(0.05, 0.1, _slab(0.49), want)
    assert b.model.lid_mask[0, 29] == 0


def _lid_windows(window, dt, t_end=0.6, w=0.05):
    """The smoke tank with a 2 x 2-cell lid heaving at the constant velocity w (m/s), handed
    over as implicit-coupling ice fields every window of ``window`` s with the wave step
    held at ``dt`` s: the window-mean lid force (N) at every 0.1 s and the water volume
    (m^3) before and after."""
    import numpy as np

    from coupler.config import load_scene
    from coupler.fields import IceFields
    from wave_solver.nonhydrostatic.backend import NonhydrostaticWaves

    b = NonhydrostaticWaves(load_scene(SCENE))
    b.initialize()
    b.model.dt_max = dt
    cells = np.array([27, 28, 35, 36])  # x, y in 15..25 m of the 40 m tank

    def ice(t):
        z = -0.8976 + w * t
        vel = np.zeros((cells.size, 3))
        vel[:, 2] = w
        return IceFields(cells=cells, z_t=np.full(4, z + 1.0), z_b=np.full(4, z),
                         volume=np.full(4, 25.0), velocity=vel,
                         acceleration=np.zeros((4, 3)))

    n = int(round(0.1 / window))  # windows per 0.1 s
    b.advance(0.0, window, ice(0.0), None)  # the first cover displaces the water
    v0 = b.model.volume()
    impulse = []
    for k in range(1, int(round(t_end / window))):
        b.advance(k * window, (k + 1) * window, ice((k + 1) * window), None,
                  ice_time=(k + 1) * window)
        impulse.append(float(b.model.lid.impulse[b.model.lid_mask != 0].sum()) * 25.0)
    forces = np.add.reduceat(impulse[n - 1:], np.arange(0, len(impulse) - n + 1, n)) / 0.1
    return forces, v0, b.model.volume()


def test_a_window_of_one_wave_step_agrees_with_a_window_of_two():
    """A lid moving at constant velocity, handed over anew every window (as implicit
    coupling does), behaves the same whether a window takes one wave step or two of the same
    length: the columns it keeps covered keep their water (their gap to the lid, which the
    kinematic condition closes) when a window starts, so the water volume is kept and the
    lid force does not depend on where the windows fall. Setting those columns onto the new
    lid at every window start moved the force of the one-step windows away from the two-step
    ones and added or removed water every window."""
    import numpy as np

    f2, v0_2, v1_2 = _lid_windows(0.1, 0.05)
    f1, v0_1, v1_1 = _lid_windows(0.05, 0.05)
    assert abs(v1_1 - v0_1) < 1e-9 * v0_1 and abs(v1_2 - v0_2) < 1e-9 * v0_2
    assert f1.size == f2.size == 5
    assert np.abs(f1 - f2).max() < 1e-6 * np.abs(f2).max(), (f1, f2)


def _forced_a33(dt):
    """Added mass (kg) of the block heaving at 0.02 m, T = 5 s, under the lid with wave steps
    of dt (s), on the lid scenes' numerics: the window-mean lid force of each step over the
    second period, fitted as ``benchmarks/bouncing_block.py --step`` does."""
    import math

    import numpy as np

    from benchmarks.bouncing_block import FORCED, fit_heave
    from coupler.config import scene_from_text
    from wave_solver.nonhydrostatic import objects
    from wave_solver.nonhydrostatic.backend import model_from_scene

    sc = scene_from_text(FORCED.format(duration=10.0, n=20, dx=5.0, layers=3, draft=0.8976,
                                       amp=0.02, period=5.0),
                         overrides=("wave.nonhydrostatic.reconstruction=muscl",
                                    "wave.nonhydrostatic.time_order=2"))
    m = model_from_scene(sc)
    m.set_lid(objects.ObjectLid(m.grid, sc.wave.params.objects))
    t1 = (np.arange(int(round(10.0 / dt))) + 1) * dt
    F = np.zeros(t1.size)
    for k in range(t1.size):
        m.lid.impulse[...] = 0.0
        m.advance_to(t1[k])
        F[k] = m.lid.impulse[m.lid.mask != 0].sum() * 25.0 / dt
    return fit_heave(t1, F, 2 * math.pi / 5.0, 0.02, 1025.0 * 9.81 * 100.0, 5.0)[0]


def test_lid_added_mass_converges_with_the_wave_step():
    """The explicit stages take the lid's head at their own time (``lid.Lid.before_stage``):
    the forced block's added mass at wave steps of 0.1 and 0.05 s agrees to 0.5 %. With the
    head of the step's start in every stage the two differed by 2 %."""
    a1, a2 = _forced_a33(0.1), _forced_a33(0.05)
    assert a2 > 5e5  # the added mass of the 5 m cells, over twice linear theory's
    assert abs(a1 - a2) < 5e-3 * a2, (a1, a2)
