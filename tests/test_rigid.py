"""Physics of the `rigid` ice backend, and the ice-backend contract suite (collected here)."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from coupler.config import load_scene
from coupler.errors import ConfigError, SimulationError
from coupler.fields import WaveFields

from ice_contract import TestIceContract  # noqa: F401  (collects the contract suite)
from inprocess import Run, merge_series, scene

RHO_I, RHO_W, G = 920.0, 1025.0, 9.81

HEAVE = """
[scene]
name = "heave"
duration = 10.0
[time]
ice_dt = 0.01
window = 0.05
[ice]
backend = "rigid"
{extra}
[[ice.floes]]
shape = "{shape}"
center = [0.0, 0.0]
{plan}
thickness = 1.0
offset_z = {offset}
"""

BOX = "length = 10.0\nwidth = 10.0"
DISC = "radius = 4.0"


def run_series(sc, duration):
    r = Run(sc)
    chunks = [r.ice.series()]
    while r.t < duration - 1e-9:
        r.step()
        chunks.append(r.ice.series())
    return r, merge_series(chunks)


def down_crossings(t, d):
    """Times (s) where d goes from positive to non-positive, linearly interpolated."""
    i = np.flatnonzero((d[:-1] > 0) & (d[1:] <= 0))
    return t[i] - d[i] * (t[i + 1] - t[i]) / (d[i + 1] - d[i])


@pytest.mark.parametrize("shape,plan", [("box", BOX), ("disc", DISC)])
def test_heave_period_matches_hydrostatic_theory(shape, plan):
    """A rigid block released 0.05 m above equilibrium in still water (no fluid solve: no added
    mass, no radiation) is a mass on a spring of stiffness rho_w g A: period 2 pi sqrt(M/(rho g A))
    = 2 pi sqrt(rho_i t / (rho_w g)) = 1.9005 s for t = 1 m, and the amplitude is conserved."""
    sc = scene(HEAVE.format(shape=shape, plan=plan, offset=0.05, extra=""))
    _, s = run_series(sc, 10.0)
    z_eq = -RHO_I / RHO_W + 0.5
    d = s["floe0"]["com_z"] - z_eq
    tc = down_crossings(s["floe0"]["t"], d)
    assert tc.size >= 4
    period = np.diff(tc).mean()
    expect = 2 * math.pi * math.sqrt(RHO_I * 1.0 / (RHO_W * G))
    assert abs(period / expect - 1) < 0.01, (period, expect)
    assert abs(d.max() - 0.05) < 5e-4 and abs(d.min() + 0.05) < 5e-4


def test_linear_damping_decay_rate():
    """Force -c M v on the heave oscillator z'' + c z' + omega_n^2 z = 0: the amplitude decays as
    exp(-c t / 2). Measured from successive troughs over 10 s with c = 0.2 1/s."""
    c = 0.2
    sc = scene(HEAVE.format(shape="box", plan=BOX, offset=0.05,
                            extra=f"[ice.rigid]\ndamping_linear = {c}"))
    _, s = run_series(sc, 10.0)
    t, z = s["floe0"]["t"], s["floe0"]["com_z"] + RHO_I / RHO_W - 0.5
    i = np.flatnonzero((z[1:-1] < z[:-2]) & (z[1:-1] <= z[2:])) + 1
    rate = -np.polyfit(t[i], np.log(-z[i]), 1)[0]
    assert abs(rate / (c / 2) - 1) < 0.03, rate


def test_ice_only_scene_needs_no_grid():
    sc = scene(HEAVE.format(shape="box", plan=BOX, offset=0.0, extra=""))
    r = Run(sc)
    assert r.ice_fields is None
    r.step()
    assert r.ice_fields is None
    s = r.ice.series()["floe0"]
    assert s["t"][-1] == pytest.approx(0.05)
    assert abs(s["com_z"][-1] - (0.5 - RHO_I / RHO_W)) < 1e-9


def test_shape_not_supported_names_key():
    txt = HEAVE.format(shape="ellipse", plan=BOX, offset=0.0, extra="")
    with pytest.raises(ConfigError, match=r"ice\.floes\.0\.shape.*ellipse"):
        scene(txt)


def test_substep_above_limit_is_refused():
    """time.ice_dt above dt_fraction * heave period (0.02 * 1.9005 s = 0.038 s) exits 2."""
    txt = HEAVE.format(shape="box", plan=BOX, offset=0.0, extra="").replace(
        "ice_dt = 0.01", "ice_dt = 0.05")
    with pytest.raises(ConfigError, match=r"time\.ice_dt.*0\.038") as e:
        scene(txt)
    assert e.value.exit_code == 2


def test_floe_leaving_grid_is_named():
    txt = """
