"""The `nonhydrostatic` wave component on several MPI ranks (``wave.nonhydrostatic.ranks``).

The coordinator starts the component behind ``mpiexec -n ranks`` (the mpich wheel's Hydra,
``MpiLauncher``) and sees one wave component: rank 0 serves it with ``DistributedWaves``, the
serial backend whose model (``RootModel``) holds the whole domain's grid, bed and scalars but
no 3-D field. Each rank steps its slab of the scene's model (``slabs.SlabModel``, the pressure
over the ranks on PETSc, ``distributed``) and keeps its state between windows (``Rank``);
rank 0 hands every rank the same commands (a window, the step size, the records, a save or
restore, a checkpoint's state), and gathers or reduces only their results: the gauges' and
energies' sums, the surface of the cells exchanged, the snapshots asked for, and the whole
state at a checkpoint (in the serial ``Model.get_state`` form, scattered back on restart).
With ice the lid's source (the whole domain's, ``objects.IceLid``) goes to every rank, cut to
its columns (``SlabSource``), and the lid's per-column fields come back after each window
(``RootLid``: what the fields handed to the ice side are made of).
A follower waits for the next window by polling (``POLL_S``), not spinning in MPI, so the
ranks leave the cores to the ice component while the coordinator is elsewhere.
"""
from __future__ import annotations

import copy
import importlib.metadata
import sys
import time
import traceback
from types import SimpleNamespace

import numpy as np

from . import diagnostics, kernels_records
from .backend import NonhydrostaticWaves, model_from_scene
from .grid import NG
from .slabs import SlabModel

#: seconds between a follower's looks for rank 0's next command
POLL_S = 0.002
_TAG = 12


def mpiexec_path() -> str:
    """Hydra's mpiexec of the mpich wheel (the MPI that mpi4py runs on)."""
    for f in importlib.metadata.files("mpich") or []:
        if str(f).endswith(("bin/mpiexec.hydra", "bin/mpiexec")):
            return str(f.locate())
    raise RuntimeError("the mpich wheel has no mpiexec (pip install -e '.[mpi]')")


def _slab(scene, comm) -> SlabModel:
    return model_from_scene(scene, make=lambda g, h, **kw: SlabModel(comm, g, h, **kw))


def _x_concat(parts, axis=-1):
    return None if parts is None else np.concatenate(parts, axis=axis)


def _whole(parts):
    """The whole domain's ghost-padded array (..., ny + 2 NG, nx + 2 NG) from the slabs'
    (rank order): each slab's interior columns, the outer ghosts of the first and last."""
    last = len(parts) - 1
    return np.concatenate([p[..., (0 if r == 0 else NG):(p.shape[-1] if r == last else
                                                          p.shape[-1] - NG)]
                           for r, p in enumerate(parts)], axis=-1)


