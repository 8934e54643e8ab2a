"""Does the lid edge converge? Wave energy of a sloshing basin with a fixed surface-piercing
block, against the cell size, with the nonhydrostatic solver's ice lid (the fixed block's
K_r, K_t error is set by what this measures).

    python benchmarks/lid_edge_convergence.py            # ~3 min on the 2-core machine
    python benchmarks/lid_edge_convergence.py --nx 30 60 120 240 --places node
    python benchmarks/lid_edge_convergence.py --amplitude 0.01   # the nonlinear regime

The sloshing basin of ``cases.lid_sloshing`` (a 6 m basin, 1 m deep, 5 sigma layers, a fixed
block 1 m wide of draft 0.3 m at the sloshing's "node" or "antinode"), at an amplitude of
1 mm by default (a / h = 1e-3: the linear regime, where the change per unit of wave energy no
longer depends on the amplitude). Printed: the energy change from the first to the fifth
period (``energy_change``) for the open basin (the solver's own numerical damping) and the
basin with the block (the lid of ``wave_solver/nonhydrostatic/lid.py``, its sides the
staggered edge of ``lid_edge.py``), with the observed order between successive resolutions.

A consistent discretisation of the block's sides converges: the change with the block goes
to zero with the cell size. Results: benchmarks/README_coupled.md ("Does the lid edge
converge?").
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cases.lid_sloshing import AMPLITUDE, BASIN, PLACES, energy_change  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int, nargs="+", default=[60, 120],
                    help="cells across the 6 m basin (default 60 120: dx 0.1, 0.05 m)")
    ap.add_argument("--layers", type=int, default=5)
    ap.add_argument("--amplitude", type=float, default=AMPLITUDE,
                    help=f"initial sloshing amplitude, m (default {AMPLITUDE})")
    ap.add_argument("--places", nargs="+", default=list(PLACES), choices=list(PLACES),
                    help="where the block stands (default both)")
    ap.add_argument("--no-open", action="store_true", help="skip the open basin's row")
    a = ap.parse_args(argv)
    cols = " | ".join(f"nx {n} (dx {BASIN / n:.3g} m)" for n in a.nx)
    print(f"energy change, first to fifth sloshing period, {a.layers} layers, amplitude "
          f"{a.amplitude} m (fraction of the initial wave energy)")
    print(f"| block at | {cols} | observed order | wall s |")
    print("|---|" + "---|" * len(a.nx) + "---|---|")
    for place in ([] if a.no_open else [None]) + a.places:
        vals, wall = [], 0.0
        for n in a.nx:
            c, w = energy_change(n, place, a.layers, amplitude=a.amplitude)
            vals.append(c)
            wall += w
        order = ", ".join(f"{math.log(abs(e0 / e1)) / math.log(n1 / n0):.2f}"
                          for e0, e1, n0, n1 in zip(vals, vals[1:], a.nx, a.nx[1:]))
        print(f"| {place or '- (open basin)'} | " + " | ".join(f"{c:+.4f}" for c in vals)
              + f" | {order} | {wall:.0f} |", flush=True)


if __name__ == "__main__":
    main()
