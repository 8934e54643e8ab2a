"""The ice lid in 3-D: a square fixed block at rest in a square basin (still water,
hydrostatic lid pressure, side forces on all four sides), slow forced heave of a square object
(quasi-static force) and x/y symmetry of a heaving square object (the y faces of the lid
edges are treated as the x faces)."""
import numpy as np
import pytest

from coupler.config import scene_from_text
from wave_solver.nonhydrostatic.backend import NonhydrostaticWaves
from wave_solver.nonhydrostatic.objects import cell_forces

RHO, G = 1025.0, 9.81
N, DX, DEPTH = 16, 0.1, 0.5
SQUARE = """[[wave.nonhydrostatic.objects]]
motion = "{motion}"
x0 = 0.5
x1 = 1.1
y0 = 0.5
y1 = 1.1
draft = 0.2
{extra}
"""


def basin(objects="", extra="", layers=3, solver="direct"):
    text = f"""
[scene]
name = "lid3d"
duration = 1.0
[grid]
nx = {N}
ny = {N}
dx = {DX}
dy = {DX}
depth = {DEPTH}
[time]
dt_max = 0.02
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
layers = {layers}
poisson_solver = "{solver}"
reconstruction = "muscl"
time_order = 2
{extra}
{objects}
"""
    b = NonhydrostaticWaves(scene_from_text(text, "<lid 3-D test>"))
    b.initialize()
    return b


def run(b, t1, window=0.05):
    t = b.model.t
    while t < t1 - 1e-12:
        b.advance(t, t + window, None, None)
        t += window


SPONGES = "\n".join(f"sponge_{s} = 0.4" for s in ("west", "east", "south", "north")) \
    + "\nsponge_rate = 2.0"


def test_square_block_at_rest_in_3d():
    """Still water under a fixed 0.6 m x 0.6 m block of draft 0.2 m: u = v = w = 0, the
    volume is kept, the lid pressure is rho g d, and the sides carry no force (the still
    water's rho g d^2 / 2 per unit length is part of the buoyancy, the ice side's)."""
    b = basin(SQUARE.format(motion="fixed", extra=""))
    m = b.model
    v0 = m.volume()
    run(b, 0.3)
    u, v, w = m.velocities()
    for a in (u, v, w):
        assert np.abs(a).max() < 1e-12
    assert abs(m.volume() - v0) < 1e-12
    cov = m.lid_mask != 0
    assert cov.sum() == 36
    np.testing.assert_allclose(m.lid_pressure[cov], RHO * G * 0.2, rtol=1e-12)
    F = cell_forces(m)
    assert np.abs(F[..., :2]).max() < 1e-9 * RHO * G * 0.2 ** 2 * 0.6
    Fo = b.series()["object0"]["force"][-1]
    assert Fo[2] == pytest.approx(RHO * G * 0.2 * 0.36, rel=1e-12)
    assert abs(Fo[0]) < 1e-9 and abs(Fo[1]) < 1e-9


def test_slow_forced_heave_of_a_square_object():
    """Heave of 1 cm at T = 20 s: the vertical force follows the hydrostatic
    rho g (d - s) A to within 1 % of the draft force after the first second."""
    b = basin(SQUARE.format(motion="heave", extra="amplitude = 0.01\nperiod = 20.0"),
              extra=SPONGES, solver="amg")
    run(b, 3.0, window=0.1)
    s = b.series()["object0"]
    late = s["t"] > 1.0
    F, disp = s["force"][late, 2], s["displacement"][late]
    expect = RHO * G * (0.2 - disp) * 0.36
    err = np.abs(F - expect).max() / (RHO * G * 0.2 * 0.36)
    assert err < 0.01, err
    assert np.ptp(F) > 0.8 * RHO * G * np.ptp(disp) * 0.36


