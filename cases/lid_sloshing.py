"""The sloshing basin past a fixed surface-piercing block: the wave energy it keeps, the
measure of whether the ice lid's edge converges (``benchmarks/lid_edge_convergence.py``, the
tests).

A closed 6 m basin, 1 m deep, sloshing in the mode cos(2 pi x / 6 m), with a fixed block 1 m
wide of draft 0.3 m where the sloshing flow is strongest ("node", x = 1 .. 2 m) or where the
surface moves most ("antinode", x = 2.5 .. 3.5 m). ``energy_change`` is the change of the
wave energy (kinetic + potential, ``diagnostics.totals``) from the mean over the first
period (2.4 s) to the mean over the fifth, in units of the initial wave energy
rho g a^2 / 4 per unit area times the basin's area; a fixed body does no work, so linear
potential flow keeps it at 0.
"""
from __future__ import annotations

import time

import numpy as np

from coupler.config import scene_from_text
from wave_solver.nonhydrostatic import diagnostics
from wave_solver.nonhydrostatic.backend import NonhydrostaticWaves

RHO, G = 1025.0, 9.81
AMPLITUDE = 0.001  # m
BASIN = 6.0  # m
PERIOD_WINDOW = 24  # samples of 0.1 s: about one sloshing period (2.4 s)

SCENE = """
[scene]
name = "lid_edge_sloshing"
duration = 12.0
[grid]
nx = {nx}
ny = 1
dx = {dx!r}
depth = 1.0
[time]
dt_max = 0.02
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
layers = {layers}
initial = "standing"
initial_amplitude = {amp!r}
initial_wavelength = {basin!r}
{block}
"""

BLOCK = """[[wave.nonhydrostatic.objects]]
motion = "fixed"
x0 = {x0!r}
x1 = {x1!r}
draft = 0.3
"""

PLACES = {"node": (1.0, 2.0), "antinode": (2.5, 3.5)}


def energy_change(nx: int, place: str | None, layers: int = 5, duration: float = 12.0,
                  amplitude: float = AMPLITUDE) -> tuple[float, float]:
    """(relative energy change from the first to the fifth period, wall s); ``amplitude``
    of the initial sloshing mode (m)."""
    block = "" if place is None else BLOCK.format(x0=PLACES[place][0], x1=PLACES[place][1])
    text = SCENE.format(nx=nx, dx=BASIN / nx, layers=layers, amp=amplitude, basin=BASIN,
                        block=block)
    b = NonhydrostaticWaves(scene_from_text(text, "<lid edge sloshing>"))
    b.initialize()
    m = b.model
    w0 = time.perf_counter()
    E = []
    for t in np.arange(0.1, duration + 1e-9, 0.1):
        m.advance_to(t)
        tot = diagnostics.totals(m)
        E.append(tot["kinetic"] + tot["potential"])
    e_wave = 0.25 * RHO * G * amplitude ** 2 * m.grid.nx * m.grid.dx * m.grid.dy
    change = (np.mean(E[-PERIOD_WINDOW:]) - np.mean(E[:PERIOD_WINDOW])) / e_wave
    return float(change), time.perf_counter() - w0
