"""numba's on-disk cache of the solver kernels: which kernels a run would compile first, the
one-line notice for that, and a warm-up that compiles them all ahead of a run.

numba (``@njit(cache=True)``) keeps each compiled kernel in an index file beside its source
(``__pycache__/<module>.<kernel>-<line>.py<ver>.nbi``, or under ``NUMBA_CACHE_DIR``) stamped
with the source file's modification time and size; a missing or stale index means the kernel
is compiled on its first call. Kernels inlined into others (``inline="always"``) have no index
of their own.
"""
from __future__ import annotations

import time

from numba.core.caching import FunctionCache
from numba.core.registry import CPUDispatcher

from . import (kernels, kernels_lid, kernels_poisson, kernels_projection, kernels_records,
               kernels_weno)

MODULES = (kernels, kernels_lid, kernels_poisson, kernels_projection, kernels_records,
           kernels_weno)

#: compile time (s) of one kernel: the mean of a cold warm-up on two shared cores
SECONDS_PER_KERNEL = 10.0


def dispatchers():
    """(module.kernel, dispatcher) of every cached kernel that is compiled on its own."""
    for m in MODULES:
        for name, obj in vars(m).items():
            if (isinstance(obj, CPUDispatcher) and obj.__module__ == m.__name__
                    and isinstance(obj._cache, FunctionCache)
                    and obj.targetoptions.get("inline", "never") != "always"):
                yield f"{m.__name__.rpartition('.')[2]}.{name}", obj


def uncached() -> list[str]:
    """The kernels that have no valid cache entry (compiled on their first call)."""
    out = []
    for name, d in dispatchers():
        try:
            cached = bool(d._cache._cache_file._load_index())  # numba.core.caching
        except (AttributeError, OSError, EOFError, ValueError):
            cached = False
        if not cached:
            out.append(name)
    return out


#: kernels every run calls in every step: uncached, this is a first run
CORE = ("kernels.fill_ghosts", "kernels_weno.fluxes", "kernels.update", "kernels.cfl_scan")


def notice() -> str | None:
    """The line to print before a first run (a kernel of ``CORE`` not cached), else None.
    Kernels of options a run did not use (a solver, the lid) compile on their first use
    later, quietly: seconds to a minute."""
    left = uncached()
    n = len(left)
    if not set(CORE) & set(left):
        return None
    return (f"compiling numerical kernels, first run only, about "
            f"{max(10, round(n * SECONDS_PER_KERNEL, -1)):.0f} s ({n} kernels; "
            f"`waveice warmup` compiles them ahead)")


_BASE = """
[scene]
name = "warmup"
duration = 1.0
[time]
dt_max = 0.05
[grid]
nx = 10
ny = {ny}
dx = 1.0
dy = 1.0
depth = 2.0
[wave]
backend = "nonhydrostatic"
[wave.nonhydrostatic]
layers = 3
gauges = [[3.0, 0.5, -0.5]]
{extra}
"""

#: (ny, scene lines, ice lid) whose few steps call every kernel: open water (amg_line) with a
#: source wavemaker, sponges and snapshots; an object and an ice lid; the numba AMG; a 2-D flume
#: (banded) under ice with the boundary wavemaker, MUSCL with the Koren limiter and
#: third-order stepping;
#: hydrostatic
VARIANTS = (
    (4, 'wavemaker = "source"\nwave_height = 0.05\nwave_period = 2.0\nwavemaker_x = 3.0\n'
        'sponge_east = 2.0\nsnapshot_interval = 0.05\nsnapshot_volume = true\n'
        'transects = [1.5]', False),
    (4, '[[wave.nonhydrostatic.objects]]\nmotion = "heave"\nx0 = 6.0\nx1 = 8.0\n'
        'draft = 0.2\namplitude = 0.01\nperiod = 1.0', True),
    (4, 'poisson_solver = "amg"\ninitial = "standing"\ninitial_amplitude = 0.05', False),
    (1, 'west = "wavemaker"\nwavemaker = "boundary"\nwave_height = 0.05\nwave_period = 2.0\n'
        'reconstruction = "muscl"\nlimiter = "koren"\ntime_order = 3\n'
        'pressure_gradient = "wide"', True),
    (4, 'hydrostatic = true\ninitial = "standing"\ninitial_amplitude = 0.05', False),
)


def warmup(steps: int = 3, log=print) -> list[str]:
    """Compile every kernel by running a few steps of each of ``VARIANTS`` (the ice lid over
    two cells) and the blow-up scan; returns the kernels still uncached (none when every
    kernel was reached)."""
    import numpy as np

    from coupler.config import scene_from_text
    from coupler.fields import IceFields

    from .backend import NonhydrostaticWaves

    start = time.perf_counter()
    for ny, extra, lid in VARIANTS:
        sc = scene_from_text(_BASE.format(ny=ny, extra=extra), "<warmup>")
        b = NonhydrostaticWaves(sc)
        grid = b.initialize()
        ice = None
        if lid:
            cells = np.array([4, 5], dtype=np.int64)
            ice = IceFields(cells=cells, z_t=np.full(2, 0.05), z_b=np.full(2, -0.2),
                            volume=np.full(2, 0.25 * grid.dx * grid.dy),
                            velocity=np.zeros((2, 3)), acceleration=np.zeros((2, 3)))
        t = 0.0
        for _ in range(steps):
            dt = b.propose_step()
            b.advance(t, t + dt, ice, None if ice is None else ice.cells)
            t += dt
        b.series()
    for ndim in (2, 3):  # called on a blow-up only, to name the first bad cell
        kernels.first_nonfinite(np.zeros((2,) * ndim))
    left = uncached()
    log(f"compiled the numerical kernels in {time.perf_counter() - start:.1f} s"
        + (f"; not reached: {', '.join(left)}" if left else ""))
    return left
