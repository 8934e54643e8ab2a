"""Elements -> cells (ice_solver.binning) against a hand-computed case."""
import numpy as np
import pytest

from coupler.errors import SimulationError
from coupler.fields import Grid, WaveFields
from ice_solver.binning import bin_elements, share_forces

# 3 x 2 cells of 2 m x 1 m from (10, 20): flat index j * 3 + i
GRID = Grid(10.0, 20.0, 2.0, 1.0, 3, 2, np.full((2, 3), 5.0))
# four elements: two in cell (i=0, j=1) = 3, one in cell (2, 0) = 2, one in cell (1, 1) = 4
X = np.array([10.5, 11.5, 15.0, 12.2])
Y = np.array([21.5, 21.2, 20.1, 21.9])
Z = np.array([0.0, -0.3, 0.2, -0.1])
H = np.array([0.4, 0.2, 0.5, 0.3])
VOL = np.array([1.0, 3.0, 2.0, 0.5])
VEL = np.array([[1.0, 0, 0], [0, 2.0, 0], [0, 0, 3.0], [1, 1, 1]])
ACC = -2.0 * VEL


def test_bin_elements_hand_case():
    f = bin_elements(GRID, X, Y, Z, H, VOL, VEL, ACC)
    assert f.cells.tolist() == [2, 3, 4]
    # cell 2: element 2 alone; cell 3: elements 0 and 1; cell 4: element 3
    assert np.allclose(f.z_t, [0.45, 0.2, 0.05])
    assert np.allclose(f.z_b, [-0.05, -0.4, -0.25])
    assert np.allclose(f.volume, [2.0, 4.0, 0.5])
    assert np.allclose(f.velocity, [[0, 0, 3.0], [0.25, 1.5, 0], [1, 1, 1]])
    assert np.allclose(f.acceleration, -2.0 * f.velocity)


def test_element_outside_grid_is_named():
    x = X.copy()
    x[2] = 16.5  # beyond x1 = 16 m
    with pytest.raises(SimulationError, match=r"ice element 2 at \(x, y\) = \(16\.5, 20\.1\)"):
        bin_elements(GRID, x, Y, Z, H, VOL, VEL, ACC)


def test_share_forces_by_volume_fraction():
    wave = WaveFields(cells=np.array([1, 3, 4]), eta=np.zeros(3),
                      force=np.array([[9.0, 9, 9], [4.0, 0, -8.0], [0, 1.0, 0]]))
    f = share_forces(GRID, X, Y, VOL, wave)
    assert np.allclose(f, [[1.0, 0, -2.0], [3.0, 0, -6.0], [0, 0, 0], [0, 1.0, 0]])
    # the cells' forces are shared out completely
    assert np.allclose(f.sum(axis=0), [4.0, 1.0, -8.0])
    assert np.array_equal(share_forces(GRID, X, Y, VOL, None), np.zeros((4, 3)))


# ----------------------------------------------------------------------------- footprint binning

from ice_solver.binning import footprint_weights  # noqa: E402


def test_footprint_straddling_a_face_hand_case():
    """An element of plan area 0.16 m^2 (side 0.4 m) centred at x = 11.9 m spans 11.7..12.1 m:
    3/4 of it in cell (i=0, j=1) = 3, 1/4 in cell (1, 1) = 4 (faces at x = 12 m); its volume,
    momentum and z range go to both cells in those shares."""
    x, y = np.array([11.9]), np.array([21.5])
    z, h, vol = np.array([0.0]), np.array([0.5]), np.array([0.08])   # area = vol / h = 0.16
    vel = np.array([[1.0, 2.0, 3.0]])
    f = bin_elements(GRID, x, y, z, h, vol, vel, -vel, footprint=True)
    assert f.cells.tolist() == [3, 4]
    np.testing.assert_allclose(f.volume, [0.06, 0.02])
    np.testing.assert_allclose(f.z_t, [0.25, 0.25])
    np.testing.assert_allclose(f.z_b, [-0.25, -0.25])
    np.testing.assert_allclose(f.velocity, [[1, 2, 3], [1, 2, 3]])
    e, c, w = footprint_weights(GRID, x, y, vol / h)
    assert c.tolist() == [3, 4] and np.allclose(w, [0.75, 0.25])


