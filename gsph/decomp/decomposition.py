"""The decomposition of one run over the ranks of a communicator: slabs of whole cell columns
along x (gsph.decomp.slabs), each rank owning the particles of its columns.

Layout of a rank's particle arrays (views of capacity buffers): before the cell sort, the owned
particles [0, n_owned), then the halo copies of the neighbours' edge columns; after the sort
they are mixed in (cell, id) order, and ws.dd_owned marks the owned ones. The force pass and
the updates run over all of them (a halo copy's own rates are never used: it is refreshed from
its owner before every force pass and dropped before the next migration); the reductions (time
step, health check) and the output count only the owned ones.

At a cell sort (Simulation.sort: when the global drift since the last one reaches half the
skin, so every rank sorts at the same steps, or every step with sph.reuse_cells = false):
global columns -> (balance_every steps or more since the last check) load balance -> migration
-> halo copies (of the edge `width` columns, gsph.decomp.halo.halo_width) -> sort -> owned mask
and halo index lists. Between sorts the particles keep their rank and their rows, and the halo
copies are the same particles, refreshed by index: the skin argument of one rank's reused cell
lists holds for them (a neighbour within 2h now was within 2h + skin at the sort, in a column
the halo holds). The first force pass after a sort needs no refresh (the copies were sent with
that state); every later one refreshes them, with decomp.overlap split around the refresh
(Decomposition.forces). The global particle count and the total mass are checked at every
balance check, less the fluid particles removed when they left the domain
(Simulation.remove_lost: they stop being owned, and the next sort, due at once, drops them).
"""

from __future__ import annotations

import math
import time
from dataclasses import fields

import numpy as np

from ..pairs import set_grid_params
from ..state import ParticleState
from .halo import Halo, halo_width
from .migrate import migrate
from .ops import Ops
from .slabs import balanced_bounds, imbalance, local_columns, rank_of_column, slab_counts


def _ptr(a) -> int:
    try:
        return int(a.__array_interface__["data"][0])
    except AttributeError:
        return int(a.__cuda_array_interface__["data"][0])


def _is_array(a) -> bool:
    return hasattr(a, "shape") and hasattr(a, "dtype") and len(getattr(a, "shape", ())) >= 1


class DecompositionError(RuntimeError):
    """The decomposition's own checks failed (same on every rank: raised collectively)."""


