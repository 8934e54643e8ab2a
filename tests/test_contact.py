"""Contact between rigid floes and with walls (``ice_solver.contact`` in the `rigid` backend):
geometry, broad phase against brute force, conservation, restitution against the analytic
value, Coulomb friction, walls, the stable substep and the stops of a run that goes beyond
what the model represents. Ice-only scenes in still water; each test takes well under a
second of simulated time."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from coupler.config import ice_dt_limit
from coupler.errors import ConfigError, SimulationError
from ice_solver import contact
from ice_solver.binning import share_forces
from ice_solver.rigid import _rotations

from inprocess import Run, grid_of, scene, still_water

RHO_I, RHO_W, G = 920.0, 1025.0, 9.81

TWO = """
[scene]
name = "contact"
duration = 1.0
[time]
ice_dt = {dt!r}
window = {window!r}
{grid}
[ice]
backend = "rigid"
[ice.rigid]
restitution = {e}
{extra}
[[ice.floes]]
shape = "{shape}"
center = [{x0}, {y0}]
{plan}
velocity = [{u0}, {v0}, 0.0]
offset_z = {z0}
[[ice.floes]]
shape = "{shape}"
center = [{x1}, {y1}]
{plan}
velocity = [{u1}, {v1}, 0.0]
offset_z = {z1}
"""

BOX = "length = 2.0\nwidth = 2.0"
DISC = "radius = 1.0"
GRID = "[grid]\nnx = {nx}\nny = 8\ndx = 1.0\ndy = 1.0\nx0 = -4.0\ny0 = -4.0\ndepth = 10.0"


def two_floes(shape="box", e=0.5, gap=0.0057, speed=1.0, extra="", window=0.01, dy=0.0,
              v=(0.0, 0.0), z1=0.0, grid=""):
    """Two equal floes, 1 m thick, closing head on along x at ``speed`` each; ``dt`` the
    backend's own limit."""
    kw = dict(window=window, grid=grid, e=e, extra=extra, shape=shape,
              plan=BOX if shape == "box" else DISC, x0=0.0, y0=0.0, u0=speed, v0=v[0], z0=0.0,
              x1=2.0 + gap, y1=dy, u1=-speed, v1=v[1], z1=z1)
    lim = ice_dt_limit(scene(TWO.format(dt=1e-9, **kw)))
    return scene(TWO.format(dt=lim, **kw))


def run_until(r, t_end):
    while r.t < t_end - 1e-12:
        r.step()
    return r


def momenta(ice):
    """Total linear momentum (kg m/s) and angular momentum about the origin (kg m^2/s)."""
    s = ice.state
    P = s["P"].sum(axis=0)
    L = (np.cross(s["X"], s["P"]) + s["L"]).sum(axis=0)
    return P, L


# ------------------------------------------------------------------------------ geometry


def square(cx, cy, a=1.0, yaw=0.0):
    q = yaw + np.pi / 4 + np.arange(4) * np.pi / 2
    return np.column_stack([cx + a / math.sqrt(2) * np.cos(q), cy + a / math.sqrt(2) * np.sin(q)])


def test_box_face_contact_depth_normal_and_point():
    """Unit squares 0.9 m apart in x, 0.2 m in y: depth 0.1 m along +x, the contact point at
    the middle of the overlap (x 0.45 m) and of the shared face (y 0.1 m); swapping the two
    reverses the normal only."""
    hit, n, d, p = contact.polygon_polygon(square(0, 0)[None], square(0.9, 0.2)[None])
    assert hit[0] and d[0] == pytest.approx(0.1, abs=1e-12)
    assert n[0] == pytest.approx([1.0, 0.0], abs=1e-12)
    assert p[0] == pytest.approx([0.45, 0.1], abs=1e-12)
    hit2, n2, d2, p2 = contact.polygon_polygon(square(0.9, 0.2)[None], square(0, 0)[None])
    assert d2[0] == pytest.approx(d[0], abs=1e-12) and n2[0] == pytest.approx(-n[0], abs=1e-12)
    assert p2[0] == pytest.approx(p[0], abs=1e-12)
    miss, *_ = contact.polygon_polygon(square(0, 0)[None], square(1.01, 0.0)[None])
    assert not miss[0]


