"""Many floes as the lid of the nonhydrostatic solver: columns switching between open and
covered as floes drift keep the water volume; the sub-cell occupancy of binned pancakes
against the exact disc-cell overlap; per-floe forces against a direct sum; the criterion
between explicit and implicit coupling."""
import math

import numpy as np
import pytest

from coupler.config import coupling_scheme, scene_from_text
from ice_solver import buoyancy
from wave_solver.nonhydrostatic.grid import SigmaGrid, depth_with_ghosts, sigma_levels
from wave_solver.nonhydrostatic.lid import switch_depths
from wave_solver.nonhydrostatic.model import Model


def test_switch_depths_keep_the_volume_and_fill_the_left_columns():
    rng = np.random.default_rng(3)
    h = np.full((4, 6), 2.0)
    D = h + 0.02 * rng.standard_normal(h.shape)
    zb = np.full(h.shape, -0.18)
    old = np.zeros(h.shape, bool)
    old[1:3, 1:3] = True
    D[old] = h[old] + zb[old]  # on the lid
    cov = np.roll(old, 1, axis=1)  # the floe moved one column east
    new, opened = cov & ~old, old & ~cov
    out = switch_depths(D, h, zb, cov, new, opened)
    assert out.sum() == pytest.approx(D.sum(), rel=1e-14)
    assert np.allclose(out[new], h[new] + zb[new])
    # the left columns are filled to the still-water level, the rest is spread evenly
    other = ~cov & ~opened
    share = out[other] - D[other]
    assert np.allclose(share, share[0]) and abs(share[0]) < 0.01
    assert np.allclose(out[opened], h[opened] + share[0])
    # the unaffected covered column keeps its depth
    keep = cov & old
    assert np.array_equal(out[keep], D[keep])
    # columns that open with none newly covered (a pancake drifting out of half a cell):
    # filled to the level the lid pressure stood for, the water taken evenly from the rest
    level = np.full(h.shape, -0.05)
    shrunk = old.copy()
    shrunk[1, 1] = False
    out = switch_depths(D, h, zb, shrunk, shrunk & ~old, old & ~shrunk, level)
    assert out.sum() == pytest.approx(D.sum(), rel=1e-14)
    rest = ~shrunk & ~old
    share = out[rest] - D[rest]
    assert np.allclose(share, share[0]) and share[0] < 0.0
    assert out[1, 1] == pytest.approx(h[1, 1] - 0.05 + share[0], rel=1e-12)


def sway_model():
    nx, ny, nz = 16, 3, 3
    g = SigmaGrid(nx, ny, nz, 1.0, 1.0, 0.0, 0.0, sigma_levels(nz, 0.0))
    h = depth_with_ghosts(g, np.full((ny, nx), 2.0), (0, 0, 0, 0))
    return Model(g, h, poisson_tol=1e-10), g


def sway_source(g, x0=6.0, width=3.0, amp=2.5, period=8.0, draft=0.15):
    """A box of draft 0.15 m swaying along x: columns more than half inside are covered."""
    xf = g.x0 + np.arange(g.nx + 1) * g.dx

    def src(t):
        s = amp * math.sin(2 * math.pi * t / period)
        frac = (np.clip(xf[1:], x0 + s, x0 + width + s)
                - np.clip(xf[:-1], x0 + s, x0 + width + s)) / g.dx
        mask = np.broadcast_to((frac > 0.5).astype(np.int8), (g.ny, g.nx)).copy()
        return mask, np.full((g.ny, g.nx), -draft), np.zeros((g.ny, g.nx)), \
            np.zeros((g.ny, g.nx, 3))
    return src


def test_a_drifting_floe_switching_columns_keeps_the_water_volume():
    """The box crosses several columns each way (each switch moves 0.15 m x 1 m^2 of
    water per column); the water volume stays to round-off, where setting the newly covered
    columns on the lid alone loses that water at every switch."""
    m, g = sway_model()
    src = sway_source(g)
    m.set_lid(src)
    v0 = m.volume()
    switches = 0
    last = m.lid.mask.copy()
    while m.t < 6.0:
        m.step(min(m.propose_dt(), 0.05))
        switches += int(np.count_nonzero(m.lid.mask != last))
        last = m.lid.mask.copy()
    assert switches >= 4 * g.ny
    assert abs(m.volume() - v0) < 1e-9 * v0