def test_heaving_square_in_the_middle_is_symmetric_in_x_and_y():
    """A square object heaving (2 cm, T = 1 s) in the middle of a square basin with sponges on
    all sides: the fields stay symmetric under x <-> y (u(x, y) = v(y, x), w and eta
    transposed) to round-off, and the x and y side forces agree (with MUSCL-HLL left on the
    y faces of the lid edges, u and v.T differ by 30 % of max |w|)."""
    b = basin(SQUARE.format(motion="heave", extra="amplitude = 0.02\nperiod = 1.0"),
              extra=SPONGES)
    # the block 0.5..1.1 on a 1.6 m basin is centred at 0.8 in both directions
    run(b, 0.6)
    m = b.model
    u, v, w = m.velocities()
    scale = np.abs(w).max()
    assert scale > 1e-3
    assert np.abs(u - v.transpose(0, 2, 1)).max() < 1e-9 * scale
    assert np.abs(w - w.transpose(0, 2, 1)).max() < 1e-9 * scale
    assert np.abs(m.eta - m.eta.T).max() < 1e-9 * np.abs(m.eta).max()
    assert np.abs(u).max() > 0.1 * scale  # the flow is 3-D
    F = cell_forces(m)
    np.testing.assert_allclose(F[..., 0], F[..., 1].T, atol=1e-9 * np.abs(F[..., 2]).max())


def test_ice_fields_slab_at_rest_in_3d():
    """IceFields of a 0.6 m x 0.6 m slab (z_b = -0.2 m, z_t = 0.02 m) through the backend in
    the 3-D basin: still water, eta at the ice is the still level, the vertical force returned
    is 0 (the ice side adds the buoyancy), and so is the horizontal force of every cell (the
    still water's side pressure rho g d^2 / 2 per unit length is part of that buoyancy); the
    columns are mapped with j nx + i."""
    from coupler.fields import IceFields

    b = basin()
    jj, ii = np.meshgrid(np.arange(5, 11), np.arange(5, 11), indexing="ij")
    cells = (jj * N + ii).ravel()
    n = cells.size
    ice = IceFields(cells=cells, z_t=np.full(n, 0.02), z_b=np.full(n, -0.2),
                    volume=np.full(n, 0.22 * DX * DX), velocity=np.zeros((n, 3)),
                    acceleration=np.zeros((n, 3)))
    t = 0.0
    for _ in range(4):
        f = b.advance(t, t + 0.05, ice, cells)
        t += 0.05
    m = b.model
    assert (m.lid_mask != 0).sum() == n and np.all(m.lid_mask[5:11, 5:11] != 0)
    assert np.abs(f.eta).max() < 1e-12
    assert np.abs(f.force[:, 2]).max() < 1e-9 * RHO * G * 0.2 * DX * DX
    F = f.force.reshape(6, 6, 3)
    assert np.abs(F[..., :2]).max() < 1e-9 * RHO * G * 0.2 ** 2 * DX
    u, v, w = m.velocities()
    assert max(np.abs(u).max(), np.abs(v).max(), np.abs(w).max()) < 1e-12


def test_correction_takes_the_central_gradient_along_the_axes_where_it_crosses_a_floe_edge():
    """``kernels_projection.correct`` under a 3-D lid: D u of a column gets the 2 dx central
    gradient where its x stencil (neighbours -3 .. 3) reads both covered and open columns, the
    matched one elsewhere, and D v independently so along y."""
    from wave_solver.nonhydrostatic import kernels, kernels_projection
    from wave_solver.nonhydrostatic.grid import NG, SigmaGrid, sigma_levels
    from wave_solver.nonhydrostatic.model import _neighbours
    rng = np.random.default_rng(3)
    nx, ny, nz = 14, 12, 3
    g = SigmaGrid(nx, ny, nz, DX, DX, 0.0, 0.0, sigma_levels(nz, 0.0))
    h = np.full((ny + 2 * NG, nx + 2 * NG), DEPTH)
    D = h + 0.01 * rng.standard_normal(h.shape)
    U, V, W = (0.1 * rng.standard_normal(g.shape3) for _ in range(3))
    P = rng.standard_normal(nx * ny * (nz + 1))
    mask = np.zeros((ny, nx), dtype=np.int8)
    mask[4:8, 5:9] = 1
    W_ = kernels.WALL
    mx, my = _neighbours(nx, W_, W_), _neighbours(ny, W_, W_)
    out = {}
    for name, matched, cov in (("matched", True, 0 * mask), ("wide", False, 0 * mask),
                               ("lid", True, mask)):
        a = [U.copy(), V.copy(), W.copy()]
        kernels_projection.correct(D, h, P, g.sigc, g.dsig, NG, nx, ny, g.dx, g.dy, True,
                                   mx, my, *a, matched, nz + 1, cov[:, mx], cov[my, :])
        out[name] = [x[(slice(None),) + g.interior] for x in a]
    for j in range(ny):
        for i in range(nx):
            for axis, mixed in ((0, np.ptp(mask[j, mx[i:i + 7]]) > 0),
                                (1, np.ptp(mask[my[j:j + 7], i]) > 0)):
                want = out["wide" if mixed else "matched"][axis][:, j, i]
                np.testing.assert_allclose(out["lid"][axis][:, j, i], want, rtol=1e-12,
                                           atol=1e-14)
    assert np.abs(out["matched"][0] - out["wide"][0]).min() > 1e-6
    np.testing.assert_allclose(out["lid"][2], out["matched"][2], rtol=1e-12)