def test_box_corner_contact_is_the_corner():
    """A square turned by 0.3 rad pokes one corner into the other's face x = 0.5: depth and
    point are the corner's (0.5 - x_corner, halfway in)."""
    c = square(0.9, 0.0, yaw=0.3)
    corner = c[np.argmin(c[:, 0])]
    hit, n, d, p = contact.polygon_polygon(square(0, 0)[None], c[None])
    assert hit[0] and n[0] == pytest.approx([1.0, 0.0], abs=1e-12)
    assert d[0] == pytest.approx(0.5 - corner[0], abs=1e-12)
    assert p[0] == pytest.approx(corner + [0.5 * d[0], 0.0], abs=1e-12)


def test_disc_contacts():
    hit, n, d, p = contact.disc_disc(np.array([[0.0, 0.0]]), np.array([1.0]),
                                     np.array([[1.2, 1.6]]), np.array([1.5]))
    assert d[0] == pytest.approx(0.5) and n[0] == pytest.approx([0.6, 0.8])
    assert p[0] == pytest.approx(np.array([0.6, 0.8]) * 0.75)
    sq = square(0, 0)[None]
    # outside the square: nearest point on the face x = 0.5
    hit, n, d, p = contact.polygon_disc(sq, np.array([[0.9, 0.1]]), np.array([0.5]))
    assert d[0] == pytest.approx(0.1) and n[0] == pytest.approx([1.0, 0.0])
    # beyond a corner: along the corner's direction
    hit, n, d, p = contact.polygon_disc(sq, np.array([[0.8, 0.9]]), np.array([0.6]))
    assert d[0] == pytest.approx(0.1) and n[0] == pytest.approx([0.6, 0.8])
    # centre inside: out through the nearest face
    hit, n, d, p = contact.polygon_disc(sq, np.array([[0.3, 0.1]]), np.array([0.5]))
    assert d[0] == pytest.approx(0.7) and n[0] == pytest.approx([1.0, 0.0])


def test_wall_contacts():
    """The square crosses the wall x = 0.4 by 0.1 m along a whole face: depth 0.1 m, normal
    back into the domain, point at the middle of the face's overlap; a disc likewise."""
    hit, n, d, p = contact.polygon_wall(square(0, 0)[None], 0, 1.0, 0.4)
    assert d[0] == pytest.approx(0.1) and n[0] == pytest.approx([-1.0, 0.0])
    assert p[0] == pytest.approx([0.45, 0.0], abs=1e-12)
    hit, n, d, p = contact.disc_wall(np.array([[0.0, -0.7]]), np.array([0.5]), 1, -1.0, -1.0)
    assert d[0] == pytest.approx(0.2) and n[0] == pytest.approx([0.0, 1.0])


def test_damping_ratio_and_restitution_are_inverse():
    """zeta(e) = -ln e / sqrt(pi^2 + ln^2 e) inverts e = exp(-pi zeta / sqrt(1 - zeta^2))."""
    for e in (0.05, 0.2, 0.5, 0.9, 1.0):
        assert contact.restitution(contact.damping_ratio(e)) == pytest.approx(e, rel=1e-12)
    assert contact.damping_ratio(1.0) == 0.0
    with pytest.raises(ValueError):
        contact.damping_ratio(0.0)


# ------------------------------------------------------------------------------ broad phase


def random_field(n, seed=3, spread=12.0):
    """n boxes and discs of 0.5-1.5 m scattered (some overlapping) over spread x spread m."""
    rng = np.random.default_rng(seed)
    is_disc = rng.random(n) < 0.5
    half = rng.uniform(0.25, 0.75, (n, 2))
    r = half[:, 0]
    poly = np.stack([np.column_stack([-half[:, 0], -half[:, 1]]),
                     np.column_stack([half[:, 0], -half[:, 1]]),
                     np.column_stack([half[:, 0], half[:, 1]]),
                     np.column_stack([-half[:, 0], half[:, 1]])], axis=1)
    bound = np.where(is_disc, r, np.hypot(half[:, 0], half[:, 1]))
    X = np.column_stack([rng.uniform(0, spread, (n, 2)), rng.uniform(-0.2, 0.2, n)])
    yaw = rng.uniform(0, 2 * np.pi, n)
    R = _rotations(np.column_stack([np.zeros((n, 2)), yaw]))
    V = rng.normal(0, 1, (n, 3))
    W = rng.normal(0, 0.5, (n, 3))
    args = (poly, is_disc, r, bound, np.full(n, 0.5), rng.uniform(200, 800, n))
    kw = dict(walls={"xlo": 0.0, "yhi": spread}, modulus=1e6, restitution=0.5, friction=0.3,
              max_overlap=1e9)
    return args, kw, X, R, V, W


