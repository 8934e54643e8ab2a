"""Forced fixed-draft rectangle in a 2-D flume, radiating waves: heave, sway and roll of the
nonhydrostatic solver's prescribed-motion objects, measured against linear potential-flow
theory (``wave_solver.analytic.radiation2d``, matched eigenfunctions; the model's roll tilts
the bottom about its centre with the sides at rest, the theory's ``tilt``).

T = 2 s in 1 m of water (kh = 1.205, L = 5.215 m), the block of the fixed-block scan
(B = 1.04 m in whole cells, draft 0.3 m), heave and sway amplitude 5 mm, roll 0.01 rad; other
periods on the grid of T = 2 s (dx = 5.215 m / cells), the flume and the records in each
period's own wavelengths. Flume: sponges of 2 L at both ends, the block in the middle,
records of 1.5 L on each side from 0.75 L off the block; the surface of every record cell is
sampled 40 times a period over the last periods of the run, its complex amplitude fitted as a
wave leaving the block plus one coming back (complex wavenumber fitted, as
``cases.fixed_block_scene``). Measured: the radiated amplitude per unit motion amplitude on
both sides; for heave the added mass A and damping B (kg/m, kg/m/s) from the lid force,
F_z = F_0 - C z - A z'' - B z' (C = rho g B; F_z the mean between samples, from the lid's
pressure impulse).
"""
from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np

from coupler.config import scene_from_text
from wave_solver.analytic.radiation2d import radiation
from wave_solver.nonhydrostatic import corner as cn, forcing
from wave_solver.nonhydrostatic.backend import NonhydrostaticWaves
from cases.fixed_block_scene import fit_wavenumber, separate

AMPLITUDE = {"heave": 0.005, "sway": 0.005, "roll": 0.01}
THEORY = {"heave": "heave", "sway": "sway", "roll": "tilt"}  # the model's roll: sides at rest


def scene_text(mode, cells_per_wavelength=40, layers=5, period=2.0, depth=1.0, width=1.0,
               draft=0.3, periods=16.0, g=9.81, grid_period=2.0):
    """Scene TOML of the flume (module docstring); dx = L(grid_period) / cells_per_wavelength,
    the flume and the motion at ``period`` (s)."""
    L = 2 * math.pi / forcing.wavenumber(2 * math.pi / period, depth, g)
    dx = 2 * math.pi / forcing.wavenumber(2 * math.pi / grid_period, depth, g) / \
        cells_per_wavelength
    nb = max(1, int(round(width / dx)))
    side = int(round(4.75 * L / dx))
    nx = 2 * side + nb
    x0 = side * dx
    return f"""
[scene]
name = "radiation_2d"
duration = {periods * period:.6g}
[grid]
nx = {nx}
ny = 1
dx = {dx!r}
depth = {depth!r}
[time]
dt_min = 1e-4
dt_max = 1.0
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
reconstruction = "muscl"
time_order = 2
layers = {layers}
limiter = "koren"
sponge_west = {2.0 * L!r}
sponge_east = {2.0 * L!r}
drag = false
[[wave.nonhydrostatic.objects]]
motion = "{mode}"
x0 = {x0!r}
x1 = {x0 + nb * dx!r}
draft = {draft!r}
amplitude = {AMPLITUDE[mode]!r}
period = {period!r}
"""


def run(mode, cells_per_wavelength=40, layers=5, analyse=4.0, periods=16.0, samples=40,
        period=2.0):
    """Radiated amplitude per unit motion amplitude east and west of the block (m/m, m/rad)
    against theory, and the run's wall time (s); the motion's ``period`` (s) on the grid of
    T = 2 s."""
    text = scene_text(mode, cells_per_wavelength, layers, period=period, periods=periods)
    scene = scene_from_text(text, "<radiation_2d>")
    b = NonhydrostaticWaves(scene)
    w0 = time.perf_counter()
    b.initialize()
    m = b.model
    p = scene.wave.params
    o = p.objects[0]
    T = o.period
    omega = 2 * math.pi / T
    h = scene.grid.depth
    k0 = forcing.wavenumber(omega, h, m.g)
    L = 2 * math.pi / k0
    x = m.grid.xc()
    t0 = scene.scene.duration - analyse * T
    m.advance_to(t0)
    ts, rows, imp = [], [], []
    area = m.grid.dx * m.grid.dy
    for i in range(1, int(round(analyse * samples)) + 1):
        m.advance_to(t0 + i * T / samples)
        ts.append(m.t)
        rows.append(m.eta[0].copy())
        imp.append(float(m.lid.impulse[m.lid_mask != 0].sum()) * area)  # N s
    wall = time.perf_counter() - w0
    eta = np.array(rows)
    A = 2.0 * (eta * np.exp(1j * omega * np.array(ts))[:, None]).mean(axis=0)
    out = {}
    for side, sel, xr in (("east", (x > o.x1 + 0.75 * L) & (x < o.x1 + 2.25 * L), o.x1),
                          ("west", (x < o.x0 - 0.75 * L) & (x > o.x0 - 2.25 * L), o.x0)):
        ph = np.unwrap(np.angle(A[sel]))
        kn = abs(np.polyfit(x[sel], ph, 1)[0])
        kap = fit_wavenumber([(x[sel], A[sel], xr)], kn)
        ap, am = separate(x[sel], A[sel], kap, xr)
        out[side] = (abs(ap) if side == "east" else abs(am)) / o.amplitude
    ref = radiation(omega, h, 0.5 * (o.x1 - o.x0), o.draft, THEORY[mode], g=m.g)
    # heave: F_z = F_0 - C z - A z'' - B z' per unit length, z = a sin(omega t), F_z the mean
    # lid force between samples (the lid's impulse: its stage pressures as the Runge-Kutta
    # scheme weighs them), at the interval's middle
    ts_ = np.array(ts)
    tm = 0.5 * (ts_[1:] + ts_[:-1])
    Fz = np.diff(imp) / np.diff(ts_) / m.grid.dy
    X = np.column_stack([np.ones(tm.size), np.sin(omega * tm), np.cos(omega * tm)])
    c, *_ = np.linalg.lstsq(X, Fz, rcond=None)
    C = m.rho * m.g * (o.x1 - o.x0)
    added = {"A": (c[1] / o.amplitude + C) / omega ** 2, "B": -c[2] / (o.amplitude * omega),
             "A_theory": ref.get("A"), "B_theory": ref.get("B")}
    return {**added, "mode": mode, "cells": cells_per_wavelength, "layers": layers,
            "kB": k0 * (o.x1 - o.x0), "east": out["east"], "west": out["west"],
            "theory": ref["eta_ratio"], "wall": wall}


