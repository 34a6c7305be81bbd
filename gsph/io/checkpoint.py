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


# ------------------------------------------------------------------ restart checkpoints
# checkpoint/ckpt_SSSSSSSSS.r0000.h5   the particles (a decomposed run gathers them on rank 0: one
#                                      file, restartable on any number of ranks), t, step, the integrator
#                                      state and the output callbacks' state (JSON attributes)
# checkpoint/ckpt_SSSSSSSSS.json       the manifest (written by rank 0 after every rank's file)
# checkpoint/latest.json               a copy of the newest manifest (what --restart auto reads)
MANIFEST_VERSION = 1


def checkpoint_paths(out_dir, step: int, rank: int):
    d = Path(out_dir) / "checkpoint"
    return d / f"ckpt_{step:09d}.r{rank:04d}.h5", d / f"ckpt_{step:09d}.json"


def write_manifest(out_dir, step: int, t: float, nranks: int, keep: int) -> Path:
    import json

    d = Path(out_dir) / "checkpoint"
    _, manifest = checkpoint_paths(out_dir, step, 0)
    text = json.dumps({"version": MANIFEST_VERSION, "step": int(step), "t": float(t), "ranks": int(nranks),
                       "files": [checkpoint_paths(out_dir, step, r)[0].name for r in range(nranks)]}, indent=1)
    for path in (manifest, d / "latest.json"):
        tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        tmp.write_text(text + "\n")
        os.replace(tmp, path)
    # keep the newest `keep` checkpoints
    old = sorted(d.glob("ckpt_*.json"))[:-keep] if keep > 0 else []
    for m in old:
        stem = m.stem
        for f in d.glob(f"{stem}.r*.h5"):
            f.unlink(missing_ok=True)
        m.unlink(missing_ok=True)
    return manifest


def resolve_restart(spec: str, out_dir, rank: int = 0):
    """--restart auto|PATH -> (h5 path of this rank, manifest dict) or None (auto, nothing there).
    PATH: a manifest (.json), a checkpoint directory, or one rank's .h5 file."""
    import json

    out_dir = Path(out_dir)
    if spec == "auto":
        latest = out_dir / "checkpoint" / "latest.json"
        if not latest.exists():
            return None
        path = latest
    else:
        path = Path(spec)
        if path.is_dir():
            path = path / "latest.json" if (path / "latest.json").exists() else path / "checkpoint" / "latest.json"
        if not path.exists():
            raise FileNotFoundError(f"--restart {spec}: no such checkpoint ({path})")
    if path.suffix == ".h5":
        return path, {"ranks": 1}
    manifest = json.loads(path.read_text())
    files = manifest["files"]
    if len(files) == 1:  # gathered on rank 0 (what gsph writes): every rank reads it
        return path.parent / files[0], manifest
    if rank >= len(files):
        raise ValueError(f"--restart {spec}: the checkpoint has {len(files)} rank files, this is rank {rank}")
    return path.parent / files[rank], manifest
