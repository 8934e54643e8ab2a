"""Bonded floes (`lammps` backend) in the hard cases of a floe field: a floe pushed onto a
wall and a floe dropped onto another (rafting). Neither may blow up: the run either goes on
with every state finite and the floes where the contacts put them, or stops naming the time,
the floe and the cause. Small floes (1 x 1 x 0.5 m, D = 0.25 m), seconds each."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("lammps")

from coupler.errors import SimulationError  # noqa: E402
from ice_solver.lammps.backend import LammpsIce  # noqa: E402

from inprocess import grid_of, scene  # noqa: E402
from test_lammps_backend import SCENE  # noqa: E402
from test_lammps_contact import FLOE, pushing, run, two_floes  # noqa: E402


def _pushed(fx, extra=""):
    """A 1 x 1 x 0.5 m floe 0.25 m from the grid's east wall, pushed east by a held force of
    fx (N) per cell."""
    from coupler.fields import WaveFields

    txt = SCENE.format(ice_dt=5e-5, nx=8, ny=8, dx=1.0, dy=1.0, cx=7.25, cy=4.0, L=1.0,
                       W=1.0, T=0.5, extra='walls = ["xhi"]\n' + extra)
    sc = scene(txt)
    ice = LammpsIce(sc)
    ice.initialize(grid_of(sc))
    cells = np.arange(grid_of(sc).ncells)
    zero = np.zeros(cells.size)
    push = WaveFields(cells=cells, eta=zero, force=np.column_stack([np.full(cells.size, fx),
                                                                    zero, zero]))
    return sc, ice, push


def test_floe_pushed_onto_a_wall_rests_against_it():
    """A held 200 N per cell (about 0.1 g on the 460 kg floe) drives a floe of strong bonds
    onto the east wall at about 0.7 m/s: it stops there, inside the grid (within the wall's
    reach of half an element), with finite states and every bond intact."""
    sc, ice, push = _pushed(200.0, "sigma_c = 1.0e8")
    bonds0 = ice.intact
    run(ice, 0.0, 1.2, push)
    x1 = grid_of(sc).x0 + 8 * 1.0
    assert np.isfinite(ice.x).all() and np.isfinite(ice.v).all()
    right = ice.x[:, 0] + 0.5 * ice.e.diameters
    assert x1 - 0.05 < right.max() < x1 + 0.125          # at the wall, not through it
    assert ice.intact == bonds0
    ice.close()


def test_floe_crushed_on_a_wall_stops_naming_time_floe_and_cause():
    """A push of 20 kN per cell (about 9 g) slams the floe onto the wall: the run stops,
    naming the time, the floe and the cause (an energy jump or a bond avalanche)."""
    sc, ice, push = _pushed(2e4)
    with pytest.raises(SimulationError, match=r"lammps ice at t = [0-9.]+ s: .*(in floe 0: "
                       r"unstable step or blow-up|in floe 0: a bond-breaking avalanche)"):
        run(ice, 0.0, 0.6, push)
    ice.close()


def test_floe_dropped_onto_another_rafts_or_stops_naming_the_cause():
    """A floe released 0.6 m up, 0.1 m beside another and thrown onto it at 3 m/s across and
    1 m/s down: the element contacts stack it (rafting, which spheres represent) without
    blow-up, or the run stops naming time and cause."""
    txt = SCENE.format(ice_dt=5e-5, nx=8, ny=8, dx=1.0, dy=1.0, cx=4.0, cy=4.0, L=1.0, W=1.0,
                       T=0.5, extra="")
    top = FLOE.format(x=5.1, u=0.0, v=0.0).replace("velocity = [0.0, 0.0, 0.0]",
                                                    "velocity = [-3.0, 0.0, -1.0]\n"
                                                    "offset_z = 0.6")
    sc = scene(txt + top)
    ice = LammpsIce(sc)
    ice.initialize(grid_of(sc))
    try:
        run(ice, 0.0, 0.3, pushing(grid_of(sc), 0.0, 0.0))
    except SimulationError as e:
        assert "lammps ice at t =" in str(e) and "floe" in str(e)
    else:
        assert np.isfinite(ice.x).all() and np.isfinite(ice.v).all()
        f = ice.e.floe_id
        # the thrown floe rides over the other (its centre above), never through it
        assert ice.x[f == 1, 2].mean() > ice.x[f == 0, 2].mean()
        assert ice.x[f == 1, 0].mean() < 5.0
        assert np.abs(ice.v).max() < 10.0
    ice.close()


def test_energy_jump_of_an_implicit_pass_stops_the_run_once_the_pass_is_kept():
    """The crushing push above on a floe of strong bonds (no avalanche) as the passes of
    implicit windows (``save`` at each window's start): the pass whose kinetic energy jumps is
    held, not raised; restored and run again, it stops the run at the next ``save`` with the
    same message, naming the time and the floe."""
    import math

    sc, ice, push = _pushed(2e4, "sigma_c = 1.0e8")
    dt, w, t = ice.stable_dt(), 0.02, 0.0
    while t < 0.6 and ice.held_stop is None:
        ice.save()
        ice.advance(t, t + w, math.ceil(w / dt), push, push)
        t += w
    held = ice.held_stop
    assert held is not None and "kinetic energy jumped" in held and "in floe 0" in held
    ice.restore()
    ice.save()  # the replaced pass: nothing to stop for
    ice.advance(t - w, t, math.ceil(w / dt), push, push)
    with pytest.raises(SimulationError) as e:
        ice.save()
    assert str(e.value) == held
    ice.close()