def test_footprint_binning_conserves_volume_and_momentum_with_edges_clipped():
    """200 random elements, some with footprints over the grid's edge (clipped): the binned
    volumes sum to the elements' volume and sum(V_c v_c) to sum(V_e v_e) (momentum / rho_i), to
    round-off; with tiny footprints the result equals the point binning."""
    rng = np.random.default_rng(1)
    n = 200
    x = rng.uniform(10.0, 16.0, n)
    y = rng.uniform(20.0, 22.0, n)
    z = rng.uniform(-0.2, 0.2, n)
    h = rng.uniform(0.1, 0.4, n)
    vol = rng.uniform(0.05, 0.5, n)   # sides sqrt(vol / h) up to ~2.2 m: several cells
    vel = rng.normal(size=(n, 3))
    f = bin_elements(GRID, x, y, z, h, vol, vel, vel, footprint=True)
    assert abs(f.volume.sum() - vol.sum()) < 1e-12 * vol.sum()
    np.testing.assert_allclose((f.volume[:, None] * f.velocity).sum(axis=0),
                               (vol[:, None] * vel).sum(axis=0), rtol=1e-12, atol=1e-12)
    tiny = bin_elements(GRID, x, y, z, 1e6, vol, vel, vel, footprint=True)
    point = bin_elements(GRID, x, y, z, 1e6, vol, vel, vel)
    assert tiny.cells.tolist() == point.cells.tolist()
    np.testing.assert_allclose(tiny.volume, point.volume, rtol=1e-12)


def test_footprint_fields_vary_continuously_across_a_face():
    """One element (side 1 m) moved across the face x = 12 m in 2 mm steps: the volume of
    cell 3 changes by at most vol x step / side per step (Lipschitz), where the point binning
    jumps by the whole element's volume."""
    xs = np.arange(11.4, 12.6, 2e-3)
    vol = 0.5
    v_fp, v_pt = [], []
    for x in xs:
        a = [np.array([x]), np.array([21.5]), np.array([0.0]), 0.5, vol, np.zeros((1, 3)),
             np.zeros((1, 3))]
        for out, fp in ((v_fp, True), (v_pt, False)):
            f = bin_elements(GRID, *a, footprint=fp)
            out.append(f.volume[f.cells == 3].sum())
    assert np.abs(np.diff(v_fp)).max() <= vol * 2e-3 / 1.0 * (1 + 1e-9)
    assert np.abs(np.diff(v_pt)).max() == pytest.approx(vol)


def test_share_forces_by_footprint_is_the_transpose_of_the_binning():
    """With h given, an element gets from each cell its share vol_e w_ec / V_c of the cell's
    force: the straddling element of the hand case and one inside cell 4 split cell 4's force
    0.02 : 0.1; all of the force of the cells holding ice is shared out."""
    x, y = np.array([11.9, 13.0]), np.array([21.5, 21.5])
    h, vol = np.array([0.5, 0.5]), np.array([0.08, 0.1])
    wave = WaveFields(cells=np.array([3, 4, 5]), eta=np.zeros(3),
                      force=np.array([[0, 0, 6.0], [0, 0, 12.0], [0, 0, 99.0]]))
    f = share_forces(GRID, x, y, vol, wave, h=h)
    # element 0: all of cell 3 (6 N) + 0.02 / 0.12 of cell 4; element 1: 0.1 / 0.12 of cell 4
    np.testing.assert_allclose(f[:, 2], [6.0 + 12.0 * 0.02 / 0.12, 12.0 * 0.1 / 0.12])
    assert f[:, 2].sum() == pytest.approx(18.0)   # cell 5 holds no ice: nothing shared


def test_periodic_footprint_goes_on_at_the_other_edge():
    """GRID periodic along y (20..22 m, cells of 1 m): an element of side 0.4 m centred at
    y = 20.05 m spans 19.85..20.25 m, 3/8 of it in the top row j = 1 and 5/8 in j = 0; moved
    across the edge in 1 mm steps, every cell's share changes by at most step / side."""
    e, c, w = footprint_weights(GRID, np.array([11.0]), np.array([20.05]), 0.16,
                                periodic=(1,))
    assert sorted(zip(c.tolist(), np.round(w, 12).tolist())) == [(0, 0.625), (3, 0.375)]
    _, cc, wc = footprint_weights(GRID, np.array([11.0]), np.array([20.05]), 0.16)
    assert cc.tolist() == [0] and wc.tolist() == [1.0]  # clipped without periodic
    ys = np.concatenate([np.linspace(21.7, 21.999, 300), np.linspace(20.0, 20.3, 301)])
    share = []
    for y in ys:
        _, c, w = footprint_weights(GRID, np.array([11.0]), np.array([y]), 0.16,
                                    periodic=(1,))
        share.append([w[c == k].sum() for k in (0, 3)])
    assert np.abs(np.diff(share, axis=0)).max() <= 1e-3 / 0.4 * (1 + 1e-6)