class Rank:
    """One rank's part of the component: its slab, the slab's share of the records
    (gauge corners and energy-region masks cut to its columns) and the states saved for
    a repeated window. Every rank runs the same ``OPS`` in the same order (rank 0 names
    them, ``DistributedWaves._call``); the results are reduced or gathered to rank 0."""

    def __init__(self, scene, comm):
        self.comm = comm
        self.slab = slab = _slab(scene, comm)
        p = scene.wave.params
        whole = diagnostics.Gauges(SimpleNamespace(grid=slab.global_grid), p.gauges)
        cols = whole.cols - slab.i0
        self.gauges = whole
        self.gauges.cols = np.ascontiguousarray(np.clip(cols, 0, slab.grid.nx - 1))
        self.gauges.weights = np.where((cols >= 0) & (cols < slab.grid.nx), whole.weights, 0.0)
        self.energy = diagnostics.Energy(slab, [list(r) for r in p.energy_regions])
        self.saved = None

    def window(self, t0, t1):
        s = self.slab
        s.t = t0
        if s.lid is not None:
            s.lid.impulse[...] = 0.0
        s.advance_to(t1)

    def set_lid(self, source, roughness):
        """The lid of the whole domain's ``source`` (or None) on the slab."""
        self.slab.set_lid(None if source is None else SlabSource(source, *self.slab.slabs[
            self.comm.Get_rank()]), roughness)

    def set_source(self, source):
        """The slab lid's source replaced without taking it (a restored checkpoint's)."""
        self.slab.lid.source = None if source is None else SlabSource(
            source, *self.slab.slabs[self.comm.Get_rank()])

    def lid_fields(self):
        """The lid's per-column fields of the whole domain (``RootLid``), gathered."""
        s = self.slab
        lid = s.lid
        mine = {"mask": lid.mask, "zb": lid.zb, "head": lid.head, "w": lid.w,
                "impulse": lid.impulse, "drag_stress": lid.drag_stress,
                "top_pressure": lid.top_pressure(s.p_dt), "D": s.D[s.grid.interior]}
        got = self.comm.gather((mine, lid.drag_work), root=0)
        if got is None:
            return None
        out = {k: np.concatenate([p[0][k] for p in got], axis=1) for k in mine}
        return out, float(sum(p[1] for p in got))

    def propose_dt(self):
        return self.slab.propose_dt()

    def sample_gauges(self):
        """The sums of the slab's gauge corners (eta, u, v, w, p), reduced over the ranks."""
        g, s = self.gauges, self.slab
        out = np.zeros((5, len(g.points)))
        if len(g.points):
            P = g._none if s.hydrostatic else s.pressure()
            kernels_records.gauges(s.D, s.h, s.U, s.V, s.W, P, g.rows, g.cols, g.weights, g._z,
                                   s.grid.sigc, s.grid.sigf, NG, out)
        return self.comm.reduce(out, root=0)

    def sample_energy(self):
        """The region sums, the KE and PE sums (J/m^2) and the volume (m^3), reduced."""
        self.energy.sample(self.slab)
        e = self.energy
        return self.comm.reduce(np.concatenate([e._sums, e._tot, [self.slab.volume()]]),
                                root=0)

    def surface(self):
        return _x_concat(self.comm.gather(self.slab.eta.copy(), root=0))

    def snapshot(self, rows, volume):
        """The snapshot's fields of the whole domain (``NonhydrostaticWaves._snapshot_fields``),
        the slabs' columns gathered."""
        s = self.slab
        eta, cov = diagnostics.surface(s)
        mine = {"eta": eta, "covered": cov,
                "transects": [diagnostics.transect(s, j) for j in rows]}
        if volume:
            mine.update(diagnostics.volume(s))
        got = self.comm.gather(mine, root=0)
        if got is None:
            return None
        out = {k: _x_concat([p[k] for p in got]) for k in mine if k != "transects"}
        out["transects"] = [{k: _x_concat([p["transects"][n][k] for p in got])
                             for k in mine["transects"][n]} for n in range(len(rows))]
        return out

    def save(self):
        self.saved = self.slab.save()

    def restore(self):
        self.slab.restore(copy.deepcopy(self.saved))

    def get_state(self):
        """The whole domain's state in ``Model.get_state``'s form (rank 0 gathers the slabs';
        the solver's state is rank 0's slab's)."""
        s = self.slab
        mine = s.get_state()
        g = s.grid
        mine["P"] = mine["P"].reshape(g.ny, g.nx, -1)
        lid = mine["lid"]
        if lid is not None:
            lid = dict(lid, P=None if lid["P"] is None else lid["P"].reshape(g.ny, g.nx, -1))
        got = self.comm.gather(({k: mine[k] for k in _FIELDS}, lid), root=0)
        if got is None:
            return None
        for k in ("D", "U", "V", "W"):
            mine[k] = _whole([p[0][k] for p in got])
        mine["P"] = np.concatenate([p[0]["P"] for p in got], axis=1).reshape(-1)
        if lid is not None:
            lids = [p[1] for p in got]
            mine["lid"] = dict(lid, **{k: np.concatenate([q[k] for q in lids], axis=1)
                                       for k in _LID_COLUMNS},
                               drag_work=float(sum(q["drag_work"] for q in lids)))
            if lid["P"] is not None:
                mine["lid"]["P"] = np.concatenate([q["P"] for q in lids], axis=1).reshape(-1)
        return mine

    def set_state(self, state):
        """The slab's part of the whole domain's ``state`` (rank 0's; None elsewhere)."""
        s = self.slab
        parts = None
        if state is not None:
            G = s.global_grid
            P = state["P"].reshape(G.ny, G.nx, -1)
            parts = [dict(state, **{k: state[k][..., i0:i1 + 2 * NG]
                                    for k in ("D", "U", "V", "W")},
                          P=np.ascontiguousarray(P[:, i0:i1]).reshape(-1),
                          lid=_lid_part(state["lid"], G, i0, i1, r))
                     for r, (i0, i1) in enumerate(s.slabs)]
        s.set_state(self.comm.scatter(parts, root=0))

    def bytes(self):
        return self.comm.gather(state_bytes(self), root=0)