[scene]
name = "drift"
duration = 5.0
[time]
ice_dt = 0.01
[grid]
nx = 6
ny = 6
dx = 2.0
dy = 2.0
depth = 10.0
[wave]
backend = "linear"
[wave.linear]
height = 0.0
[ice]
backend = "rigid"
[[ice.floes]]
shape = "box"
center = [6.0, 6.0]
length = 2.0
width = 2.0
velocity = [3.0, 0.0, 0.0]
"""
    with pytest.raises(SimulationError,
                       match=r"rigid ice at t = [0-9.]+ s: floe 0 left the fluid grid") as e:
        Run(scene(txt)).run(5.0)
    # the leading quadrature points (4 per side: 0.75 m ahead of the centre at x = 6 m) cross
    # x = 12 m at 3 m/s after 5.25 / 3 = 1.75 s; the error names the first substep beyond
    t = float(re.search(r"t = ([0-9.]+) s", str(e.value)).group(1))
    assert 1.75 < t <= 1.76 + 1e-9, t


WAVES = """
[scene]
name = "floe_in_waves"
duration = {duration}
[time]
ice_dt = {ice_dt}
dt_max = 1.0
[grid]
nx = 7
ny = 7
dx = 4.0
dy = 4.0
depth = {depth}
[wave]
backend = "linear"
[wave.linear]
height = {H}
period = {T}
dt = {window}
ramp = {ramp}
[ice]
backend = "rigid"
[[ice.floes]]
shape = "box"
center = [14.0, 14.0]
length = 2.0
width = 2.0
thickness = 1.0
"""


@pytest.mark.parametrize("T,window,ice_dt,expect_near_one",
                         [(4.0, 0.05, 0.01, False), (20.0, 0.2, 0.02, True)])
def test_small_floe_heaves_with_linear_waves(T, window, ice_dt, expect_near_one):
    """Heave of a floe much smaller than the wavelength under Froude-Krylov forcing.

    With Z the heave of the floe from its still-water equilibrium (bottom at z_b0 = -d, draft d,
    plan area A, mass M = rho_w A d), the ice side's buoyancy rho g A (eta - z_b) and the wave
    side's force rho g A eta (K(z_b) - 1), K(z) = cosh(k(h+z)) / cosh(kh), sum to
    M g + rho g A (K eta - Z), so

        M Z'' = rho g A (K(z_b0) eta - Z)   ->   Z'' + omega_n^2 Z = omega_n^2 K eta,

    omega_n^2 = rho g A / M. For eta = a cos(omega t) the steady response is
    Z / eta = K(z_b0) / (1 - omega^2 / omega_n^2), in phase (lag 0) below resonance. The floe sits
    inside one 4 m cell (its buoyancy sees that cell's eta), so there is no spatial averaging.
    The fitted response removes the free oscillation at omega_n left by the ramp: the record
    is least-squares fitted by cos and sin at omega and omega_n and a constant.
    """
    depth, H = 10.0, 0.1
    ramp = 2 * T if T < 10 else T
    duration = ramp + (4 if T < 10 else 3) * T
    sc = scene(WAVES.format(duration=duration, depth=depth, H=H, T=T, window=window, ramp=ramp,
                            ice_dt=ice_dt))
    r, s = run_series(sc, duration)
    f = s["floe0"]
    t, Z = f["t"], f["com_z"] - (0.5 - RHO_I / RHO_W)
    keep = t >= ramp
    t, Z = t[keep], Z[keep]
    wave = r.wave
    eta = wave.eta_at(14.0, 14.0, t)
    omega = 2 * math.pi / T
    omega_n = math.sqrt(RHO_W * G / (RHO_I * 1.0))
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.cos(omega_n * t),
                             np.sin(omega_n * t), np.ones_like(t)])
    cz = np.linalg.lstsq(basis, Z, rcond=None)[0]
    ce = np.linalg.lstsq(basis[:, :2], eta, rcond=None)[0]
    zc = complex(cz[0], -cz[1])  # Z = Re(zc e^{i omega t})
    ec = complex(ce[0], -ce[1])
    ratio = abs(zc) / abs(ec)
    lag = -np.angle(zc / ec)  # rad, positive: floe behind the surface
    z_b0 = -RHO_I / RHO_W
    K = math.cosh(wave.k * (depth + z_b0)) / math.cosh(wave.k * depth)
    expect = K / (1 - omega ** 2 / omega_n ** 2)
    print(f"T = {T} s: Z/eta = {ratio:.4f} (theory {expect:.4f}), lag {lag:.4f} rad")
    assert abs(ratio / expect - 1) < 0.01, (ratio, expect)
    assert abs(lag) < 0.005, lag
    if expect_near_one:
        assert abs(ratio - 1) < 0.02, ratio


CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@pytest.mark.parametrize("name", ["rigid_heave", "rigid_floe_linear_waves"])
def test_smoke_scene_is_the_full_scene_shortened(name):
    """The _smoke variant differs from its scene only in scene.name and scene.duration."""
    full = load_scene(CONFIGS / f"{name}.toml")
    smoke = load_scene(CONFIGS / f"{name}_smoke.toml")
    assert smoke.scene.duration < full.scene.duration
    strip = lambda raw: {k: v for k, v in raw.items() if k != "scene"}  # noqa: E731
    assert strip(smoke.raw) == strip(full.raw)


def test_heave_smoke_scene_reaches_its_trough_at_half_a_period():
    """configs/rigid_heave_smoke.toml in-process: released 0.05 m high at rest, the block is
    lowest (0.05 m below equilibrium) at half the heave period, 0.9503 s."""
    sc = load_scene(CONFIGS / "rigid_heave_smoke.toml")
    _, s = run_series(sc, sc.scene.duration)
    t, z = s["floe0"]["t"], s["floe0"]["com_z"] - (0.5 - RHO_I / RHO_W)
    i = int(np.argmin(z))
    # parabola through the three samples around the minimum
    a, b, _ = np.polyfit(t[i - 1:i + 2], z[i - 1:i + 2], 2)
    t_min = -b / (2 * a)
    half = math.pi * math.sqrt(RHO_I / (RHO_W * G))
    assert abs(t_min / half - 1) < 0.005, t_min
    assert abs(z.min() + 0.05) < 5e-4


def test_pitch_period_matches_hydrostatic_restoring_moment():
    """A 10 x 4 x 1 m box tilted 1 deg about y in still water pitches at
    T = 2 pi sqrt(I_yy / C55): I_yy = M (L^2 + t^2) / 12 and the hydrostatic restoring
    C55 = rho g (W L^3 / 12 + V_sub (z_B - z_G)), z_B - z_G = (d - t) / 2 for draft d
    (Newman 1977, "Marine Hydrodynamics", sec. 6.16; no added inertia without a fluid solve).
    Tests the torques of the quadrature points and the rotation update."""
    txt = HEAVE.format(shape="box", plan="length = 10.0\nwidth = 4.0", offset=0.0,
                       extra="[ice.rigid]\npoints_per_side = 20")
    r = Run(scene(txt))
    th = math.radians(1.0)
    r.ice.state["R"] = np.array([[[math.cos(th), 0, math.sin(th)], [0, 1, 0],
                                  [-math.sin(th), 0, math.cos(th)]]])
    r.ice.series()
    chunks = []
    while r.t < 8.0 - 1e-9:
        r.step()
        chunks.append(r.ice.series())
    s = merge_series(chunks)["floe0"]
    pitch = s["euler"][:, 1]
    tc = down_crossings(s["t"], pitch)
    assert tc.size >= 3
    L, W, t, d = 10.0, 4.0, 1.0, RHO_I / RHO_W
    M = RHO_I * L * W * t
    c55 = RHO_W * G * (W * L ** 3 / 12 + L * W * d * (d - t) / 2)
    expect = 2 * math.pi * math.sqrt(M * (L * L + t * t) / 12 / c55)
    period = np.diff(tc).mean()
    assert abs(period / expect - 1) < 0.01, (period, expect)
    assert abs(np.abs(pitch).max() - 1.0) < 0.02
    # symmetric box: pitch does not drive roll, yaw or horizontal motion
    assert np.abs(s["euler"][:, [0, 2]]).max() < 1e-9


def mechanical_energy(ice):
    """Kinetic + gravitational + hydrostatic potential energy (J) in still water. A slab of
    height h and volume V at height z has buoyancy potential rho g V u(z), with -du/dz = f_sub:
    u = -z below -h/2, (h/2 - z)^2 / (2 h) across the surface, 0 above h/2."""
    s = ice.state
    _, pts = ice._points(s["X"], s["R"])
    z, h = pts[:, 2], ice.ph
    u = np.where(z <= -h / 2, -z, np.where(z >= h / 2, 0.0, (h / 2 - z) ** 2 / (2 * h)))
    w = ice._omega(s["R"], s["L"])
    kin = 0.5 * np.sum(s["P"] ** 2 / ice.mass[:, None]) + 0.5 * np.sum(w * s["L"])
    return kin + G * np.sum(ice.mass * s["X"][:, 2]) + RHO_W * G * np.sum(ice.pvol * u)


def tumbling_energy_error(ice_dt):
    """Largest energy error (J) and its drift over 10 s of a heaving, pitching, rolling and
    spinning 10 x 6 x 1 m floe in still water, with the yaw range (deg)."""
    txt = HEAVE.format(shape="box", plan="length = 10.0\nwidth = 6.0", offset=0.03,
                       extra="[ice.rigid]\npoints_per_side = 12")
    r = Run(scene(txt.replace("ice_dt = 0.01", f"ice_dt = {ice_dt}")))
    ice = r.ice
    a, b = math.radians(2.0), math.radians(1.5)
    ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    rx = np.array([[1, 0, 0], [0, math.cos(b), -math.sin(b)], [0, math.sin(b), math.cos(b)]])
    R = ry @ rx
    ice.state["R"] = R[None]
    w_body = np.array([0.01, -0.02, 0.2])  # rad/s
    ice.state["L"] = (R @ (ice.inertia[0] * w_body))[None]
    e0 = mechanical_energy(ice)
    es = []
    while r.t < 10.0 - 1e-9:
        r.step()
        es.append(mechanical_energy(ice))
    es = np.array(es) - e0
    yaw = ice.series()["floe0"]["euler"][:, 2]
    return np.abs(es).max(), es[-20:].mean() - es[:20].mean(), np.ptp(yaw)


def test_tumbling_floe_conserves_energy_to_second_order():
    """Leapfrog with the exact rotation update: the energy of a floe heaving, pitching, rolling
    and spinning in still water stays within a small fraction of the heave oscillation energy
    over 10 s with no secular drift, and the error falls as dt^2 (ratio 4 for dt halved)."""
    swing = RHO_W * G * 60.0 * 0.03 ** 2 / 2  # heave alone: 0.5 rho g A dz^2
    err1, drift1, yaw = tumbling_energy_error(0.01)
    err2, _, _ = tumbling_energy_error(0.005)
    assert err1 < 0.01 * swing, err1 / swing
    assert abs(drift1) < 0.002 * swing, drift1 / swing
    assert 3.0 < err1 / err2 < 5.5, err1 / err2
    assert yaw > 50.0  # it did spin (0.2 rad/s for 10 s = 115 deg)


def test_quadratic_damping_decay_law():
    """Force -c M |v| v on the heave oscillator: the energy lost per cycle,
    c M A^3 omega^2 (8/3), gives d(1/A)/dt = 4 c omega / (3 pi) (light damping). c = 0.5 1/m."""
    c = 0.5
    sc = scene(HEAVE.format(shape="box", plan=BOX, offset=0.05,
                            extra=f"[ice.rigid]\ndamping_quadratic = {c}"))
    _, s = run_series(sc, 10.0)
    t, z = s["floe0"]["t"], s["floe0"]["com_z"] + RHO_I / RHO_W - 0.5
    i = np.flatnonzero((np.abs(z[1:-1]) >= np.abs(z[:-2])) & (np.abs(z[1:-1]) > np.abs(z[2:]))) + 1
    slope = np.polyfit(t[i], 1.0 / np.abs(z[i]), 1)[0]
    omega = math.sqrt(RHO_W * G / RHO_I)
    expect = 4 * c * omega / (3 * math.pi)
    assert abs(slope / expect - 1) < 0.05, (slope, expect)


def test_two_floes_move_independently():
    """A box released 0.05 m high beside a disc at equilibrium: the disc stays put (1e-9 m) and
    each floe has its own series group; the binned volume is the sum of both solids. (Two floes
    can touch, so the substep is held below the contact limit, 4.2e-4 s here.)"""
    txt = """
[scene]
name = "two"
duration = 2.0
[time]
ice_dt = 4e-4
[grid]
nx = 20
ny = 10
dx = 1.0
dy = 1.0
depth = 5.0
[wave]
backend = "linear"
[wave.linear]
height = 0.0
[ice]
backend = "rigid"
[[ice.floes]]
shape = "box"
center = [5.0, 5.0]
length = 4.0
width = 4.0
offset_z = 0.05
[[ice.floes]]
shape = "disc"
center = [14.0, 5.0]
radius = 2.0
thickness = 0.5
density = 900.0
"""
    r = Run(scene(txt))
    vol0 = r.ice_fields.volume.sum()
    assert vol0 == pytest.approx(16.0 + math.pi * 4.0 * 0.5, rel=1e-12)
    chunks = [r.ice.series()]
    while r.t < 1.0 - 1e-9:
        r.step()
        chunks.append(r.ice.series())
    s = merge_series(chunks)
    assert set(s) == {"floe0", "floe1", "contacts"}
    assert not s["contacts"]["count"].any() and not s["contacts"]["dissipated"].any()
    box, disc = s["floe0"]["com_z"], s["floe1"]["com_z"]
    assert box.max() - box.min() > 0.08
    assert np.abs(disc - (0.25 - 0.5 * 900.0 / RHO_W)).max() < 1e-9
    assert r.ice_fields.volume.sum() == pytest.approx(vol0, rel=1e-12)


def test_floe_over_several_cells_heaves_with_the_cell_mean_of_the_forcing():
    """A 10 x 10 x 1 m floe over 5 x 5 cells of 2 m in 6 s waves (L = 50.6 m in 10 m of water).
    Each cell's buoyancy and Froude-Krylov force use that cell's eta, so the heave forcing of the
    previous test is averaged over the five cell centres along x, x_c + j dx (j = -2..2):
    mean cos(k j dx) = sin(5 k dx / 2) / (5 sin(k dx / 2)) = S, and
    Z / eta(x_c) = S K(z_b0) / (1 - omega^2 / omega_n^2). Pitch and heave are decoupled (the
    floe is symmetric), surge does not enter at first order."""
    T, depth, dx = 6.0, 10.0, 2.0
    txt = WAVES.format(duration=42.0, depth=depth, H=0.2, T=T, window=0.1, ramp=12.0,
                       ice_dt=0.025)
    txt = txt.replace("nx = 7\nny = 7\ndx = 4.0\ndy = 4.0", "nx = 15\nny = 15\ndx = 2.0\ndy = 2.0")
    txt = txt.replace("center = [14.0, 14.0]\nlength = 2.0\nwidth = 2.0",
                      "center = [15.0, 15.0]\nlength = 10.0\nwidth = 10.0")
    r, s = run_series(scene(txt), 42.0)
    assert np.count_nonzero(r.ice_fields.covered(dx * dx)) == 25  # its footprints: 25 cells
    f = s["floe0"]
    t, Z = f["t"], f["com_z"] - (0.5 - RHO_I / RHO_W)
    keep = t >= 12.0
    t, Z = t[keep], Z[keep]
    wave = r.wave
    # eta at the floe's mean position: it drifts with the waves, and the footprint
    # binning follows it across the cells
    eta = wave.eta_at(float(f["com"][keep, 0].mean()), 15.0, t)
    omega = 2 * math.pi / T
    omega_n = math.sqrt(RHO_W * G / RHO_I)
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.cos(omega_n * t),
                             np.sin(omega_n * t), np.ones_like(t)])
    cz = np.linalg.lstsq(basis, Z, rcond=None)[0]
    ce = np.linalg.lstsq(basis[:, :2], eta, rcond=None)[0]
    resp = complex(cz[0], -cz[1]) / complex(ce[0], -ce[1])
    k = wave.k
    S = math.sin(5 * k * dx / 2) / (5 * math.sin(k * dx / 2))
    K = math.cosh(k * (depth - RHO_I / RHO_W)) / math.cosh(k * depth)
    expect = S * K / (1 - omega ** 2 / omega_n ** 2)
    print(f"10 m floe, T = 6 s: Z/eta = {abs(resp):.4f} (theory {expect:.4f}, S = {S:.4f}), "
          f"lag {-np.angle(resp):.4f} rad")
    assert abs(abs(resp) / expect - 1) < 0.01
    assert abs(np.angle(resp)) < 0.005


@pytest.mark.parametrize("force,words", [(float("nan"), "state is not finite"),
                                         (1e9, "exceeds 100 m/s")])
def test_blow_up_is_named(force, words):
    """A non-finite or absurd force from the wave side (a blown-up fluid solve) stops the ice
    with the time, the floe and the cause instead of returning NaN fields."""
    txt = HEAVE.format(shape="box", plan=BOX, offset=0.0, extra="").replace(
        "[ice]", "[grid]\nnx = 20\nny = 20\ndx = 1.0\ndy = 1.0\nx0 = -10.0\n"
        "y0 = -10.0\ndepth = 50.0\n[ice]")
    r = Run(scene(txt))
    cells = r.ice_fields.cells
    f = np.zeros((cells.size, 3))
    f[3, 2] = force
    wave = WaveFields(cells=cells, eta=np.zeros(cells.size), force=f)
    with pytest.raises(SimulationError, match=rf"rigid ice at t = 0.0[1-5] s: floe 0 .*{words}"):
        r.ice.advance(0.0, 0.05, 5, wave, wave)


def test_sinking_floe_reaching_the_bed_is_named():
    """Ice denser than water (1100 > 1025 kg/m^3) sinks; hitting the bed at 5 m depth stops the
    run with the floe's index."""
    txt = HEAVE.format(shape="box", plan=BOX, offset=0.0, extra="").replace(
        "thickness = 1.0", "thickness = 1.0\ndensity = 1100.0")
    txt = txt.replace("[ice]", "[grid]\nnx = 20\nny = 20\ndx = 1.0\ndy = 1.0\nx0 = -10.0\n"
                      "y0 = -10.0\ndepth = 5.0\n[ice]")
    with pytest.raises(SimulationError, match=r"floe 0 reached the sea bed"):
        Run(scene(txt)).run(20.0)


def test_a_drifting_pancake_moves_its_volume_between_cells_continuously():
    """A 1.6 m pancake (12 quadrature points in plan, 0.4 m apart) moved 1 mm at a time
    across cell faces of a 1 m grid, one row of its points on a face at the start (round-off
    decides their cell): no cell's binned volume changes by more than 5 % of a point's volume
    per step (about 1.7 mm / 0.4 m of each of the few points crossing a face), where
    centre binning moves whole points (1/12 of the pancake per layer) at once."""
    txt = """
[scene]
name = "pancake_cells"
duration = 1.0
[grid]
nx = 6
ny = 4
dx = 1.0
dy = 1.0
depth = 10.0
[wave]
backend = "linear"
[wave.linear]
height = 0.0
period = 5.0
[ice]
backend = "rigid"
density = 920.0
[[ice.floes]]
shape = "disc"
center = [3.3, 2.2]
radius = 0.8
thickness = 0.2
"""
    r = Run(scene(txt))
    ice = r.ice
    assert np.unique(ice.rb[:, :2], axis=0).shape[0] == 12  # plan points (times the layers)
    X0 = ice.state["X"].copy()
    vols = []
    for k in range(400):
        ice.state["X"][0, :2] = X0[0, :2] + k * 1e-3 * np.array([1.0, 0.7])
        f = ice._fields()
        v = np.zeros(24)
        v[f.cells] = f.volume
        vols.append(v)
    step = np.abs(np.diff(vols, axis=0)).max()
    point = ice.pvol[0]
    assert step <= 0.05 * point, (step, point)
    assert np.allclose(np.sum(vols, axis=1), ice.pvol.sum(), rtol=1e-12)


def test_floe_loads_kernel_against_the_numpy_sums():
    """``rigid_kernels.floe_loads`` (the substep's point loads summed per floe) against the
    same sums in numpy: buoyancy of ``buoyancy.buoyancy_force``, torque r x F, the cells' yaw
    moment; and the first point off the grid (none on a periodic axis)."""
    from ice_solver.buoyancy import buoyancy_force
    from ice_solver.rigid import _rotations
    from ice_solver.rigid_kernels import floe_loads

    rng = np.random.default_rng(7)
    counts = np.array([5, 1, 9])
    starts = np.concatenate([[0], np.cumsum(counts)])
    owner = np.repeat(np.arange(3), counts)
    n = int(counts.sum())
    X = rng.uniform(2.0, 8.0, (3, 3))
    X[:, 2] = rng.uniform(-0.3, 0.1, 3)
    R = _rotations(rng.normal(0.0, 0.3, (3, 3)))
    rb, fw = rng.normal(0.0, 0.5, (n, 3)), rng.normal(0.0, 50.0, (n, 3))
    ph, pv = rng.uniform(0.2, 1.0, n), rng.uniform(0.01, 0.1, n)
    e0, de, mom = rng.normal(0, 0.1, n), rng.normal(0, 0.1, n), rng.normal(0, 10.0, n)
    r = np.einsum("nij,nj->ni", R[owner], rb)
    p = X[owner] + r
    fp = fw.copy()
    fp[:, 2] += buoyancy_force(p[:, 2], ph, pv, e0 + 0.3 * de, 1025.0, 9.81)
    tz = mom - (p[:, 0] * fw[:, 1] - p[:, 1] * fw[:, 0])
    F_ref = np.array([fp[owner == f].sum(axis=0) for f in range(3)])
    T_ref = np.array([np.cross(r, fp)[owner == f].sum(axis=0) for f in range(3)])
    T_ref[:, 2] += [tz[owner == f].sum() for f in range(3)]
    F, T = np.empty((3, 3)), np.empty((3, 3))
    inside = np.array([0.0, 1.0, 10, 0, 0.0, 1.0, 10, 0])
    assert floe_loads(X, R, starts, rb, ph, pv, e0, de, 0.3, fw, mom, True, 1025.0 * 9.81,
                      inside, True, F, T) == -1
    np.testing.assert_allclose(F, F_ref, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(T, T_ref, rtol=1e-12, atol=1e-9)
    narrow = inside.copy()
    narrow[2] = math.floor(np.median(p[:, 0]))  # x in [0, nx) m
    first = int(np.flatnonzero(p[:, 0] >= narrow[2])[0])
    assert floe_loads(X, R, starts, rb, ph, pv, e0, de, 0.3, fw, mom, True, 1025.0 * 9.81,
                      narrow, True, F, T) == first
    narrow[3] = 1  # periodic along x: every coordinate is on the grid
    assert floe_loads(X, R, starts, rb, ph, pv, e0, de, 0.3, fw, mom, True, 1025.0 * 9.81,
                      narrow, True, F, T) == -1


def test_rotate_kernel_against_the_numpy_rotation():
    """``rigid_kernels.rotate`` against the same substep in numpy: omega = R I^-1 R^T L at R
    and at R_h = R + dt/2 [omega]x R, then exp(dt [omega_h]x) R by ``_rotations``; the result
    stays a rotation."""
    from ice_solver.rigid import _rotations
    from ice_solver.rigid_kernels import rotate

    rng = np.random.default_rng(11)
    R = _rotations(rng.normal(0.0, 0.5, (4, 3)))
    L = rng.normal(0.0, 5.0, (4, 3))
    inertia = rng.uniform(1.0, 9.0, (4, 3))
    dt = 0.05

    def omega(R):
        return np.einsum("nij,nj->ni", R, np.einsum("nji,nj->ni", R, L) / inertia)
    w0 = omega(R)
    Rh = R + 0.5 * dt * np.cross(w0[:, :, None], R, axis=1)
    ref = _rotations(dt * omega(Rh)) @ R
    out = np.empty_like(R)
    rotate(R, L, inertia, dt, out)
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-14)
    assert np.abs(np.einsum("nki,nkj->nij", out, out) - np.eye(3)).max() < 1e-13
