"""Scene-specific report figures, one module per scene family.

Each module exposes ``figures(h5, outdir) -> list[Path]``: it reads a finished run's HDF5 file
(an open ``h5py.File``), draws that scene's figures as PNG into ``outdir`` and returns the
paths. They are registered by scene-name prefix in ``coupler.report.SCENE_REPORTS`` and called
by ``waveice report``.
"""