def test_sweep_and_prune_finds_every_contact_of_brute_force():
    """On 300 boxes and discs (hundreds of overlaps), the sweep-and-prune Verlet list gives the
    same contacts and bit-for-bit the same forces as testing every pair, also after the floes
    moved by less than the skin (list reused) and by more (list rebuilt)."""
    args, kw, X, R, V, W = random_field(300)
    sweep = contact.Contacts(*args, **kw)
    brute = contact.Contacts(*args, broad="all", **kw)
    for shift in (0.0, 0.2 * sweep.skin, 3.0 * sweep.skin):
        Xs = X + shift * np.array([1.0, -0.5, 0.0])
        fa, ta = sweep.forces(Xs, R, V, W)
        fb, tb = brute.forces(Xs, R, V, W)
        assert sweep.stats.count == brute.stats.count > 100
        assert np.array_equal(fa, fb) and np.array_equal(ta, tb)
    assert len(sweep.candidates(X[:, :2])) < 0.05 * 300 * 299 / 2


def test_contact_forces_conserve_momentum_and_angular_momentum():
    """Every contact puts equal and opposite forces at one point: over the random field the
    floe-floe forces sum to zero and so do their moments about the origin (round-off)."""
    args, kw, X, R, V, W = random_field(200, seed=5)
    kw["walls"] = {}
    c = contact.Contacts(*args, **kw)
    F, T = c.forces(X, R, V, W)
    scale = np.abs(F).sum()
    assert c.stats.count > 50 and scale > 0
    assert np.abs(F.sum(axis=0)).max() < 1e-13 * scale
    moment = (np.cross(X, F) + T).sum(axis=0)
    assert np.abs(moment).max() < 1e-13 * scale * 12.0


# ------------------------------------------------------------------------------ collisions


@pytest.mark.parametrize("shape", ["box", "disc"])
@pytest.mark.parametrize("e", [0.5, 0.9])
def test_head_on_restitution_and_momentum(shape, e):
    """Two equal floes closing at 2 m/s, head on: they separate at e times the approach speed
    (within 1.5 %: the dashpot force jumps where a contact starts and ends, an error first order
    in the substep), and the horizontal momentum is conserved to round-off; the energy the
    backend reports as dissipated is the kinetic energy lost, (1 - e^2) m v^2 / 4 per unit of
    relative speed squared, within 8 % (the power summed once per substep)."""
    r = Run(two_floes(shape, e=e))
    m = r.ice.mass[0]
    P0, L0 = momenta(r.ice)
    run_until(r, 0.04)
    P1, L1 = momenta(r.ice)
    u = r.ice.state["P"][:, 0] / r.ice.mass
    assert (u[1] - u[0]) / 2.0 == pytest.approx(e, rel=0.015)
    assert np.abs(P1[:2] - P0[:2]).max() < 1e-12 * 2 * m
    assert abs(L1[2] - L0[2]) < 1e-12 * 2 * m
    lost = 0.25 * m * 4.0 * (1 - e * e)
    dissipated = r.ice.series()["contacts"]["dissipated"].sum()
    assert dissipated == pytest.approx(lost, rel=0.08)


def test_strongly_damped_restitution_converges_with_the_substep():
    """e = 0.2 (zeta = 0.456): within 1.5 % of e at contact_dt_fraction = 0.005."""
    r = run_until(Run(two_floes("box", e=0.2, extra="contact_dt_fraction = 0.005")), 0.03)
    u = r.ice.state["P"][:, 0] / r.ice.mass
    assert (u[1] - u[0]) / 2.0 == pytest.approx(0.2, rel=0.015)


def test_elastic_collision_keeps_the_kinetic_energy():
    r = Run(two_floes("disc", e=1.0, gap=0.0013))
    k0 = r.ice._kinetic(r.ice.state["P"], r.ice.state["R"], r.ice.state["L"]).sum()
    run_until(r, 0.03)
    k1 = r.ice._kinetic(r.ice.state["P"], r.ice.state["R"], r.ice.state["L"]).sum()
    assert k1 == pytest.approx(k0, rel=0.01)