_FIELDS = ("D", "U", "V", "W", "P")
#: the lid state's per-column arrays ((ny, nx, ...): ``Lid.get_state``)
_LID_COLUMNS = ("mask", "head", "zb", "excess", "excess_rate", "w", "uobs", "impulse",
                "drag_stress")


def _lid_part(lid, G, i0, i1, rank):
    """The slab's columns i0 <= i < i1 of the whole domain's lid state (drag work on rank 0)."""
    if lid is None:
        return None
    out = dict(lid, **{k: np.ascontiguousarray(np.asarray(lid[k])[:, i0:i1])
                       for k in _LID_COLUMNS}, drag_work=lid["drag_work"] if rank == 0 else 0.0)
    if lid["P"] is not None:
        P = lid["P"].reshape(G.ny, G.nx, -1)
        out["P"] = np.ascontiguousarray(P[:, i0:i1]).reshape(-1)
    return out


class SlabSource:
    """A lid source of the whole domain (``Model.set_lid``) cut to the columns i0 <= i < i1."""

    def __init__(self, source, i0, i1):
        self.source, self.i0, self.i1 = source, i0, i1

    def __call__(self, t):
        return tuple(np.ascontiguousarray(a[:, self.i0:self.i1]) for a in self.source(t))


#: the commands of ``Rank`` that rank 0 hands out
OPS = ("window", "set_lid", "set_source", "lid_fields", "propose_dt", "sample_gauges",
       "sample_energy", "surface", "snapshot", "save", "restore", "get_state", "set_state",
       "bytes")


def state_bytes(obj, min_ndim=3) -> int:
    """Bytes of the numpy arrays of ``min_ndim`` dimensions or more that ``obj`` (a model)
    holds (a view counts its base's, once): its attributes, in lists, tuples and dicts, and
    in the wave solver's objects among them (lids, pressure solvers, slabs)."""
    seen, bases, total, todo = set(), set(), 0, [obj]
    while todo:
        o = todo.pop()
        if id(o) in seen:
            continue
        seen.add(id(o))
        if isinstance(o, np.ndarray):
            base = o
            while isinstance(base.base, np.ndarray):
                base = base.base
            if o.ndim >= min_ndim and id(base) not in bases:
                bases.add(id(base))
                total += base.nbytes
        elif isinstance(o, (list, tuple)):
            todo.extend(o)
        elif isinstance(o, dict):
            todo.extend(o.values())
        elif type(o).__module__.startswith("wave_solver.") and hasattr(o, "__dict__"):
            todo.extend(vars(o).values())
    return total


