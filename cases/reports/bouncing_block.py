"""Bouncing block (Orzech et al. 2018 section 3b(1), Fig 4): the heave analysis of a
finished run and its report figures.

The run is a floe released ``offset_z`` above its floating equilibrium in still water; its
centre-of-mass height is the ice series ``/ice/floe0/com_z`` (m), one row per coupling window.

Heave (``heave_summary``): displacement a(t) = com_z - z_eq (m), z_eq the floe's still-water
equilibrium from the ice backend's static ``/ice/floes/equilibrium_z`` (for the `lammps` backend
that of its elements, a few mm below the solid's; the solid's -d + t/2 when absent). Extremes:
local maxima of |a| with alternating sign, refined by a parabola through the three window
samples around each, kept while |a| is above ``floor`` times the release. From them:

- ``period`` (s): mean spacing of successive extremes of the same sign (troughs and peaks), at
  most the first three of each; with a single trough and peak, 2 (t_peak - t_trough);
- ``half_cycle_ratios``: |a_{k+1} / a_k| of successive extremes, the release a_0 first;
- ``peak_ratios``: a_{k+1} / a_k of successive extremes of the same sign (peaks and troughs
  alike, in time order).

Linear theory (``linear_reference``): the Cummins (1962) time-domain free decay of the
equal-area cylinder (``wave_solver.analytic.heave.bouncing_block_decay``; Yeung 1981
coefficients), scaled to the run's release (linear theory is scale-free), sampled at the run's
window times and put through the same ``heave_summary``, so the two are compared like for like.

Energy budget of the first bounce (``energy_budget``), over [t_a, t_b]: t_a the end of the
first coupling window (the wave side applies the lid at the start of the first window, after
its t = 0 row: that row has the water flat under the raised block, so it is not a state of the
coupled system), t_b the first upward return (the first positive extreme of a after the first
trough, refined as above; the nearest window end is used for the energies).

- block: E_b = 1/2 M |v|^2 + M g z_c (J): kinetic energy of the centre of mass plus
  gravitational potential energy (rotation and, for `lammps`, the elements' vibration left out);
  M from ``/ice/floes/mass``, v from ``/ice/floe0/velocity``;
- fluid: E_f = ``/wave/totals/kinetic`` + ``/wave/totals/potential`` (J; the potential energy
  is rho g eta^2 / 2 per unit area, eta = z_b under the lid, so it carries the displaced water's
  part of the buoyancy); only differences are used, so the rest reference drops out;
- drag: W = change of ``/wave/totals/drag_work`` (J, the energy the floe-bottom log-law drag
  dissipated, paper eqs 6-9), 0 when the run does not record it.

The buoyancy is internal to block + fluid (its work on the block is the fluid potential energy
of the displaced water), so with walls (no sponge) the budget closes when the block's loss
-dE_b equals dE_f + W. Reported: the three terms (J) and the closure error
(-dE_b - dE_f - W) / (-dE_b) at t_b, and the largest imbalance inside the interval
(``imbalance_max``, same normalisation). Energy the numerics lose (or gain) shows up there.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

#: extremes with |a| below this fraction of the release are not counted
FLOOR = 0.02


# ----------------------------------------------------------------------------------- reading
def scene_of(h5) -> dict:
    """The run's scene (TOML text stored at the root), as a dict."""
    text = h5.attrs["scene"]
    return tomllib.loads(text if isinstance(text, str) else text.decode())


def heave_series(h5, floe: int = 0) -> dict:
    """t (s), com_z (m), velocity (n, 3) m/s, z_eq (m), mass (kg), release a_0 (m) and a (m)
    of floe ``floe`` of a finished run."""
    sc = scene_of(h5)
    g = h5[f"ice/floe{floe}"]
    t = g["time"][:]
    z = g["com_z"][:] if "com_z" in g else g["com"][:, 2]
    vel = g["velocity"][:] if "velocity" in g else np.gradient(g["com"][:], t, axis=0)
    f = sc["ice"]["floes"][floe]
    rho_w = sc.get("water", {}).get("density", 1025.0)
    rho_i = f.get("density", sc["ice"].get("density", 920.0))
    thick = f.get("thickness", 1.0)
    if "ice/floes/equilibrium_z" in h5 and np.isfinite(h5["ice/floes/equilibrium_z"][floe]):
        zeq = float(h5["ice/floes/equilibrium_z"][floe])
    else:
        zeq = -thick * rho_i / rho_w + 0.5 * thick
    if "ice/floes/mass" in h5:
        mass = float(h5["ice/floes/mass"][floe])
    else:
        mass = rho_i * f["length"] * f["width"] * thick
    a = z - zeq
    return {"t": t, "com_z": z, "velocity": vel, "z_eq": zeq, "mass": mass, "a": a,
            "release": float(a[0]), "gravity": sc.get("water", {}).get("gravity", 9.81)}