def test_oblique_disc_collision_conserves_angular_momentum_and_spins_the_discs():
    """Discs offset by 0.8 m across the line of approach, sliding past each other: friction
    spins both the same way, and linear and angular momentum (about the origin, z) are
    conserved to round-off."""
    r = Run(two_floes("disc", e=0.5, dy=0.8, gap=0.3))
    P0, L0 = momenta(r.ice)
    run_until(r, 0.3)
    P1, L1 = momenta(r.ice)
    m = r.ice.mass[0]
    assert np.abs(P1[:2] - P0[:2]).max() < 1e-12 * 2 * m
    assert abs(L1[2] - L0[2]) < 1e-11 * 2 * m
    w = r.ice._omega(r.ice.state["R"], r.ice.state["L"])[:, 2]
    assert w[0] * w[1] > 0 and abs(w[0]) > 0.05
    assert r.ice.state["P"][1, 1] > 0.05 * m   # the upper disc was pushed up (+y)


# ------------------------------------------------------------------------------ friction


def disc_at_wall(vn, vt, mu=0.3, e=1.0):
    """A disc 1 cm from the wall x = 4 m moving at (vn, vt); e = 1: no dashpot, so the
    normal force is never negative and the normal impulse is the one friction is bounded by."""
    txt = TWO.split("[[ice.floes]]")[0] + """[[ice.floes]]
shape = "disc"
center = [2.99, 0.0]
radius = 1.0
velocity = [{vn}, {vt}, 0.0]
"""
    kw = dict(window=0.01, grid=GRID.format(nx=8), e=e,
              extra=f'walls = ["xhi"]\nfriction = {mu}', vn=vn, vt=vt)
    lim = ice_dt_limit(scene(txt.format(dt=1e-9, **kw)))
    return Run(scene(txt.format(dt=lim, **kw)))


def test_sliding_contact_carries_mu_times_the_normal_impulse():
    """A disc hits the wall x = 4 m at 1 m/s while sliding along it at 3 m/s: it slides during
    the whole contact, so the tangential impulse is mu times the normal impulse (1 %), and the
    friction spins it by J_t r / I_z."""
    r = disc_at_wall(1.0, 3.0)
    p0 = r.ice.state["P"].copy()
    run_until(r, 0.05)
    dp = r.ice.state["P"][0] - p0[0]
    assert dp[0] < -1.9 * r.ice.mass[0]     # bounced: J_n = (1 + e) m v_n
    assert -dp[1] / -dp[0] == pytest.approx(0.3, rel=0.01)
    w = r.ice._omega(r.ice.state["R"], r.ice.state["L"])[0, 2]
    assert w == pytest.approx(dp[1] * 1.0 / r.ice.inertia[0, 2], rel=0.01)


def test_slow_sliding_stops_within_the_contact():
    """At 0.3 m/s along the wall (sliding would need a tangential impulse m v_t / 3 below
    mu J_n): the contact point stops slipping (the disc rolls off) and the tangential impulse
    stays below mu J_n."""
    r = disc_at_wall(1.0, 0.3)
    p0 = r.ice.state["P"].copy()
    run_until(r, 0.05)
    dp = r.ice.state["P"][0] - p0[0]
    assert abs(dp[1]) < 0.3 * abs(dp[0])
    v = r.ice.state["P"][0] / r.ice.mass[0]
    w = r.ice._omega(r.ice.state["R"], r.ice.state["L"])[0, 2]
    slip = v[1] + w * 1.0    # tangential velocity of the point that touched the wall
    assert abs(slip) < 0.05 * 0.3, slip


def test_no_friction_no_tangential_impulse():
    r = disc_at_wall(1.0, 3.0, mu=0.0)
    p0 = r.ice.state["P"].copy()
    run_until(r, 0.05)
    assert r.ice.state["P"][0, 0] < 0
    assert abs(r.ice.state["P"][0, 1] - p0[0, 1]) < 1e-9 * r.ice.mass[0]


# ------------------------------------------------------------------------------ walls