class RootLid:
    """The lid as rank 0's backend reads it: the whole domain's per-column fields after the
    last window (``Rank.lid_fields``), its source, and rank 0's slab's lid solver."""

    def __init__(self, model):
        self._model = model
        self._source = None
        self.solver = model._rank.slab.lid.solver

    @property
    def source(self):
        return self._source

    @source.setter
    def source(self, src):
        self._source = src
        self._model._call("set_source", src)

    def take(self, fields):
        for k, a in fields.items():
            setattr(self, k, a)

    def top_pressure(self, p_dt=None):
        return self.top_pressure_


class RootModel:
    """What rank 0's backend sees as its model: the whole domain's grid, bed and scalars and,
    under a lid, its per-column fields (``RootLid``), no 3-D field (those stay in the ranks'
    slabs between windows); stepping, records and states run collectively over the ranks
    (``Rank``) through ``call``."""

    def __init__(self, grid, h, *, call, rank, density, gravity, **_):
        self.grid, self.h = grid, h
        self.rho, self.g = float(density), float(gravity)
        self._call, self._rank = call, rank
        s = rank.slab
        self.hydrostatic, self.order, self.solver = s.hydrostatic, s.order, s.solver
        self.codes = s.global_codes  # the whole domain's boundary codes
        self._open = np.zeros((grid.ny, grid.nx), dtype=np.int8)
        self.lid = None
        self.drag_work = 0.0
        self.D = h.copy()  # the column depths (m) after the last window, with the bed's ghosts

    def _take_lid(self):
        """The lid's fields of the whole domain after a window or a restore."""
        if self.lid is None:
            return
        fields, self.drag_work = self._call("lid_fields")
        self.D[self.grid.interior] = fields.pop("D")
        fields["top_pressure_"] = fields.pop("top_pressure")
        self.lid.take(fields)

    @property
    def lid_pressure(self):
        return self.lid.top_pressure_

    def set_surface(self, eta):
        """Done: every slab took the scene's initial surface (``model_from_scene``)."""

    t = property(lambda self: self._rank.slab.t,
                 lambda self, v: setattr(self._rank.slab, "t", v))
    steps = property(lambda self: self._rank.slab.steps)
    timers = property(lambda self: self._rank.slab.timers)
    lid_mask = property(lambda self: self._open if self.lid is None else self.lid.mask)

    @property
    def eta(self):
        return self._call("surface")

    def propose_dt(self):
        return self._call("propose_dt")

    def advance_to(self, t1, on_step=None):
        if on_step is not None:
            raise ValueError("per-step callbacks are not available over MPI ranks")
        self._call("window", self.t, t1)
        self._take_lid()

    def save(self):
        self._call("save")
        return {"t": self.t, "lid": self.lid is not None}

    def restore(self, s):
        self._call("restore")
        self._take_lid()

    def get_state(self):
        return self._call("get_state")

    def set_state(self, s):
        self._call("set_state", s)
        if s["lid"] is not None and self.lid is None:
            self.lid = RootLid(self)
        self._take_lid()

    def set_lid(self, source, drag_roughness=None):
        """``Model.set_lid`` on every slab (``Rank.set_lid``)."""
        self._call("set_lid", source, drag_roughness)
        if source is None:
            if self.lid is not None:
                self.lid._source = None
                self._take_lid()
            return
        if self.lid is None:
            self.lid = RootLid(self)
        self.lid._source = source
        self._take_lid()


class _Gauges(diagnostics.Gauges):
    def sample(self, model):
        out = model._call("sample_gauges")
        rec = dict(zip(("eta", "u", "v", "w", "p"), out))
        rec["p_dyn"] = rec["p"] + model.rho * model.g * rec["eta"]
        return rec


class _Energy(diagnostics.Energy):
    def sample(self, model):
        out = model._call("sample_energy")
        nr = self.count.size
        self._sums, self._tot = out[:nr], out[nr:nr + 2]
        with np.errstate(invalid="ignore"):
            E = np.where(self.count > 0, self._sums / np.maximum(self.count, 1), np.nan)
        a = model.grid.dx * model.grid.dy
        return E, {"mass": model.rho * float(out[-1]), "kinetic": float(out[nr] * a),
                   "potential": float(out[nr + 1] * a)}


