"""Rigid floes periodic across y (``ice.rigid.periodic = ["y"]``): contacts through the minimum
image against the brute-force reference and against the same collision in mid-domain, a floe
drifting across the edge binned at both sides with its volume kept, and the scene checks.
Ice-only scenes in still water on an 8 m x 8 m grid (period 8 m along y)."""
from __future__ import annotations

import numpy as np
import pytest

from coupler.config import ice_dt_limit
from coupler.errors import ConfigError
from ice_solver import contact
from ice_solver.rigid import _rotations

from inprocess import Run, scene
from test_contact import random_field, run_until

SPREAD = 12.0  # m, the random field's patch and period

HEAD = """
[scene]
name = "periodic"
duration = 1.0
[time]
ice_dt = {dt!r}
window = 0.01
[grid]
nx = 8
ny = {ny}
dx = 1.0
dy = 1.0
x0 = -4.0
y0 = -4.0
depth = 10.0
[ice]
backend = "rigid"
[ice.rigid]
"""

PAIR = HEAD + """restitution = {e}
{extra}
[[ice.floes]]
shape = "disc"
radius = 1.0
center = [0.0, {ya!r}]
velocity = [0.0, {va!r}, 0.0]
[[ice.floes]]
shape = "disc"
radius = 1.0
center = [0.0, {yb!r}]
velocity = [0.0, {vb!r}, 0.0]
"""

PERIODIC = 'periodic = ["y"]'


def pair(ya, yb, va=1.0, vb=-1.0, e=0.5, extra=PERIODIC, ny=8):
    """Two discs of radius 1 m, 1 m thick, on the y axis; ``dt`` the backend's own limit."""
    kw = dict(ya=ya, yb=yb, va=va, vb=vb, e=e, extra=extra, ny=ny)
    lim = ice_dt_limit(scene(PAIR.format(dt=1e-9, **kw)))
    return scene(PAIR.format(dt=lim, **kw))


# ------------------------------------------------------------------------------ contacts


@pytest.mark.parametrize("e", [0.5, 0.9])
def test_collision_across_the_edge_is_the_collision_in_mid_domain(e):
    """Discs closing at 2 m/s across y = 4 m = -4 m (the contact on the edge) separate at e
    times the approach speed (within 1.5 %, as in mid-domain), momentum kept to round-off, and
    with the velocities and spins of the same collision at y = 0 to 1e-12."""
    gap = 0.0057
    edge = Run(pair(3.0, -3.0 + gap, e=e))
    mid = Run(pair(-1.0, 1.0 + gap, e=e, extra=""))
    m = edge.ice.mass[0]
    P0 = edge.ice.state["P"].sum(axis=0)
    run_until(edge, 0.04)
    run_until(mid, 0.04)
    s, t = edge.ice.state, mid.ice.state
    v = s["P"][:, 1] / edge.ice.mass
    assert edge.ice.series()["contacts"]["onsets"].sum() == 1
    assert (v[1] - v[0]) / 2.0 == pytest.approx(e, rel=0.015)
    assert np.abs(s["P"].sum(axis=0)[:2] - P0[:2]).max() < 1e-12 * 2 * m
    assert np.abs(s["L"]).max() < 1e-12 * m
    assert np.abs(s["P"] - t["P"]).max() < 1e-12 * 2 * m
    assert np.abs(s["L"] - t["L"]).max() < 1e-12 * m
    # the centres differ by the placement only (b stays on the low side of the edge)
    assert np.abs(s["X"] - t["X"] - [0.0, 4.0, 0.0] * np.array([[1], [-1]])).max() < 1e-12


def test_periodic_sweep_finds_every_contact_of_brute_force_and_ignores_wraps():
    """On 300 boxes and discs in a 12 m patch periodic in y, the ghost sweep gives bit for bit
    the forces of testing every pair through its minimum image, also after moves below the
    skin (list reused) and above it (rebuilt); wrapping floes by +-12 m changes the forces
    only by round-off and keeps the list."""
    args, kw, X, R, V, W = random_field(300, spread=SPREAD)
    kw.update(walls={}, periods=[(1, 0.0, SPREAD)])
    sweep = contact.Contacts(*args, **kw)
    brute = contact.Contacts(*args, broad="all", **kw)
    across = 0
    for shift in (0.0, 0.2 * sweep.skin, 3.0 * sweep.skin):
        Xs = X + shift * np.array([0.3, 1.0, 0.0])
        fa, ta = sweep.forces(Xs, R, V, W)
        fb, tb = brute.forces(Xs, R, V, W)
        assert sweep.stats.count == brute.stats.count > 100
        assert np.array_equal(fa, fb) and np.array_equal(ta, tb)
        a, b, *_, sh = sweep._geometry(Xs, R)
        across = max(across, int(np.count_nonzero(sh[:, 1])))
    assert across > 3
    built = sweep._built
    Xw = Xs.copy()
    Xw[::3, 1] += SPREAD
    Xw[1::3, 1] -= SPREAD
    fw, tw = sweep.forces(Xw, R, V, W)
    assert sweep._built is built
    scale = np.abs(fa).max()
    assert np.abs(fw - fa).max() < 1e-11 * scale and np.abs(tw - ta).max() < 1e-11 * scale
    assert np.abs(fw.sum(axis=0)).max() < 1e-12 * np.abs(fw).sum()


