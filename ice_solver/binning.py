"""Elements -> per-cell interface fields, and per-cell fluid forces -> elements (paper section 2c;
docs/architecture.md, "Backend interface").

The ice reports, for every fluid cell that holds ice, the top and bottom of the ice (z_t, z_b, m),
the ice volume (m^3) and the volume-weighted mean velocity (m/s) and acceleration (m/s^2) of the
elements in it. The wave side's force on the ice of a cell (N) is shared back to the elements of
that cell in proportion to their volume. Elements are vertical slabs of height ``h`` centred at
``z`` (see ``ice_solver.buoyancy``).

Two ways to assign an element to cells: by its centre (the default: the fields jump when an
element crosses a cell face), or by its footprint (``footprint=True`` / ``h=`` in
``share_forces``): the square of plan area volume / h around its centre, shared among the cells
it overlaps (``footprint_weights``), so that the per-cell fields, and with them the implicit
coupling's fixed point, vary continuously as elements move. A backend that bins by footprint
must also share forces by footprint (the transpose), or the force of a cell that holds only
the edge of a footprint is lost.
"""
from __future__ import annotations

import numpy as np

from coupler.errors import SimulationError
from coupler.fields import Grid, IceFields, WaveFields


def element_cells(grid: Grid, x, y) -> np.ndarray:
    """Flat cell index of each element (int64, (N,)); an element outside the grid raises
    ``SimulationError`` naming the first such element and its position."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    cells = grid.cell_of(x, y)
    bad = np.flatnonzero(cells < 0)
    if bad.size:
        e = int(bad[0])
        raise SimulationError(
            f"ice element {e} at (x, y) = ({x[e]:.6g}, {y[e]:.6g}) m is outside the fluid grid "
            f"x {grid.x0:g}..{grid.x0 + grid.nx * grid.dx:g} m, "
            f"y {grid.y0:g}..{grid.y0 + grid.ny * grid.dy:g} m ({bad.size} elements outside)")
    return cells


def footprint_weights(grid: Grid, x, y, area, tiny: float = 1e-9, periodic=()):
    """Overlap of each element's footprint with the fluid cells.

    The footprint of element e is the axis-aligned square of side sqrt(area_e) (m; area_e =
    volume / h, its plan area) centred at (x_e, y_e), clipped to the grid. Returns (elem, cell,
    w): for every (element, cell) pair with overlap, the element index, the flat cell index
    and the fraction w of the (clipped) footprint in that cell; the fractions of an element sum
    to 1. Fractions below ``tiny`` (round-off slivers of footprints that end on a cell face) are
    dropped and the rest renormalised. The fractions are continuous (piecewise linear) in the
    element's position, which makes the binned fields continuous as an element crosses a cell
    face. Elements whose centre is outside the grid raise ``SimulationError``. Along the axes
    in ``periodic`` (0: x, 1: y; centres wrapped into the grid) a footprint that crosses the
    grid's edge goes on in the cells at the other edge instead of being clipped.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n = x.size
    element_cells(grid, x, y)  # names an element outside the grid
    half = 0.5 * np.sqrt(np.broadcast_to(np.asarray(area, dtype=np.float64), (n,)))
    axes = []
    for a, (c, x0, d, m) in enumerate(((x, grid.x0, grid.dx, grid.nx),
                                       (y, grid.y0, grid.dy, grid.ny))):
        wrap = a in periodic
        lo, hi = c - half, c + half
        if not wrap:
            lo, hi = np.clip(lo, x0, x0 + m * d), np.clip(hi, x0, x0 + m * d)
        i0 = np.floor((lo - x0) / d).astype(np.int64)
        i1 = np.floor((hi - x0) / d).astype(np.int64)
        if not wrap:
            i0, i1 = np.clip(i0, 0, m - 1), np.clip(i1, 0, m - 1)
        k = int((i1 - i0).max()) + 1 if n else 1
        idx = i0[:, None] + np.arange(k)[None, :]
        left = x0 + idx * d
        ov = np.clip(np.minimum(hi[:, None], left + d) - np.maximum(lo[:, None], left), 0.0,
                     None)
        ov = np.where(idx <= i1[:, None], ov, 0.0)
        length = hi - lo
        frac = np.where(length[:, None] > 0, ov / np.where(length > 0, length, 1.0)[:, None],
                        0.0)
        # a footprint of zero length (point element) lies in the cell of its centre
        frac[:, 0] = np.where(length > 0, frac[:, 0], 1.0)
        axes.append((idx % m if wrap else np.minimum(idx, m - 1), frac))
    (ix, fx), (iy, fy) = axes
    w = fx[:, :, None] * fy[:, None, :]
    cell = iy[:, None, :] * grid.nx + ix[:, :, None]
    elem = np.broadcast_to(np.arange(n)[:, None, None], w.shape)
    keep = w > tiny
    elem, cell, w = elem[keep], cell[keep], w[keep]
    tot = np.bincount(elem, weights=w, minlength=n)
    return elem, cell.astype(np.int64), w / tot[elem]


