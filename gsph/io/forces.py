"""forces.nc: the force and moment of the fluid on named solids and bodies (output.forces).

Each sample runs the body-force pass of gsph.scene.floating over the boundary particles of the
recorded pieces (fixed [[solids]] and [[geometry]] obstacles, moving and floating bodies):
f_i = -m_i sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2 + Pi_ij) grad_i W_ij over the fluid neighbours
j, the same pair terms that move the fluid, so the recorded force is what the fluid exchanges
with the piece (contact between bodies and walls is not included). The per-piece sums (force,
moment about the piece's centroid at t = 0, centroid) are taken on the backend over the particles
this rank owns, summed over the ranks, and the moment is moved to the piece's current centroid:
M_c = M_0 - (c - c_0) x F. In 2D the force is per metre of width (N/m) and the moment is about z.
"""

from __future__ import annotations

import numpy as np
from numba import cuda  # module level: the CUDA simulator swaps this global inside kernels

from ..cuda.cache import jit as cached_jit
from ..scene.floating import BF_WIDTH, atomic_force_torque, body_force_launcher, host_force_torque
from .series import SeriesCallback
from .timeseries import SeriesFile, Static, Var, data_attrs, station_statics

NSUM = 10     # force (3), moment about c0 (3), sum of (r - c0) (3), particle count


def _cuda_tag():
    @cached_jit
    def tag_kernel(pid, tag, pid0, nref, bf):
        i = cuda.grid(1)
        if i < pid.shape[0]:
            k = pid[i] - pid0
            t = 0.0
            if k >= 0 and k < nref:
                t = tag[k]
            bf[i, 3] = t
            bf[i, 4] = 0.0

    return tag_kernel


def _cuda_sums():
    @cached_jit
    def sums_kernel(posm, bf, owned, use_owned, c0, sums):
        i = cuda.grid(1)
        if i < posm.shape[0] and bf[i, 3] < 0 and (use_owned == 0 or owned[i] != 0):
            b = int(-bf[i, 3]) - 1
            rx = np.float64(posm[i, 0]) - c0[b, 0]
            ry = np.float64(posm[i, 1]) - c0[b, 1]
            rz = np.float64(posm[i, 2]) - c0[b, 2]
            atomic_force_torque(sums, b, np.float64(bf[i, 0]), np.float64(bf[i, 1]), np.float64(bf[i, 2]), rx, ry, rz)
            cuda.atomic.add(sums, (b, 6), rx)
            cuda.atomic.add(sums, (b, 7), ry)
            cuda.atomic.add(sums, (b, 8), rz)
            cuda.atomic.add(sums, (b, 9), 1.0)

    return sums_kernel


def piece_totals(sums: np.ndarray, c0: np.ndarray):
    """(force (n, 3), moment about the current centroid (n, 3), centroid (n, 3)) from the
    per-piece sums (n, NSUM) about the reference points c0 (n, 3)."""
    F = sums[:, 0:3]
    count = np.maximum(sums[:, 9:10], 1.0)
    c = c0 + sums[:, 6:9] / count
    M = sums[:, 3:6] - np.cross(c - c0, F)
    return F, M, c


