"""The corner flow of ``nonhydrostatic.corner`` and its flux factors: the singular function
against its definition (harmonic, no flux through either wall), the factor of square cells
against its closed form, and the corner-corrected finite-volume solve of the linear radiation
problem (``cases.radiation_scene.grid_potential``) against linear theory."""
import math

import numpy as np
import pytest

from cases.radiation_scene import grid_potential
from wave_solver.analytic.radiation2d import radiation
from wave_solver.nonhydrostatic import corner, forcing


def test_corner_solution_is_harmonic_with_walls_of_zero_flux():
    """phi + i psi analytic (Cauchy-Riemann by finite differences at fluid points) and psi
    constant (0) along the body's bottom and side, i.e. no flux through either wall."""
    e = 1e-6
    for X, Z in ((0.3, -0.2), (-0.4, -0.1), (0.2, 0.5), (1.0, -1e-3)):
        px = (corner.phi(X + e, Z) - corner.phi(X - e, Z)) / (2 * e)
        pz = (corner.phi(X, Z + e) - corner.phi(X, Z - e)) / (2 * e)
        sx = (corner.psi(X + e, Z) - corner.psi(X - e, Z)) / (2 * e)
        sz = (corner.psi(X, Z + e) - corner.psi(X, Z - e)) / (2 * e)
        assert px == pytest.approx(sz, rel=1e-6) and pz == pytest.approx(-sx, rel=1e-6)
    assert np.allclose(corner.psi(np.array([-0.1, -1.0, -5.0]), 0.0), 0.0, atol=1e-12)
    assert np.allclose(corner.psi(0.0, np.array([0.1, 1.0, 5.0])), 0.0, atol=1e-12)
    # the bottom wall seen from below, phi there -r^(2/3)
    assert float(corner.phi(-0.5, 0.0)) == pytest.approx(-0.5 ** (2 / 3))


def test_square_cells_factor_is_the_cube_root_of_two():
    """The two faces of square cells h that end at the corner: exact flux 3^(1/2)/2 h^(2/3),
    the two-point flux of the cell-centre values smaller by 2^(1/3), at every h."""
    for h in (1.0, 0.01):
        st = (corner.phi(h / 2, -h / 2) - corner.phi(-h / 2, -h / 2))
        assert corner.flux((0.0, -h), (0.0, 0.0)) == pytest.approx(
            math.sqrt(3) / 2 * h ** (2 / 3))
        assert corner.factor((0.0, -h), (0.0, 0.0), st) == pytest.approx(2 ** (1 / 3))
        st = corner.phi(h / 2, h / 2) - corner.phi(h / 2, -h / 2)
        assert corner.factor((h, 0.0), (0.0, 0.0), st) == pytest.approx(2 ** (1 / 3))


#: (plain two-point fluxes at 20 cells per L, with the factors at 20 and at 40): bands of the
#: error (heave: added mass A; tilt, sway: the radiated wave)
FV_BANDS = {"heave": ((0.15, 0.19), 0.07, 0.025),
            "tilt": ((-0.16, -0.12), 0.06, 0.01),
            "sway": ((0.06, 0.09), 0.01, 0.005)}


@pytest.mark.parametrize("mode", sorted(FV_BANDS))
def test_corner_factors_cut_the_finite_volume_error(mode):
    """The linear problem on the model's cells (20 and 40 per L: dx = 0.261, 0.130 m, dz =
    0.05 m), T = 2 s: with the corner faces' factors on the part that is not the regular
    corner flow, heave's added mass is within 7 % at 20 cells per L and 2.5 % at 40 (plain
    two-point fluxes: +16.9 % at 20), the tilting bottom's wave within 6 % and 1 % (plain:
    -13.9 % at 20), the swaying side's within 1 % and 0.5 % (plain: +7.2 % at 20)."""
    g, h = 9.81, 1.0
    plain, at20, at40 = FV_BANDS[mode]
    err = {}
    for cells, c in ((20, False), (20, True), (40, True)):
        dx = 2 * math.pi / forcing.wavenumber(math.pi, h, g) / cells
        b = 0.5 * int(round(1.0 / dx)) * dx
        ref = radiation(math.pi, h, b, 0.3, mode, g=g)
        A, B, wave = grid_potential(math.pi, h, b, 0.3, dx, 0.05, mode, corner=c)
        err[cells, c] = A / ref["A"] - 1 if mode == "heave" else wave / ref["eta_ratio"] - 1
    assert plain[0] < err[20, False] < plain[1], err
    assert abs(err[20, True]) < at20 and abs(err[40, True]) < at40, err


def test_floe_sides_of_the_staggered_edge_carry_mirrored_corner_factors():
    """A block of draft 0.3 m over cells 6..9 of a 16-cell flume (dx 0.26 m, 5 layers, h 1 m):
    each floe side's top face cell has f in (1.2, 2) (the covered column's top level on the
    floe bottom against the open column's Galerkin average; ``corner.factor``), every other
    face cell f = 1, and the west and east sides (the
    covered column on the right and on the left) have the same factors, in their face cells
    and in the corner layers (the covered top layer, the open layer at the corner's height)."""
    from wave_solver.nonhydrostatic.grid import SigmaGrid, depth_with_ghosts, sigma_levels
    from wave_solver.nonhydrostatic.kernels import WALL
    from wave_solver.nonhydrostatic.lid_edge import EdgeIsland

    codes = (WALL,) * 4
    g = SigmaGrid(16, 1, 5, 0.2608, 1.0, 0.0, 0.0, sigma_levels(5, 0.0))
    h = depth_with_ghosts(g, np.ones((1, 16)), codes)
    mask = np.zeros((1, 16), np.int8)
    mask[0, 6:10] = 1
    D = h.copy()
    D[g.interior] -= 0.3 * mask
    isl = EdgeIsland(g, mask, codes)
    f = isl.corner_factors(D, h)
    steps = np.nonzero(isl.step)[0]
    assert steps.size == 2
    assert np.all(f[~isl.step] == 1.0) and np.all(f[steps, :-1] == 1.0)
    assert 1.2 < f[steps[0], -1] < 2.0
    assert f[steps[0], -1] == pytest.approx(f[steps[1], -1], rel=1e-12)
    lay = isl.corner_layers(D, h)
    assert len(lay) == 4
    by = {(i, k): fk for j, i, k, fk, zx in lay}
    assert set(by) == {(6, 4), (5, 3), (9, 4), (10, 3)}  # covered top layer; open layer 3
    assert by[(6, 4)] == pytest.approx(by[(9, 4)], rel=1e-12) and by[(6, 4)] > 1.0
    assert by[(5, 3)] == pytest.approx(by[(10, 3)], rel=1e-12) and by[(5, 3)] > 1.0


def test_sloshing_past_a_fixed_block_keeps_its_energy_in_the_linear_regime():
    """The sloshing basin of ``cases.lid_sloshing`` (a = 1 mm, 5 layers) with the block where
    the flow passes under it (the node): the wave energy changes by under 1 % from the first
    to the fifth period at dx = 0.1 m, and by less than at dx = 0.2 m (measured -0.0128 at
    0.2 m, -0.0086 at 0.1 m, -0.0025 at 0.05 m, +0.00002 at 0.025 m:
    benchmarks/README_coupled.md)."""
    from cases.lid_sloshing import energy_change
    coarse, _ = energy_change(30, "node")
    fine, _ = energy_change(60, "node")
    assert abs(fine) < 0.01 and abs(fine) < 0.8 * abs(coarse), (coarse, fine)
