"""The implicit coupling scheme's numerics (``coupling.scheme = "implicit"``; Orzech et al.
2018, section 2c, iterated within each window): the interface unknown, its scales, the
accelerators and the window driver ``implicit_window``, which the coupling loop
(``coupler.loop``) runs over whatever exchange carries its messages.

Each coupling window [t0, t1] is a fixed-point problem x = H(x), H one coupled pass over the
window, solved by repeating the window (both components save their state once and restore it
before every repeat). The unknown x (``coupling.interface``) is the wave fields handed to the
ice, eta (m) and force (N, 3) per cell (``"force"``, pass: ice, then wave), or the ice fields
handed to the wave side, z_t, z_b (m), volume (m^3), velocity (m/s, 3) and acceleration
(m/s^2, 3) per cell (``"ice"``, pass: wave, then ice); as an (n, width) array over a cell set
(``interface_matrix``, columns in ``WAVE_LAYOUT`` / ``ICE_LAYOUT`` order, a zero row = no ice /
no force).

Residual (what ``coupling.tolerance`` measures, ``InterfaceScales``): r = H(x) - x; per quantity
q the RMS of r_q over the cells divided by the scale s_q = max(largest RMS of q in the run so
far, floor_q); the residual is the largest of these, dimensionless, over the quantities the
receiving side reads (the wave backend's params may name them, ``ice_fields_read``).

Accelerators (``coupling.accelerator``, ``make_accelerator``): ``IQNILS``, interface
quasi-Newton with an inverse Jacobian from least squares (Degroote, Bruggeman, Haelterman &
Vierendeels 2009, Computers & Structures 87:793; reuse and filtering after Haelterman et al.
2016, Computers & Structures 171:9); ``IQNIMVJ``, the same with the inverse Jacobian of past
windows kept (multi-vector update); ``AitkenRelaxation``, Aitken's dynamic under-relaxation
(Kuettler & Wall 2008, eq. 44); ``ConstantRelaxation``, x + omega r. See docs/architecture.md,
"Implicit coupling".

Kept in one module (about 550 lines): the accelerators, the scales and the window driver work
on one interface matrix and its cell sets.
"""
from __future__ import annotations

import numpy as np

from .config import Scene, shortest_heave_period
from .errors import SimulationError
from .fields import Grid, IceFields, WaveFields


#: no cells (the cover of a window without ice)
_NO_CELLS = np.zeros(0, dtype=np.int64)
#: past windows whose length is within this fraction of the window's are reused (the wave
#: step grows by up to 5 % per step, ``Model.dt_growth``; a run's last window, cut short, is
#: another map)
REUSE_LENGTH_TOLERANCE = 0.05


def _same_length(a, b) -> bool:
    """Whether two window lengths (s; None: not known) are within
    ``REUSE_LENGTH_TOLERANCE`` of each other (both unknown: the same)."""
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= REUSE_LENGTH_TOLERANCE * max(abs(a), abs(b))


#: the ice fields as the implicit scheme's unknown, per cell: (name, components)
ICE_LAYOUT = (("z_t", 1), ("z_b", 1), ("volume", 1), ("velocity", 3), ("acceleration", 3))
#: the wave fields as the unknown (coupling.interface = "force"), per cell
WAVE_LAYOUT = (("eta", 1), ("force", 3))


def _slices(layout):
    out, k = [], 0
    for _, w in layout:
        out.append(slice(k, k + w))
        k += w
    return out, k


def interface_matrix(f, cells: np.ndarray, layout=ICE_LAYOUT) -> np.ndarray:
    """The fields of ``f`` (IceFields or WaveFields) on ``cells`` as an (n, width) array, one
    column per component in ``layout`` order; zero where ``f`` does not carry the cell (no ice
    there: the representation of an empty cell)."""
    sl, width = _slices(layout)
    out = np.zeros((cells.size, width))
    if f is not None and f.cells.size and cells.size:
        pos = np.clip(np.searchsorted(f.cells, cells), 0, f.cells.size - 1)
        hit = f.cells[pos] == cells
        p = pos[hit]
        for (name, w), s in zip(layout, sl):
            out[hit, s] = np.asarray(getattr(f, name), dtype=np.float64).reshape(-1, w)[p]
    return out