def test_a_replaced_lid_source_keeps_the_switched_water():
    """A new source each window (the coupled runs' ``IceLid``) puts the columns that stay
    covered back on the lid (their small gap to it is the only change of volume) and
    switches columns keeping the water, as one source does: the volume changes by under 2 %
    of the water the switches moved (the reset alone: about 36 %)."""
    m, g = sway_model()
    src = sway_source(g)
    m.set_lid(src)
    v0 = m.volume()
    t, switches, last = 0.0, 0, m.lid.mask.copy()
    while t < 4.0 - 1e-9:
        m.set_lid(lambda s, t0=t: src(t0))  # the window's lid, frozen at its start
        switches += int(np.count_nonzero(m.lid.mask != last))
        last = m.lid.mask.copy()
        m.advance_to(t + 0.1)
        t += 0.1
    moved = 0.15 * g.dx * g.dy * switches
    assert switches >= 4 * g.ny
    assert abs(m.volume() - v0) < 0.02 * moved


SCENE = """
[scene]
name = "mu"
duration = 1.0
[grid]
nx = 40
ny = 16
dx = 1.5
dy = 1.5
depth = 10.0
[coupling]
scheme = "auto"
[wave]
backend = "nonhydrostatic"
[ice]
backend = "rigid"
density = 920.0
"""


def test_added_mass_criterion_picks_the_scheme():
    """mu = 4 rho_w a / (3 pi rho_i t): a 0.2 m pancake of 2 m is above 1 (implicit), a
    1 m thick disc of 1 m radius below (explicit)."""
    pancakes = SCENE + """[ice.rigid]
contact_modulus = 1e7
[ice.field]
kind = "pancake"
x_start = 20.0
x_end = 40.0
y_start = 2.0
y_end = 20.0
"""
    sc = scene_from_text(pancakes, overrides=("time.ice_dt=1e-3",))
    mu = buoyancy.added_mass_ratio(sc)
    assert mu == pytest.approx(4 * 1025.0 * 1.0 / (3 * math.pi * 920.0 * 0.2), rel=1e-12)
    assert coupling_scheme(sc) == "implicit"
    disc = SCENE + """[[ice.floes]]
shape = "disc"
center = [30.0, 12.0]
radius = 1.0
thickness = 1.0
"""
    sc = scene_from_text(disc)
    assert buoyancy.added_mass_ratio(sc) == pytest.approx(0.47, abs=0.01)
    assert coupling_scheme(sc) == "explicit"
    assert coupling_scheme(scene_from_text(disc, overrides=(
        'coupling.scheme="implicit"',))) == "implicit"


FIELD = SCENE.replace("nx = 40", "nx = 24").replace("ny = 16", "ny = 8") + """[ice.rigid]
contact_modulus = 1e7
points_per_side = 8   # 0.12-0.25 m quadrature on 1-2 m pancakes
[ice.field]
kind = "pancake"
x_start = 6.0
x_end = 30.0
y_start = 1.0
y_end = 11.0
"""


def rigid_field():
    from coupler.fields import Grid
    from ice_solver.rigid import RigidIce
    sc = scene_from_text(FIELD, overrides=("time.ice_dt=1e-3",))
    g = sc.grid
    grid = Grid(g.x0, g.y0, g.dx, g.dy, g.nx, g.ny, np.full((g.ny, g.nx), g.depth))
    ice = RigidIce(sc)
    return sc, grid, ice, ice.initialize(grid)