# ----------------------------------------------------------------------------------- heave
def extremes(t: np.ndarray, a: np.ndarray, floor: float = FLOOR) -> tuple[np.ndarray, np.ndarray]:
    """Alternating-sign extremes of a(t) after t[0] (times s, values m), each refined by the
    parabola through its sample and the two neighbours (non-uniform spacing allowed); stops at
    the first extreme with |a| below floor |a[0]|."""
    a = np.asarray(a, float)
    t = np.asarray(t, float)
    out_t, out_a = [], []
    lim = floor * abs(a[0])
    sign = -np.sign(a[0]) if a[0] != 0 else -1.0
    i = 1
    while i < a.size - 1:
        s = sign * a
        if s[i] >= s[i - 1] and s[i] > s[i + 1] and s[i] > 0:
            t0, t1, t2 = t[i - 1], t[i], t[i + 1]
            y0, y1, y2 = a[i - 1], a[i], a[i + 1]
            # Newton form p(t) = y0 + d01 (t - t0) + c2 (t - t0)(t - t1); vertex at p' = 0
            d01, d12 = (y1 - y0) / (t1 - t0), (y2 - y1) / (t2 - t1)
            c2 = (d12 - d01) / (t2 - t0)
            if c2 != 0:
                tv = 0.5 * (t0 + t1) - d01 / (2 * c2)
                tv = min(max(tv, t0), t2)
                yv = y0 + d01 * (tv - t0) + c2 * (tv - t0) * (tv - t1)
            else:
                tv, yv = t1, y1
            if abs(yv) < lim:
                break
            out_t.append(tv)
            out_a.append(yv)
            sign = -sign
        i += 1
    return np.array(out_t), np.array(out_a)


def heave_summary(t, a, floor: float = FLOOR) -> dict:
    """Period (s), extremes, half-cycle and same-sign ratios of a heave decay a(t) (module
    docstring). Keys: release (m), extreme_t (s), extreme_a (m), period (s, nan if fewer than
    two extremes), half_cycle_ratios, peak_ratios, first_extreme_t (s), first_extreme_ratio
    (a_1 / a_0)."""
    te, ae = extremes(t, a, floor)
    a0 = float(a[0])
    same = []
    for k in (0, 1):
        tk = te[k::2][:3]
        if tk.size >= 2:
            same.append(np.diff(tk))
    if same:
        period = float(np.mean(np.concatenate(same)))
    elif te.size >= 2:
        period = 2.0 * float(te[1] - te[0])
    else:
        period = math.nan
    seq = np.concatenate([[a0], ae])
    half = np.abs(seq[1:] / seq[:-1]) if seq.size > 1 else np.zeros(0)
    peak = ae[2:] / ae[:-2] if ae.size > 2 else np.zeros(0)
    return {"release": a0, "extreme_t": te, "extreme_a": ae, "period": period,
            "half_cycle_ratios": half, "peak_ratios": peak,
            "first_extreme_t": float(te[0]) if te.size else math.nan,
            "first_extreme_ratio": float(ae[0] / a0) if te.size else math.nan}