def regrid(a: np.ndarray, cells: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Rows of ``a`` on ``cells`` re-expressed on the superset ``new`` (zero rows added)."""
    out = np.zeros((new.size, a.shape[1]))
    out[np.searchsorted(new, cells)] = a
    return out


def ice_from_matrix(a: np.ndarray, cells: np.ndarray) -> IceFields:
    """IceFields from an ``ICE_LAYOUT`` matrix. Rows that an extrapolating update left without
    ice (volume <= 0 or z_t <= z_b) are left out: the wave side sees open water there."""
    ok = (a[:, 2] > 0) & (a[:, 0] > a[:, 1])
    a = a[ok]
    return IceFields(cells=cells[ok].copy(), z_t=a[:, 0].copy(), z_b=a[:, 1].copy(),
                     volume=a[:, 2].copy(), velocity=a[:, 3:6].copy(),
                     acceleration=a[:, 6:9].copy())


def wave_from_matrix(a: np.ndarray, cells: np.ndarray) -> WaveFields:
    """WaveFields from a ``WAVE_LAYOUT`` matrix."""
    return WaveFields(cells=cells.copy(), eta=a[:, 0].copy(), force=a[:, 1:4].copy())


class InterfaceScales:
    """Per-quantity scales that make the interface residual dimensionless.

    Quantity q (a group of columns of the layout: z_t, z_b, volume, velocity, acceleration; or
    eta, force) has the scale s_q = max(largest RMS of q seen in the run so far, floor_q); the
    residual of a pass is max_q RMS(x_out,q - x_in,q) / s_q (``residual``). The floors, from the
    ice thickness L (m), the shortest heave period T (s, ``config.shortest_heave_period``) and
    the cell area A (m^2): L for z_t, z_b and eta; L A for the volume; L / T and L / T^2 for the
    velocity and acceleration; rho_w g L A for the force. They keep the measure meaningful for
    a floe at rest (velocity ~ 0). Scales are frozen for a window (the secant pairs of a window
    then live in one metric) and updated with each converged window (``observe``).
    """

    def __init__(self, layout, floors, measured=None):
        self.layout = tuple(layout)
        #: the quantities the residual measures (default all): those the receiving side reads
        self.measured = tuple(n for n, _ in self.layout) if measured is None else \
            tuple(n for n, _ in self.layout if n in measured)
        self.slices, self.width = _slices(layout)
        self.floors = np.asarray(floors, dtype=np.float64)
        if self.floors.shape != (len(self.layout),) or not np.all(self.floors > 0):
            raise ValueError(f"InterfaceScales: need {len(self.layout)} positive floors, got "
                             f"{floors!r}")
        self.seen = np.zeros(len(self.layout))

    @classmethod
    def for_scene(cls, scene: Scene, interface: str, ice0: IceFields | None, grid: Grid | None):
        s = scene.spec if hasattr(scene, "spec") else scene
        thick = [f.thickness for f in s.ice.floes]
        fieldp = s.ice.tables.get("field") if hasattr(s.ice, "tables") else None
        if fieldp is not None and getattr(fieldp, "thickness", None):
            thick.append(fieldp.thickness)
        if not thick and ice0 is not None and ice0.cells.size:
            thick = [float(np.max(ice0.z_t - ice0.z_b))]
        L = min(thick) if thick else 1.0
        g, rho_w = s.water.gravity, s.water.density
        T = shortest_heave_period(scene) or 2 * np.pi * np.sqrt(L / g)
        A = grid.cell_area if grid is not None else 1.0
        if interface == "force":
            return cls(WAVE_LAYOUT, [L, rho_w * g * L * A])
        # the wave backend's params may name the ice fields it reads (``ice_fields_read``):
        # a quantity it ignores does not hold the iteration back
        reads = getattr(s.wave.params, "ice_fields_read", None)
        return cls(ICE_LAYOUT, [L, L, L * A, L / T, L / T ** 2], reads)

    def _rms(self, a: np.ndarray) -> np.ndarray:
        if a.size == 0:
            return np.zeros(len(self.layout))
        return np.array([np.sqrt(np.mean(a[:, s] ** 2)) for s in self.slices])

    def observe(self, a: np.ndarray) -> None:
        """Take the RMS of each quantity of ``a`` into the run's largest values."""
        self.seen = np.maximum(self.seen, self._rms(a))

    def scales(self) -> np.ndarray:
        """Per-quantity scales s_q, (n_quantities,)."""
        return np.maximum(self.seen, self.floors)

    def columns(self, scales: np.ndarray) -> np.ndarray:
        """The scales expanded to one per column, (width,)."""
        out = np.empty(self.width)
        for s, v in zip(self.slices, scales):
            out[s] = v
        return out

    def per_quantity(self, r: np.ndarray, scales: np.ndarray) -> dict[str, float]:
        """RMS(r_q) / s_q of the measured quantities."""
        return {n: float(v) for (n, _), v in zip(self.layout, self._rms(r) / scales)
                if n in self.measured}

    def residual(self, r: np.ndarray, scales: np.ndarray) -> float:
        """max_q RMS(r_q) / s_q over the measured quantities (dimensionless)."""
        parts = self.per_quantity(r, scales)
        return max(parts.values()) if r.size and parts else 0.0


class ConstantRelaxation:
    """x_next = x + omega (x_out - x), omega = coupling.relaxation."""

    name = "constant"

    def __init__(self, omega: float):
        self.omega = float(omega)

    def start_window(self, cover=None, window=None):
        pass

    def regrid(self, cells, new):
        pass

    def end_window(self, cells):
        pass

    def update(self, x, xt, cells, colscale):
        return x + self.omega * (xt - x)

    def get_state(self) -> dict:
        """What carries from one window to the next (a checkpoint): nothing here."""
        return {}

    def set_state(self, state: dict) -> None:
        pass


class AitkenRelaxation(ConstantRelaxation):
    """Aitken's dynamic under-relaxation (Kuettler & Wall 2008, eq. 44) on the scaled residual
    r = (x_out - x) / s: omega_k = -omega_{k-1} r_{k-1} . (r_k - r_{k-1}) / |r_k - r_{k-1}|^2,
    starting each window from coupling.relaxation."""

    name = "aitken"

    def start_window(self, cover=None, window=None):
        self.w = self.omega
        self.r_prev = None

    def regrid(self, cells, new):
        if self.r_prev is not None:
            self.r_prev = regrid(self.r_prev, cells, new)

    def update(self, x, xt, cells, colscale):
        r = (xt - x) / colscale
        if self.r_prev is not None:
            dr = r - self.r_prev
            denom = float(np.sum(dr * dr))
            if denom > 0:
                self.w = -self.w * float(np.sum(self.r_prev * dr)) / denom
        self.r_prev = r
        return x + self.w * (xt - x)


class _QuasiNewton:
    """What IQN-ILS and IQN-IMVJ share: the window's secant columns (differences of
    successive scaled residuals V and outputs W, newest first) and their regridding."""

    def __init__(self, omega: float, reuse: int, filter: float):
        self.omega = float(omega)
        self.reuse = int(reuse)
        self.eps = max(float(filter), 1e-12)
        self.used = 0  # columns used by the last update

    def start_window(self, cover=None, window=None):
        """A new window; ``cover``: its covered cells (sorted flat indices; None: none);
        ``window``: its length (s; None: not known). A cell whose cover differs from a past
        window's has another pass map there (a covered cell's lid heaves against its ice, an
        open cell's ice floats on eta alone), and so does a window of another length (a run's
        last, cut short, ``_same_length``): what the past window learnt does not hold there."""
        self.cols: list[tuple[np.ndarray, np.ndarray]] = []
        self.prev = None
        self.cover = _NO_CELLS if cover is None else np.asarray(cover, dtype=np.int64)
        self.window = window

    def regrid(self, cells, new):
        self.cols = [(regrid(v, cells, new), regrid(w, cells, new)) for v, w in self.cols]
        if self.prev is not None:
            self.prev = tuple(regrid(a, cells, new) for a in self.prev)

    def _push(self, r, xt):
        """The pass's residual r and output xt (in the metric the columns use) into the
        window's columns."""
        if self.prev is not None:
            self.cols.insert(0, (r - self.prev[0], xt - self.prev[1]))
        self.prev = (r, xt)


class IQNILS(_QuasiNewton):
    """Interface quasi-Newton with an approximation of the inverse Jacobian from least squares
    (IQN-ILS; Degroote, Bruggeman, Haelterman & Vierendeels 2009, Computers & Structures 87:793,
    section 3; column reuse and filtering after Haelterman et al. 2016, Computers & Structures
    171:9, filter "QR2").

    The window's fixed point x = H(x) (H: one coupled pass) is solved on the residual
    r(x) = H(x) - x. Pass k gives x~_k = H(x_k), r_k. The differences of successive passes,
    V = [r_k - r_{k-1}, ...] and W = [x~_k - x~_{k-1}, ...] (newest first, then the columns of
    up to ``reuse`` past windows on the same cells and covered cells, of about the same
    length), approximate the inverse Jacobian: the coefficients c = argmin |V c + r_k| (least
    squares in the scaled metric r / s, by QR) give x_{k+1} = x~_k + W c. A column is dropped
    when its part orthogonal to the newer columns is below ``filter`` times its norm (modified
    Gram-Schmidt, twice). Without columns (the first pass of a run, or of a window whose
    cells, cover or length changed, or reuse = 0) the update is the constant relaxation
    x + omega r. On a linear map H(x) = A x + b with n unknowns, x_{n+1} is the fixed
    point (the columns span the space after n + 1 passes).
    """

    name = "iqn-ils"

    def __init__(self, omega: float, reuse: int, filter: float):
        super().__init__(omega, reuse, filter)
        # (cells, covered cells, length, [(dr, dxt), ...]) of past windows, newest first
        self.past: list[tuple[np.ndarray, np.ndarray, float | None, list]] = []

    def get_state(self) -> dict:
        """The columns kept from past windows (what the next window reuses)."""
        return {"past": self.past, "used": self.used}

    def set_state(self, state: dict) -> None:
        self.past = [(np.asarray(c), np.asarray(cov), None if w is None else float(w),
                      [tuple(p) for p in cols]) for c, cov, w, cols in state["past"]]
        self.used = int(state["used"])

    def end_window(self, cells):
        if self.reuse > 0 and self.cols:
            self.past.insert(0, (cells.copy(), self.cover.copy(), self.window, self.cols))
            del self.past[self.reuse:]

    def update(self, x, xt, cells, colscale):
        r = xt - x
        self._push(r, xt)
        cols = list(self.cols)
        for pc, pcov, plen, pcols in self.past:
            if (np.array_equal(pc, cells) and np.array_equal(pcov, self.cover)
                    and _same_length(plen, self.window)):
                cols.extend(pcols)
        self.used = 0
        if not cols:
            return x + self.omega * r
        V = np.stack([(v / colscale).ravel() for v, _ in cols], axis=1)
        keep, Q, R = _qr_filter(V, self.eps)
        if not keep:
            return x + self.omega * r
        self.used = len(keep)
        c = np.linalg.solve(R, -(Q.T @ (r / colscale).ravel()))
        dx = np.zeros(x.size)
        for ci, j in zip(c, keep):
            dx += ci * cols[j][1].ravel()
        return xt + dx.reshape(x.shape)


def _rows_on(a: np.ndarray, cells: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Rows of ``a`` (..., n, width) on ``cells`` re-expressed on another cell set ``new``:
    the common cells' rows, zero rows for cells only ``new`` holds."""
    out = np.zeros(a.shape[:-2] + (new.size, a.shape[-1]))
    if cells.size and new.size:
        pos = np.minimum(np.searchsorted(cells, new), cells.size - 1)
        hit = cells[pos] == new
        out[..., hit, :] = a[..., pos[hit], :]
    return out


class IQNIMVJ(_QuasiNewton):
    """Interface quasi-Newton with a multi-vector inverse Jacobian carried across windows
    (IQN-IMVJ; Bogaers, Kok, Reddy & Franz 2014, CMAME 279:113; Lindner, Mehl, Scheufele &
    Uekermann 2015, COUPLED 2015), in the matrix-free form with a limited history of windows
    (after Scheufele & Mehl 2017, SIAM J. Sci. Comput. 39:S404: the oldest window dropped).

    In the scaled metric (x / s, r / s), the inverse Jacobian J of the residual map
    (dx~ ~ J dr) of window m is J_m = J_{m-1} + (W_m - J_{m-1} V_m) V_m^+, with V_m, W_m the
    differences of the window's passes (as in ``IQNILS``) and J_0 = (1 - omega) I (the
    constant relaxation). The next guess is x_{k+1} = x~_k - J r_k, with J built from the
    window's columns on top of J_{m-1}. J_{m-1} is kept as its chunks (Z_j = W_j - J_{j-1}
    V_j, V_j^+) of the last ``reuse`` windows, each on its own cells: a changed set of cells
    keeps the common cells' rows, less those whose cover differs between that window and this
    one (there J_0 holds until the window's own columns span them); a window of another
    length (``_same_length``) is left out. Unlike IQN-ILS, what a past window learnt about a mode
    stays in J when the window's own columns span other modes: a field of floes has a
    collective heave mode whose added mass is many times the floes' mass, and local ones.
    """

    name = "iqn-imvj"

    def __init__(self, omega: float, reuse: int, filter: float):
        super().__init__(omega, reuse, filter)
        # (cells, covered cells, [length (s)] (empty: not known), Z, V^+) of past windows,
        # newest first
        self.chunks: list[tuple[np.ndarray, ...]] = []

    def get_state(self) -> dict:
        return {"chunks": self.chunks, "used": self.used}

    def set_state(self, state: dict) -> None:
        self.chunks = [tuple(np.asarray(a) for a in c) for c in state["chunks"]]
        self.used = int(state["used"])

    def start_window(self, cover=None, window=None):
        super().start_window(cover, window)
        self.zcols: list[np.ndarray] = []  # W - J_{m-1} V per column of ``cols``
        # per chunk, its cells whose cover is that of this window (the rows it applies on)
        self._agree = [(np.isin(pc, pcov) == np.isin(pc, self.cover))
                       & _same_length(float(w[0]) if w.size else None, window)
                       for pc, pcov, w, _, _ in self.chunks]

    def regrid(self, cells, new):
        super().regrid(cells, new)
        self.zcols = [w - self._j_prev(v, new) for v, w in self.cols]

    def _j_prev(self, r, cells):
        """J_{m-1} r for r (n, width) on ``cells`` (scaled)."""
        out = (1.0 - self.omega) * r
        for (pc, _, _, Z, Vp), ok in zip(self.chunks, self._agree):
            rp = _rows_on(r, cells, pc)
            rp[~ok] = 0.0
            c = np.tensordot(Vp, rp, axes=([1, 2], [0, 1]))
            jr = np.tensordot(c, Z, axes=(0, 0))
            jr[~ok] = 0.0
            out = out + _rows_on(jr, pc, cells)
        return out

    def _window_terms(self):
        """(Z = W - J_{m-1} V, Q, R) of the window's columns that the QR filter keeps (Z from
        ``zcols``: J_{m-1} does not change within a window)."""
        V = np.stack([v.ravel() for v, _ in self.cols], axis=1)
        keep, Q, R = _qr_filter(V, self.eps)
        if not keep:
            return None
        return np.stack([self.zcols[j] for j in keep]), Q, R

    def update(self, x, xt, cells, colscale):
        r = (xt - x) / colscale
        n = len(self.cols)
        self._push(r, xt / colscale)
        if len(self.cols) > n:  # the new column's W - J_{m-1} V, once
            v, w = self.cols[0]
            self.zcols.insert(0, w - self._j_prev(v, cells))
        dx = self._j_prev(r, cells)
        self.used = 0
        if self.cols:
            t = self._window_terms()
            if t is not None:
                Z, Q, R = t
                self.used = Z.shape[0]
                c = np.linalg.solve(R, Q.T @ r.ravel())
                dx = dx + np.tensordot(c, Z, axes=(0, 0))
        return xt - dx * colscale

    def end_window(self, cells):
        if self.reuse <= 0 or not self.cols:
            return
        t = self._window_terms()
        if t is None:
            return
        Z, Q, R = t
        Vp = np.linalg.solve(R, Q.T).reshape((Z.shape[0],) + Z.shape[1:])
        length = np.zeros(0) if self.window is None else np.array([float(self.window)])
        self.chunks.insert(0, (cells.copy(), self.cover.copy(), length, Z, Vp))
        del self.chunks[self.reuse:]


def _qr_filter(V: np.ndarray, eps: float):
    """Thin QR of the columns of V (m, k) taken in order, leaving out a column whose part
    orthogonal to the kept ones is below ``eps`` times its norm (or zero). Returns (kept column
    indices, Q (m, p), R (p, p) upper triangular) with V[:, kept] = Q R."""
    qs, rcols, keep = [], [], []
    for j in range(V.shape[1]):
        v = V[:, j].copy()
        nv = float(np.linalg.norm(v))
        if not nv > 0 or not np.isfinite(nv):
            continue
        coef = np.zeros(len(qs))
        for _ in range(2):  # Gram-Schmidt twice ("twice is enough")
            for i, q in enumerate(qs):
                a = float(q @ v)
                v -= a * q
                coef[i] += a
        nr = float(np.linalg.norm(v))
        if nr < eps * nv:
            continue
        qs.append(v / nr)
        rcols.append(np.append(coef, nr))
        keep.append(j)
    p = len(keep)
    if p == 0:
        return keep, None, None
    R = np.zeros((p, p))
    for j, col in enumerate(rcols):
        R[: col.size, j] = col
    return keep, np.stack(qs, axis=1), R


def make_accelerator(c):
    """The accelerator named by ``coupling.accelerator`` (c: CouplingParams)."""
    if c.accelerator == "iqn-ils":
        return IQNILS(c.relaxation, c.reuse, c.filter)
    if c.accelerator == "iqn-imvj":
        return IQNIMVJ(c.relaxation, c.reuse, c.filter)
    if c.accelerator == "aitken":
        return AitkenRelaxation(c.relaxation)
    return ConstantRelaxation(c.relaxation)


def implicit_window(c, accel, scales: InterfaceScales, ice0: IceFields, wave_prev,
                    wave_step, ice_step, restore, t0: float, cell_area: float | None = None,
                    window: float | None = None):
    """One implicit window: repeat the coupled pass until the interface residual
    (``InterfaceScales.residual``) is at most ``c.tolerance``.

    c: CouplingParams; accel: an accelerator (``make_accelerator``); ice0: the ice fields at t0;
    wave_prev: the wave fields at t0 (None in the first window); wave_step(ice) -> (WaveFields
    at t1, series); ice_step(wave0, wave1) -> (IceFields at t1, series); restore(): both
    components back to t0. ``c.interface`` = "ice": the unknown is the ice fields handed to the
    wave side (pass: wave, then ice); "force": the wave fields (eta, force) handed to the ice
    side (pass: ice, then wave; the first window starts from a wave pass with the ice of t0).
    The covered cells may change between passes: the unknown lives on the union of the cells
    seen in the window (zero rows = no ice). Returns (wave1, ice1, wave_series, ice_series,
    passes, residual); raises SimulationError when ``c.max_iterations`` passes do not reach
    the tolerance or the residual is not finite. ``cell_area`` (m^2): the grid's, for the
    window's covered cells (those of ice0, as the wave side takes them), which the accelerator
    keys its reuse of past windows on (None: no cover), with ``window`` (s) the window's length.
    """
    force = c.interface == "force"
    layout = WAVE_LAYOUT if force else ICE_LAYOUT
    if force:
        guess = wave_prev
        if guess is None:  # first window: a predictor pass of the wave side
            guess, _ = wave_step(ice0)
            restore()
    else:
        guess = ice0
    cells = np.asarray(guess.cells, dtype=np.int64)
    x = interface_matrix(guess, cells, layout)
    scales.observe(x)
    sq = scales.scales()
    colscale = scales.columns(sq)
    cover = None
    if cell_area is not None and ice0 is not None and ice0.cells.size:
        cover = np.asarray(ice0.cells, dtype=np.int64)[ice0.covered(cell_area)]
    accel.start_window(cover, window)
    residual = np.inf
    for it in range(1, c.max_iterations + 1):
        if force:
            w0 = wave_prev if wave_prev is not None else guess
            ice, ice_series = ice_step(w0, guess)
            wave1, wave_series = wave_step(ice)
            out = wave1
        else:
            wave1, wave_series = wave_step(guess)
            w0 = wave_prev if wave_prev is not None else wave1
            ice, ice_series = ice_step(w0, wave1)
            out = ice
        ocells = np.asarray(out.cells, dtype=np.int64)
        if np.setdiff1d(ocells, cells).size:
            new = np.union1d(cells, ocells)
            x = regrid(x, cells, new)
            accel.regrid(cells, new)
            cells = new
        xt = interface_matrix(out, cells, layout)
        parts = scales.per_quantity(xt - x, sq)
        residual = max(parts.values()) if parts else 0.0
        if not np.isfinite(residual):
            raise SimulationError(f"implicit coupling: non-finite interface residual at "
                                  f"t = {t0:.6g} s, iteration {it}")
        if residual <= c.tolerance:
            scales.observe(xt)
            accel.end_window(cells)
            return wave1, ice, wave_series, ice_series, it, residual
        x = accel.update(x, xt, cells, colscale)
        guess = wave_from_matrix(x, cells) if force else ice_from_matrix(x, cells)
        restore()
    worst = max(parts, key=parts.get) if parts else "?"
    raise SimulationError(
        f"implicit coupling did not converge in coupling.max_iterations = "
        f"{c.max_iterations} iterations at t = {t0:.6g} s (residual "
        f"{residual:.3e}, largest in {worst}, tolerance {c.tolerance:.1e}, accelerator "
        f"{c.accelerator}); raise max_iterations or use a smaller time.dt_max")