def box_against_wall(force_per_cell, modulus=1e9, extra=""):
    """A 2 x 2 x 1 m box 0.5 m from the wall x = 4 m, pushed towards it by a held force per
    cell (N); restitution 0.1 and linear damping 2 /s settle it."""
    txt = TWO.split("[[ice.floes]]")[0] + """[[ice.floes]]
shape = "box"
center = [2.5, 0.0]
length = 2.0
width = 2.0
"""
    kw = dict(window=0.01, grid=GRID.format(nx=8), e=0.1,
              extra=f'walls = ["xhi"]\ncontact_modulus = {modulus!r}\ndamping_linear = 2.0\n'
              + extra)
    lim = ice_dt_limit(scene(txt.format(dt=1e-9, **kw)))
    sc = scene(txt.format(dt=lim, **kw))
    r = Run(sc)
    wave = still_water(grid_of(sc), force=[force_per_cell, 0.0, 0.0])
    return r, wave, lim


def push(r, wave, dt, duration, window=0.05):
    """Advance the ice of ``r`` for ``duration`` (s) under the held fields ``wave``."""
    t = 0.0
    n = max(1, math.ceil(window / dt - 1e-9))
    while t < duration - 1e-9:
        r.ice.advance(t, t + window, n, wave, wave)
        t += window


def test_floe_pushed_onto_a_wall_rests_at_force_over_stiffness():
    """A held push of F along +x drives a box onto the wall x = 4 m; it comes to rest there
    (no blow-up in 1.5 s) pressed in by F / (E t) (1 %; E = 1e7 Pa keeps the test short)."""
    r, wave, dt = box_against_wall(2.0e4, modulus=1e7)
    ice = r.ice
    push(r, wave, dt, 1.5)
    _, pts = ice._points(ice.state["X"], ice.state["R"])
    F = share_forces(r.grid, pts[:, 0], pts[:, 1], ice.pvol, wave)[:, 0].sum()
    a, b, n, dep, *_ = ice.contacts.geometry(ice.state["X"], ice.state["R"])
    assert len(a) == 1 and a[0] == -1
    assert dep[0] == pytest.approx(F / (1e7 * 1.0), rel=0.01)
    assert abs(ice.state["P"][0, 0]) / ice.mass[0] < 1e-4


def test_floe_pushed_through_a_wall_stops_the_run_naming_it():
    r, wave, dt = box_against_wall(2.0e4, modulus=1e3)
    with pytest.raises(SimulationError, match=r"rigid ice at t = [0-9.]+ s: floe 0 "
                       r"\(ice\.floes\.0\) was pushed through the wall xhi \(quadrature "
                       r"point [0-9]+ at x = 4\.[0-9]+ m"):
        push(r, wave, dt, 10.0)


def test_floe_pushed_deep_into_a_wall_stops_at_the_overlap_limit():
    r, wave, dt = box_against_wall(2.0e4, modulus=1e3, extra="max_overlap = 0.1")
    with pytest.raises(SimulationError, match=r"rigid ice at t = [0-9.]+ s: floe 0 "
                       r"\(ice\.floes\.0\) is pushed 0\.[12][0-9]* m into the wall xhi, more "
                       r"than ice\.rigid\.max_overlap = 0\.1 of the thickness 1 m"):
        push(r, wave, dt, 10.0)


def test_walls_keep_a_fast_floe_in_the_grid():
    """A box sent at 5 m/s along x and y inside a 8 x 8 m walled basin bounces off the walls
    for 3 s and never leaves it (without walls it would leave the grid in under 1 s)."""
    txt = TWO.split("[[ice.floes]]")[0] + """[[ice.floes]]
shape = "box"
center = [0.0, 0.0]
length = 2.0
width = 2.0
velocity = [5.0, 3.0, 0.0]
"""
    kw = dict(window=0.02, grid=GRID.format(nx=8), e=0.9,
              extra='walls = ["xlo", "xhi", "ylo", "yhi"]\ncontact_modulus = 1e7')
    lim = ice_dt_limit(scene(txt.format(dt=1e-9, **kw)))
    r = Run(scene(txt.format(dt=lim, **kw)))
    bounces = 0
    while r.t < 3.0 - 1e-9:
        u0 = r.ice.state["P"][0, :2].copy()
        r.step()
        bounces += int(np.sum(u0 * r.ice.state["P"][0, :2] < 0))
        _, pts = r.ice._points(r.ice.state["X"], r.ice.state["R"])
        assert np.all(np.abs(pts[:, :2]) < 4.0)
    assert bounces >= 3


# ------------------------------------------------------------------------------ stops