def decay_coefficients(t, a, mass: float, stiffness: float, v=None, skip: float = 0.3) -> dict:
    """Effective heave added mass A (kg) and damping B (kg/s) of a free decay: the least-squares
    fit of (M + A) a'' + B a' + C a = 0 over the record after ``skip`` (s), with a' = ``v`` (m/s;
    from a when None) and a'' its time derivative, M the floe's ``mass`` (kg) and C its heave
    ``stiffness`` rho g A_wp (N/m). A fit without the memory of the radiation force (Cummins
    1962), so it is read against the same fit of linear theory's series, not against A33 and
    B33 themselves."""
    t = np.asarray(t, float)
    a = np.asarray(a, float)
    v = np.gradient(a, t) if v is None else np.asarray(v, float)
    acc = np.gradient(v, t)
    sel = (t > t[0] + skip) & (t < t[-1] - 0.1)
    X = np.c_[acc[sel], v[sel]]
    y = -stiffness * a[sel] - mass * acc[sel]
    (A, B), *_ = np.linalg.lstsq(X, y, rcond=None)
    return {"A": float(A), "B": float(B)}


def linear_reference(release: float, duration: float, sample_t=None, side: float = 10.0,
                     thickness: float = 1.0, depth: float = 5.0, rho_ice: float = 920.0,
                     rho: float = 1025.0, g: float = 9.81, square: bool = False) -> dict:
    """Linear theory's free decay (Cummins 1962 with the Yeung 1981 coefficients of the
    equal-area cylinder, ``bouncing_block_decay``) for a release (m) and duration (s); with
    ``sample_t`` (s) its series is also sampled there and summarised by ``heave_summary``.
    Returns t, a (m) and, when sampled, the summary under "summary". ``square``: with the
    square's shape correction of the coefficients (``heave.SQUARE_A33``, ``SQUARE_B33``)."""
    from wave_solver.analytic import single_blas_thread
    from wave_solver.analytic.heave import SQUARE_A33, SQUARE_B33, bouncing_block_decay

    with single_blas_thread():
        r = bouncing_block_decay(z0=1.0, duration=max(duration, 1.0), dt=0.01,
                                 rho_ice=rho_ice, rho=rho, g=g, side=side,
                                 thickness=thickness, depth=depth,
                                 a33_scale=SQUARE_A33 if square else 1.0,
                                 b33_scale=SQUARE_B33 if square else 1.0)
    out = {"t": r["t"], "a": release * r["z"]}
    if sample_t is not None:
        ts = np.asarray(sample_t, float)
        out["summary"] = heave_summary(ts, np.interp(ts, r["t"], out["a"]))
        out["summary_fine"] = heave_summary(r["t"], out["a"])
    return out


# ----------------------------------------------------------------------------------- energy
def energy_budget(h5, floe: int = 0) -> dict:
    """Energy budget of the first bounce (module docstring): t_a, t_b (s), block_loss
    -dE_b, fluid_gain dE_f, drag W (J), closure (-dE_b - dE_f - W) / (-dE_b), imbalance_max
    (the largest |-dE_b - dE_f - W| at a window end inside the interval, over -dE_b), the series
    (t, E_b, E_f, W relative to t_a) for the figure. Raises KeyError without /wave/totals and
    ValueError when the run has no upward return."""
    s = heave_series(h5, floe)
    t, a = s["t"], s["a"]
    te, ae = extremes(t, a)
    up = [k for k in range(1, te.size) if np.sign(ae[k]) == np.sign(s["release"])]
    if not up:
        raise ValueError(f"no upward return of the floe in the run (extremes at "
                         f"{np.round(te, 3).tolist()} s): run longer")
    tb = te[up[0]]
    M, g = s["mass"], s["gravity"]
    Eb = 0.5 * M * np.sum(s["velocity"] ** 2, axis=1) + M * g * s["com_z"]
    w = h5["wave/totals"]
    tw = w["time"][:]
    Ef = w["kinetic"][:] + w["potential"][:]
    W = w["drag_work"][:] if "drag_work" in w else np.zeros_like(tw)
    # both sides record one row per window end (t = 0 first): match by time
    Ef_i = np.interp(t, tw, Ef)
    W_i = np.interp(t, tw, W)
    ia = 1
    ib = int(np.argmin(np.abs(t - tb)))
    loss = Eb[ia] - Eb[ib]
    gain = Ef_i[ib] - Ef_i[ia]
    drag = W_i[ib] - W_i[ia]
    seg = slice(ia, ib + 1)
    res = (Eb[ia] - Eb[seg]) - (Ef_i[seg] - Ef_i[ia]) - (W_i[seg] - W_i[ia])
    return {"t_a": float(t[ia]), "t_b": float(t[ib]), "t_b_refined": float(tb),
            "imbalance_max": float(np.max(np.abs(res)) / loss) if loss != 0 else math.nan,
            "block_loss": float(loss), "fluid_gain": float(gain), "drag": float(drag),
            "closure": float((loss - gain - drag) / loss) if loss != 0 else math.nan,
            "has_drag_work": "drag_work" in w,
            "t": t, "E_b": Eb - Eb[ia], "E_f": Ef_i - Ef_i[ia], "W": W_i - W_i[ia]}