class _FVGrid(NamedTuple):
    """x-z cells of ``grid_potential``: nx by nz cells dx, dz (m), the body over the first nbx
    columns and the top nbz layers; fluid mask and the fluid cells' unknown numbers."""
    nbx: int
    nbz: int
    nx: int
    nz: int
    dx: float
    dz: float
    xc: np.ndarray
    fluid: np.ndarray
    idx: np.ndarray


def _fv_grid(h, b, d, dx, dz, margin) -> _FVGrid:
    """The cells of depth h (m) from the axis to b + margin (m), the body (half-width b, draft
    d, m) rounded to whole cells."""
    nbx, nbz = int(round(b / dx)), int(round(d / dz))
    nx, nz = nbx + int(round(margin / dx)), int(round(h / dz))
    xc = (np.arange(nx) + 0.5) * dx
    fluid = np.ones((nx, nz), bool)
    fluid[:nbx, nz - nbz:] = False
    idx = -np.ones((nx, nz), int)
    idx[fluid] = np.arange(int(fluid.sum()))
    return _FVGrid(nbx, nbz, nx, nz, dx, dz, xc, fluid, idx)


def _two_point_faces(gr: _FVGrid, diag, rows, cols, vals) -> None:
    """Append the plain two-point fluxes of every face between two fluid cells."""
    fluid, idx = gr.fluid, gr.idx
    for axis, w in ((0, gr.dz / gr.dx), (1, gr.dx / gr.dz)):  # face conductances
        lo = (slice(None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, -1))
        hi = (slice(1, None), slice(None)) if axis == 0 else (slice(None), slice(1, None))
        both = fluid[lo] & fluid[hi]
        a_, b_ = idx[lo][both], idx[hi][both]
        rows += [a_, b_]
        cols += [b_, a_]
        vals += [np.full(a_.size, w), np.full(a_.size, w)]
        diag[lo] -= w * both
        diag[hi] -= w * both


def _corner_faces(gr: _FVGrid, mode, diag, rhs, rows, cols, vals) -> None:
    """Add the corner factors of ``nonhydrostatic.corner`` to the two faces that end at the
    body's corner, with the regular corner flow's part moved to the right-hand side."""
    nbx, nbz, nz, dx, dz, idx = gr.nbx, gr.nbz, gr.nz, gr.dx, gr.dz, gr.idx
    # (X, Z) about the corner: the body at X < 0, Z > 0
    kc = nz - nbz  # the body's first layer: the fluid cells U (under the body, nbx - 1),
    # C (nbx, diagonal to the corner) and S (nbx, beside the body), both in layer kc - 1
    # but S
    fx = cn.factor((0.0, -dz), (0.0, 0.0), (cn.phi(dx / 2, -dz / 2)
                                             - cn.phi(-dx / 2, -dz / 2)) * dz / dx)
    fz = cn.factor((dx, 0.0), (0.0, 0.0), (cn.phi(dx / 2, dz / 2)
                                            - cn.phi(dx / 2, -dz / 2)) * dx / dz)
    for (i0, m0), (i1, m1), w in (((nbx - 1, kc - 1), (nbx, kc - 1), (fx - 1.0) * dz / dx),
                                  ((nbx, kc - 1), (nbx, kc), (fz - 1.0) * dx / dz)):
        a_, b_ = idx[i0, m0], idx[i1, m1]
        rows += [np.array([a_, b_])]
        cols += [np.array([b_, a_])]
        vals += [np.array([w, w])]
        diag[i0, m0] -= w
        diag[i1, m1] -= w
    # the regular flow's differences across the two faces: U_s dx under the corner,
    # W_c dz beside it (per unit motion amplitude; tilt: w = x on the bottom)
    u_s = 1.0 if mode == "sway" else 0.0
    w_c = {"heave": 1.0, "tilt": nbx * dx}.get(mode, 0.0)
    for (i0, m0), (i1, m1), c in (((nbx - 1, kc - 1), (nbx, kc - 1), (fx - 1.0) * dz * u_s),
                                  ((nbx, kc - 1), (nbx, kc), (fz - 1.0) * dx * w_c)):
        rhs[i0, m0] += c
        rhs[i1, m1] -= c