def test_pancake_occupancy_and_cover_against_the_exact_overlap():
    """Pancakes of 1-2 m in 1.5 m cells: the binned occupancy volume / ((z_t - z_b) A) of
    each cell against the discs' area fraction in it (numpy reference: the plan sampled at
    dx / 40; the quadrature's 8 x 8 points per pancake resolve it to about 0.04 RMS,
    0.2 at most), and the covered cells (the paper's rule: volume above half the cell volume
    between z_b and z_t) against that fraction above one half."""
    from ice_solver.floes import scene_floes
    sc, grid, ice, f = rigid_field()
    discs = [fl for _, fl in scene_floes(sc)]
    assert len(discs) > 20 and all(2 * d.radius <= 2.0 for d in discs)
    n = 40
    xs = grid.x0 + (np.arange(grid.nx * n) + 0.5) * grid.dx / n
    ys = grid.y0 + (np.arange(grid.ny * n) + 0.5) * grid.dy / n
    X, Y = np.meshgrid(xs, ys)
    inside = np.zeros(X.shape, bool)
    for d in discs:
        inside |= (X - d.center[0]) ** 2 + (Y - d.center[1]) ** 2 <= d.radius ** 2
    frac = inside.reshape(grid.ny, n, grid.nx, n).mean(axis=(1, 3)).ravel()
    area = grid.cell_area
    occ = np.zeros(grid.ncells)
    occ[f.cells] = f.volume / ((f.z_t - f.z_b) * area)
    cov = np.zeros(grid.ncells, bool)
    cov[f.cells] = f.covered(area)
    assert np.sqrt(np.mean((occ - frac) ** 2)) < 0.05
    assert np.abs(occ - frac).max() < 0.25
    clear = np.abs(frac - 0.5) > 0.15
    assert clear.sum() > 100
    assert np.array_equal(cov[clear], frac[clear] > 0.5)
    assert 0.2 < cov.mean() < 0.8  # floes smaller than the cells: some cells covered, not all
    # the field's ice volume is the floes' volume
    vol = sum(math.pi * d.radius ** 2 * d.thickness for d in discs)
    assert f.volume.sum() == pytest.approx(vol, rel=1e-12)


def test_per_floe_sums_are_the_direct_sums():
    """The rigid backend's per-floe gathering of per-point forces (``floe_loads``, the
    points of a floe contiguous) against a loop over the floes, on a built field."""
    from ice_solver.rigid_kernels import floe_loads

    _, _, ice, _ = rigid_field()
    a = np.random.default_rng(1).standard_normal((ice.owner.size, 3))
    direct = np.array([a[ice.owner == k].sum(axis=0) for k in range(ice.nf)])
    F, T = np.empty((ice.nf, 3)), np.empty((ice.nf, 3))
    z = np.zeros(ice.owner.size)  # no buoyancy: the wave force alone
    s = ice.state
    floe_loads(s["X"], s["R"], ice._starts, ice.rb, ice.ph, z, z, z, 0.0, a, z, False, 1.0,
               ice._bounds, False, F, T)
    assert np.allclose(F, direct, rtol=1e-13, atol=1e-12)


PANCAKES = """
[scene]
name = "pancakes_smoke"
duration = 0.4
[time]
ice_dt = 0.001
[grid]
nx = 14
ny = 6
dx = 1.5
dy = 1.5
depth = 5.0
[coupling]
scheme = "auto"
accelerator = "aitken"
tolerance = 1e-4
interface = "ice"
max_iterations = 60
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
layers = 3
wavemaker = "source"
wave_height = 0.2
wave_period = 3.0
wavemaker_x = 4.0
wavemaker_ramp = 0.5
poisson_tol = 1e-6
[ice]
backend = "rigid"
density = 920.0
[ice.rigid]
contact_modulus = 1e7
[ice.field]
kind = "pancake"
x_start = 8.0
x_end = 16.0
y_start = 1.0
y_end = 8.0
"""


def test_coupled_rigid_pancakes_converge_implicitly():
    """A field of rigid pancakes (mu = 2.4: ``auto`` takes the implicit scheme) in a ramped
    wave, on the default numerics (WENO5-Z, RK4), 0.8 s: every window's residual reaches the
    tolerance in under 40 passes with IQN-IMVJ (the residual measures the ice fields the lid
    reads). The field's collective heave has an added mass tens of times its mass, its
    pancakes' own modes a few times: Aitken's single relaxation factor does not converge in
    60 passes in the window from 0.64 s."""
    from coupler.inprocess import LocalPair
    sc = scene_from_text(PANCAKES.replace('"aitken"', '"iqn-imvj"').replace(
        "duration = 0.4", "duration = 0.8"))
    assert coupling_scheme(sc) == "implicit"
    lp = LocalPair(sc).run()
    assert lp.t == pytest.approx(0.8, abs=1e-9)
    its, res = lp.iterations, lp.residuals
    assert len(its) >= 4 and all(r <= 1e-4 for r in res)
    assert max(its) < 40, its
    ice = lp.backend("ice")
    v = ice.state["P"] / ice.mass[:, None]
    assert ice.nf > 8 and np.all(np.isfinite(v)) and np.abs(v).max() < 0.5