# ------------------------------------------------------------------------------ binning

DRIFT = HEAD.format(dt=0.002, ny=8) + """periodic = ["y"]
[[ice.floes]]
shape = "{shape}"
{plan}
center = [0.3, 2.6]
yaw = 20.0
velocity = [0.0, 10.0, 0.0]
"""


@pytest.mark.parametrize("shape,plan", [("disc", "radius = 1.0"),
                                        ("box", "length = 1.5\nwidth = 1.0")])
def test_floe_drifting_across_the_edge_is_binned_at_both_sides(shape, plan):
    """A floe drifting at 10 m/s through y = 4 m = -4 m: at every window its binned volume is
    its volume (round-off), while it straddles the edge it covers cells in rows j = 0 and
    j = ny - 1, and its centre comes back in at the low edge."""
    r = Run(scene(DRIFT.format(shape=shape, plan=plan)))
    vol = r.ice.volume[0]
    nx, ny = 8, 8
    both = 0
    ys = []
    while r.t < 0.25 - 1e-12:
        r.step()
        f = r.ice_fields
        assert f.volume.sum() == pytest.approx(vol, rel=1e-12)
        rows = np.unique(f.cells // nx)
        both += int(0 in rows and ny - 1 in rows)
        ys.append(r.ice.state["X"][0, 1])
    assert both >= 10
    assert min(ys) < -3.0 and max(ys) > 3.5 and all(-4.0 <= y < 4.0 for y in ys)


# ------------------------------------------------------------------------------ scene checks


def test_periodic_y_refuses_walls_across_y_and_needs_a_grid():
    with pytest.raises(ConfigError, match=r"ice\.rigid\.walls.*wall ylo on the periodic "
                       r"axis y") as e:
        pair(3.0, -2.0, extra='periodic = ["y"]\nwalls = ["ylo", "yhi"]')
    assert e.value.exit_code == 2
    pair(3.0, -2.0, extra='periodic = ["y"]\nwalls = ["xlo", "xhi"]')  # x walls are fine
    text = PAIR.format(dt=1e-4, ya=3.0, yb=-2.0, va=0.0, vb=0.0, e=0.5, extra=PERIODIC, ny=8)
    no_grid = text.split("[grid]")[0] + "[ice]" + text.split("[ice]")[1]
    with pytest.raises(ConfigError, match=r"ice\.rigid\.periodic.*needs a \[grid\]"):
        scene(no_grid)
    with pytest.raises(ConfigError, match=r"ice\.rigid\.periodic\.0.*unknown periodic axis"):
        pair(3.0, -2.0, extra='periodic = ["z"]')


def test_overlap_across_the_edge_at_start_is_refused():
    """Discs 0.2 m into each other through y = 4 m = -4 m; 0.2 m apart they start."""
    with pytest.raises(ConfigError, match=r"floes ice\.floes\.0 and ice\.floes\.1 overlap at "
                       r"start") as e:
        Run(pair(3.0, -3.2, va=0.0, vb=0.0))
    assert e.value.exit_code == 2
    assert "0.2 m deep" in str(e.value)
    Run(pair(3.0, -2.8, va=0.0, vb=0.0))
    with pytest.raises(ConfigError, match=r"ice\.rigid\.periodic.*period 3 m along y is "
                       r"shorter"):
        Run(pair(-3.6, -1.5, va=0.0, vb=0.0, ny=3))


def test_periodic_ice_needs_a_wave_domain_periodic_across_y():
    """The pancake smoke's periodic pancakes over waves with walls at the strip's sides are
    refused naming ice.rigid.periodic; over its y-periodic waves the scene loads."""
    from coupler.config import load_scene
    from conftest import CONFIGS
    path = CONFIGS / "pancake_smoke.toml"
    load_scene(path)
    with pytest.raises(ConfigError, match=r"ice\.rigid\.periodic.*periodic ice across y over "
                       r"a wave domain that is not periodic across y") as e:
        load_scene(path, ["wave.nonhydrostatic.south=wall", "wave.nonhydrostatic.north=wall"])
    assert e.value.exit_code == 2
