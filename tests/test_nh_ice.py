"""Floating ice and prescribed-motion objects in the nonhydrostatic solver: the lid
kernels, a fixed block at rest (hydrostatic lid and wall forces), the force split with the ice
side, slow forced heave (quasi-static force) and bad object input."""
import math

import numpy as np
import pytest

from coupler.config import scene_from_text
from coupler.errors import ConfigError
from coupler.fields import IceFields
from wave_solver.nonhydrostatic import kernels, kernels_projection
from wave_solver.nonhydrostatic.backend import NonhydrostaticWaves
from wave_solver.nonhydrostatic.grid import NG, SigmaGrid, depth_with_ghosts, sigma_levels
from wave_solver.nonhydrostatic.poisson import PressureSolver

W, P_, IN = kernels.WALL, kernels.PERIODIC, kernels.INFLOW
RHO, G = 1025.0, 9.81


def random_state(nx=17, nz=4, codes=(W, W, W, W), seed=0):
    rng = np.random.default_rng(seed)
    g = SigmaGrid(nx, 1, nz, 0.1, 1.0, 0.0, 0.0, sigma_levels(nz, 1.0))
    x = g.xc()
    h = depth_with_ghosts(g, (1.0 + 0.3 * np.sin(2.1 * x))[None], codes)
    D = h.copy()
    D[g.interior] += 0.05 * np.cos(3 * x) + 0.01 * rng.standard_normal(nx)
    U, V, Wv = (0.1 * rng.standard_normal(g.shape3) * D[None] for _ in range(3))
    for a, px in ((D[None], 1.0), (U, -1.0), (V, 1.0), (Wv, 1.0)):
        kernels.fill_ghosts(a, NG, nx, 1, *codes, px, 1.0)
    return g, h, D, U, V, Wv