# ----------------------------------------------------------------------------------- figures
def figures(h5, outdir) -> list[Path]:
    """com_z against time with the extremes marked and the linear-theory curve; the energy
    budget of the first bounce. PNG files in outdir; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    s = heave_series(h5)
    t, a = s["t"], s["a"]
    hs = heave_summary(t, a)
    sc = scene_of(h5)
    f0 = sc["ice"]["floes"][0]
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, s["com_z"], lw=1.2, label=f"run ({sc['ice'].get('backend')})")
    ax.plot(hs["extreme_t"], hs["extreme_a"] + s["z_eq"], "o", ms=5, mfc="none",
            label="extremes")
    try:
        lin = linear_reference(s["release"], float(t[-1]), side=f0.get("length", 10.0),
                               thickness=f0.get("thickness", 1.0),
                               depth=sc.get("grid", {}).get("depth", 5.0))
        ax.plot(lin["t"], lin["a"] + s["z_eq"], "k--", lw=0.9,
                label="linear theory (Cummins, Yeung 1981 coefficients)")
    except Exception as e:  # noqa: BLE001 - the run's own curve is still worth drawing
        ax.text(0.02, 0.02, f"linear theory unavailable: {e}", transform=ax.transAxes,
                fontsize=7)
    ax.axhline(s["z_eq"], color="0.6", lw=0.6)
    txt = f"period {hs['period']:.3f} s; half-cycle ratios " + \
        ", ".join(f"{x:.3f}" for x in hs["half_cycle_ratios"][:4])
    ax.set_title(f"{sc['scene']['name']}: centre of mass (released {s['release']:.3f} m "
                 f"above z_eq = {s['z_eq']:.4f} m)\n{txt}", fontsize=9)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("com_z (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = outdir / "bouncing_block_com_z.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    written.append(p)
    if "wave/totals" in h5:
        try:
            eb = energy_budget(h5)
        except ValueError:
            eb = None
        if eb is not None:
            fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4),
                                         gridspec_kw={"width_ratios": [2, 1]})
            m = (eb["t"] >= eb["t_a"] - 1e-9) & (eb["t"] <= eb["t_b"] + 1e-9)
            tt = eb["t"][m]
            a1.plot(tt, -eb["E_b"][m] / 1e3, label="block energy lost -dE_b")
            a1.plot(tt, eb["E_f"][m] / 1e3, label="fluid energy gained dE_f")
            a1.plot(tt, eb["W"][m] / 1e3, label="drag work W")
            a1.plot(tt, (-eb["E_b"][m] - eb["E_f"][m] - eb["W"][m]) / 1e3, "k--",
                    label="-dE_b - dE_f - W")
            a1.set_xlabel("t (s)")
            a1.set_ylabel("kJ")
            a1.grid(alpha=0.3)
            a1.legend(fontsize=8)
            a1.set_title(f"first bounce, t = {eb['t_a']:.2f} .. {eb['t_b']:.2f} s", fontsize=9)
            vals = [eb["block_loss"], eb["fluid_gain"], eb["drag"]]
            a2.bar(["block lost", "fluid gained", "drag"], np.array(vals) / 1e3,
                   color=["C0", "C1", "C2"])
            a2.set_ylabel("kJ")
            a2.set_title(f"closure {100 * eb['closure']:+.1f} % (largest imbalance inside "
                         f"{100 * eb['imbalance_max']:.1f} %)"
                         + ("" if eb["has_drag_work"] else " (no drag_work recorded)"),
                         fontsize=9)
            fig.tight_layout()
            p = outdir / "bouncing_block_energy.png"
            fig.savefig(p, dpi=110)
            plt.close(fig)
            written.append(p)
    return written
