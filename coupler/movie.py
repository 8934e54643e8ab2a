"""`waveice report RUN --movie`: the plan view of a run over time as an MP4 (H.264 by the
ffmpeg that imageio-ffmpeg ships) or, where no encoder is found, an animated GIF.

A frame per wave snapshot (``/wave/snapshots``: eta of the open water, covered cells
hatched), else per ice snapshot; the ice of the nearest ice snapshot on top: lammps elements
coloured by fragment (``/ice/elements``), rigid floes as their top-face outlines
(``/ice/outlines``).
"""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np


def ffmpeg() -> str | None:
    """The path of imageio-ffmpeg's ffmpeg, or None without the package."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


def _frames(h5: h5py.File) -> np.ndarray:
    for g in ("wave/snapshots", "ice/elements", "ice/outlines"):
        if g in h5 and "time" in h5[g] and h5[g]["time"].shape[0]:
            return h5[g]["time"][:]
    raise ValueError(f"{h5.filename}: no wave snapshots (wave.nonhydrostatic."
                     "snapshot_interval) and no ice snapshots (output.ice_snapshot_interval) "
                     "to make a movie of")


def _nearest(g: h5py.Group | None, t: float) -> int | None:
    if g is None or "time" not in g or not g["time"].shape[0]:
        return None
    return int(np.argmin(np.abs(g["time"][:] - t)))


def write(path: str | Path, outdir: str | Path | None = None, fps: float = 8.0,
          fmt: str | None = None) -> Path:
    """Write the movie of run ``path`` into ``outdir`` (default beside the run); ``fmt``
    "mp4" or "gif" (default: mp4 where ffmpeg is found). Returns the file written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    path = Path(path)
    out = Path(outdir) if outdir else path.parent
    out.mkdir(parents=True, exist_ok=True)
    exe = ffmpeg()
    fmt = fmt or ("mp4" if exe else "gif")
    with h5py.File(path, "r") as h5:
        times = _frames(h5)
        snaps, elems, outl = (h5.get(g) for g in ("wave/snapshots", "ice/elements",
                                                  "ice/outlines"))
        fig, ax = plt.subplots(figsize=(8, 4.5))
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        mesh, hatch, dots, polys, x, y, top, floe = _first_frame(fig, ax, snaps, elems, outl,
                                                                 len(times))
        if mesh is None:
            ax.autoscale()
        title = ax.set_title("")

        def draw(k):
            nonlocal hatch
            t = float(times[k])
            title.set_text(f"{path.stem}: t = {t:.2f} s")
            i = _nearest(snaps, t)
            if mesh is not None and i is not None:
                mesh.set_array(_open_eta(snaps, i).ravel())
                hatch.remove()
                hatch = ax.contourf(x, y, snaps["covered"][i], levels=[0.5, 1.5],
                                    colors="none", hatches=["//"])
            i = _nearest(elems, t)
            if dots is not None and i is not None:
                dots.set_offsets(elems["position"][i][:, :2])
                dots.set_array(elems["fragment"][i])
            i = _nearest(outl, t)
            if polys is not None and i is not None:
                v = outl["position"][i][top]
                polys.set_verts([v[floe == f, :2] for f in np.unique(floe)])
            return []

        if outl is not None and mesh is None:
            v = outl["position"][:][:, top]
            ax.set_xlim(v[..., 0].min() - 1, v[..., 0].max() + 1)
            ax.set_ylim(v[..., 1].min() - 1, v[..., 1].max() + 1)
        anim = animation.FuncAnimation(fig, draw, frames=len(times), blit=False)
        target = out / f"{path.stem}.{fmt}"
        anim.save(target, writer=_writer(fmt, fps, exe), dpi=100)
        plt.close(fig)
    return target


def _open_eta(snaps: h5py.Group, i: int) -> np.ndarray:
    """Wave snapshot ``i``'s surface elevation eta (m), NaN in the covered cells."""
    return np.where(snaps["covered"][i] != 0, np.nan, snaps["eta"][i])


def _first_frame(fig, ax, snaps, elems, outl, n_frames: int):
    """Draw the first frame on ``ax``: eta of the open water (colour range the largest |eta| of
    the ``n_frames`` snapshots) with its colour bar and the covered cells hatched, the elements
    coloured by fragment, an empty collection for the floes' top-face outlines. Returns
    ``(mesh, hatch, dots, polys, x, y, top, floe)``: the artists (None where the run has no such
    data), the snapshots' cell centres, the outline rows of the top faces and their floes."""
    from matplotlib.collections import PolyCollection

    mesh = hatch = dots = polys = None
    x = y = top = floe = None
    if snaps is not None and "eta" in snaps:
        x, y = snaps["x"][:], snaps["y"][:]
        lim = max([float(np.nanmax(np.abs(_open_eta(snaps, i)), initial=0.0))
                   for i in range(n_frames)] + [1e-6])
        mesh = ax.pcolormesh(x, y, _open_eta(snaps, 0), cmap="RdBu_r", vmin=-lim, vmax=lim,
                             shading="nearest")
        fig.colorbar(mesh, ax=ax, label="surface elevation eta (m)", shrink=0.8)
        hatch = ax.contourf(x, y, snaps["covered"][0], levels=[0.5, 1.5], colors="none",
                            hatches=["//"])
    if elems is not None:
        p = elems["position"][0]
        frag = elems["fragment"][:]
        dots = ax.scatter(p[:, 0], p[:, 1], s=4, c=frag[0], cmap="tab20",
                          vmin=0, vmax=max(19, int(frag.max())))
    if outl is not None:
        top = outl["face"][:] == 1
        floe = outl["floe"][:][top]
        polys = PolyCollection([], facecolor="0.85", edgecolor="k", alpha=0.8)
        ax.add_collection(polys)
    return mesh, hatch, dots, polys, x, y, top, floe


def _writer(fmt: str, fps: float, exe: str | None):
    """The matplotlib movie writer for ``fmt``: H.264 by ``exe`` (ffmpeg) for "mp4", else an
    animated GIF by Pillow."""
    import matplotlib
    from matplotlib import animation

    if fmt == "mp4":
        if exe is None:
            raise RuntimeError("no ffmpeg for an MP4: pip install imageio-ffmpeg, or ask "
                               "for a GIF")
        matplotlib.rcParams["animation.ffmpeg_path"] = exe
        return animation.FFMpegWriter(fps=fps, codec="libx264",
                                      extra_args=["-pix_fmt", "yuv420p"])
    return animation.PillowWriter(fps=fps)