def bin_elements(grid: Grid, x, y, z, h, volume, velocity, acceleration, *,
                 footprint: bool = False, periodic=(), tiny: float = 1e-9) -> IceFields:
    """Per covered cell (sorted ascending): z_t = max(z + h/2), z_b = min(z - h/2) (m), the volume
    sum (m^3), and the volume-weighted mean velocity (m/s) and acceleration (m/s^2), (n, 3).

    x, y, z (m), h (m, scalar or (N,)), volume (m^3, scalar or (N,)), velocity and acceleration
    (N, 3). Elements outside the grid raise ``SimulationError``.

    footprint=False: an element belongs to the cell holding its centre (the fields jump when
    it crosses a cell face). footprint=True: an element's volume is shared among the cells its
    footprint (``footprint_weights``, plan area volume / h) overlaps, in proportion to the
    overlap; z_t, z_b are the max / min over the elements overlapping the cell. Volumes still
    sum to the ice volume and sum(volume velocity) to the ice momentum / rho_i; the volume and
    the means vary continuously with the element positions. ``periodic``: the axes along
    which footprints wrap, ``tiny`` the smallest share kept (``footprint_weights``).
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    z = np.asarray(z, dtype=np.float64).reshape(n)
    h = np.broadcast_to(np.asarray(h, dtype=np.float64), (n,))
    vol = np.broadcast_to(np.asarray(volume, dtype=np.float64), (n,))
    vel = np.asarray(velocity, dtype=np.float64).reshape(n, 3)
    acc = np.asarray(acceleration, dtype=np.float64).reshape(n, 3)
    if n == 0:
        return IceFields()
    if footprint:
        elem, cells, frac = footprint_weights(grid, x, y, vol / h, tiny, periodic)
        wvol = vol[elem] * frac
    else:
        cells = element_cells(grid, x, y)
        elem = np.arange(n)
        wvol = vol
    ucells, inv = np.unique(cells, return_inverse=True)
    m = ucells.size
    z_t = np.full(m, -np.inf)
    z_b = np.full(m, np.inf)
    np.maximum.at(z_t, inv, z[elem] + 0.5 * h[elem])
    np.minimum.at(z_b, inv, z[elem] - 0.5 * h[elem])
    vsum = np.bincount(inv, weights=wvol, minlength=m)
    safe = np.where(vsum > 0, vsum, 1.0)
    mean_v = np.stack([np.bincount(inv, weights=wvol * vel[elem, k], minlength=m)
                       for k in range(3)], axis=1) / safe[:, None]
    mean_a = np.stack([np.bincount(inv, weights=wvol * acc[elem, k], minlength=m)
                       for k in range(3)], axis=1) / safe[:, None]
    return IceFields(cells=ucells.astype(np.int64), z_t=z_t, z_b=z_b, volume=vsum,
                     velocity=mean_v, acceleration=mean_a)


def footprint_shares(grid: Grid, x, y, volume, h, periodic=(), tiny: float = 1e-9):
    """The (element, cell) pairs of ``footprint_weights`` with two weights each: ``frac``, the
    share of the element's footprint in the cell (an element's sum to 1), and ``share``, the
    share of the cell's binned ice volume that is the element's (a cell's sum to 1, the
    transpose of ``bin_elements(..., footprint=True)``). Returns (elem, cell, frac, share)."""
    n = np.asarray(x).size
    vol = np.broadcast_to(np.asarray(volume, dtype=np.float64), (n,))
    hh = np.broadcast_to(np.asarray(h, dtype=np.float64), (n,))
    elem, cells, frac = footprint_weights(grid, x, y, vol / hh, tiny, periodic)
    wvol = vol[elem] * frac
    _, inv = np.unique(cells, return_inverse=True)
    vsum = np.bincount(inv, weights=wvol)
    share = np.where(vsum[inv] > 0, wvol / np.where(vsum[inv] > 0, vsum[inv], 1.0), 0.0)
    return elem, cells, frac, share


def share_forces(grid: Grid, x, y, volume, wave: WaveFields | None, *, h=None) -> np.ndarray:
    """Force (N) on each element, (N, 3): the force of the element's cell in ``wave`` times the
    element's share of the ice volume in that cell. Cells not in ``wave`` carry no force; an
    element outside the grid raises ``SimulationError``. ``wave=None``: zero force.

    h (m, scalar or (N,)) given: the shares of ``bin_elements(..., footprint=True)``
    (``footprint_shares``): every cell's force is shared out completely among the elements
    overlapping it."""
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    if wave is None or n == 0:
        return np.zeros((n, 3))
    vol = np.broadcast_to(np.asarray(volume, dtype=np.float64), (n,))
    if h is not None:
        elem, cells, _, share = footprint_shares(grid, x, y, vol, h)
        _, fcell = wave.lookup(cells)
        out = np.zeros((n, 3))
        for k in range(3):
            out[:, k] = np.bincount(elem, weights=fcell[:, k] * share, minlength=n)
        return out
    cells = element_cells(grid, x, y)
    ucells, inv = np.unique(cells, return_inverse=True)
    vsum = np.bincount(inv, weights=vol, minlength=ucells.size)
    _, fcell = wave.lookup(ucells)
    share = np.where(vsum[inv] > 0, vol / np.where(vsum[inv] > 0, vsum[inv], 1.0), 0.0)
    return fcell[inv] * share[:, None]
