"""Rigid floes with six degrees of freedom: the `rigid` ice backend (a test and lightweight
backend).

Each floe of ``scene.ice.floes`` and of an ``[ice.field]`` (shape ``box`` or ``disc``) is a
rigid solid of uniform density:
centre of mass X (m), orientation R (rotation matrix, body -> world), linear momentum P (kg m/s)
and angular momentum L (kg m^2/s, world frame), with the exact inertia tensor of the solid box
(M/12 (w^2 + t^2), M/12 (l^2 + t^2), M/12 (l^2 + w^2)) or disc (M/12 (3 r^2 + t^2) twice,
M r^2 / 2) in its body frame.

Forces (paper section 2c):

- gravity -M g at the centre of mass;
- hydrostatic buoyancy per quadrature point (``ice_solver.buoyancy``): the floe carries a lattice
  of points inside its solid (``nx x ny x layers`` cell centres of the box, or the lattice
  points inside the disc with their volumes scaled so that the total is the exact solid volume),
  each a vertical slab of height thickness / layers; eta at the point is that of the cells its
  footprint covers at the window's start, interpolated linearly in time between ``wave0`` and
  ``wave1``, and the buoyancy is recomputed every substep (holding it over the window pumps
  energy into a heaving floe);
- the wave side's force per cell (wave1, held over the window), shared out to the points whose
  footprint covers the cell by volume (``ice_solver.binning.footprint_shares``).

The points are binned to the cells by their footprints (``binning.bin_elements`` with
``footprint``: the point's plan area as a square around it, shared among the cells it
overlaps), so the fields the wave side reads vary continuously as a floe moves: binned by
their centres, a pancake's dozen points each move 1/12 of its volume from one cell to the next
as they cross a face, which the implicit iteration meets as a jump of its fixed-point map.
- optional damping: force -c_lin M v - c_quad M |v| v and torque -c_lin I omega;
- contact with other floes and with walls at the grid's edges (``ice_solver.contact``: linear
  spring-dashpot of stiffness E h_c with restitution e and Coulomb friction mu, after Cundall &
  Strack 1979; vertical where a floe rides on another, which lets floes raft and stack),
  recomputed every substep from positions and velocities.

Torques are sums of (point - X) x (point force).

Integrator: velocity Verlet (a kick-drift-kick leapfrog, symplectic and second order) for P and
L: half kick, drift of X by P/M and of R by the exact rotation exp(dt [omega]x) with omega taken
at the half rotation (implicit-midpoint-like, second order), forces at the new positions, half
kick. R is re-orthonormalised (polar decomposition) after every window. Velocity-dependent
forces (damping, the contact dashpots and friction) take the momenta predicted at the step's
end, P + dt/2 F with the last force (the modified velocity Verlet of Groot & Warren 1997,
J. Chem. Phys. 107: 4423, lambda = 1/2).

Stable substep (``stable_dt``): ``dt_fraction`` (default 0.02) of the shortest heave natural
period 2 pi sqrt(M / (rho_w g A)) = 2 pi sqrt(rho_i t / (rho_w g)) of the floes. Leapfrog is
stable for omega dt < 2, i.e. dt below 1/pi of the period; 1/50 of it keeps the phase error of a
heave oscillation near 0.07 % ((omega dt)^2 / 24). Pitch and roll of a floe wider than it is thick
have natural periods of the same order or longer. Where floes can touch (two floes, or a wall),
also ``contact_dt_fraction`` (default 0.05) of the shortest contact period 2 pi sqrt(m_c / (E t))
(``contact.contact_period``): a collision then takes about ten substeps or more.

Stops (SimulationError naming the floe, the time and the cause): a non-finite state, a speed
above ``MAX_SPEED``, a floe reaching the sea bed or leaving the grid, a contact deeper than
``max_overlap`` of the thickness (floes driven through each other, sideways or from above,
faster than the soft contact holds them), a window whose kinetic energy grows by more than
``ke_jump``.
In implicit coupling a pass may be replaced (``restore``) before the coordinator accepts it:
the kinetic-energy check of such a pass stops the run only once the pass is kept (at the next
``save``, ``advance``, checkpoint or ``finish``), since a first pass that lands far from the
window's fixed point (a cell newly covered, its lid taking the ice's velocity) is part of the
iteration, not a state of the run.
Floes that overlap each other or a wall at t = 0 are refused (ConfigError).

Periodic ice (``periodic = ["y"]``, over a wave domain periodic across y): the quadrature
points' y is mapped into the grid's period (``contact.wrap``) before their cell is looked up
(eta, the wave force, the binned IceFields), so a floe straddling the edge covers cells at
both sides; the "leaving the grid" stop does not apply across y; contacts act through the
minimum image (``contact``); the centres' y is wrapped into the period after each window
(and at t = 0), so the series' com and the outlines show the wrapped centre (an outline
then may reach past the grid's edge). Floes overlapping across the edge at t = 0 are refused.

At t = 0 each floe floats at the solid-ice draft t rho_i / rho_w in still water, raised by
``offset_z``, with orientation yaw about z and its initial ``velocity``.

Kept in one module (about 650 lines): one object, the floes' state with its integrator, forces,
checks and series; the scene keys are in ``rigid_params``, the contact model in ``contact``.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from coupler.backend import IceBackend
from coupler.cf import Var
from coupler.errors import ConfigError, SimulationError
from coupler.fields import Grid, IceFields

from . import contact, shapes
from .contact import cross as _cross
from .binning import bin_elements, footprint_shares
from .buoyancy import heave_period
from .rigid_kernels import floe_loads, rotate
from .rigid_params import RigidParams, _mass_inertia, plan_points

#: footprint shares below this fraction of a point's footprint are left out (the rest
#: renormalised): a floe whose edge lies on a cell face would otherwise touch a ring of cells
#: with slivers as it drifts by round-off, and the implicit coupling would carry them
SLIVER = 1e-3

#: floe speed (m/s) above which a run is declared blown up
MAX_SPEED = 100.0


def _rotz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotations(phi: np.ndarray) -> np.ndarray:
    """Rotation matrices exp([phi]x) (Rodrigues), phi (n, 3) rad -> (n, 3, 3):
    cos(th) I + sin(th)/th [phi]x + (1 - cos(th))/th^2 phi phi^T, th = |phi|."""
    th2 = np.einsum("ni,ni->n", phi, phi)
    th = np.sqrt(th2)
    small = th < 1e-6
    ths = np.where(small, 1.0, th)
    c = np.where(small, 1.0 - 0.5 * th2, np.cos(ths))
    a = np.where(small, 1.0 - th2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ths)) / (ths * ths))
    out = b[:, None, None] * phi[:, :, None] * phi[:, None, :]
    ap = a[:, None] * phi
    out[:, 0, 0] += c
    out[:, 1, 1] += c
    out[:, 2, 2] += c
    out[:, 0, 1] -= ap[:, 2]
    out[:, 1, 0] += ap[:, 2]
    out[:, 0, 2] += ap[:, 1]
    out[:, 2, 0] -= ap[:, 1]
    out[:, 1, 2] -= ap[:, 0]
    out[:, 2, 1] += ap[:, 0]
    return out


class RigidIce(IceBackend):
    """Rigid box and disc floes, 6 DOF (test/lightweight backend): see the module docstring."""

    def __init__(self, scene):
        super().__init__(scene)
        self.p: RigidParams = scene.ice.params
        self.rho_w = scene.water.density
        self.g = scene.water.gravity
        self.grid: Grid | None = None
        self._t_sub = 0.0  # time of the substep being computed (s), for error messages

    # --------------------------------------------------------------------------- construction
    def _build_floe(self, f):
        rho_i = f.density or self.scene.ice.density
        t = f.thickness
        m = self.p.layers
        zs = -0.5 * t + (np.arange(m) + 0.5) * t / m
        mass, inertia, area = _mass_inertia(f, rho_i)
        if f.shape == "box":
            lx, ly = f.length, f.width
            plan = 0.5 * np.array([[-lx, -ly], [lx, -ly], [lx, ly], [-lx, ly]])
        else:
            plan = np.zeros((4, 2))
        gx, gy = plan_points(self.p, self.grid, f)
        npl = gx.size
        rb = np.column_stack([np.repeat(gx, m), np.repeat(gy, m), np.tile(zs, npl)])
        draft = t * rho_i / self.rho_w
        com = np.array([f.center[0], f.center[1], -draft + 0.5 * t + f.offset_z])
        vol = area * t
        return dict(mass=mass, volume=vol, inertia=inertia, area=area, rb=rb,
                    pvol=np.full(rb.shape[0], vol / rb.shape[0]), ph=np.full(rb.shape[0], t / m),
                    com=com, R=_rotz(f.yaw), P=mass * np.asarray(f.velocity, dtype=np.float64),
                    plan=plan)

    def initialize(self, grid: Grid | None) -> IceFields | None:
        from .floes import scene_floes  # noqa: PLC0415  (the [ice.field] builders)

        self.grid = grid
        named = scene_floes(self.scene)
        if not named:
            raise self.scene.error("ice.floes", "the rigid ice backend needs floes", None,
                                   "at least one [[ice.floes]] table or an [ice.field] table")
        self.names = [name for name, _ in named]
        specs = [f for _, f in named]
        floes = [self._build_floe(f) for f in specs]
        self.nf = len(floes)
        self.mass = np.array([fl["mass"] for fl in floes])
        self.volume = np.array([fl["volume"] for fl in floes])
        self.inertia = np.array([fl["inertia"] for fl in floes])
        self.area = np.array([fl["area"] for fl in floes])
        self.thickness = np.array([f.thickness for f in specs])
        self.density = np.array([f.density or self.scene.ice.density for f in specs])
        self.owner = np.concatenate([np.full(fl["rb"].shape[0], i) for i, fl in enumerate(floes)])
        self.rb = np.concatenate([fl["rb"] for fl in floes])
        self.pvol = np.concatenate([fl["pvol"] for fl in floes])
        self.ph = np.concatenate([fl["ph"] for fl in floes])
        self._starts = np.concatenate([[0], np.cumsum([fl["rb"].shape[0] for fl in floes])])
        self._zeros = np.zeros(self.rb.shape[0])
        self.depth = self.scene.grid.depth if self.scene.grid is not None else math.inf
        p = self.p
        walls = contact.wall_positions(self.scene.grid, p.walls) if p.walls else {}
        self.periods = p.periods(grid if grid is not None else self.scene.grid) \
            if p.periodic else []
        self._axes = tuple(axis for axis, _, _ in self.periods)  # footprints wrap along these
        self._bounds = np.zeros(8) if grid is None else np.array(
            [grid.x0, grid.dx, grid.nx, 0 in self._axes, grid.y0, grid.dy, grid.ny,
             1 in self._axes], dtype=np.float64)
        self._check_period(specs)
        self.contacts = contact.Contacts(
            np.array([fl["plan"] for fl in floes]), [f.shape == "disc" for f in specs],
            [f.radius or 0.0 for f in specs], [f.half_extent() for f in specs],
            self.thickness, self.mass, walls=walls, modulus=p.contact_modulus,
            restitution=p.restitution, friction=p.friction, max_overlap=p.max_overlap,
            names=self.names, periods=self.periods)
        self._limit = self.p.stable_dt(self.scene)
        self.state = {
            "X": np.array([fl["com"] for fl in floes]),
            "R": np.array([fl["R"] for fl in floes]),
            "P": np.array([fl["P"] for fl in floes]),
            "L": np.zeros((self.nf, 3)),
            "F": np.zeros((self.nf, 3)),
            "T": np.zeros((self.nf, 3)),
            "t": 0.0,
        }
        self._wrap_centres(self.state["X"])
        self._check_start()
        self._rows: list[tuple] = []
        self._saved = None
        self._outline_setup(specs)
        s = self.state
        s["F"], s["T"] = self._forces(s["X"], s["R"], s["P"], s["L"], None, 0.0,
                                      np.zeros((self.rb.shape[0], 3)))
        self._record()
        return self._fields() if grid is not None else None

    def _check_period(self, specs):
        """Refuse a period shorter than 2 (r_1 + r_2), r_1, r_2 the two largest bounding radii
        (m): a pair could then touch through two images at once (``contact`` needs one)."""
        if not self.periods:
            return
        r = sorted((f.half_extent() for f in specs), reverse=True)
        reach = 2.0 * (r[0] + (r[1] if len(r) > 1 else r[0]))
        for axis, _, length in self.periods:
            if length < reach:
                raise ConfigError(
                    f"period {length:g} m along {'xy'[axis]} is shorter than twice the two "
                    f"largest floes' bounding radii", file=self.scene.file,
                    key="ice.rigid.periodic", value=self.p.periodic,
                    expected=f"a grid at least {reach:g} m long along {'xy'[axis]}")

    def _wrap(self, pts):
        """Plan points (n, >= 2) m with their coordinate on each periodic axis mapped into the
        period (``contact.wrap_points``)."""
        return contact.wrap_points(pts, self.periods)

    def _wrap_centres(self, X):
        """Wrap the centres X (nf, 3) m into the period in place (the state stays consistent:
        positions enter only through the wrapped points and the minimum image)."""
        X[...] = self._wrap(X)

    def _check_start(self):
        """Refuse floes that overlap each other (across a periodic edge too: the contacts'
        minimum image) or a wall at t = 0 (ConfigError naming them)."""
        if not self.contacts.active:
            return
        s = self.state
        a, b, _, dep, *_ = self.contacts.geometry(s["X"], s["R"])
        if len(a) == 0:
            return
        k = int(np.argmax(dep))
        fb = int(b[k])
        if a[k] < 0:
            wall = self.contacts.walls[-1 - int(a[k])][0]
            msg = f"floe {self.names[fb]} crosses the wall {wall} at start"
        else:
            msg = f"floes {self.names[int(a[k])]} and {self.names[fb]} overlap at start"
        raise ConfigError(msg, file=self.scene.file, key=self.names[fb],
                          value=f"{dep[k]:.4g} m deep",
                          expected="floes apart from each other and inside the walls")

    def _outline_setup(self, specs):
        """Body-frame outline of each floe for the ice snapshots: its plan polygon
        (``shapes.local_polygon``) at the bottom and at the top face."""
        interval = self.scene.output.ice_snapshot_interval
        self._next_snap = 0.0 if interval > 0 else None
        rings, owner, face = [], [], []
        for i, f in enumerate(specs):
            poly = shapes.local_polygon(f)
            for side, z in ((0, -0.5 * f.thickness), (1, 0.5 * f.thickness)):
                rings.append(np.column_stack([poly, np.full(len(poly), z)]))
                owner.append(np.full(len(poly), i, dtype=np.int32))
                face.append(np.full(len(poly), side, dtype=np.int8))
        self._outline = np.concatenate(rings)
        self._outline_floe = np.concatenate(owner)
        self._outline_face = np.concatenate(face)

    def _outline_world(self, X, R) -> np.ndarray | None:
        """The outline vertices (n, 3) in the world at a snapshot time, else None."""
        if self._next_snap is None or self.state["t"] < self._next_snap - 1e-12:
            return None
        while self._next_snap <= self.state["t"] + 1e-12:
            self._next_snap += self.scene.output.ice_snapshot_interval
        o = self._outline_floe
        return X[o] + np.einsum("nij,nj->ni", R[o], self._outline)

    # --------------------------------------------------------------------------- mechanics
    def _omega(self, R, L):
        """Angular velocity (rad/s), world frame: R I_b^-1 R^T L."""
        lb = np.einsum("nji,nj->ni", R, L)
        return np.einsum("nij,nj->ni", R, lb / self.inertia)

    def _points(self, X, R):
        r = np.einsum("nij,nj->ni", R[self.owner], self.rb)
        return r, X[self.owner] + r

    def _eta_table(self, wave0, wave1, pairs):
        """(eta0, eta1 - eta0) at each point for one window: the footprint-weighted eta of the
        cells it covers (``pairs`` of ``binning.footprint_shares`` at the window's start);
        cells the wave side did not send are at still water."""
        if self.grid is None or (wave0 is None and wave1 is None):
            return None
        ref = wave1 if wave1 is not None else wave0
        cells = np.asarray(ref.cells, dtype=np.int64)
        if cells.size == 0:
            return None
        e1 = ref.lookup(cells)[0]
        e0 = e1
        if wave0 is not None and wave1 is not None and wave0.cells.size:
            # cells that wave0 lacks (the covered set grew) keep eta of wave1
            pos = np.minimum(np.searchsorted(wave0.cells, cells), wave0.cells.size - 1)
            hit = wave0.cells[pos] == cells
            e0 = np.where(hit, np.asarray(wave0.eta)[pos], e1)
        elem, pc, frac, _ = pairs
        pos = np.minimum(np.searchsorted(cells, pc), cells.size - 1)
        hit = cells[pos] == pc
        n = self.rb.shape[0]
        return tuple(np.bincount(elem, weights=np.where(hit, e[pos], 0.0) * frac, minlength=n)
                     for e in (e0, e1 - e0))

    def _cells(self, pts):
        """Flat cell of each point (its coordinates on periodic axes wrapped into the period);
        a point outside the grid stops the run naming the floe."""
        pts = self._wrap(pts)
        cells = self.grid.cell_of(pts[:, 0], pts[:, 1])
        bad = np.flatnonzero(cells < 0)
        if bad.size:
            e = int(bad[0])
            if not np.all(np.isfinite(pts[e])):
                raise SimulationError(
                    f"rigid ice at t = {self._t_sub:.6g} s: floe {int(self.owner[e])} state is "
                    f"not finite (blow-up; substep too large or forces not finite?)")
            i = int(self.owner[e])
            beyond = [name for name, axis, sign, pos in self.contacts.walls
                      if sign * (pts[e, axis] - pos) > 0]
            how = (f"({self.names[i]}) was pushed through the wall {beyond[0]}" if beyond
                   else "left the fluid grid")
            raise SimulationError(
                f"rigid ice at t = {self._t_sub:.6g} s: floe {i} {how} (quadrature point {e} "
                f"at x = {pts[e, 0]:.6g} m, y = {pts[e, 1]:.6g} m)")
        return cells

    def _forces(self, X, R, P, L, table, s, fwave, moment=None, dt=0.0):
        """Total force (N) and torque (N m) on each floe at the window fraction s, (nf, 3),
        contacts included (``dt``: the substep, s, that weights their dissipated power).

        ``moment`` (Np,): sum over the cells a point's footprint covers of its share of the
        cell's horizontal wave force times the cell centre's arm, x_c F_y - y_c F_x (N m, about
        the origin, the centre taken next to the point on a periodic axis; at the window's
        start). The yaw torque of the wave's horizontal force acts at the cells' centres
        instead of the point: that force is the pressure on the cell's own faces
        (``objects.cell_forces``), which do not turn with the floe. At the points, the large
        opposing still-water side pressures (0.5 rho g d^2 per metre of each face, summing to
        zero) have a moment arm that turns with the floe, a yaw torque
        ~ psi sum |x_edge| |F_side| along the yaw psi (no yaw restoring balances it): the free
        floe of single_floe_waves would yaw up exponentially, e-folding in 1.5 s
        (benchmarks/README_single_floe.md "Drift")."""
        # the points' wave force and buoyancy (eta linear in time between wave0 and wave1,
        # ``_eta_table``), summed per floe (``rigid_kernels.floe_loads``); with eta, a point
        # off the grid stops the run (``_cells`` names it)
        F, T = np.empty((self.nf, 3)), np.empty((self.nf, 3))
        e0, de = table if table is not None else (self._zeros, self._zeros)
        bad = floe_loads(X, R, self._starts, self.rb, self.ph, self.pvol, e0, de, s, fwave,
                         self._zeros if moment is None else moment, moment is not None,
                         self.rho_w * self.g, self._bounds, table is not None, F, T)
        if bad >= 0:
            self._cells(self._points(X, R)[1])
        F[:, 2] -= self.mass * self.g
        cl, cq = self.p.damping_linear, self.p.damping_quadratic
        if cl or cq:
            v = P / self.mass[:, None]
            F -= (cl + cq * np.linalg.norm(v, axis=1))[:, None] * self.mass[:, None] * v
            if cl:
                w = self._omega(R, L)
                lb = np.einsum("nji,nj->ni", R, w) * self.inertia
                T -= cl * np.einsum("nij,nj->ni", R, lb)
        if self.contacts.active:
            fc, tc = self.contacts.forces(X, R, P / self.mass[:, None], self._omega(R, L),
                                          self._t_sub, dt)
            F += fc
            T += tc
        return F, T

    def _wave_forces(self, pts, pairs, wave1):
        """The wave force (N, (Np, 3)) on each point and its yaw moment about the origin at the
        cells' centres (N m, (Np,), ``_forces``) from the cells of ``pairs``
        (``binning.footprint_shares``, at the window's start)."""
        elem, cells, _, share = pairs
        fc = wave1.lookup(cells)[1] * share[:, None]
        n = pts.shape[0]
        fwave = np.stack([np.bincount(elem, weights=fc[:, k], minlength=n) for k in range(3)],
                         axis=1)
        xc, yc = self.grid.centres(cells)
        for axis, _, length in self.periods:  # the centre next to the point, not its image
            c = xc if axis == 0 else yc
            c += length * np.round((pts[elem, axis] - c) / length)
        moment = np.bincount(elem, weights=xc * fc[:, 1] - yc * fc[:, 0], minlength=n)
        return fwave, moment

    def stable_dt(self) -> float:
        return float(self._limit)

    def advance(self, t0, t1, nsub, wave0, wave1):
        self.kept()
        if nsub < 1 or not t1 > t0:
            raise SimulationError(f"rigid ice: bad window [{t0}, {t1}] s with {nsub} substeps")
        s = self.state
        X, R, P, L = s["X"].copy(), s["R"].copy(), s["P"].copy(), s["L"].copy()
        window = t1 - t0
        dt = window / nsub
        if dt > self._limit * (1 + 1e-9):
            raise SimulationError(f"rigid ice at t = {t0:.6g} s: substep {dt:.4g} s is above "
                                  f"the stability limit {self._limit:.4g} s")
        ke0 = self._kinetic(P, R, L)
        self.contacts.stats.dissipated = 0.0
        self.contacts.stats.onsets = 0
        m = self.mass[:, None]
        fwave, moment, pairs = np.zeros((self.rb.shape[0], 3)), None, None
        if self.grid is not None:
            _, pts = self._points(X, R)
            self._cells(pts)  # stops the run on a point off the grid
            wp = self._wrap(pts)
            pairs = footprint_shares(self.grid, wp[:, 0], wp[:, 1], self.pvol, self.ph,
                                     self._axes, SLIVER)
            if wave1 is not None:
                fwave, moment = self._wave_forces(pts, pairs, wave1)
        table = self._eta_table(wave0, wave1, pairs)
        self._t_sub = t0
        F, T = self._forces(X, R, P, L, table, 0.0, fwave, moment)
        for n in range(nsub):
            frac = (n + 1) / nsub
            self._t_sub = t0 + frac * window
            P += 0.5 * dt * F
            L += 0.5 * dt * T
            X += dt * P / m
            Rn = np.empty_like(R)
            rotate(R, L, self.inertia, dt, Rn)  # exp(dt [omega_h]x) R (``rotate``)
            R = Rn
            # velocity-dependent forces see the momenta predicted at the step's end from the
            # last forces (P + dt/2 F), not the half-step ones
            F, T = self._forces(X, R, P + 0.5 * dt * F, L + 0.5 * dt * T, table, frac, fwave,
                                moment, dt)
            P += 0.5 * dt * F
            L += 0.5 * dt * T
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
        self._wrap_centres(X)
        jump = self._check(t0, t1, X, R, P, L, ke0)
        if jump is not None:  # a pass of an implicit window starts from a save at t0
            self.hold(jump, self._saved is not None and self._saved_state["t"] == t0)
        self.state = {"X": X, "R": R, "P": P, "L": L, "F": F, "T": T, "t": t1}
        self._record()
        return self._fields() if self.grid is not None else None

    def _kinetic(self, P, R, L) -> np.ndarray:
        """Kinetic energy (J) of each floe: P^2 / 2M + omega . L / 2."""
        return 0.5 * (np.einsum("ni,ni->n", P, P) / self.mass
                      + np.einsum("ni,ni->n", self._omega(R, L), L))

    def _check(self, t0, t, X, R, P, L, ke0):
        """Stop (SimulationError) on a non-finite state, a speed above ``MAX_SPEED`` or a floe
        at the sea bed; returns the message of a kinetic-energy growth above ``ke_jump``
        (None: none), which ``advance`` raises or keeps for when the pass is kept."""
        v = np.linalg.norm(P / self.mass[:, None], axis=1)
        bad = ~(np.all(np.isfinite(X), axis=1) & np.all(np.isfinite(P), axis=1)
                & np.all(np.isfinite(L), axis=1))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise SimulationError(f"rigid ice at t = {t:.6g} s: floe {i} state is not finite "
                                  f"(blow-up; substep too large or forces not finite?)")
        fast = np.flatnonzero(v > MAX_SPEED)
        if fast.size:
            i = int(fast[0])
            raise SimulationError(f"rigid ice at t = {t:.6g} s: floe {i} speed {v[i]:.4g} m/s "
                                  f"exceeds {MAX_SPEED:g} m/s (blow-up)")
        _, pts = self._points(X, R)
        low = np.flatnonzero(pts[:, 2] < -self.depth)
        if low.size:
            i = int(self.owner[low[0]])
            raise SimulationError(f"rigid ice at t = {t:.6g} s: floe {i} reached the sea bed "
                                  f"(z = {pts[low[0], 2]:.4g} m below the depth "
                                  f"{self.depth:g} m)")
        # energy growth: a floor of every floe at 1 cm/s + 0.1 g window keeps a release from
        # rest in a long window from being a false alarm
        ke1 = self._kinetic(P, R, L)
        vf = 0.01 + 0.1 * self.g * (t - t0)
        floor = 0.5 * float(self.mass.sum()) * vf * vf
        if ke1.sum() > self.p.ke_jump * (ke0.sum() + floor):
            i = int(np.argmax(ke1 - ke0))
            return (f"rigid ice at t = {t:.6g} s: floe {i} ({self.names[i]}) kinetic energy "
                    f"rose from {ke0[i]:.4g} J to {ke1[i]:.4g} J in one window (all floes: "
                    f"{ke0.sum():.4g} -> {ke1.sum():.4g} J, more than ice.rigid.ke_jump = "
                    f"{self.p.ke_jump:g} times): unstable substep or blow-up")
        return None

    # --------------------------------------------------------------------------- output
    def _fields(self) -> IceFields:
        s = self.state
        r, pts = self._points(s["X"], s["R"])
        w = self._omega(s["R"], s["L"])
        v = s["P"] / self.mass[:, None]
        a = s["F"] / self.mass[:, None]
        # angular acceleration from Euler's equations in the world frame: I alpha = T - w x (I w)
        Rb = s["R"]
        iw = np.einsum("nij,nj->ni", Rb, np.einsum("nji,nj->ni", Rb, w) * self.inertia)
        rhs = s["T"] - _cross(w, iw)
        alpha = np.einsum("nij,nj->ni", Rb, np.einsum("nji,nj->ni", Rb, rhs) / self.inertia)
        o = self.owner
        vp = v[o] + _cross(w[o], r)
        ap = a[o] + _cross(alpha[o], r) + _cross(w[o], _cross(w[o], r))
        pts = self._wrap(pts)
        return bin_elements(self.grid, pts[:, 0], pts[:, 1], pts[:, 2], self.ph, self.pvol,
                            vp, ap, footprint=True, periodic=self._axes, tiny=SLIVER)

    def _record(self):
        s = self.state
        R = s["R"]
        roll = np.degrees(np.arctan2(R[:, 2, 1], R[:, 2, 2]))
        pitch = np.degrees(-np.arcsin(np.clip(R[:, 2, 0], -1.0, 1.0)))
        yaw = np.degrees(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
        st = self.contacts.stats
        self._rows.append((s["t"], s["X"].copy(), s["P"] / self.mass[:, None],
                           np.column_stack([roll, pitch, yaw]), self._omega(R, s["L"]),
                           st.count, st.dissipated, st.onsets,
                           self._outline_world(s["X"], R)))

    def series(self):
        """Per floe group ``floe<i>``: t (s), com (n, 3) m, com_z (n,) m (the centre of mass's
        height, z up from still water), velocity (n, 3) m/s,
        euler (n, 3) degrees (roll, pitch, yaw; z-y-x convention), angular_velocity (n, 3)
        rad/s; where floes can touch, group ``contacts``: t (s), count (n,) (contacts at the
        window's end), dissipated (n,) J (the work of the contact dashpots and friction over
        the window, summed per substep), onsets (n,) (contacts begun in the window, per
        substep). One row per window end (and t = 0 after ``initialize``)."""
        if not self._rows:
            return {}
        t = np.array([row[0] for row in self._rows])
        out = {}
        for i in range(self.nf):
            com = np.array([row[1][i] for row in self._rows])
            out[f"floe{i}"] = {
                "t": t.copy(), "com": com, "com_z": com[:, 2].copy(),
                "velocity": np.array([row[2][i] for row in self._rows]),
                "euler": np.array([row[3][i] for row in self._rows]),
                "angular_velocity": np.array([row[4][i] for row in self._rows]),
            }
        if self.contacts.active:
            out["contacts"] = {"t": t.copy(),
                               "count": np.array([row[5] for row in self._rows], np.int64),
                               "dissipated": np.array([row[6] for row in self._rows]),
                               "onsets": np.array([row[7] for row in self._rows], np.int64)}

        snaps = [(row[0], row[8]) for row in self._rows if row[8] is not None]
        if snaps:
            out["outlines"] = {"t": np.array([a for a, _ in snaps]),
                               "position": np.stack([b for _, b in snaps])}
        self._rows = []
        self._saved = 0 if self._saved is not None else None
        return out

    def variables(self):
        return {
            "floe*/com": Var("m", "centre of mass x, y, z (z up from still water)",
                             ("time", "xyz")),
            "floe*/com_z": Var("m", "height of the centre of mass", ("time",)),
            "floe*/velocity": Var("m s-1", "velocity of the centre of mass", ("time", "xyz")),
            "floe*/euler": Var("degree", "roll, pitch, yaw (z-y-x convention)",
                               ("time", "angle")),
            "floe*/angular_velocity": Var("rad s-1", "angular velocity", ("time", "xyz")),
            "contacts/count": Var("1", "floe-floe and floe-wall contacts at the window's end",
                                  ("time",)),
            "contacts/dissipated": Var("J", "work of the contact dashpots and friction over "
                                       "the window", ("time",)),
            "contacts/onsets": Var("1", "contacts begun in the window", ("time",)),
            "outlines/position": Var("m", "floe outline vertex x, y, z",
                                     ("time", "vertex", "xyz")),
            "outlines/floe": Var("1", "floe of the outline vertex", ("vertex",)),
            "outlines/face": Var("1", "face of the outline vertex: 0 bottom, 1 top",
                                 ("vertex",)),
            "floes/mass": Var("kg", "floe mass", ("floe",)),
            "floes/volume": Var("m3", "floe volume", ("floe",)),
            "floes/inertia": Var("kg m2", "principal moments of inertia", ("floe", "xyz")),
            "floes/heave_period": Var("s", "natural heave period 2 pi sqrt(M / (rho_w g A))",
                                      ("floe",)),
            "floes/equilibrium_z": Var("m", "centre-of-mass height floating at rest",
                                       ("floe",)),
            "floes/heave_stiffness": Var("N m-1", "hydrostatic heave stiffness rho_w g A",
                                         ("floe",)),
        }

    def statics(self):
        attrs = {"floes": self.nf, "quadrature_points": int(self.rb.shape[0])}
        data = {} if self._next_snap is None else {"outlines/floe": self._outline_floe.copy(),
                                                   "outlines/face": self._outline_face.copy()}
        data |= {"floes/mass": self.mass.copy(), "floes/volume": self.volume.copy(),
                "floes/inertia": self.inertia.copy(),
                "floes/heave_period": np.array([
                    heave_period(t, rho, self.rho_w, self.g)
                    for t, rho in zip(self.thickness, self.density)]),
                "floes/equilibrium_z": self._equilibrium_z(),
                "floes/heave_stiffness": self.rho_w * self.g * self.area}
        return attrs, data

    def _equilibrium_z(self) -> np.ndarray:
        """Centre-of-mass height (m) of each floe floating level in still water: -d + t / 2,
        d = t rho_i / rho_w the solid's draft (the quadrature slabs stack without gaps, so they
        displace the solid's volume and this is their equilibrium too); nan for a floe
        heavier than water."""
        return np.where(self.density < self.rho_w,
                        -self.thickness * self.density / self.rho_w + 0.5 * self.thickness,
                        math.nan)

    def finish(self):
        self.kept()
        return super().finish()

    def save(self):
        self.kept()
        self._saved_state = copy.deepcopy(self.state)
        self._saved_pairs = self.contacts.pairs.copy()
        self._saved = len(self._rows)
        self._saved_snap = self._next_snap

    def get_state(self):
        self.kept()
        c = self.contacts
        st = c.stats
        return {"bodies": self.state, "next_snap": self._next_snap, "pairs": c.pairs,
                "verlet": (c._built, c._cand),
                "stats": (st.count, st.dissipated, st.onsets)}

    def set_state(self, state):
        self.state = state["bodies"]
        self._next_snap = state["next_snap"]
        c = self.contacts
        c.pairs = state["pairs"]
        c._built, c._cand = state["verlet"]
        c.stats.count, c.stats.dissipated, c.stats.onsets = state["stats"]
        self._rows, self._saved = [], None
        self.held_stop = None

    def restore(self):
        if self._saved is None:
            raise SimulationError("rigid ice: restore without a previous save")
        self.held_stop = None
        self.state = copy.deepcopy(self._saved_state)
        self.contacts.reset()
        self.contacts.pairs = self._saved_pairs.copy()
        del self._rows[self._saved:]
        self._next_snap = self._saved_snap
