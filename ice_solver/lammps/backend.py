"""The `lammps` ice backend: bonded-particle floes with fracture (paper section 2b, eqs 10-13).

Floes are random close packings of spheres (``ice_solver.floes``) whose masses and volumes come
from Voronoi cells, bonded by LAMMPS ``bpm/rotational`` bonds (the mapping from E, nu, D and the
critical stresses is ``LammpsParams.bond_constants``); broken pieces and separate floes touch
through ``pair gran/hooke`` contacts; walls at the grid's edges where the scene asks.

Coupling per window (paper section 2c; docs/architecture.md): the wave side's per-cell force of ``wave1`` is shared
to the elements of each cell by volume (``ice_solver.binning.share_forces``) and held; eta of
each element's cell is interpolated linearly in time from ``wave0`` to ``wave1`` and buoyancy is
recomputed every substep inside LAMMPS (``model.BondedModel``); gravity acts on every element.
Back to the wave side go z_t, z_b (the spheres' extents, see ``_binned``), volume, mean
velocity and the window-mean acceleration (v(t1) - v(t0)) / (t1 - t0) per cell
(``ice_solver.binning.bin_elements``).

Series: ``floe<i>`` per floe of the scene (up to ``MAX_FLOE_SERIES``): t (s), com (n, 3) m
(mass-weighted centre of the floe's elements, including pieces that broke off), com_z (n,) m,
velocity (n, 3) m/s (the centre of mass's), kinetic (n,) J (sum of 1/2 m v^2 over the elements:
the rigid-body part plus the elastic vibration; rotation of the spheres is left out);
``bonds`` (t, intact, broken in the window), ``floes`` (t, pieces, largest (elements),
histogram of piece sizes in elements over the bins of the ``floes/bin_edges`` static),
and for a stress test ``<kind>`` (t, stress Pa, strain). ``finish()`` adds the datasets
``timing/{t,run,exchange,binning,checks,substeps}``: wall seconds of each window's LAMMPS run,
exchange (wave fields -> per-atom inputs -> scatter; gather of x, v), binning, and checks.

Kept in one module (about 620 lines): one object, the backend over one LAMMPS instance, whose
element arrays its exchange, checks, series and state share; the LAMMPS script is
``model.BondedModel``, the scene keys ``params``.
"""
from __future__ import annotations

import copy
import math
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from coupler.backend import IceBackend
from coupler.cf import Var
from coupler.config import FloeParams
from coupler.errors import ConfigError, SimulationError
from coupler.fields import Grid, IceFields, WaveFields

from ..contact import wall_positions
from .model import DRIVEN, FIXED, FREE, BondedModel
from .params import LammpsParams

#: per-floe centre-of-mass series are kept for at most this many floes
MAX_FLOE_SERIES = 64


class Elements:
    """Element set as the floe builders return it (positions (N, 3) m, diameters (N,) m,
    volumes (N,) m^3, heights (N,) m, masses (N,) kg, floe_id (N,) int)."""

    def __init__(self, positions, diameters, volumes, heights, masses, floe_id, velocities=None):
        self.positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        n = self.positions.shape[0]
        self.diameters = np.broadcast_to(np.asarray(diameters, float), (n,)).copy()
        self.volumes = np.broadcast_to(np.asarray(volumes, float), (n,)).copy()
        self.heights = np.broadcast_to(np.asarray(heights, float), (n,)).copy()
        self.masses = np.broadcast_to(np.asarray(masses, float), (n,)).copy()
        self.floe_id = np.broadcast_to(np.asarray(floe_id, np.int64), (n,)).copy()
        self.velocities = None if velocities is None else \
            np.asarray(velocities, float).reshape(n, 3)

    @classmethod
    def of(cls, es) -> "Elements":
        return cls(es.positions, es.diameters, es.volumes, es.heights, es.masses, es.floe_id,
                   getattr(es, "velocities", None))


def size_bins(n: int) -> np.ndarray:
    """Piece-size bin edges in elements: 1, 2, 4, ... up to above n (log2 bins)."""
    k = max(1, int(math.ceil(math.log2(max(n, 1)))) + 1)
    return 2.0 ** np.arange(k + 1)


