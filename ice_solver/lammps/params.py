"""[ice.lammps] scene schema (light module: no LAMMPS import).

The bond model is the paper's (section 2b, eqs 10-13) mapped onto LAMMPS ``bpm/rotational``
by treating each bond as a cylinder of the element diameter D (see ``bond_constants``).
``stable_dt`` gives the DEM stability limit from E, D and the ice density alone, so that
``waveice check`` can refuse a too-large ``time.ice_dt`` without starting LAMMPS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional


from coupler.config import param

from ..buoyancy import added_mass_ratio, shortest_heave_period
from ..contact import check_walls, walls_param

#: lower bound of an element's Voronoi-cell volume in units of D^3, used by ``stable_dt``
#: before the floes are built: a random close packing (volume fraction ~0.64) has a mean cell of
#: (pi/6)/0.64 = 0.82 D^3 and, with a few per cent size spread, no cell below about 0.6 D^3.
MIN_CELL_VOLUME = 0.5

STRESS_TESTS = ("compression", "tension", "flexure")

#: packing fraction the floe builder aims at (``packing.random_close_packing``'s default)
PACKING_FRACTION = 0.62
#: peak bytes of one floe's build per packed element: the packing's relaxation with its
#: cKDTree pair lists and the clipped Voronoi tessellation of the elements and their mirrors
#: (measured peak RSS of 1 m thick box floes of D = 0.25 m, 1.6e3 to 2.6e4 elements)
BUILD_BYTES = 16 * 1024
#: bytes per element that the Python side keeps: the element sets of the floes and their
#: concatenation, the model's copies, the bond pairs, the gathered positions and velocities
#: (measured with 36 floes of about 180 elements, LAMMPS's share taken off)
PYTHON_BYTES = 700
#: bytes per atom held by LAMMPS (atom_style bpm/sphere, newton_bond off: every atom keeps all
#: its bonds): x, v, f, omega, torque, quat, radius, rmass, tag, molecule, image, type, mask
#: (200 B); 18 bond slots (up to 14 partners in the packing + 4 spare) of type, partner and 4
#: history values (792 B); the special list of up to 54 partners and its counts (444 B); the
#: 7 per-atom inputs (56 B); the half neighbor list within D + skin (~9 neighbours, 30 B);
#: the bond list and its history store (~3.1 bonds per atom, 137 B)
ATOM_BYTES = 1660

#: keys that state the ice's macroscopic strength (one at most; sigma_c is then derived)
STRENGTH_KEYS = ("flexural_strength", "compressive_strength", "tensile_strength")

#: bond critical stress (Pa) when neither sigma_c nor an ice strength is given
DEFAULT_SIGMA_C = 1.0e6


@dataclass(frozen=True, kw_only=True)
class StressTestParams:
    """A virtual stress test (paper section 3a, Fig 2-3): an ice-only scene with its own
    specimen, loaded at a constant nominal strain rate until it fails."""

    kind: str = param(choices=STRESS_TESTS, doc="compression / tension: uniaxial along z "
                      "between two rigid platens (the top and bottom element layers); "
                      "flexure: three-point bending of a beam along x, supported at both ends "
                      "of its underside and loaded at mid-span on its top.")
    size: list[float] = param([2.5, 2.5, 5.0], unit="m", length=3, doc="Specimen [x, y, z] "
                              "extent (compression/tension load along z; flexure: [span, "
                              "width, depth]). Fig 2 of the paper is 2.5 x 2.5 x 5 m.")
    rate: float = param(0.02, unit="1/s", gt=0, doc="Nominal strain rate: platen speed / "
                        "specimen height; flexure: outer-fibre rate, load-point speed "
                        "rate * span^2 / (6 depth).")
    ramp: float = param(0.005, unit="s", ge=0, doc="Time over which the loading speed rises "
                        "linearly from 0 (avoids a shock at start).")
    platen_layers: float = param(1.0, unit="D", gt=0, doc="Thickness of the rigid platen / "
                                 "support / load strips, in element diameters.")
    stop_fraction: float = param(0.3, gt=0, lt=1, doc="After the peak, loading stops once "
                                 "the stress has fallen below this fraction of the peak.")


@dataclass(frozen=True, kw_only=True)
class LammpsParams:
    diameter: float = param(0.25, unit="m", gt=0, doc="Element (sphere) diameter D.")
    spread: float = param(0.05, ge=0, lt=0.5, doc="Relative spread of element diameters in "
                          "the random close packing.")
    seed: int = param(1, ge=0, doc="Seed of the packing (same seed, same floes).")
    youngs_modulus: float = param(1.0e9, unit="Pa", gt=0, doc="Young's modulus E of the ice "
                                  "(eq 12: k_bn = E / D).")
    poisson_ratio: float = param(0.3, gt=-1, lt=0.5, doc="Poisson's ratio nu (eq 13: k_bs "
                                 "= k_bn / (2 (1 + nu))).")
    sigma_c: Optional[float] = param(None, unit="Pa", gt=0, doc="Bond critical normal "
                                     "stress sigma_b,crit (eq 10); default 1 MPa, or derived "
                                     "from a stated ice strength (flexural_strength, "
                                     "compressive_strength or tensile_strength).")
    tau_c: Optional[float] = param(None, unit="Pa", gt=0, doc="Bond critical shear stress "
                                   "tau_b,crit (eq 11); default sigma_c (the paper's choice).")
    flexural_strength: Optional[float] = param(None, unit="Pa", gt=0, doc="The ice's "
                                               "flexural strength (three-point bending): "
                                               "sigma_c = tau_c is derived from the measured "
                                               "strength / sigma_c of virtual beams as thick "
                                               "(in elements) as the scene's thinnest floe "
                                               "(ice_solver/lammps/strength.py). Excludes "
                                               "sigma_c and tau_c.")
    compressive_strength: Optional[float] = param(None, unit="Pa", gt=0, doc="The ice's "
                                                  "uniaxial compressive strength; as "
                                                  "flexural_strength, from virtual "
                                                  "compression tests.")
    tensile_strength: Optional[float] = param(None, unit="Pa", gt=0, doc="The ice's uniaxial "
                                              "tensile strength; as flexural_strength, from "
                                              "virtual tension tests.")
    bond_tolerance: float = param(0.1, ge=0, lt=1, doc="Elements of one floe closer than "
                                  "(1 + tol) (D_i + D_j) / 2 are bonded at start.")
    damping: float = param(0.1, ge=0, lt=1, doc="Bond damping as a fraction of the critical "
                           "damping of a two-element bond (all four modes).")
    brittle: bool = param(True, doc="Brittle bonds (LAMMPS `smooth no`); false softens a "
                          "bond as it nears its limit.")
    contact_stiffness: Optional[float] = param(None, unit="N/m", gt=0, doc="Stiffness of the "
                                               "repulsive contact between unbonded elements "
                                               "(pair gran/hooke); default the bond's Kr.")
    contact_damping: float = param(0.1, ge=0, lt=1, doc="Contact damping as a fraction of "
                                   "critical.")
    contact_friction: float = param(0.3, ge=0, doc="Coulomb friction coefficient of contacts "
                                    "between unbonded elements.")
    walls: list[str] = walls_param()
    wall_stiffness: Optional[float] = param(None, unit="N/m", gt=0, doc="Wall contact "
                                            "stiffness; default the bond's Kr.")
    dt_factor: float = param(0.3, gt=0, le=0.35, doc="Stable DEM step = dt_factor * "
                             "sqrt(m_min / Kr). Measured on a 2 x 2 x 1 m floe in waves: 0.3 "
                             "is stable, 0.4 breaks bonds spuriously, 0.5 and above end in a "
                             "bond avalanche.")
    ke_jump: float = param(1.0e3, gt=1, doc="A window whose kinetic energy grows by more than "
                           "this factor (above a floor: all elements at 1 cm/s + 0.1 g window) "
                           "stops the run (in implicit coupling, once its pass is kept).")
    max_speed: float = param(50.0, unit="m/s", gt=0, doc="An element faster than this stops "
                             "the run (blow-up).")
    avalanche: float = param(0.1, gt=0, le=1, doc="More than this fraction of the intact "
                             "bonds breaking in one window stops the run (bond avalanche).")
    ranks: int = param(1, ge=1, doc="MPI ranks of the ice component (mpiexec -n ranks from "
                       "the mpich wheel).")
    stress_test: Optional[StressTestParams] = param(None, doc="A virtual stress test: the "
                                                    "backend builds its own specimen.")

    def memory(self, scene) -> dict[str, float]:
        """The memory estimate of the ice component (``memory_bytes``) and its parts:
        ``packed`` (the packing's count for the boxes it fills, a disc's being its square:
        PACKING_FRACTION of the box less the thinner layers at its walls, in spheres of the
        mean volume pi D^3 / 6, as ``packing.random_close_packing`` counts), ``elements``
        (those inside the solids), ``build`` (bytes: the peak of the largest floe's build,
        BUILD_BYTES per packed element, and PYTHON_BYTES per element of all floes, on every
        rank: each rank builds every floe, one after the other), ``lammps`` (bytes per rank,
        ATOM_BYTES per atom of the rank's share N / ranks, with as many ghost atoms again
        under MPI: an upper bound), ``ranks`` and ``bytes`` (every rank's together)."""
        from ..packing import WALL_DEFICIT  # noqa: PLC0415  (scipy)

        d = self.diameter
        if self.stress_test is not None:
            boxes = [(tuple(self.stress_test.size), 1.0)]
        else:
            from ..floes import scene_floes  # noqa: PLC0415  (a field is generated)

            boxes = [((f.length, f.width, f.thickness), 1.0) if f.shape == "box" else
                     ((2 * f.radius, 2 * f.radius, f.thickness), math.pi / 4)
                     for _, f in scene_floes(scene)]
        v = math.pi / 6 * d ** 3
        fill = [PACKING_FRACTION * math.prod(max(a - WALL_DEFICIT * d, 0.0) for a in box) / v
                for box, _ in boxes]
        packed = sum(fill)
        n = sum(k * share for k, (_, share) in zip(fill, boxes))
        build = BUILD_BYTES * max(fill, default=0.0) + PYTHON_BYTES * n
        lammps = ATOM_BYTES * n / self.ranks * (2 if self.ranks > 1 else 1)
        return {"elements": n, "packed": packed, "build": build, "lammps": lammps,
                "ranks": self.ranks, "bytes": self.ranks * (build + lammps)}

    def memory_bytes(self, scene) -> int:
        """Estimated peak memory (bytes) of the ice component, every rank together
        (``memory``), above each process's libraries (Python, numpy, scipy, LAMMPS: about
        90 MiB)."""
        return int(self.memory(scene)["bytes"])

    #: the key a too-large estimate names, and what to change
    memory_key = ("ice.lammps.diameter", "larger elements, or smaller or fewer floes")

    @property
    def builds_own_floes(self) -> bool:
        """A stress test builds its specimen, so the scene needs no [[ice.floes]]."""
        return self.stress_test is not None

    @property
    def bond_sigma_c(self) -> float:
        """The bond critical normal stress (Pa): sigma_c, or the one derived from a stated
        ice strength (by ``validate``), or the default 1 MPa."""
        if self.sigma_c is not None:
            return self.sigma_c
        if self.stated_strength() is not None:
            derived = self.__dict__.get("_derived_sigma_c")
            if derived is None:
                raise ValueError("LammpsParams with a stated ice strength needs validate(scene) "
                                 "to derive sigma_c")
            return derived
        return DEFAULT_SIGMA_C

    @property
    def shear_strength(self) -> float:
        return self.bond_sigma_c if self.tau_c is None else self.tau_c

    def stated_strength(self) -> tuple[str, float] | None:
        """(key, Pa) of the macroscopic strength the scene states, if any."""
        given = [(k, getattr(self, k)) for k in STRENGTH_KEYS if getattr(self, k) is not None]
        return given[0] if given else None

    def elements_across(self, scene) -> float:
        """Elements across the thickness of the scene's ice (thickness / diameter): the stress
        test's specimen (flexure: its depth; compression, tension: its smallest side) or the
        thinnest floe."""
        st = self.stress_test
        if st is not None:
            t = st.size[2] if st.kind == "flexure" else min(st.size)
        else:
            ts = [f.thickness for f in scene.ice.floes]
            fp = scene.ice.tables.get("field")
            if fp is not None:
                ts.append(float(fp.get("thickness")))
            t = min(ts)
        return t / self.diameter

    def _derive_sigma_c(self, scene, key):
        from . import strength  # noqa: PLC0415  (reads the measured table)

        given = [k for k in STRENGTH_KEYS if getattr(self, k) is not None]
        if len(given) > 1:
            raise scene.error(f"{key}.{given[1]}", f"both {key}.{given[0]} and {key}.{given[1]} "
                              f"are set: state one strength of the ice", getattr(self, given[1]),
                              "one of " + ", ".join(STRENGTH_KEYS))
        name, value = given[0], getattr(self, given[0])
        for bond in ("sigma_c", "tau_c"):
            if getattr(self, bond) is not None:
                raise scene.error(f"{key}.{name}", f"both {key}.{bond} (bond strength) and "
                                  f"{key}.{name} (ice strength) are set: give one, the other "
                                  f"is derived", getattr(self, bond), f"{key}.{bond} or "
                                  f"{key}.{name}, not both")
        off = strength.check_conditions(self)
        if off is not None:
            k, have, want = off
            raise scene.error(f"{key}.{k}", f"{key}.{name} needs the strength table measured at "
                              f"{k} = {want!r} ({strength.REGENERATE} with this {k} remakes "
                              f"it)", have, f"{want!r}")
        try:
            derived = strength.bond_sigma_c(strength.KEYS[name], value,
                                            self.elements_across(scene))
        except ValueError as e:
            raise scene.error(f"{key}.{name}", str(e), value) from None
        object.__setattr__(self, "_derived_sigma_c", derived)

    def validate(self, scene, key):
        check_walls(scene, f"{key}.walls", self.walls)
        if self.stated_strength() is not None:
            self._derive_sigma_c(scene, key)
        if self.stress_test is not None:
            st = self.stress_test
            if scene.has_wave:
                raise scene.error(f"{key}.stress_test", "a stress test is an ice-only scene",
                                  scene.wave.backend, "no [wave] backend")
            if scene.ice.floes:
                raise scene.error(f"{key}.stress_test", "a stress test builds its own "
                                  "specimen", f"{len(scene.ice.floes)} [[ice.floes]]",
                                  "no [[ice.floes]] tables")
            n = min(st.size) / self.diameter
            if n < 3:
                raise scene.error(f"{key}.stress_test.size", "specimen too small for the "
                                  "element size", st.size, f"every side at least 3 D = "
                                  f"{3 * self.diameter:g} m")

    # ---------------------------------------------------------------------------------------
    def bond_constants(self) -> dict[str, float]:
        """LAMMPS ``bpm/rotational`` coefficients from eqs 10-13 (SI units).

        The paper's bond stresses (eqs 10-11) are those of a parallel bond (Potyondy & Cundall
        2004) of cross-section A: sigma_b = F_n / A + |M_b| R / I and tau_b = |F_s| / A +
        |M_t| R / J, with stiffnesses per unit area k_bn = E / D (eq 12) and
        k_bs = k_bn / (2 (1 + nu)) (eq 13). For a cylinder of radius R = D / 2,
        A = pi D^2 / 4, I = pi D^4 / 64, J = 2 I:

        Kr = k_bn A (N/m), Ks = k_bs A (N/m), Kb = k_bn I, Kt = k_bs J (N m / rad);
        Fcr = sigma_c A, Tcb = sigma_c I / R (normal), Fcs = tau_c A, Tct = tau_c J / R (shear).

        LAMMPS breaks a bond when Fr/Fcr + |Fs|/Fcs + |Tb|/Tcb + |Tt|/Tct >= 1; with these
        limits the first two ratios of that sum are sigma_b / sigma_c and the last two
        tau_b / tau_c, so LAMMPS breaks at sigma_b / sigma_c + tau_b / tau_c >= 1 where the
        paper breaks at max(sigma_b / sigma_c, tau_b / tau_c) >= 1. Both agree when one of
        the two stresses is zero (pure pull, pure shear, which the tests check); under mixed
        loading LAMMPS breaks at between 1/2 and 1 times the paper's load. We keep the
        LAMMPS criterion (a change would need a new bond style) and measure its effect in the
        virtual stress tests (benchmarks/README_ice.md).

        Damping: gamma = 2 zeta sqrt(mu K) per mode with the reduced mass mu = m / 2 of a
        two-element bond (rotational modes: inertia 0.1 m D^2 / 2 and the lever R).
        """
        D = self.diameter
        R = 0.5 * D
        A = math.pi * D * D / 4
        I = math.pi * D ** 4 / 64
        J = 2 * I
        k_bn = self.youngs_modulus / D
        k_bs = k_bn / (2 * (1 + self.poisson_ratio))
        sc, tc = self.bond_sigma_c, self.shear_strength
        return dict(Kr=k_bn * A, Ks=k_bs * A, Kt=k_bs * J, Kb=k_bn * I,
                    Fcr=sc * A, Fcs=tc * A, Tct=tc * J / R, Tcb=sc * I / R)

    def damping_constants(self, mass: float) -> dict[str, float]:
        """bpm/rotational damping prefactors (gn, gs in N s/m; gr, gt in N m s) for elements
        of ``mass`` (kg): a fraction ``damping`` of the critical value of each mode."""
        k = self.bond_constants()
        z = self.damping
        mu = 0.5 * mass
        inertia = 0.5 * 0.1 * mass * self.diameter ** 2
        R = 0.5 * self.diameter
        return dict(gn=2 * z * math.sqrt(mu * k["Kr"]), gs=2 * z * math.sqrt(mu * k["Ks"]),
                    gr=2 * z * math.sqrt(inertia * k["Kb"]) / R,
                    gt=2 * z * math.sqrt(inertia * k["Kt"]))

    def dt_limit(self, mass: float) -> float:
        """Stable DEM step (s) for an element of ``mass`` (kg) on a bond of stiffness Kr:
        dt_factor * sqrt(m / Kr) (explicit velocity Verlet on a bonded network with rotational
        modes: stable up to about 0.45 undamped and 0.33 with 10 % damping, docs/sources.md,
        "LAMMPS")."""
        return self.dt_factor * math.sqrt(mass / self.bond_constants()["Kr"])

    def min_element_mass(self, density: float) -> float:
        """Lower bound of an element's mass (kg) before the packing exists."""
        d = self.diameter * (1 - self.spread)
        return density * MIN_CELL_VOLUME * d ** 3

    def stable_dt(self, scene) -> float:
        """DEM stability limit (s) from E, D and the ice density alone (``waveice check``)."""
        densities = [scene.ice.density] + [f.density for f in scene.ice.floes
                                           if f.density is not None]
        return self.dt_limit(self.min_element_mass(min(densities)))

    def stable_dt_cause(self, scene) -> str:
        """What sets ``stable_dt``, for the refusal of a larger time.ice_dt."""
        return "the limit from bond stiffness and element mass"

    def heave_period(self, scene) -> float | None:
        """The shortest heave period of the scene's floes (s), ``buoyancy.heave_period``."""
        return shortest_heave_period(scene)

    def added_mass_ratio(self, scene) -> float | None:
        """The largest heave added mass over mass of the scene's floes,
        ``buoyancy.added_mass_ratio``."""
        return added_mass_ratio(scene)
