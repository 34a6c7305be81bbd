"""Particle arrays: what every backend stores for each particle.

    posm (n, 4)  x, y, z, mass           velr (n, 4)  u, v, w, rho
                 (posm in float64 in mixed precision, the other float arrays float32)
    acc  (n, 4)  ax, ay, az, drho/dt     kind (n,) uint8 (0 fluid, 1 fixed boundary)
    pid  (n,)    uint32 global particle id (stable across sorts, ranks and restarts)

Arrays live on the host (numpy) or on a device (numba device arrays); `to_host` copies back.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

ARRAYS = ("posm", "velr", "acc", "kind", "pid")
PID_DTYPE = np.uint32  # 4 bytes a particle (a run holds fewer than 2^32 particles)


@dataclass
class ParticleState:
    posm: object
    velr: object
    acc: object
    kind: object
    pid: object

    @property
    def n(self) -> int:
        return int(self.kind.shape[0])

    @classmethod
    def from_arrays(cls, pos, vel, rho, mass, kind, pid, float_type, pos_type=None) -> "ParticleState":
        n = len(kind)
        posm = np.zeros((n, 4), float_type if pos_type is None else pos_type)
        velr = np.zeros((n, 4), float_type)
        d = pos.shape[1]
        posm[:, :d] = pos
        posm[:, 3] = mass
        velr[:, :d] = vel
        velr[:, 3] = rho
        return cls(posm=posm, velr=velr, acc=np.zeros((n, 4), float_type),
                   kind=np.ascontiguousarray(kind, np.uint8), pid=_pid_array(pid))

    def with_pid_dtype(self) -> "ParticleState":
        """This state with pid as PID_DTYPE (a host array of another integer type, e.g. from an
        older checkpoint, is converted; device arrays are left as they are)."""
        p = self.pid
        if isinstance(p, np.ndarray) and p.dtype != PID_DTYPE:
            return replace(self, pid=_pid_array(p))
        return self

    def host_copy(self) -> "ParticleState":
        """A numpy copy, whatever the arrays are."""
        out = {}
        for f in fields(self):
            a = getattr(self, f.name)
            out[f.name] = a.copy_to_host() if hasattr(a, "copy_to_host") else np.array(a, copy=True)
        return ParticleState(**out)

    def sorted_by_id(self) -> "ParticleState":
        h = self.host_copy()
        order = np.argsort(h.pid, kind="stable")
        return replace(h, **{k: getattr(h, k)[order] for k in ARRAYS})

    def fluid_mask(self) -> np.ndarray:
        k = self.kind.copy_to_host() if hasattr(self.kind, "copy_to_host") else self.kind
        return k == 0


def _pid_array(pid) -> np.ndarray:
    p = np.asarray(pid)
    if p.size and (p.min() < 0 or p.max() > np.iinfo(PID_DTYPE).max):
        raise ValueError(f"particle ids {p.min()}..{p.max()}: allowed 0..{np.iinfo(PID_DTYPE).max} "
                         f"(ids are {np.dtype(PID_DTYPE).name})")
    return np.ascontiguousarray(p, PID_DTYPE)