class BodyForces(SeriesCallback):
    """forces.nc: fx, fy, (fz), the moment and the centroid of each recorded piece."""

    name = "forces"

    def __init__(self, case):
        super().__init__(case.output.forces.dt)
        self.names = list(case.output.forces.bodies)

    def build(self, sim):
        case, b = sim.case, sim.backend
        d = case.domain.dim
        pieces = sim.scene.pieces
        ranges = [pieces[n] for n in self.names]
        self.pid0 = np.int64(min(s for s, _ in ranges))
        nref = max(s + c for s, c in ranges) - int(self.pid0)
        self.nref = np.int64(nref)
        tag = np.zeros(nref, np.float64)
        host = sim.scene.state
        c0 = np.zeros((len(ranges), 3))
        for k, (s, c) in enumerate(ranges):
            tag[s - self.pid0:s - self.pid0 + c] = -(k + 1)
            c0[k, :d] = host.posm[s:s + c, :d].astype(np.float64).mean(axis=0)   # ids = rows at the build
        self.c0 = c0
        self.launch = body_force_launcher(sim)
        F = sim.kernels.F
        self.F = F
        self.width = BF_WIDTH
        self.tag_host = tag
        self.tag = b.to_device(tag.astype(F))
        self.bf = b.zeros((sim.ws.n, BF_WIDTH), F)
        self.contact = b.to_device(np.zeros(3, F))       # no contact in the recorded force
        if b.name == "cuda":
            self.tag_kernel, self.sums_kernel = _cuda_tag(), _cuda_sums()
            self.c0_dev = b.to_device(c0)
            self.sums = b.zeros((len(ranges), NSUM), np.float64)
        dims, statics = station_statics(self.names, {a: c0[:, k] for k, a in enumerate("xyz"[:d])}, d)
        for a in "xyz"[:d]:
            statics[a].attrs["long_name"] = f"centroid of the piece's particles at t = 0, {a}"
        statics["particle_count"] = Static(("station",), np.array([c for _, c in ranges], np.int32),
                                           {"long_name": "boundary particles of the piece", "units": "1"}, "i4")
        coords = "time station_name " + " ".join("xyz"[:d])
        fu, mu = ("N", "N m") if d == 3 else ("N m-1", "N")
        per = "" if d == 3 else " per metre of width"
        variables = {}
        for a in "xyz"[:d]:
            variables[f"f{a}"] = Var(("station",), data_attrs({
                "long_name": f"force of the fluid on the piece along {a}{per}", "units": fu,
                "comment": "sum over the piece's boundary particles of the SPH pair forces of their fluid neighbours "
                           "(pressure and viscosity); contact forces are not included"}, coords), "f8", np.nan)
        for a in ("xyz" if d == 3 else "z"):
            variables[f"m{a}"] = Var(("station",), data_attrs({
                "long_name": f"moment of the fluid's force about the piece's current centroid, {a} component{per}",
                "units": mu}, coords), "f8", np.nan)
        for a in "xyz"[:d]:
            variables[f"centroid_{a}"] = Var(("station",), data_attrs({
                "long_name": f"centroid of the piece's particles, {a}", "units": "m"}, coords), "f8", np.nan)
        return SeriesFile(sim.out_dir / "forces.nc", case, sim.meta(), dims, statics, variables)

    def _tag(self, sim):
        ws, s, b = sim.ws, sim.ws.state, sim.backend
        n = ws.n
        if self.bf.shape[0] < n:
            self.bf = b.zeros((n + n // 8, self.width), self.F)
        if b.name == "cuda":
            self.tag_kernel[(n + 127) // 128, 128](s.pid, self.tag, self.pid0, self.nref, self.bf)
            return
        k = s.pid[:n].astype(np.int64) - self.pid0
        ok = (k >= 0) & (k < self.nref)
        self.bf[:n, 3] = np.where(ok, self.tag_host[np.clip(k, 0, self.nref - 1)], 0.0)
        self.bf[:n, 4] = 0.0

    def totals(self, sim):
        """(force, moment, centroid), each (pieces, 3), summed over the ranks."""
        ws, s, b = sim.ws, sim.ws.state, sim.backend
        n = ws.n
        if sim.decomp is not None:
            # sampled after the step: the halo copies as their owners ended it (as for the
            # floating bodies' sums, gsph.scene.floating)
            sim.decomp.refresh((s.posm, s.velr))
        self._tag(sim)
        self.launch(n, s.posm, s.velr, s.kind, ws.cellid, ws.offset, ws.gridn, ws.prm, self.contact, self.bf)
        owned = ws.dd_owned if sim.decomp is not None else None
        if b.name == "cuda":
            self.sums.copy_to_device(np.zeros(self.sums.shape))
            # (unused when use_owned = 0, but typed: a 1-D array, as owned is)
            mask = owned if owned is not None else ws.no_mask
            self.sums_kernel[(n + 127) // 128, 128](s.posm, self.bf, mask, np.int32(owned is not None),
                                                     self.c0_dev, self.sums)
            sums = self.sums.copy_to_host()
        else:
            sel = self.bf[:n, 3] < 0
            if owned is not None:
                sel &= np.asarray(owned[:n]) != 0
            idx = np.flatnonzero(sel)
            piece = (-self.bf[idx, 3]).astype(np.int64) - 1
            f = self.bf[idx, :3].astype(np.float64)
            r = np.zeros((len(idx), 3))
            r[:, :] = s.posm[idx, :3].astype(np.float64) - self.c0[piece]
            sums = np.zeros((len(self.names), NSUM))
            sums[:, 0:6] = host_force_torque(piece, f, r, len(self.names))
            np.add.at(sums[:, 6:9], piece, r)
            np.add.at(sums[:, 9], piece, 1.0)
        sums = np.asarray(sim.allreduce(sums), np.float64)
        return piece_totals(sums, self.c0)

    def sample(self, sim):
        F, M, c = self.totals(sim)
        d = sim.case.domain.dim
        out = {f"f{a}": F[:, k] for k, a in enumerate("xyz"[:d])}
        if d == 3:
            out.update({f"m{a}": M[:, k] for k, a in enumerate("xyz")})
        else:
            out["mz"] = M[:, 2]
        out.update({f"centroid_{a}": c[:, k] for k, a in enumerate("xyz"[:d])})
        return out