class LammpsIce(IceBackend):
    """Bonded discrete-element ice on LAMMPS (see the module docstring).

    ``elements``: an element set to use instead of building the scene's floes (tests);
    ``rank`` / ``workdir``: set by the MPI follower machinery (``ice_solver.lammps.mpi``);
    ``extents``: "spheres" or "slabs", which element extents give the per-cell z_t, z_b
    (``_binned``; default "spheres" for the scene's packed floes, "slabs" for a given set).
    """

    def __init__(self, scene, *, elements=None, rank: int = 0, workdir: str | None = None,
                 extents: str | None = None):
        super().__init__(scene)
        if extents not in (None, "spheres", "slabs"):
            raise ValueError(f"extents must be 'spheres' or 'slabs', got {extents!r}")
        self.extents = extents or ("slabs" if elements is not None else "spheres")
        self.p: LammpsParams = scene.ice.params
        self._given = elements
        self.rank = rank
        self.workdir = workdir
        self.model: BondedModel | None = None
        self.grid: Grid | None = None
        self._limit = math.nan
        self._rec: dict[str, dict[str, list]] = {}
        self._saved = None
        self.timing: list[tuple] = []

    # ------------------------------------------------------------------------- build
    def _elements(self) -> Elements:
        if self._given is not None:
            return Elements.of(self._given)
        sc = self.scene
        from ice_solver import floes  # noqa: PLC0415  (the builders need scipy's Voronoi)

        if self.p.stress_test is not None:
            st = self.p.stress_test
            spec = FloeParams(shape="box", center=[0.0, 0.0], length=st.size[0],
                              width=st.size[1], thickness=st.size[2])
            es = floes.build_floe(spec, self.p.diameter, self.p.spread, self.p.seed,
                                  sc.ice.density, sc.water.density)
            e = Elements.of(es)
            e.floe_id[:] = 0
            return e
        es = floes.build_all(sc, self.p.diameter, self.p.spread, self.p.seed)
        e = Elements.of(es)
        if e.velocities is None and sc.ice.floes:
            v = np.zeros((e.positions.shape[0], 3))
            for i, f in enumerate(sc.ice.floes):
                v[e.floe_id == i] = f.velocity
            e.velocities = v
        return e

    def _stress_types(self, e: Elements) -> np.ndarray:
        """Atom types of a stress test's rigid strips (FIXED supports / platen, DRIVEN)."""
        st = self.p.stress_test
        x, z = e.positions[:, 0], e.positions[:, 2]
        band = st.platen_layers * self.p.diameter
        types = np.full(len(z), FREE, np.int64)
        if st.kind in ("compression", "tension"):
            types[z < z.min() + band] = FIXED
            types[z > z.max() - band] = DRIVEN
        else:
            xc = 0.5 * (x.min() + x.max())
            bottom = z < z.min() + band
            ends = (x < x.min() + band) | (x > x.max() - band)
            types[bottom & ends] = FIXED
            types[(z > z.max() - band) & (np.abs(x - xc) < 0.5 * band)] = DRIVEN
        if not np.any(types == FIXED) or not np.any(types == DRIVEN):
            raise ConfigError("stress-test specimen has no elements in a platen or support "
                              "strip", key="ice.lammps.stress_test.platen_layers",
                              value=st.platen_layers, expected="a thicker strip")
        return types

    def initialize(self, grid: Grid | None) -> IceFields | None:
        sc, p = self.scene, self.p
        self.grid = grid
        e = self._elements()
        self.e = e
        n = e.positions.shape[0]
        if n == 0:
            raise SimulationError("lammps ice: the scene's floes hold no elements")
        self.mass_min = float(e.masses.min())
        self._limit = p.dt_limit(self.mass_min)
        if sc.time.ice_dt > self._limit:
            raise SimulationError(
                f"lammps ice at t = 0 s: configured DEM step time.ice_dt = {sc.time.ice_dt:.4g} s "
                f"is above the stability limit {self._limit:.4g} s (dt_factor {p.dt_factor} * "
                f"sqrt(m_min {self.mass_min:.4g} kg / Kr {p.bond_constants()['Kr']:.4g} N/m))")
        dt = min(sc.time.ice_dt, self._limit)
        stress = p.stress_test is not None
        types = self._stress_types(e) if stress else None
        walls = wall_positions(sc.grid, p.walls) if p.walls else {}
        self.model = BondedModel(p, e.positions, e.diameters, e.masses, e.volumes, e.heights,
                                 e.floe_id, rho_w=sc.water.density,
                                 gravity=0.0 if stress else sc.water.gravity, dt=dt,
                                 types=types, velocities=e.velocities, walls=walls,
                                 workdir=self.workdir, rank=self.rank)
        self.model.set_inputs(np.zeros(n), np.zeros(n), None)   # still water until advance
        self.model.run_setup()
        self.x = self.model.positions()
        self.v = self.model.velocities()
        self.intact = self.model.intact_bonds()
        self.t = 0.0
        self.nfloes = int(e.floe_id.max()) + 1
        self._floe_masses = np.bincount(e.floe_id, weights=e.masses, minlength=self.nfloes)
        self.bins = size_bins(n)
        self._pieces = None
        self._next_output = 0.0
        self._next_snap = 0.0 if sc.output.ice_snapshot_interval > 0 else None
        self._water = (np.zeros(n), None)  # eta (m) and held force (N) per element, last window
        self.stress = None
        if stress:
            self._stress_init(types)
        self._record(0.0, force_fsd=True)
        return self._binned(self.v * 0.0) if grid is not None else None

    def stable_dt(self) -> float:
        return self._limit

    # ------------------------------------------------------------------------- stress test
    def _stress_init(self, types):
        st, e = self.p.stress_test, self.e
        z = e.positions[:, 2]
        x = e.positions[:, 0]
        area = st.size[0] * st.size[1]
        if st.kind in ("compression", "tension"):
            gauge = float(z[types == DRIVEN].mean() - z[types == FIXED].mean())
            speed = st.rate * gauge
            v = (0.0, 0.0, -speed if st.kind == "compression" else speed)
            span = None
        else:
            sup = types == FIXED
            xc = 0.5 * (x.min() + x.max())
            span = float(x[sup & (x > xc)].mean() - x[sup & (x < xc)].mean())
            depth = st.size[2]
            gauge = None
            speed = st.rate * span ** 2 / (6 * depth)
            v = (0.0, 0.0, -speed)
        self.stress = dict(kind=st.kind, area=area, gauge=gauge, span=span, v=v, speed=speed,
                           z0=self.model.group_mean("driven", "z"), peak=0.0, peak_strain=0.0,
                           done=False, width=st.size[1], depth=st.size[2])

    def _stress_drive(self, t0, t1):
        s = self.stress
        if s["done"]:
            self.model.set_driven_velocity((0.0, 0.0, 0.0))
            return
        ramp = self.p.stress_test.ramp
        f = 1.0 if ramp <= 0 else min(1.0, 0.5 * (t0 + t1) / ramp)
        self.model.set_driven_velocity(tuple(f * c for c in s["v"]))

    def _stress_measure(self):
        """(stress Pa, strain) in the loading sense, positive."""
        s, m = self.stress, self.model
        fd = m.fix_vector("rigid_driven", 2)   # force of the ice on the driven strip, z (N)
        ff = m.fix_vector("rigid_fixed", 2)
        dz = m.group_mean("driven", "z") - s["z0"]
        if s["kind"] == "compression":
            return 0.5 * (fd - ff) / s["area"], -dz / s["gauge"]
        if s["kind"] == "tension":
            return 0.5 * (ff - fd) / s["area"], dz / s["gauge"]
        # three-point flexure: sigma_f = 3 F L / (2 b h^2), outer-fibre strain 6 h delta / L^2
        F = 0.5 * (fd - ff)
        b, h, L = s["width"], s["depth"], s["span"]
        return 3 * F * L / (2 * b * h * h), 6 * h * (-dz) / (L * L)

    # ------------------------------------------------------------------------- window
    def _cells_eta_force(self, wave0: WaveFields | None, wave1: WaveFields | None):
        n = self.model.n
        if self.grid is None or (wave0 is None and wave1 is None):
            return np.zeros(n), np.zeros(n), None
        from ice_solver.binning import element_cells, share_forces  # noqa: PLC0415

        w0 = wave0 if wave0 is not None else wave1
        w1 = wave1 if wave1 is not None else wave0
        cells = element_cells(self.grid, self.x[:, 0], self.x[:, 1])
        eta0, _ = w0.lookup(cells)
        eta1, _ = w1.lookup(cells)
        force = share_forces(self.grid, self.x[:, 0], self.x[:, 1], self.e.volumes, w1)
        return eta0, eta1, force

    def advance(self, t0: float, t1: float, nsub: int, wave0: WaveFields | None,
                wave1: WaveFields | None) -> IceFields | None:
        self.kept()
        if nsub < 1 or not t1 > t0:
            raise SimulationError(f"lammps ice: bad window {t0}..{t1} s with {nsub} substeps")
        dt = (t1 - t0) / nsub
        if dt > self._limit * (1 + 1e-9):
            raise SimulationError(
                f"lammps ice at t = {t0:.6g} s: substep {dt:.4g} s is above the stability "
                f"limit {self._limit:.4g} s")
        c0 = time.perf_counter()
        eta0, eta1, force = self._cells_eta_force(wave0, wave1)
        self._water = (eta1, force)
        m = self.model
        m.set_inputs(eta0, (eta1 - eta0) / nsub, force)
        if self.stress is not None:
            self._stress_drive(t0, t1)
        ke0 = self._kinetic(self.v)
        c1 = time.perf_counter()
        try:
            m.run(nsub, dt)
        except SimulationError as e:
            raise SimulationError(f"lammps ice between t = {t0:.6g} and {t1:.6g} s: "
                                  f"{e}") from None
        c2 = time.perf_counter()
        x1, v1 = m.positions(), m.velocities()
        c3 = time.perf_counter()
        intact = m.intact_bonds()
        jump = self._check(t0, t1, x1, v1, ke0, intact)
        if jump is not None:  # a pass of an implicit window starts from a save at t0
            self.hold(jump, self._saved is not None and self._saved[3] == t0)
        acc = (v1 - self.v) / (t1 - t0)
        broken = self.intact - intact
        self.x, self.v, self.intact, self.t = x1, v1, intact, t1
        self._record(t1, broken=broken, force_fsd=False)
        c4 = time.perf_counter()
        fields = self._binned(acc) if self.grid is not None else None
        c5 = time.perf_counter()
        # wall time (s) of this window's phases: LAMMPS run, exchange (wave fields -> per-atom
        # inputs -> scatter; gather of x, v), binning, checks and bookkeeping
        # (kept out of series(): a repeated window must reproduce its series bit for bit)
        self.timing.append((t1, c2 - c1, (c1 - c0) + (c3 - c2), c5 - c4, c4 - c3, nsub))
        return fields

    def _kinetic(self, v) -> float:
        return 0.5 * float(np.sum(self.e.masses[:, None] * v * v))

    def _check(self, t0, t1, x, v, ke0, intact):
        """Stop (SimulationError) on lost atoms, a non-finite state, the sea bed, a speed above
        ``max_speed`` or a bond avalanche; returns the message of a kinetic-energy growth
        above ``ke_jump`` (None: none), which a pass of an implicit window holds until it is
        kept (``IceBackend.kept``): the first pass after a cover switch lands far from the
        fixed point."""
        m = self.model
        jump = None
        where = f"lammps ice at t = {t1:.6g} s"
        n = m.natoms()
        if n != m.n:
            raise SimulationError(f"{where}: lost atoms ({m.n - n} of {m.n} elements left the "
                                  f"domain): a blow-up")
        bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise SimulationError(f"{where}: non-finite position or velocity of element {i} "
                                  f"(floe {int(self.e.floe_id[i])}; {int(bad.sum())} elements): "
                                  f"a blow-up")
        if self.grid is not None:
            # the sea bed: an element's bottom below the still-water depth of its cell
            cells = self.grid.cell_of(x[:, 0], x[:, 1])
            depth = np.where(cells >= 0, self.grid.depth.ravel()[np.maximum(cells, 0)], np.inf)
            low = np.flatnonzero(x[:, 2] - 0.5 * self.e.heights < -depth)
            if low.size:
                i = int(low[0])
                raise SimulationError(
                    f"{where}: floe {int(self.e.floe_id[i])} reached the sea bed (element {i} "
                    f"at z = {x[i, 2]:.4g} m, depth {depth[i]:g} m)")
        speed = np.sqrt(np.sum(v * v, axis=1))
        i = int(np.argmax(speed))
        if speed[i] > self.p.max_speed:
            raise SimulationError(f"{where}: element {i} (floe {int(self.e.floe_id[i])}) moves "
                                  f"at {speed[i]:.4g} m/s, above ice.lammps.max_speed = "
                                  f"{self.p.max_speed:g} m/s: a blow-up")
        ke1 = self._kinetic(v)
        # floor: the energy of every element moving at 1 cm/s + 0.1 g window, so a floe
        # released from rest in a long window is no false alarm (with ke_jump = 1000 that
        # allows 3 g window from rest; a blow-up goes far beyond within a few substeps)
        vf = 0.01 + 0.1 * 9.81 * (t1 - t0)
        floor = 0.5 * float(self.e.masses.sum()) * vf * vf
        if ke1 > self.p.ke_jump * (ke0 + floor):
            per_floe = np.bincount(self.e.floe_id, weights=self.e.masses * np.sum(v * v, axis=1),
                                   minlength=self.nfloes)
            jump = (f"{where}: kinetic energy jumped from {ke0:.4g} J to {ke1:.4g} J in one "
                    f"window (factor above ice.lammps.ke_jump = {self.p.ke_jump:g}), most of "
                    f"it in floe {int(np.argmax(per_floe))}: unstable step or blow-up")
        broken = self.intact - intact
        if broken > max(10, self.p.avalanche * self.intact):
            raise SimulationError(f"{where}: {broken} of {self.intact} bonds broke in one window "
                                  f"(more than ice.lammps.avalanche = {self.p.avalanche:g}), "
                                  f"most of the broken ones in floe {self._most_broken()}: a "
                                  f"bond-breaking avalanche")
        return jump

    def _most_broken(self) -> int:
        """The floe with the most broken bonds so far."""
        m = self.model
        now = {tuple(b) for b in np.sort(m.bond_list(), axis=1)}
        lost = [i for i, j in m.pairs if (i, j) not in now]
        return int(np.argmax(np.bincount(self.e.floe_id[lost], minlength=self.nfloes)))

    # ------------------------------------------------------------------------- output
    def _binned(self, acc) -> IceFields:
        """Per-cell fields for the wave side. The extents z_t, z_b are those of the spheres
        (z +- D/2), not of the buoyancy slabs (z +- h/2): the slab heights are fitted to the
        solid's volume per unit height and some exceed D (up to 0.6 m at D = 0.5 m), so their
        min / max per cell put the lid on average 0.11 m (up to 0.48 m) below the solid's
        bottom (10 x 10 x 1 m block, 2.5 m cells), which lengthened the coupled heave period
        and broke its energy budget; the spheres span the solid's box to 1e-4 m. A given
        element set (``elements=``: independent slabs, as in the tests) keeps the slab extents
        unless ``extents="spheres"``."""
        from ice_solver.binning import bin_elements  # noqa: PLC0415

        ext = self.e.diameters if self.extents == "spheres" else self.e.heights
        return bin_elements(self.grid, self.x[:, 0], self.x[:, 1], self.x[:, 2], ext,
                            self.e.volumes, self.v, acc)

    def _append(self, group: str, t: float, **values):
        g = self._rec.setdefault(group, {"t": []})
        g["t"].append(t)
        for k, v in values.items():
            g.setdefault(k, []).append(v)

    def fragments(self, bonds: np.ndarray | None = None) -> np.ndarray:
        """Fragment id of every element: its connected piece of the intact-bond graph."""
        n = self.model.n
        b = self.model.bond_list() if bonds is None else bonds
        g = coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n, n))
        return connected_components(g, directed=False)[1]

    def pieces(self) -> np.ndarray:
        """Sizes (elements) of the connected pieces of the intact-bond graph."""
        return np.bincount(self.fragments())

    def _element_snapshot(self, t: float) -> None:
        """Every element at t (group ``elements``): position, velocity, the force of the
        water (the held fluid force of the last window plus the buoyancy below its eta,
        ``ice_solver.buoyancy``), fragment id and intact bonds."""
        from ice_solver.buoyancy import buoyancy_force  # noqa: PLC0415

        e, (eta, held) = self.e, self._water
        force = np.zeros((self.model.n, 3)) if held is None else np.array(held, dtype=float)
        force[:, 2] += buoyancy_force(self.x[:, 2], e.heights, e.volumes, eta,
                                      self.scene.water.density, self.scene.water.gravity)
        b = self.model.bond_list()
        bonds = np.bincount(b.ravel(), minlength=self.model.n).astype(np.int32)
        self._append("elements", t, position=self.x.copy(), velocity=self.v.copy(),
                     force=force, fragment=self.fragments(b).astype(np.int32), bonds=bonds)
        while self._next_snap <= t + 1e-12:
            self._next_snap += self.scene.output.ice_snapshot_interval

    def _record(self, t, broken=0, force_fsd=False):
        x, e = self.x, self.e
        if self.nfloes <= MAX_FLOE_SERIES:
            w = e.masses
            v = self.v
            nf = self.nfloes
            com = np.stack([np.bincount(e.floe_id, weights=w * x[:, k], minlength=nf)
                            for k in range(3)], axis=1) / self._floe_masses[:, None]
            vel = np.stack([np.bincount(e.floe_id, weights=w * v[:, k], minlength=nf)
                            for k in range(3)], axis=1) / self._floe_masses[:, None]
            ke = 0.5 * np.bincount(e.floe_id, weights=w * np.sum(v * v, axis=1), minlength=nf)
            for i in range(nf):
                self._append(f"floe{i}", t, com=com[i].copy(), com_z=float(com[i, 2]),
                             velocity=vel[i].copy(), kinetic=float(ke[i]))
        self._append("bonds", t, intact=self.intact, broken=int(broken))
        interval = self.scene.time.output_interval
        due = force_fsd or interval <= 0 or t >= self._next_output - 1e-12
        if due:
            if self._pieces is None or broken:
                self._pieces = self.pieces()
            sizes = self._pieces
            hist, _ = np.histogram(sizes, bins=self.bins)
            self._append("floes", t, pieces=len(sizes), largest=int(sizes.max()),
                         histogram=hist.astype(np.int64))
            if interval > 0:
                while self._next_output <= t + 1e-12:
                    self._next_output += interval
        if self._next_snap is not None and t >= self._next_snap - 1e-12:
            self._element_snapshot(t)
        if self.stress is not None:
            s = self.stress
            if t == 0.0:
                sig, eps = 0.0, 0.0
            else:
                sig, eps = self._stress_measure()
            if sig > s["peak"]:
                s["peak"], s["peak_strain"] = sig, eps
            elif s["peak"] > 0 and sig < self.p.stress_test.stop_fraction * s["peak"]:
                s["done"] = True
            self._append(s["kind"], t, stress=sig, strain=eps)

    def series(self):
        out = {}
        for g, cols in self._rec.items():
            out[g] = {k: np.asarray(v) for k, v in cols.items()}
        self._rec = {}
        return out

    def variables(self):
        v = {
            "floe*/com": Var("m", "centre of mass x, y, z (z up from still water)",
                             ("time", "xyz")),
            "floe*/com_z": Var("m", "height of the centre of mass", ("time",)),
            "floe*/velocity": Var("m s-1", "velocity of the centre of mass", ("time", "xyz")),
            "floe*/kinetic": Var("J", "kinetic energy of the floe's elements", ("time",)),
            "bonds/intact": Var("1", "intact bonds", ("time",)),
            "bonds/broken": Var("1", "bonds broken in the window", ("time",)),
            "floes/pieces": Var("1", "connected pieces of the intact-bond graph", ("time",)),
            "floes/largest": Var("1", "elements in the largest piece", ("time",)),
            "floes/histogram": Var("1", "pieces per size bin", ("time", "bin")),
            "floes/bin_edges": Var("1", "edges of the piece-size bins (elements)",
                                   ("bin_edge",)),
            "floes/mass": Var("kg", "floe mass", ("floe",)),
            "floes/equilibrium_z": Var("m", "centre-of-mass height floating at rest",
                                       ("floe",)),
            "floes/heave_stiffness": Var("N m-1", "hydrostatic heave stiffness of the "
                                         "elements' waterplane", ("floe",)),
            "floes/heave_period": Var("s", "natural heave period 2 pi sqrt(M / C)", ("floe",)),
            "elements/position": Var("m", "element centre x, y, z", ("time", "element", "xyz")),
            "elements/velocity": Var("m s-1", "element velocity", ("time", "element", "xyz")),
            "elements/force": Var("N", "force of the water on the element (held fluid force "
                                  "and buoyancy)", ("time", "element", "xyz")),
            "elements/fragment": Var("1", "fragment (connected piece of intact bonds) id",
                                     ("time", "element")),
            "elements/bonds": Var("1", "intact bonds of the element", ("time", "element")),
            "elements/diameter": Var("m", "element diameter", ("element",)),
            "elements/floe": Var("1", "floe the element was built in", ("element",)),
            "timing/run": Var("s", "wall time in LAMMPS run", ("time",)),
            "timing/exchange": Var("s", "wall time exchanging fields with LAMMPS", ("time",)),
            "timing/binning": Var("s", "wall time binning elements to cells", ("time",)),
            "timing/checks": Var("s", "wall time of the blow-up checks", ("time",)),
            "timing/substeps": Var("1", "DEM substeps of the window", ("time",)),
        }
        for kind in ("compression", "tension", "flexure"):
            v[f"{kind}/stress"] = Var("Pa", f"nominal {kind} stress", ("time",))
            v[f"{kind}/strain"] = Var("1", f"nominal {kind} strain", ("time",))
        return v

    def statics(self):
        attrs = {"elements": int(self.model.n), "bonds": int(self.model.nbonds0),
                 "stable_dt": float(self._limit), "dem_dt": float(self.model.dt),
                 "element_mass_min": self.mass_min}
        attrs.update({f"bond/{k}": float(v) for k, v in self.p.bond_constants().items()})
        attrs["bond/sigma_c"] = float(self.p.bond_sigma_c)
        stated = self.p.stated_strength()
        if stated is not None:   # sigma_c derived from the ice's strength
            attrs[f"bond/{stated[0]}"] = float(stated[1])
        data = {"floes/bin_edges": self.bins, "floes/mass": self._floe_masses.copy()}
        if self._next_snap is not None:
            data["elements/diameter"] = np.asarray(self.e.diameters, dtype=float).copy()
            data["elements/floe"] = np.asarray(self.e.floe_id, dtype=np.int32).copy()
        if self.nfloes <= MAX_FLOE_SERIES and self.p.stress_test is None:
            data.update(self._hydrostatics())
        return attrs, data

    def _hydrostatics(self) -> dict[str, np.ndarray]:
        """Still-water hydrostatics of each floe as its elements float (``ice_solver.buoyancy``:
        each element a slab of its height), rigidly shifted in z from the built positions:
        ``floes/equilibrium_z`` (m), the centre-of-mass height where the slabs' buoyancy
        rho_w g sum V f_sub equals the weight; ``floes/heave_stiffness`` (N/m),
        C = rho_w g sum V / h over the slabs that the water line cuts there (the discrete
        waterplane area times rho_w g; the solid's is rho_w g A); ``floes/heave_period`` (s),
        2 pi sqrt(M / C). The slab heights are fitted so that the waterplane and the draft are
        the solid's (``voronoi.element_heights`` with ``waterline``; 10 x 10 x 1 m at
        D = 0.4-0.8 m: waterplane 100.000 m^2, period 1.9005 s; benchmarks/README_ice.md)."""
        from scipy.optimize import brentq  # noqa: PLC0415

        from ice_solver.buoyancy import buoyancy_force  # noqa: PLC0415

        e = self.e
        rho, g = self.scene.water.density, self.scene.water.gravity
        x0 = np.asarray(self.e.positions)
        zeq = np.full(self.nfloes, np.nan)
        stiff = np.full(self.nfloes, np.nan)
        for i in range(self.nfloes):
            sel = e.floe_id == i
            z, h, vol = x0[sel, 2], e.heights[sel], e.volumes[sel]
            w = float(e.masses[sel].sum()) * g
            lo, hi = float(-(z + 0.5 * h).max()), float(-(z - 0.5 * h).min())

            def excess(s):
                return float(buoyancy_force(z + s, h, vol, 0.0, rho, g).sum()) - w
            if not (excess(lo) > 0 > excess(hi)):
                continue  # a floe heavier than water (or empty) has no floating equilibrium
            s = brentq(excess, lo, hi, xtol=1e-10)
            zs = z + s
            cut = (zs - 0.5 * h < 0) & (zs + 0.5 * h > 0)
            stiff[i] = rho * g * float(np.sum(vol[cut] / h[cut]))
            zeq[i] = float(np.sum(e.masses[sel] * zs) / e.masses[sel].sum())
        with np.errstate(invalid="ignore", divide="ignore"):
            period = 2 * np.pi * np.sqrt(self._floe_masses / stiff)
        return {"floes/equilibrium_z": zeq, "floes/heave_stiffness": stiff,
                "floes/heave_period": period}

    def finish(self):
        self.kept()
        attrs = {"bonds_intact": int(self.intact), "bonds_broken": int(self.model.nbonds0
                                                                       - self.intact)}
        if self.stress is not None:
            s = self.stress
            k = s["kind"]
            attrs.update({f"{k}/strength": float(s["peak"]),
                          f"{k}/strength_ratio": float(s["peak"] / self.p.bond_sigma_c),
                          f"{k}/strain_at_peak": float(s["peak_strain"]),
                          f"{k}/bond_sigma_c": float(self.p.bond_sigma_c)})
        tm = np.asarray(self.timing, dtype=np.float64).reshape(-1, 6)
        data = {f"timing/{name}": tm[:, i] for i, name in
                enumerate(("t", "run", "exchange", "binning", "checks", "substeps"))}
        return attrs, data

    def strength(self) -> float:
        """Peak stress (Pa) of the stress test so far."""
        return float(self.stress["peak"]) if self.stress is not None else math.nan

    # ------------------------------------------------------------------------- save/restore
    def save(self):
        self.kept()
        self.model.save()
        self._saved = copy.deepcopy((self.x, self.v, self.intact, self.t, self._rec,
                                     self._pieces, self._next_output, self.stress,
                                     self._next_snap, self._water))

    def restore(self):
        if self._saved is None:
            raise SimulationError("lammps ice: restore() without a save()")
        self.held_stop = None
        self.model.restore()
        (self.x, self.v, self.intact, self.t, self._rec, self._pieces, self._next_output,
         self.stress, self._next_snap, self._water) = copy.deepcopy(self._saved)

    #: the Python side of a checkpoint (the wall-clock ``timing`` rows are not: those of a
    #: restarted run start at the restart)
    _STATE = ("x", "v", "intact", "t", "_pieces", "_next_output", "stress", "_next_snap",
              "_water")

    def get_state(self):
        self.kept()
        out = copy.deepcopy({k: getattr(self, k) for k in self._STATE})
        out["lammps"] = self.model.get_state()
        return out

    def set_state(self, state):
        self.model.set_state(state["lammps"])
        for k in self._STATE:
            setattr(self, k, state[k])
        self._rec, self._saved = {}, None
        self.held_stop = None

    def close(self):
        if self.model is not None:
            self.model.close()
            self.model = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