class DistributedWaves(NonhydrostaticWaves):
    """Rank 0's backend of the wave component over MPI ranks (module docstring)."""

    Gauges, Energy = _Gauges, _Energy

    def __init__(self, scene, comm):
        super().__init__(scene)
        self.comm = comm
        self.stopped = False
        self.rank = None

    def _send(self, msg):
        for r in range(1, self.comm.Get_size()):
            self.comm.send(msg, dest=r, tag=_TAG)

    def _call(self, op, *args):
        """``Rank.op(*args)`` on every rank; rank 0's result."""
        self._send(("op", op, args))
        return getattr(self.rank, op)(*args)

    def statics(self):
        attrs, ds = super().statics()
        attrs["ranks"] = self.comm.Get_size()
        return attrs, ds

    def new_model(self):
        self._send(("new", self.scene))
        self.rank = Rank(self.scene, self.comm)
        return model_from_scene(self.scene, make=lambda g, h, **kw: RootModel(
            g, h, call=self._call, rank=self.rank, **kw))

    def _snapshot_fields(self, m):
        return self._call("snapshot", self._rows_j, bool(self.p.snapshot_volume))

    def finish(self):
        attrs, ds = super().finish()
        attrs["state_bytes_ranks"] = int(sum(self._call("bytes")))
        attrs["state_bytes_rank0"] = state_bytes(self.model)
        self.stop()
        return attrs, ds

    def stop(self):
        """Release the followers (once)."""
        if not self.stopped:
            self.stopped = True
            self._send(("stop",))


def follow(comm) -> int:
    """A follower rank: build the slab, step the windows rank 0 hands out, until stop. An
    error prints its message and ends the process with exit code 1 (Hydra then ends the
    job, so rank 0 never waits on a dead peer)."""
    from mpi4py import MPI  # noqa: PLC0415

    rank = None
    try:
        while True:
            while not comm.Iprobe(source=0, tag=_TAG):
                time.sleep(POLL_S)
            msg = comm.recv(source=0, tag=_TAG)
            if msg[0] == "stop":
                return 0
            if msg[0] == "new":
                rank = Rank(msg[1], comm)
            elif msg[1] in OPS:
                getattr(rank, msg[1])(*msg[2])
            else:
                raise ValueError(f"unknown command {msg[1]!r} from rank 0")
    except BaseException as e:  # noqa: BLE001 - any failure must end the whole job
        print(f"waveice wave rank {comm.Get_rank()}: {type(e).__name__}: {e}\n"
              f"{traceback.format_exc()}", file=sys.stderr, flush=True)
        MPI.COMM_WORLD.Abort(1)
        return 1


class MpiLauncher:
    """The nonhydrostatic backend's launcher (``coupler.config.LAUNCHERS``)."""

    @staticmethod
    def prefix(params) -> list[str]:
        """``mpiexec -n ranks`` for ``wave.nonhydrostatic.ranks`` > 1, else nothing."""
        ranks = getattr(params, "ranks", 1)
        return [mpiexec_path(), "-n", str(int(ranks))] if ranks > 1 else []

    @staticmethod
    def main(serve) -> int:
        """Every rank of the job: rank 0 serves the coordinator with ``DistributedWaves``,
        the others follow it."""
        from mpi4py import MPI  # noqa: PLC0415 (optional dependency)

        comm = MPI.COMM_WORLD
        if comm.Get_rank() != 0:
            return follow(comm)
        made = []

        def factory(scene):
            made.append(DistributedWaves(scene, comm))
            return made[-1]

        code = serve(factory)
        for backend in made:
            backend.stop()
        if code != 0:
            sys.stderr.flush()
            comm.Abort(code)
        return code
