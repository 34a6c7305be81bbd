"""HDF5 checkpoints: the full particle state, step, time and the case (not CF)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..state import ARRAYS, ParticleState


def write_checkpoint(path, state: ParticleState, t: float, step: int, case=None, extra: dict | None = None) -> Path:
    import h5py

    from ..case import resolved_toml
    from .. import __version__

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with h5py.File(tmp, "w") as f:
        for name in ARRAYS:
            f.create_dataset(name, data=np.asarray(getattr(state, name)))
        f.attrs["t"] = float(t)
        f.attrs["step"] = int(step)
        f.attrs["gsph_version"] = __version__
        if case is not None:
            f.attrs["case_toml"] = resolved_toml(case)
        for k, v in (extra or {}).items():
            f.attrs[k] = v
    os.replace(tmp, path)
    return path


def read_checkpoint(path):
    """(ParticleState, attrs dict)."""
    import h5py

    with h5py.File(path, "r") as f:
        state = ParticleState(**{name: f[name][...] for name in ARRAYS})
        attrs = dict(f.attrs)
    return state, attrs