def test_coupled_pancakes_in_still_water_stay_at_rest():
    """Pancakes sharing covered cells, in still water: no floe moves. The sides of the
    covered region are sides of different floes, so the still water's pressure on them
    (rho g d^2 / 2 per unit length, part of the buoyancy) would push the edge floes
    inwards, at up to 0.9 m/s^2 here, if the lid's side forces held it."""
    from coupler.inprocess import LocalPair
    sc = scene_from_text(PANCAKES.replace("duration = 0.4", "duration = 0.1")
                         .replace("wave_height = 0.2", "wave_height = 1e-9"))
    lp = LocalPair(sc).run()
    ice = lp.backend("ice")
    v = ice.state["P"] / ice.mass[:, None]
    assert ice.nf > 8 and np.abs(v).max() < 1e-6


DEEP_DISC = """
[scene]
name = "pancake_over_deep_water"
duration = 1.5
[time]
ice_dt = 0.001
[grid]
nx = 20
ny = 4
dx = 1.0
dy = 1.0
depth = 30.0
[coupling]
scheme = "implicit"
tolerance = 1e-7
max_iterations = 40
interface = "ice"
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
layers = 4
poisson_tol = 1e-5
south = "periodic"
north = "periodic"
[ice]
backend = "rigid"
density = 920.0
[[ice.floes]]
shape = "disc"
center = [10.0, 2.0]
radius = 0.95
thickness = 0.2
[output]
record = "none"
"""


def test_a_small_lid_at_rest_over_deep_water_stays_at_rest():
    """A lid of 2 x 2 cells of 1 m held at rest over 30 m of water, its columns 1e-9 m off
    the lid: the excess head stays at round-off over eight 0.058 s windows
    (``lid.relax_steps``; with the depth closed onto the lid in 3 steps it grew about 18
    times per window, to metres)."""
    from coupler.inprocess import LocalPair
    lp = LocalPair(scene_from_text(DEEP_DISC))
    m = lp.backend("wave").model
    g = m.grid
    mask = np.zeros((g.ny, g.nx), np.int8)
    mask[1:3, 9:11] = 1
    zb = np.where(mask != 0, -0.18, 0.0)

    def still(t):
        return mask, zb, np.zeros_like(zb), np.zeros((g.ny, g.nx, 3))

    m.set_lid(still)
    Di = m.D[g.interior]
    Di[mask != 0] += 1e-9
    m.D[g.interior] = Di
    peak = 0.0
    for n in range(8):
        m.advance_to((n + 1) * 0.0583)
        peak = max(peak, float(np.abs(m.lid.excess[mask != 0]).max()))
    assert peak < 1e-8, peak


def test_a_pancake_over_deep_water_stays_at_rest():
    """A 1.9 m rigid pancake floating at rest over 30 m of water in 1 m cells, implicit
    coupling, one wave step or two per window: its heave stays below the coupling
    tolerance's velocity (1e-7 of L / T, about 2e-8 m/s) for 1.5 s. Two window-to-window
    feedbacks made it grow: the excess head's rate carried across a window start
    (``Lid.attach``: 2 e_n - e_(n-1) of the alternating heave, about 3 times per window),
    and the covered columns' depth relaxed onto the lid in 3 steps (``lid.relax_steps``);
    with both it reached 0.2 m/s, with the first alone 3e-6 m/s."""
    from coupler.inprocess import LocalPair
    lp = LocalPair(scene_from_text(DEEP_DISC)).run()
    ice = lp.backend("ice")
    assert lp.t == pytest.approx(1.5, abs=1e-9)
    v = ice.state["P"] / ice.mass[:, None]
    assert np.abs(v).max() < 2e-8, v


def test_ice_dt_refusal_names_the_contact_stiffness():
    """A rigid field's substep limit comes from the contact stiffness, and the refusal of a
    larger time.ice_dt says so (not the lammps bond stiffness)."""
    from coupler.errors import ConfigError
    with pytest.raises(ConfigError, match=r"time.ice_dt.*rigid contact stiffness.*"
                                          r"contact_modulus = 1e\+07 Pa"):
        scene_from_text(FIELD, overrides=("time.ice_dt=0.01",))
    with pytest.raises(ConfigError, match=r"time.ice_dt.*heave period"):
        scene_from_text(SCENE + """[[ice.floes]]
shape = "disc"
center = [30.0, 12.0]
radius = 1.0
thickness = 1.0
""", overrides=("time.ice_dt=0.1",))