@pytest.mark.parametrize("codes", [(W, W, W, W), (P_, P_, W, W), (IN, W, W, W)])
def test_lid_kernels_without_ice_are_the_open_water_kernels(codes):
    """lid = 0 everywhere: the nz + 1 level system has P = 0 on top and the same solution and
    velocity correction as the nz level system of open water (numpy-twin tested)."""
    g, h, D, U, V, Wv = random_state(codes=codes)
    seff = np.zeros((1, g.nx))
    lid = np.zeros((1, g.nx), dtype=np.int8)
    p = {}
    for nl in (g.nz, g.nz + 1):
        s = PressureSolver(g, codes, method="direct", levels=nl)
        kernels_projection.assemble_poisson(D, h, U, V, Wv, seff, lid, np.zeros((1, g.nx)),
                                            g.sigf, g.sigc, g.dsig, g.dsd, NG, g.nx, 1, g.dx,
                                            g.dy, False, *codes, nl, s.slot_pos, s.data, s.rhs)
        p[nl] = s.solve(np.zeros(s.n), 0.0)
    p0, p1 = p[g.nz], p[g.nz + 1].reshape(g.nx, g.nz + 1)
    assert np.abs(p1[:, -1]).max() < 1e-12 * np.abs(p0).max()
    np.testing.assert_allclose(p1[:, :-1].ravel(), p0, rtol=1e-10, atol=1e-13)
    from wave_solver.nonhydrostatic.model import NO_COVER, _neighbours
    mx, my = _neighbours(g.nx, codes[0], codes[1]), _neighbours(1, codes[2], codes[3])
    a = [U.copy(), V.copy(), Wv.copy()]
    b = [U.copy(), V.copy(), Wv.copy()]
    kernels_projection.correct(D, h, p0, g.sigc, g.dsig, NG, g.nx, 1, g.dx, g.dy, False, mx,
                               my, *a, True, g.nz, NO_COVER, NO_COVER)
    kernels_projection.correct(D, h, p1.ravel(), g.sigc, g.dsig, NG, g.nx, 1, g.dx, g.dy,
                               False, mx, my, *b, True, g.nz + 1, lid[:, mx], lid[my, :])
    for u0, u1 in zip(a, b):
        np.testing.assert_allclose(u1, u0, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("codes, covered, near", [
    ((IN, W, W, W), slice(3, 8), (0,)),
    ((P_, P_, W, W), slice(12, 15), (0, 16)),  # 16 two cells away, 0 three through the wrap
    ((P_, P_, W, W), slice(6, 10), ())])
def test_correction_takes_the_central_gradient_where_its_stencil_crosses_a_floe_edge(
        codes, covered, near):
    """Under the lid (``kernels_projection.correct`` with the stencil cover of
    ``Lid.stencil_cover``) a column whose six-neighbour matched gradient reads both covered
    and open columns (directly or through the periodic wrap) gets the 2 dx central gradient,
    every other one the matched gradient; the collocated boundary columns of an island's row
    (``EdgeIsland``) among them."""
    from wave_solver.nonhydrostatic.lid_edge import EdgeIsland
    from wave_solver.nonhydrostatic.model import _neighbours
    g, h, D, U, V, Wv = random_state(codes=codes)
    mask = np.zeros((1, g.nx), dtype=np.int8)
    mask[0, covered] = 1
    isl = EdgeIsland(g, mask, codes)
    P = np.random.default_rng(1).standard_normal(g.nx * (g.nz + 1))
    mx, my = _neighbours(g.nx, codes[0], codes[1]), _neighbours(1, codes[2], codes[3])
    out = {}
    for name, matched, cov in (("matched", True, 0 * mask), ("wide", False, 0 * mask),
                               ("lid", True, mask)):
        a = [U.copy(), V.copy(), Wv.copy()]
        kernels_projection.correct(D, h, P, g.sigc, g.dsig, NG, g.nx, 1, g.dx, g.dy, False,
                                   mx, my, *a, matched, g.nz + 1, cov[:, mx], cov[my, :])
        out[name] = a[0][:, NG, NG:NG + g.nx]
    outside = [i for i in (0, g.nx - 1) if not isl.S[0, i]]
    assert set(near) <= set(outside)
    for i in range(g.nx):
        assert np.abs(out["matched"][:, i] - out["wide"][:, i]).max() > 1e-3
        mixed = np.ptp(mask[0, mx[i:i + 7]]) > 0
        assert mixed == (i in near) or i not in outside
        want = out["wide"][:, i] if mixed else out["matched"][:, i]
        np.testing.assert_allclose(out["lid"][:, i], want, rtol=1e-12, atol=1e-14)


#: the numerics the lid cases were validated with (as the lid scenes in configs/)
LID_NUMERICS = 'reconstruction = "muscl"\ntime_order = 2\n'


def flume(objects="", extra="", nx=60, layers=6):
    text = f"""
[scene]
name = "lid"
duration = 1.0
[grid]
nx = {nx}
ny = 1
dx = 0.1
depth = 1.0
[time]
dt_max = 0.02
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
layers = {layers}
{LID_NUMERICS}{extra}
{objects}
"""
    b = NonhydrostaticWaves(scene_from_text(text, "<lid test>"))
    b.initialize()
    return b


FIXED = """[[wave.nonhydrostatic.objects]]
motion = "fixed"
x0 = 2.5
x1 = 3.5
draft = 0.3
"""


def test_finish_reports_the_lid_pressure_solve():
    """With a lid every stage's projection is the lid solver's: finish() reports its solves and
    iterations (poisson_lid_*) beside the open-water solver's, which then made none."""
    b = flume(FIXED)
    t = 0.0
    while t < 0.2 - 1e-12:
        b.advance(t, t + 0.05, None, None)
        t += 0.05
    attrs, _ = b.finish()
    m = b.model
    assert attrs["poisson_lid_solves"] == m.lid.solver.solves
    assert attrs["poisson_lid_solves"] >= 2 * m.steps  # RK2: one projection per stage
    assert attrs["poisson_lid_method"] == m.lid.solver.method
    assert attrs.get("poisson_solves", 0) == 0


def test_island_rows_hold_the_level_gradient_of_its_face_velocities(monkeypatch):
    """The staggered edge corrects a face velocity u_m by the pressure difference of level m
    alone (``EdgeIsland.correct``): in the pressure system it solves, the horizontal coupling
    through an island face joins level m to the neighbour's level m only (the kernel's rows
    weigh levels m - 1, m, m + 1; ``EdgeIsland.poisson_terms`` replaces them). Flat bed, flat
    lid and still water: no sigma-slope terms, so level m +- 1 of the neighbour is 0 to
    round-off and level m is D_f dsig_m / dx^2."""
    b = flume(FIXED, layers=4)
    m = b.model
    seen = []
    solver = m.lid.solver
    orig = solver.solve_matrix
    monkeypatch.setattr(solver, "solve_matrix", lambda A, r: (seen.append(A.tocsr()),
                                                               orig(A, r))[1])
    m.advance_to(0.02)
    assert seen
    A = seen[-1]
    g = m.grid
    nl = g.nz + 1
    dsl = np.append(g.dsd, 1.0 - g.sigc[-1])
    for i, D in ((29, 0.7), (10, 1.0)):  # covered (h - d) and open interior faces to i + 1
        mtop = g.nz if D < 1.0 else g.nz - 1
        for lev in range(1, mtop):
            r = i * nl + lev
            same = A[r, (i + 1) * nl + lev]
            assert same == pytest.approx(-D * dsl[lev] / g.dx ** 2, rel=1e-9)
            for o in (-1, 1):
                assert abs(A[r, (i + 1) * nl + lev + o]) < 1e-12 * abs(same)


def test_fixed_block_at_rest_holds_the_hydrostatic_lid_pressure():
    """Still water under a fixed block of draft 0.3 m: nothing moves, the lid pressure is
    rho g d, the vertical force per cell rho g d dx dy and each wall carries no force: its
    rho g d^2 / 2 per unit width (the mean of 0 and rho g d over the draft) is the still
    water's pressure, part of the buoyancy the ice side applies."""
    b = flume(FIXED)
    m = b.model
    v0 = m.volume()
    t = 0.0
    while t < 0.5 - 1e-12:
        b.advance(t, t + 0.05, None, None)
        t += 0.05
    u, v, w = m.velocities()
    assert np.abs(u).max() < 1e-12 and np.abs(w).max() < 1e-12
    assert abs(m.volume() - v0) < 1e-12
    cov = m.lid_mask[0] != 0
    assert cov.sum() == 10
    np.testing.assert_allclose(m.lid_pressure[0, cov], RHO * G * 0.3, rtol=1e-12)
    s = b.series()["object0"]
    F = s["force"][-1]
    assert F[2] == pytest.approx(RHO * G * 0.3 * 1.0 * 1.0, rel=1e-12)  # B dy = 1 m^2
    assert abs(F[0]) < 1e-9  # the two walls cancel
    from wave_solver.nonhydrostatic.objects import cell_forces
    Fc = cell_forces(m)[0]
    assert np.abs(Fc[:, 0]).max() < 1e-9 * RHO * G * 0.3 ** 2


def test_ice_fields_floating_at_rest_put_all_the_force_into_buoyancy():
    """A slab z_b = -0.3 m, z_t = 0.03 m in cells 20..29 through the backend: the lid holds
    still water, eta at the ice is the still level (0) and the force returned is 0 (the ice
    side adds rho g V_sub below that eta)."""
    b = flume()
    cells = np.arange(20, 30)
    n = cells.size
    ice = IceFields(cells=cells, z_t=np.full(n, 0.03), z_b=np.full(n, -0.3),
                    volume=np.full(n, 0.33 * 0.1 * 1.0), velocity=np.zeros((n, 3)),
                    acceleration=np.zeros((n, 3)))
    t = 0.0
    for _ in range(5):
        f = b.advance(t, t + 0.05, ice, cells)
        t += 0.05
    assert np.abs(f.eta).max() < 1e-12
    assert np.abs(f.force[:, 2]).max() < 1e-9 * RHO * G * 0.3 * 0.1
    u, v, w = b.model.velocities()
    assert np.abs(u).max() < 1e-12
    # less than half a cell of ice is not a cover
    thin = IceFields(cells=cells, z_t=np.full(n, 0.03), z_b=np.full(n, -0.3),
                     volume=np.full(n, 0.4 * 0.33 * 0.1), velocity=np.zeros((n, 3)),
                     acceleration=np.zeros((n, 3)))
    b.advance(t, t + 0.05, thin, None)
    assert not b.model.lid_mask.any()


def test_slow_forced_heave_gives_the_quasi_static_force():
    """Heave of 2 cm at T = 20 s (omega^2 B / g = 0.01): the lid force follows the
    hydrostatic rho g (d - s) B dy to within 1 % of the draft force after the first second
    (window means of the lid pressure), and the lid's vertical velocity is carried into the
    water: the squeeze flow under a long block has w = ds/dt (z + h) / (h - d), so the mean w
    of the top layer over the columns inside the edges is sigma_c ds/dt (sigma_c of the top
    layer's centre) for a long block; this one is 1.4 gaps wide and its w falls towards the
    sides (measured mean -10 %, the middle -5 %; bounds 13 %, 7 %), smoothly: no odd-even mode
    under the lid (second differences along x under 10 % of sigma_c ds/dt)."""
    obj = FIXED.replace('"fixed"', '"heave"') + "amplitude = 0.02\nperiod = 20.0\n"
    b = flume(obj, extra="sponge_west = 1.5\nsponge_east = 1.5\nsponge_rate = 2.0")
    t = 0.0
    while t < 6.0 - 1e-12:
        b.advance(t, t + 0.1, None, None)
        t += 0.1
    s = b.series()["object0"]
    late = s["t"] > 1.0  # the motion starts impulsively (ds/dt = a omega at t = 0)
    F, disp = s["force"][late, 2], s["displacement"][late]
    expect = RHO * G * (0.3 - disp) * 1.0
    err = np.abs(F - expect).max() / (RHO * G * 0.3)
    assert err < 0.01, err
    assert np.ptp(F) > 0.8 * RHO * G * np.ptp(disp)  # it does follow the motion
    m = b.model
    u, v, w = m.velocities()
    cov = np.flatnonzero(m.lid_mask[0])[1:-1]
    wdot = 0.02 * 2 * math.pi / 20 * math.cos(2 * math.pi * m.t / 20)
    expect_w = m.grid.sigc[-1] * wdot
    wc = w[-1, 0, cov]
    assert abs(wc.mean() - expect_w) < 0.13 * abs(expect_w)
    assert abs(wc[wc.size // 2] - expect_w) < 0.07 * abs(expect_w)
    assert np.abs(np.diff(wc, 2)).max() < 0.1 * abs(expect_w)


def test_bad_object_is_named():
    with pytest.raises(ConfigError, match=r"objects\.0\.draft"):
        flume(FIXED.replace("draft = 0.3", "draft = 1.5"))
    with pytest.raises(ConfigError, match=r"objects\.0\.amplitude"):
        flume(FIXED.replace('"fixed"', '"roll"'))


def test_symmetric_roll_keeps_the_vertical_force():
    """Roll of 0.05 rad at T = 4 s about the block's centre line: the displaced volume does not
    change, so the vertical force stays at rho g d B dy to within 0.1 %, while the lid tilts
    (the x force is no longer zero)."""
    obj = FIXED.replace('"fixed"', '"roll"') + "amplitude = 0.05\nperiod = 4.0\n"
    b = flume(obj, extra="sponge_west = 1.5\nsponge_east = 1.5\nsponge_rate = 2.0")
    t = 0.0
    while t < 4.0 - 1e-12:
        b.advance(t, t + 0.1, None, None)
        t += 0.1
    F = b.series()["object0"]["force"]
    ref = RHO * G * 0.3 * 1.0
    assert np.abs(F[:, 2] / ref - 1).max() < 1e-3
    assert np.abs(F[:, 0]).max() > 1e-3 * ref


def test_drag_work_is_the_integral_of_stress_times_relative_velocity():
    """A 0.1 m/s current through a periodic flume under a fixed block: Model.drag_work (J)
    matches the time integral of sum tau . u_rel dx dy over the covered cells, with tau the
    log-law stress rho C_d |u_rel| u_rel (eq 6, C_d = [0.41 / ln(30 dz / K_s)]^2) computed
    here from the top-layer velocity after each step (trapezoidal rule); it is saved and
    restored with the model state and recorded as /wave/totals/drag_work."""
    b = flume(FIXED, extra='west = "periodic"\neast = "periodic"\nroughness = 0.005')
    m = b.model
    g = m.grid
    m.U[...] = 0.1 * m.D[None]
    m._fill(m.D, m.U, m.V, m.W, 0.0)
    cov = m.lid_mask != 0
    ks = 0.005

    def rate(mm):
        D = mm.D[g.interior]
        u = mm.U[(g.nz - 1,) + g.interior] / D
        dz = g.dsig[-1] * D
        cd = (0.41 / np.log(30 * dz / ks)) ** 2
        return float(np.sum(np.where(cov, RHO * cd * np.abs(u) * u * u, 0.0))) * g.dx * g.dy

    hist = [(0.0, rate(m))]
    m.advance_to(0.5, on_step=lambda mm: hist.append((mm.t, rate(mm))))
    saved = m.save()
    m.advance_to(2.0, on_step=lambda mm: hist.append((mm.t, rate(mm))))
    t, r = np.array(hist).T
    expect = float(np.sum(0.5 * (r[1:] + r[:-1]) * np.diff(t)))
    assert expect > 0
    assert m.drag_work == pytest.approx(expect, rel=0.01)
    w_end = m.drag_work
    m.restore(saved)
    assert m.drag_work < 0.5 * w_end
    b._record()
    assert b.series()["totals"]["drag_work"][-1] == m.drag_work


def test_lid_head_split_keeps_the_energy_at_the_floe_sides():
    """The explicit stage sees the lid's last pressure as a head (``lid.Lid._split_head``):
    a 6 m basin sloshing in its first mode (a = 1 cm, 60 cells, 5 layers) against the sides of
    a fixed block where the surface moves most (x = 2.5 .. 3.5 m) loses under 2 % of its wave
    energy from the first to the fifth period (measured -0.0070 with the staggered edge,
    benchmarks/lid_edge_convergence.py). The head is carried in the covered columns only and
    is part of the saved state."""
    from wave_solver.nonhydrostatic import diagnostics
    b = flume(FIXED, extra='initial = "standing"\ninitial_amplitude = 0.01\n'
              'initial_wavelength = 6.0', layers=5)
    m = b.model
    E = []
    for t in np.arange(0.1, 12.01, 0.1):
        m.advance_to(t)
        tot = diagnostics.totals(m)
        E.append(tot["kinetic"] + tot["potential"])
    e_wave = 0.25 * RHO * G * 0.01 ** 2 * m.grid.nx * m.grid.dx * m.grid.dy
    change = (np.mean(E[-24:]) - np.mean(E[:24])) / e_wave
    assert -0.02 < change < 0.0, change
    cov = m.lid_mask != 0
    assert np.abs(m.lid.excess[cov]).max() > 1e-4
    assert np.all(m.lid.excess[~cov] == 0.0)
    saved = m.save()
    m.advance_to(12.5)
    m.restore(saved)
    np.testing.assert_array_equal(m.lid.excess, saved["lid"]["excess"])


def test_sway_in_a_flume_pushes_the_water_at_its_sides():
    """A block swaying (a = 1 cm, T = 2 s) in a closed 2-D basin: its footprint stays and its
    sides push the water above the opening (``ObjectLid.side_velocity``, the staggered edge's
    wall flux): the volume is kept to round-off (the two sides' fluxes cancel), the surface is
    antisymmetric about the block's centre (to 8 % of its largest value: the linearised wall
    ends at the still-water level, measured 5 %), and it rises on the side the block moves
    to."""
    obj = FIXED.replace('"fixed"', '"sway"') + "amplitude = 0.01\nperiod = 2.0\n"
    b = flume(obj, layers=4)
    m = b.model
    v0 = m.volume()
    mask0 = m.lid_mask.copy()
    m.advance_to(0.3)  # displacement a sin(omega t) > 0: moving east
    np.testing.assert_array_equal(m.lid_mask, mask0)
    assert m.volume() == pytest.approx(v0, rel=1e-12, abs=1e-12)
    eta = np.where(m.lid_mask[0] != 0, 0.0, m.eta[0])  # the open surface
    i = np.arange(eta.size)
    mirror = 2 * int(round(3.0 / m.grid.dx)) - 1 - i  # about the block's centre, x = 3 m
    top = np.abs(eta).max()
    np.testing.assert_allclose(eta, -eta[mirror], atol=0.08 * top)
    east, west = int(round(3.5 / m.grid.dx)), int(round(2.5 / m.grid.dx)) - 1
    assert eta[east] > 0.3 * top and eta[west] < -0.3 * top
