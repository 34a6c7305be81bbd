"""What both backends' `Kernels` share: compiling the composed per-particle functions and the
order of the buffers. A subclass supplies the neighbour sort and the reductions."""

from __future__ import annotations

import os

import numpy as np

from collections import namedtuple

from . import pairs
from .model_passes import ModelPasses
from .state import ARRAYS, ParticleState
from .physics.updates import make_updates


# The answer of the health-check reduction (one copy from the device): max |a|^2 and |v|^2 and
# max |rho/rho0 - 1| over the fluid, the index of the first bad particle (-1: none) and its
# problem code, and how many fluid particles left the domain box (pairs.PROBLEM_LOST).
Stats = namedtuple("Stats", "a2 v2 drho bad problem lost")

# The per-particle work arrays of a Workspace besides its two ParticleStates (the removal of
# lost particles shortens them all; a backend adds its own in PARTICLE_WORK)
PARTICLE_WORK = ("posm_p", "velr_p", "acc_p", "cellid", "aux", "rho_buf", "lost_code")



class Workspace:
    """The arrays of one run on one backend (attributes set by `KernelsBase.workspace`)."""

    def swap(self):
        self.state, self.spare = self.spare, self.state


class KernelsBase:
    def __init__(self, backend, phys):
        self.backend = backend
        self.phys = phys
        F = phys.float_type
        self.F = F
        b = backend
        # fastmath for the arithmetic passes; the cell index and the health check stay exact
        fast = self._jit(fastmath=phys.precision in ("single", "mixed") or b.name == "cpu")
        exact = self._jit(fastmath=False)
        predict, correct, correct_symplectic, verlet = make_updates(F, fast)
        self.force_fn = pairs.make_force_particle(phys, fast)
        # GSPH_FORCE_TPB: the force kernel's threads per block on CUDA (default 128; measured)
        tpb = {"threads_per_block": int(os.environ["GSPH_FORCE_TPB"])} if (
            b.name == "cuda" and os.environ.get("GSPH_FORCE_TPB")) else {}
        self.launch_forces = b.launcher(self.force_fn, **tpb)
        self._launch_forces_rows = None   # compiled on first use (gsph.decomp's overlap)
        self.cell_fn = pairs.make_cell_of(phys, exact)
        self.launch_cells = b.launcher(self.cell_fn)
        self.launch_predict = b.launcher(predict)
        self.launch_correct = b.launcher(correct)
        self.launch_correct_symplectic = b.launcher(correct_symplectic)
        self.launch_verlet = b.launcher(verlet)
        self.verlet_fn = verlet
        self.stats_fn = pairs.make_particle_stats(phys, exact)
        self.launch_lost = b.launcher(pairs.make_lost_code(phys, exact))
        self.models = ModelPasses(b, phys, fast)  # the model menu's extra passes (gsph.model_passes)
        self.compiled = ["forces", "cells", "predict", "correct", "correct_symplectic", "verlet", "stats"] + self.models.compiled

    def workspace(self, state, grid, prm, scratch=("posm_p", "velr_p")):
        """Device buffers for a run: the state, its spare (the last good state after a sort),
        the integrator's scratch arrays (`scratch`: which of posm_p, velr_p, acc_p it uses) and
        the cell arrays."""
        b = self.backend
        ws = Workspace()
        ws.n = state.n
        state = state.with_pid_dtype()
        for name in scratch:
            if name not in ("posm_p", "velr_p", "acc_p"):
                raise ValueError(f"workspace scratch {name!r}: allowed posm_p, velr_p, acc_p")
        # the per-particle arrays, carved out of one allocation where the backend can (CUDA:
        # one cuMemAlloc instead of a dozen, each rounded up to the allocator's 2 MiB pages)
        specs = [(getattr(state, k).shape, getattr(state, k).dtype) for k in ARRAYS] * 2
        # posm_p has the positions' type (float64 in mixed precision)
        specs += [(state.posm.shape, state.posm.dtype if name == "posm_p" else self.F) for name in scratch]
        specs.append(((ws.n,), np.uint32))
        arrays = b.empty_many(specs) if hasattr(b, "empty_many") else [b.empty(*sp) for sp in specs]
        na = len(ARRAYS)
        for a, k in zip(arrays[:na], ARRAYS):
            b.copy_into(a, getattr(state, k)) if hasattr(b, "copy_into") else a.__setitem__(slice(None), getattr(state, k))
        ws.state = ParticleState(**dict(zip(ARRAYS, arrays[:na])))
        ws.spare = ParticleState(**dict(zip(ARRAYS, arrays[na:2 * na])))
        for name, a in zip(scratch, arrays[2 * na:]):
            setattr(ws, name, a)
        ws.cellid = arrays[-1]
        ws.no_mask = b.zeros((1,), np.uint8)
        ws.grid = grid
        ws.gridf = b.to_device(grid.gridf.astype(self.F))
        ws.gridn = b.to_device(grid.gridn.astype(np.uint32))
        ws.offset = b.zeros((grid.ncells + 1,), np.uint32)
        ws.prm = b.to_device(prm.astype(self.F))
        ws.rho0 = self.F(prm[pairs.P_RHO0])
        self.models.workspace(ws)
        self._init_workspace(ws)
        return ws

    def _init_workspace(self, ws):
        ws.lost_code = self.backend.zeros((ws.n,), np.uint32)

    def lost_code(self, ws):
        """The per-particle uint32 buffer of the lost-particle codes (a backend may lend one of
        its sort's buffers, which is free outside the sort)."""
        return ws.lost_code

    particle_work = PARTICLE_WORK

    # removal of lost particles ------------------------------------------------------------
    def lost_rows(self, ws, ops, posm=None, velr=None, acc=None, mask=None):
        """(rows to keep, lost rows, n_keep, n_lost): lost = fluid outside the domain box (with
        a mask: only rows with mask != 0). Index arrays on the backend (ops: gsph.decomp.ops.Ops)."""
        s = ws.state
        n = ws.n
        self.launch_lost(n, s.posm if posm is None else posm, s.velr if velr is None else velr,
                         s.acc if acc is None else acc, s.kind, ws.gridf, ws.prm,
                         ws.no_mask if mask is None else mask, np.int32(mask is not None), self.lost_code(ws))
        lists, counts = ops.select(self.lost_code(ws), n, 2)
        return lists[0], lists[1], int(counts[0]), int(counts[1])

    def compact(self, ws, ops, keep, m: int):
        """Keep the rows `keep[:m]` of the state (in that order) and shorten every per-particle
        array to m rows (views of the same buffers). The cell lists are stale afterwards: the
        caller sorts next. The spare buffers are overwritten."""
        for k in ARRAYS:
            ops.gather_into(getattr(ws.state, k), keep, m, getattr(ws.spare, k))
        ws.swap()
        for st in (ws.state, ws.spare):
            for k in ARRAYS:
                setattr(st, k, getattr(st, k)[:m])
        for name in self.particle_work:
            a = getattr(ws, name, None)
            if a is not None and a.shape[0] == ws.n:
                setattr(ws, name, a[:m])
        ws.n = m

    def _jit(self, fastmath):
        backend = self.backend

        def jit(fn):
            return backend.jit(fn, fastmath=fastmath)

        return jit

    # the passes ---------------------------------------------------------------------------
    def forces(self, ws, posm, velr, acc):
        self.models.before_forces(ws, posm, velr)
        self.launch_forces(ws.n, posm, velr, ws.state.kind, ws.cellid, ws.offset, ws.gridn, ws.prm,
                           *self.models.force_arrays(ws), acc)

    def forces_rows(self, ws, posm, velr, acc, idx, m: int):
        """The force pass of the particles idx[:m] only (the same compiled physics as `forces`;
        a model with a neighbour pre-pass, mDBC, SPS or Antuono's diffusion, needs the whole pass: not here)."""
        if self.models.prepass:
            raise RuntimeError("forces_rows: mDBC, SPS and Antuono's diffusion run a pre-pass over every particle; "
                               "use forces")
        if self._launch_forces_rows is None:
            self._launch_forces_rows = self.backend.rows_launcher(self.force_fn)
        self._launch_forces_rows(m, idx, posm, velr, ws.state.kind, ws.cellid, ws.offset, ws.gridn, ws.prm,
                                 *self.models.force_arrays(ws), acc)

    def predict(self, ws, dt):
        s = ws.state
        self.launch_predict(ws.n, s.posm, s.velr, s.acc, s.kind, self.F(dt), ws.rho0, ws.posm_p, ws.velr_p)

    def correct(self, ws, dt):
        s = ws.state
        # the midpoint rates are in state.acc (the predictor-corrector's second force pass)
        self.launch_correct(ws.n, s.posm, s.velr, s.acc, s.kind, self.F(dt), ws.rho0)

    def correct_symplectic(self, ws, dt):
        s = ws.state
        self.launch_correct_symplectic(ws.n, s.posm, s.velr, s.acc, ws.velr_p, s.kind, self.F(dt), ws.rho0)

    def verlet_checked(self, ws, dt, dtv, euler) -> Stats:
        """`verlet`, then the end-of-step `stats` of the new state with the rates in ws.acc_p
        (a backend may do both in one pass)."""
        self.verlet(ws, dt, dtv, euler)
        return self.stats(ws, acc=ws.acc_p)

    def verlet(self, ws, dt, dtv, euler):
        """The Verlet step from the rates in ws.acc_p; ws.state.acc holds (u, v, w, rho) of the
        step before (see gsph.integrators.Verlet)."""
        s = ws.state
        self.launch_verlet(ws.n, s.posm, s.velr, s.acc, ws.acc_p, s.kind, self.F(dt), self.F(dtv),
                           np.uint32(1 if euler else 0), ws.rho0)