def _lid_state(m, level, draft=0.2):
    """The fixed square's model with every column's top and the lid pressure set for a
    water level ``level(x)`` (m, of the cell centres' x): open columns' surface at the level,
    the lid at -draft, its pressure rho g (level + draft) (a stand-in model for
    ``cell_forces``)."""
    from types import SimpleNamespace

    g = m.grid
    x = (np.arange(g.nx) + 0.5) * g.dx
    lev = np.broadcast_to(level(x)[None, :], (g.ny, g.nx))
    cov = m.lid_mask != 0
    D = m.D.copy()
    D[g.interior] = m.h[g.interior] + np.where(cov, -draft, lev)
    p = np.where(cov, RHO * G * (lev + draft), 0.0)
    return SimpleNamespace(grid=g, lid=m.lid, lid_pressure=p, D=D, h=m.h, rho=m.rho,
                           g=m.g), np.where(cov, lev, 0.0)


def test_side_forces_measured_against_the_ice_level():
    """The square's lid in water whose level is delta = -2 cm everywhere (a long trough; its
    pressure rho g (d + delta)): against the level the lid pressure stands for (``level`` =
    delta) no cell carries a side force; against the still water (z = 0) each west
    edge cell carries rho g (d delta + delta^2 / 2) dy, outward in a trough, which cancels
    only over a floe with sides all round (a field of floes sharing one covered region would
    have its edge floes pulled apart)."""
    b = basin(SQUARE.format(motion="fixed", extra=""))
    m, d, delta = b.model, 0.2, -0.02
    st, lev = _lid_state(m, lambda x: np.full_like(x, delta), d)
    F = cell_forces(st, st.lid_pressure, level=lev)
    scale = RHO * G * d ** 2 * DX
    assert np.abs(F[..., :2]).max() < 1e-9 * scale
    F0 = cell_forces(st, st.lid_pressure)
    west = F0[:, 5, 0][m.lid_mask[:, 5] != 0]
    np.testing.assert_allclose(west, RHO * G * (d * delta + delta ** 2 / 2) * DX, rtol=1e-9)
    assert west.size == 6 and np.all(west < 0)
    assert abs(F0[..., 0].sum()) < 1e-9 * scale


def test_side_forces_of_a_closed_floe_in_a_sloping_level():
    """A level sloping at s = 0.01 across the square: the x force summed over its cells is
    the Froude-Krylov force -rho g V s of the displaced volume V (to the level's curvature,
    zero here) whether the sides are measured against the ice level or against z = 0."""
    b = basin(SQUARE.format(motion="fixed", extra=""))
    m, d, s = b.model, 0.2, 0.01
    st, lev = _lid_state(m, lambda x: s * (x - 0.8), d)
    V = d * 0.36
    for level in (lev, None):
        fx = cell_forces(st, st.lid_pressure, level=level)[..., 0].sum()
        assert fx == pytest.approx(-RHO * G * V * s, rel=0.05), (level is None, fx)