def test_hard_collision_bounces_without_blowing_up():
    """20 m/s each way (a violent impact): the floes overlap by the damped oscillator's peak
    (4 cm, 3 %), bounce with e, and nothing blows up."""
    r = Run(two_floes("box", e=0.5, speed=20.0, gap=0.1, window=2e-4))
    deepest = 0.0
    while r.t < 0.03 - 1e-12:
        r.step()
        a, b, n, dep, *_ = r.ice.contacts.geometry(r.ice.state["X"], r.ice.state["R"])
        deepest = max(deepest, float(dep.max()) if len(dep) else 0.0)
    # the damped oscillator m x'' = -k x - gamma x', x'(0) = 40 m/s: its peak
    zeta = contact.damping_ratio(0.5)
    q = math.sqrt(1 - zeta * zeta)
    peak = 40.0 * math.sqrt(0.5 * r.ice.mass[0] / 1e9) * math.exp(-zeta / q * math.atan(q / zeta))
    assert deepest == pytest.approx(peak, rel=0.03)
    u = r.ice.state["P"][:, 0] / r.ice.mass
    assert (u[1] - u[0]) / 40.0 == pytest.approx(0.5, rel=0.03)


def test_collision_too_hard_for_the_contact_stops_naming_both_floes():
    """With a contact modulus of 1e5 Pa the same impact would drive the floes 1.2 m into each
    other: the run stops when the overlap passes half the thickness, naming both floes."""
    r = Run(two_floes("box", e=0.5, speed=20.0, gap=0.1, extra="contact_modulus = 1e5"))
    with pytest.raises(SimulationError, match=r"rigid ice at t = [0-9.]+ s: floes 0 "
                       r"\(ice\.floes\.0\) and 1 \(ice\.floes\.1\) overlap by [0-9.]+ m, "
                       r"more than ice\.rigid\.max_overlap = 0\.5 .*driven through"):
        run_until(r, 0.5)


def test_overlap_at_start_is_refused():
    with pytest.raises(ConfigError, match=r"floes ice\.floes\.0 and ice\.floes\.1 overlap at "
                       r"start") as e:
        Run(two_floes("box", gap=-0.2, speed=0.0))
    assert e.value.exit_code == 2
    # a 2-D flume (ny = 1) checks only the centre across y: its side walls would cut the floe
    flume = TWO.split("[[ice.floes]]")[0] + """[[ice.floes]]
shape = "disc"
center = [0.0, -3.5]
radius = 1.0
"""
    grid = "[grid]\nnx = 8\nny = 1\ndx = 1.0\ndy = 1.0\nx0 = -4.0\ny0 = -4.0\ndepth = 10.0"
    with pytest.raises(ConfigError, match=r"floe ice\.floes\.0 crosses the wall ylo at start"):
        Run(scene(flume.format(dt=1e-5, window=0.01, grid=grid, e=0.5,
                               extra='walls = ["ylo"]')))


def test_energy_growth_stops_the_run():
    """A contact far stiffer than the substep resolves (the stiffness raised behind the
    backend's back) pumps energy in: the window check stops the run naming the floe."""
    r = Run(two_floes("box", e=1.0, gap=0.001))
    r.ice.contacts.E *= 1e4
    with pytest.raises(SimulationError, match=r"rigid ice at t = [0-9.]+ s: floe [01] "
                       r"\(ice\.floes\.[01]\) kinetic energy rose from .*ke_jump"):
        run_until(r, 0.1)


def test_energy_growth_of_an_implicit_pass_stops_the_run_once_the_pass_is_kept():
    """In implicit coupling a pass may be replaced (``restore``): the window check holds its
    stop until the pass is kept. The pass that pumps energy in above, restored, leaves no
    stop; run again and kept, it stops the run at the next window's ``save`` with the same
    message, naming the floe and the window's end."""
    r = Run(two_floes("box", e=1.0, gap=0.001))
    ice = r.ice
    ice.contacts.E *= 1e4
    for _ in range(2000):
        t0 = r.t
        ice.save()
        r.step()
        if ice.held_stop is not None:
            break
    else:
        pytest.fail("no window pumped energy in")
    held = ice.held_stop
    assert re.match(r"rigid ice at t = [0-9.]+ s: floe [01] \(ice\.floes\.[01]\) kinetic "
                    r"energy rose from .*ke_jump", held)
    ice.restore()
    r.t = t0
    ice.save()  # the replaced pass: nothing to stop for
    r.step()
    with pytest.raises(SimulationError) as e:
        ice.save()
    assert str(e.value) == held