class Decomposition:
    def __init__(self, sim, comm, options, state=None):
        """Slabs over `state` (default: the scene's initial particles; a restart passes the
        checkpoint's, gathered in one file, so any number of ranks can continue it)."""
        self.sim = sim
        self.comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()
        self.backend = sim.backend
        self.kernels = sim.kernels
        self.ops = Ops(sim.backend)
        self.options = options
        self.every = int(options.balance_every)
        self.target = float(options.max_imbalance)
        self.capacity_factor = float(options.capacity_factor)
        self.cuda_aware = bool(options.cuda_aware) and self.backend.name == "cuda"
        # the force pass split around a host-staged halo refresh (see forces); its search reach
        models = sim.kernels.models
        self.overlap = bool(options.overlap) and not (models.prepass or self.cuda_aware)
        self.reach = int(sim.phys.cell_reach)
        self.rows = None      # after a sort with overlap: (interior idx, m, the rest idx, m)
        self.fresh = None     # after a sort: the state arrays whose halo copies are current
        self.refreshes = {"sent": 0, "skipped": 0, "overlapped": 0, "device": 0}
        # halo columns per face (gsph.decomp.halo.halo_width); every slab is at least this wide
        self.width = halo_width(sim)
        # the global grid; periodic along x: with `width` ghost columns at either end, where the
        # slabs at the ends of the ring keep their neighbours' copies shifted by the period
        self.periodic = bool(sim.phys.periodic_x)
        self.ghost = self.width if self.periodic else 0
        self.period = sim.grid.hi[0] - sim.grid.lo[0]
        self.grid = sim.grid.with_ghost_columns(self.width) if self.periodic else sim.grid
        self.nxg = self.grid.ncell[0]
        self.nrows = self.grid.ncell[1] * self.grid.ncell[2]
        self.ncells_global = self.grid.ncells
        self.fields = [f.name for f in fields(ParticleState)]
        self.migrated = 0
        self.rebalances = 0
        # wall time of this rank's exchanges (the run's timing summary reports them)
        self.wall = {"migration": 0.0, "halo": 0.0}
        self.sorted_once = False
        self.sort_due = False     # a sort at the next step whatever the skin (after a removal)
        self.checked_at = 0       # the step of the last balance (or conservation) check
        F = sim.phys.float_type
        self.F = F
        self.P = sim.phys.pos_type

        st = sim.scene.state if state is None else state
        self.n_total = st.n
        self.mass_total = float(np.sum(np.asarray(st.posm[:, 3], np.float64)))
        cols = self.host_columns(st.posm)
        hist = np.bincount(cols, minlength=self.nxg)
        self.bounds = self._balanced(hist)
        self.imbalance = imbalance(slab_counts(hist, self.bounds))
        mine = (cols >= self.bounds[self.rank]) & (cols < self.bounds[self.rank + 1])
        local = ParticleState(**{k: np.ascontiguousarray(getattr(st, k)[mine]) for k in self.fields})
        n = local.n
        self.cap = self._capacity(n)
        padded = ParticleState(**{k: _pad(getattr(local, k), self.cap) for k in self.fields})
        ws = self.kernels.workspace(padded, self.grid, sim.prm, sim.integrator.scratch)
        b = self.backend
        if b.name == "cuda":
            # one rank keeps the sort's temporaries in the integrator's scratch (gsph.cuda.kernels);
            # here buffers are known by their device pointer, and perm would share posm_p's
            ws.slot = b.empty((self.cap,), np.uint32)
            ws.perm = b.empty((self.cap,), np.uint32)
        ws.dd_owned = b.zeros((self.cap,), np.uint8)
        ws.dd_col = b.zeros((self.cap,), np.uint32)
        ws.dd_code = b.zeros((self.cap,), np.uint32)
        self.ws = ws
        self._collect()
        self.ops.put(ws.dd_owned, 0, np.ones(n, np.uint8))
        self.gridn_global = b.to_device(np.array([self.nxg, 1, 1, 0, self.nxg, 0], np.uint32))
        self.identity = b.to_device(np.arange(self.nxg, dtype=np.int32))
        self._set_bounds(self.bounds)
        self._set_local_grid()
        self.n_owned = n
        self._rebind(n)
        self.halo = Halo(self)
        self.counts = np.array(comm.allgather(n), np.int64)
        if int(self.counts.sum()) != self.n_total:
            raise DecompositionError(f"the slabs hold {int(self.counts.sum())} particles of {self.n_total}")

    # --------------------------------------------------------------------------- buffers
    def _capacity(self, n: int) -> int:
        cap = max(64, int(math.ceil(self.capacity_factor * n)))
        while cap in (self.ncells_global, self.ncells_global + 1):
            cap += 1
        return cap

    def _slots(self):
        ws = self.ws
        for name, val in list(vars(ws).items()):
            if isinstance(val, ParticleState):
                for f in self.fields:
                    yield val, f, getattr(val, f)
            elif _is_array(val):
                yield ws, name, val

    def _collect(self):
        """Remember the capacity buffers behind the workspace arrays (by device pointer), so that
        views of the live rows can be taken whatever the sort swapped."""
        self.particle_bases, self.cell_bases = {}, {}
        for _, name, a in self._slots():
            if a.shape[0] == self.cap:
                known = self.particle_bases.get(_ptr(a))
                if known is not None and (known.shape != a.shape or known.dtype != a.dtype):
                    raise DecompositionError(f"workspace array {name!r} shares its buffer with another "
                                             "of another shape: the decomposition tracks buffers by pointer")
                self.particle_bases[_ptr(a)] = a
            elif a.shape[0] in (self.ncells_global, self.ncells_global + 1):
                self.cell_bases[_ptr(a)] = (a, a.shape[0] - self.ncells_global)

    def base(self, view):
        return self.particle_bases[_ptr(view)]

    def _rebind(self, n: int):
        """Every per-particle array -> its first n rows; every per-cell array -> the local grid."""
        nc = self.ws.grid.ncells
        for obj, name, a in self._slots():
            p = _ptr(a)
            if p in self.particle_bases:
                setattr(obj, name, self.particle_bases[p][:n])
            elif p in self.cell_bases:
                base, extra = self.cell_bases[p]
                setattr(obj, name, base[:nc + extra])
        self.ws.n = n

    def ensure_capacity(self, need: int):
        """Grow every per-particle buffer (keeping its contents) when `need` rows do not fit."""
        if need <= self.cap:
            return
        old_cap = self.cap
        self.cap = self._capacity(max(need, int(1.5 * old_cap)))
        b = self.backend
        new = {}
        for p, a in self.particle_bases.items():
            grown = b.empty((self.cap,) + tuple(a.shape[1:]), a.dtype)
            if b.name == "cuda":
                grown[:old_cap].copy_to_device(a)
            else:
                grown[:old_cap] = a
            new[p] = grown
        for obj, name, a in self._slots():
            p = _ptr(a)
            if p in new:
                setattr(obj, name, new[p][:a.shape[0]])
        self.particle_bases = {_ptr(a): a for a in new.values()}
        self.resizes = getattr(self, "resizes", 0) + 1

    # ----------------------------------------------------------------------------- slabs
    def host_columns(self, posm) -> np.ndarray:
        """Global cell columns of host positions, as the cell-index kernel computes them."""
        F = self.F
        P = self.P    # mixed precision: float64 positions, the grid numbers in float32
        gf = self.grid.gridf.astype(F).astype(P)
        f = (np.asarray(posm[:, 0], P) - gf[0]) * gf[3]
        col = np.zeros(len(f), np.int64)
        ok = f >= 0
        col[ok] = np.minimum(np.floor(f[ok]), self.nxg - 1).astype(np.int64)
        return col

    def _balanced(self, hist):
        """Bounds over the real columns (the ghost columns, if any, hold no owned particle)."""
        g = self.ghost
        if not g:
            return balanced_bounds(hist, self.size, self.width)
        return balanced_bounds(np.asarray(hist)[g:len(hist) - g], self.size, self.width) + g

    def _set_bounds(self, bounds):
        self.bounds = np.asarray(bounds, np.int64)
        owner = np.zeros(self.nxg, np.int32)   # ghost columns: their neighbour slab's rank
        owner[self.ghost:self.nxg - self.ghost] = rank_of_column(self.bounds)[self.ghost:]
        owner[self.nxg - self.ghost:] = self.size - 1
        self.rank_of_col = self.backend.to_device(owner)
        # the x range this rank owns: samplers (gauges, probes) sum only its particles (with
        # periodic x the ends stop at the box: the images beyond it belong to the other end)
        g = self.grid
        lo = g.lo[0] + self.bounds[self.rank] * g.cell[0] if self.rank > 0 or self.periodic else -np.inf
        hi = (g.lo[0] + self.bounds[self.rank + 1] * g.cell[0] if self.rank + 1 < self.size or self.periodic
              else np.inf)
        self.sim.owned_x_range = (float(lo), float(hi))

    def _set_local_grid(self):
        x0, nx = local_columns(self.bounds, self.rank, self.nxg, self.width)
        g = self.ws.grid if hasattr(self.ws, "grid") else None
        if g is None or g.x0 != x0 or g.ncell[0] != nx or g.nx_global == 0:
            self.ws.grid = self.grid.slab(x0, nx)
            self.ws.gridn = self.backend.to_device(self.ws.grid.gridn.astype(np.uint32))
            # the grid's entries of prm (the trimmed rows of cells of h) for this slab
            prm = set_grid_params(np.array(self.sim.prm), self.ws.grid, self.sim.skin, self.sim.h)
            self.ws.prm = self.backend.to_device(prm.astype(self.ws.prm.dtype))

    def _balance_check(self, n: int):
        """Static slabs: only the conservation checks and the imbalance for the progress line."""
        every, self.every = self.every, 0
        target, self.target = self.target, float("inf")
        try:
            self._balance(n)
        finally:
            self.every, self.target = every, target

    def _balance(self, n: int):
        """Global histogram of the owned particles over the columns; new bounds when the
        imbalance exceeds the target and the new bounds are better. Checks the total mass."""
        ws, ops = self.ws, self.ops
        ops.destination(n, ws.dd_col, ws.dd_owned, self.identity, np.uint32(self.nxg), ws.dd_code)
        hist = self.sim.allreduce(ops.bincount(ws.dd_code, n, self.nxg), "sum")
        if int(hist.sum()) != self.n_total:
            raise DecompositionError(f"{int(hist.sum())} particles on the ranks, {self.n_total} at the start")
        now = imbalance(slab_counts(hist, self.bounds))
        # move the bounds once half the allowed imbalance is used: the drift until the next
        # check then stays within it
        if now > 0.5 * self.target:
            nb = self._balanced(hist)
            if imbalance(slab_counts(hist, nb)) < now and not np.array_equal(nb, self.bounds):
                self._set_bounds(nb)
                self.rebalances += 1
        self.counts = slab_counts(hist, self.bounds)   # after this step's migration
        self.imbalance = imbalance(self.counts)
        self.check_mass()

    def check_mass(self):
        m = self.owned_host(["posm"])["posm"][:, 3].astype(np.float64).sum()
        total = self.sim.allreduce(float(m), "sum")
        if not abs(total - self.mass_total) <= 1e-9 * abs(self.mass_total):
            raise DecompositionError(f"total mass {total!r} on the ranks, {self.mass_total!r} at the start")

    # ------------------------------------------------------------------------ each step
    def _lap(self, key, t0):
        self.backend.synchronize()
        t1 = time.perf_counter()
        self.wall[key] += t1 - t0
        return t1

    def before_sort(self):
        """Migration and halo copies: afterwards ws.state holds [owned | halo copies]."""
        t0 = time.perf_counter()
        ws = self.ws
        n = ws.n
        self.kernels.launch_cells(n, ws.state.posm, ws.gridf, self.gridn_global, ws.dd_col)
        # checks at the first sort once balance_every (or, balance off, 100) steps have passed
        step = self.sim.step
        if self.every > 0 and step - self.checked_at >= self.every:
            self._balance(n)
            self.checked_at = step
        elif self.every == 0 and step - self.checked_at >= 100:
            self._balance_check(n)
            self.checked_at = step
        self.sort_due = False
        self.n_owned = migrate(self)
        self._rebind(self.n_owned)
        self._set_local_grid()
        t0 = self._lap("migration", t0)
        n_local = self.halo.send_before_sort()
        self._rebind(n_local)
        self._lap("halo", t0)

    def after_sort(self):
        t0 = time.perf_counter()
        ws = self.ws
        g = ws.grid
        self.ops.owned_of_cell(ws.n, ws.cellid, np.uint32(g.ncell[0]),
                               np.uint32(self.bounds[self.rank] - g.x0),
                               np.uint32(self.bounds[self.rank + 1] - g.x0), ws.dd_owned)
        self.halo.index_lists()
        self.sorted_once = True
        # the copies were sent with the state as it is now: the first force pass needs no refresh
        self.fresh = (_ptr(ws.state.posm), _ptr(ws.state.velr))
        if self.overlap:
            # interior: particles whose search (reach R columns) stays in my columns on the
            # sides that have a neighbour
            lo = self.bounds[self.rank] - g.x0
            hi = self.bounds[self.rank + 1] - g.x0
            a = lo + (self.reach if self.halo.peer["left"] is not None else 0)
            b = hi - (self.reach if self.halo.peer["right"] is not None else 0)
            self.ops.owned_of_cell(ws.n, ws.cellid, np.uint32(g.ncell[0]), np.uint32(a), np.uint32(max(a, b)),
                                   ws.dd_code)
            self.rows = self.ops.split(ws.dd_code, ws.n)
        self._lap("halo", t0)

    def refresh(self, arrays):
        """The halo copies of `arrays` refreshed from their owners (before a force pass)."""
        t0 = time.perf_counter()
        self.halo.refresh(arrays)
        self.refreshes["sent"] += 1
        self._lap("halo", t0)

    def forces(self, posm, velr, acc, kernels) -> float:
        """The force pass with (posm, velr) and fresh halo copies of them; `kernels`: the run's
        (timed) kernels. Right after a sort the copies are current (no refresh). Otherwise the
        refresh, and with decomp.overlap the pass split around it: the interior particles'
        pass is launched between sending and receiving (asynchronous on the GPU), the rest
        after the copies arrived. Returns the wall time of a split pass's kernels (for the
        forces phase; the halo's share goes to wall['halo']), else 0."""
        ws = self.ws
        fresh, self.fresh = self.fresh, None
        if fresh is not None and fresh == (_ptr(posm), _ptr(velr)):
            self.refreshes["skipped"] += 1
            kernels.forces(ws, posm, velr, acc)
            return 0.0
        if not self.overlap or not self.halo.faces():
            self.refresh((posm, velr))
            kernels.forces(ws, posm, velr, acc)
            return 0.0
        raw = self.kernels
        inner, m_inner, rest, m_rest = self.rows
        t0 = time.perf_counter()
        pending = self.halo.start_refresh((posm, velr))
        t1 = time.perf_counter()
        raw.forces_rows(ws, posm, velr, acc, inner, m_inner)
        t2 = time.perf_counter()
        self.halo.wait_refresh(pending)
        t3 = time.perf_counter()
        self.halo.finish_refresh(pending)
        raw.forces_rows(ws, posm, velr, acc, rest, m_rest)
        self.backend.synchronize()
        t4 = time.perf_counter()
        self.refreshes["overlapped"] += 1
        self.wall["halo"] += (t1 - t0) + (t3 - t2)
        return (t2 - t1) + (t4 - t3)

    # ---------------------------------------------------------------------------- output
    def owned_host(self, names=None, spare: bool = False) -> dict:
        """Host copies of this rank's owned particles: the current state (owned rows marked
        by ws.dd_owned), or with spare=True the state before the last sort (its first n_owned
        rows: the last good state)."""
        ws, ops = self.ws, self.ops
        names = self.fields if names is None else names
        if spare and self.sorted_once:
            return {k: np.array(ops.to_host(getattr(ws.spare, k)[:self.n_owned])) for k in names}
        lists, counts = ops.select(ws.dd_owned, ws.n, 2)
        m = int(counts[1])
        return {k: np.array(ops.to_host(ops.gather(getattr(ws.state, k), lists[1], m))) for k in names}

    def gather_state(self, spare: bool = False):
        """The owned particles of all ranks on rank 0 (a ParticleState there, None elsewhere)."""
        parts = self.comm.gather(self.owned_host(spare=spare), root=0)
        if self.rank != 0:
            return None
        return ParticleState(**{k: np.concatenate([p[k] for p in parts]) for k in self.fields})

    def describe(self) -> str:
        widths = np.diff(self.bounds)
        return (f"MPI: {self.size} ranks, slabs along x of {'/'.join(map(str, widths))} cell columns "
                f"(halos of {self.width} column{'s' if self.width > 1 else ''}) "
                f"(bounds {list(map(int, self.bounds))}), particles per rank "
                f"{'/'.join(map(str, self.counts))}, imbalance {self.imbalance:.1%}; load balance "
                + (f"every {self.every} steps to {self.target:.0%}" if self.every else "off")
                + ("; CUDA-aware halos" if self.cuda_aware else "; halos staged through the host")
                + ("; force pass overlapped with the halo refresh" if self.overlap else ""))


def _pad(a, cap):
    out = np.zeros((cap,) + a.shape[1:], a.dtype)
    out[: len(a)] = a
    return out