def _boundaries(gr: _FVGrid, mode, K, k0, diag, rhs) -> None:
    """Free surface (K = omega^2 / g, 1/m), outgoing wave (k0, 1/m), the axis for the odd
    modes and the body's normal velocity per unit motion amplitude."""
    nbx, nbz, nx, nz, dx, dz = gr.nbx, gr.nbz, gr.nx, gr.nz, gr.dx, gr.dz
    diag[:, -1] += K * dx / (1.0 - K * dz / 2.0)  # free surface (body cells are not fluid)
    diag[-1, :] += 1j * k0 * dz / (1.0 - 1j * k0 * dx / 2.0)  # outgoing wave
    if mode != "heave":
        diag[0, :] -= 2.0 * dz / dx  # odd: phi = 0 on the axis
    under = np.zeros((nx, nz), bool)
    under[:nbx, nz - nbz - 1] = True
    if mode == "heave":
        rhs[under] -= dx
    elif mode == "tilt":
        rhs[under] -= dx * gr.xc[:nbx]
    else:
        rhs[nbx, nz - nbz:] += dz  # the side pushes +x into the fluid


def _sparse_solve(gr: _FVGrid, diag, rhs, rows, cols, vals):
    """Assemble the fluid cells' sparse system and return phi on all cells (0 in the body)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    fluid, idx = gr.fluid, gr.idx
    rows.append(idx[fluid])
    cols.append(idx[fluid])
    vals.append(diag[fluid])
    n = int(fluid.sum())
    M = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n))
    phi = np.zeros((gr.nx, gr.nz), complex)
    phi[fluid] = spl.spsolve(M, rhs[fluid])
    return phi


def grid_potential(omega, h, b, d, dx, dz, mode, margin=4.0, rho=1025.0, g=9.81,
                   corner=True):
    """The linear radiation problem of ``analytic.radiation2d`` (``mode`` heave, sway or tilt,
    per unit velocity amplitude) solved by second-order finite volumes on x-z cells dx, dz (m)
    with the body's bottom and side on cell faces (b, d rounded to whole cells): what a
    staggered discretisation of the potential flow gives at the model's cell size, to tell
    the grid's error at the body's corner from that of the model's edge coupling. x > 0 with
    symmetry at x = 0 (phi = 0 for the odd modes), zero flux on the bed, the body's normal
    velocity on its faces, dphi/dz = K phi at the free surface and an outgoing e^{i k0 x} at
    x = b + margin (m). Returns (A (kg/m), B (kg/m/s), radiated amplitude per unit motion
    amplitude); A and B for heave (bottom force) and sway (side force), NaN for tilt.
    ``corner``: the two faces that end at the body's corner (under it and beside it) carry
    the conductance factors f of ``nonhydrostatic.corner`` on the part of the potential that
    is not the corner's regular flow, flux w [f delta phi - (f - 1) delta phi_r] with
    phi_r = U_s X + W_c Z (the body's side and bottom velocities at the corner, whose
    two-point flux is exact already): exact on phi_r plus the singular flow; False: plain
    two-point fluxes."""
    K = omega * omega / g
    k0 = forcing.wavenumber(omega, h, g)
    gr = _fv_grid(h, b, d, dx, dz, margin)
    nbx, nbz, nz = gr.nbx, gr.nbz, gr.nz
    diag = np.zeros((gr.nx, nz), complex)
    rhs = np.zeros((gr.nx, nz), complex)
    rows, cols, vals = [], [], []
    _two_point_faces(gr, diag, rows, cols, vals)
    if corner:
        _corner_faces(gr, mode, diag, rhs, rows, cols, vals)
    _boundaries(gr, mode, K, k0, diag, rhs)
    phi = _sparse_solve(gr, diag, rhs, rows, cols, vals)
    surf = abs(phi[-1, -1]) / (1.0 - K * dz / 2.0)
    ratio = omega * omega * surf / g
    if mode == "heave":
        I = 2.0 * np.sum(phi[:nbx, nz - nbz - 1] + dz / 2.0) * dx
    elif mode == "sway":
        I = -2.0 * np.sum(phi[nbx, nz - nbz:] - dx / 2.0) * dz
    else:
        return math.nan, math.nan, ratio
    return rho * I.real, rho * omega * I.imag, ratio