# ------------------------------------------------------------------------------ scene keys


def test_stable_substep_includes_the_contact_period():
    """Two 2 x 2 x 1 m boxes: contact_dt_fraction of 2 pi sqrt(m_c / (E t)) with
    1 / m_c = 2 (1/M + R^2 / I_z + (t/2)^2 / I_x), R = sqrt(2) m; a step above it is refused
    (exit 2); one floe without walls keeps the heave limit."""
    sc = two_floes("box")
    M = RHO_I * 4.0
    iz, ix = M * 8.0 / 12.0, M * 5.0 / 12.0
    m_c = 0.5 / (1.0 / M + 2.0 / iz + 0.25 / ix)
    expect = 0.05 * 2 * math.pi * math.sqrt(m_c / 1e9)
    assert ice_dt_limit(sc) == pytest.approx(expect, rel=1e-12)
    assert Run(sc).ice.stable_dt() == pytest.approx(expect, rel=1e-12)
    txt = sc.text.replace(f"ice_dt = {sc.time.ice_dt!r}", f"ice_dt = {2 * expect!r}")
    with pytest.raises(ConfigError, match=r"time\.ice_dt.*DEM step above the stability limit"):
        scene(txt)
    one = scene(sc.text.split("[[ice.floes]]")[0] + "[[ice.floes]]"
                + sc.text.split("[[ice.floes]]")[1])
    assert ice_dt_limit(one) == pytest.approx(
        0.02 * 2 * math.pi * math.sqrt(RHO_I / (RHO_W * G)), rel=1e-12)


def test_walls_need_known_names_and_a_grid():
    with pytest.raises(ConfigError, match=r"ice\.rigid\.walls\.0.*unknown wall"):
        two_floes(extra='walls = ["zhi"]', grid=GRID.format(nx=8))
    with pytest.raises(ConfigError, match=r"ice\.rigid\.walls.*need a \[grid\]"):
        two_floes(extra='walls = ["xhi"]')


def test_restitution_out_of_range_is_refused():
    with pytest.raises(ConfigError, match=r"ice\.rigid\.restitution"):
        two_floes(e=0.0)


# ------------------------------------------------------------------------------ state


def test_save_restore_reproduces_a_collision_bitwise():
    r = Run(two_floes("box", e=0.5, gap=0.004, window=0.002))
    r.step()
    ice = r.ice
    ice.series()
    ice.save()
    dt = ice.stable_dt()
    n = math.ceil(0.004 / dt)
    ice.advance(r.t, r.t + 0.004, n, None, None)
    a, sa = ice.state, ice.series()
    ice.restore()
    ice.advance(r.t, r.t + 0.004, n, None, None)
    b, sb = ice.state, ice.series()
    assert sa["contacts"]["count"][-1] == 1
    for k in ("X", "R", "P", "L"):
        assert np.array_equal(a[k], b[k]), k
    assert np.array_equal(sa["contacts"]["dissipated"], sb["contacts"]["dissipated"])


PANCAKES = """
[scene]
name = "pancakes"
duration = 0.1
[time]
ice_dt = 1e-4
window = 0.01
[grid]
nx = {nx}
ny = {ny}
dx = 1.0
dy = 1.0
depth = 5.0
[ice]
backend = "rigid"
[ice.rigid]
walls = ["xlo", "xhi", "ylo", "yhi"]
[ice.field]
kind = "pancake"
x_start = 1.0
x_end = {x1!r}
y_start = 1.0
y_end = {y1!r}
seed = {seed}
"""


def test_a_field_of_pancakes_runs_in_the_rigid_backend():
    """[ice.field] pancakes (60 % cover of 1-2 m discs in a walled 11 x 7 m basin) are the
    rigid backend's floes too: each its own body, named ice.field.<i> in messages, with
    contacts possible between all of them."""
    sc = scene(PANCAKES.format(nx=12, ny=8, x1=11.0, y1=7.0, seed=2))
    r = Run(sc)
    n = r.ice.nf
    assert n > 20 and r.ice.names[-1] == f"ice.field.{n - 1}"
    assert r.ice.volume.sum() == pytest.approx(r.ice_fields.volume.sum(), rel=1e-12)
    run_until(r, 0.02)
    assert np.all(np.isfinite(r.ice.state["X"]))
