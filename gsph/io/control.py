"""Run control: checkpoints, signals, the wall-time limit, progress and the timing breakdown.

Signals (OUTPUT.md 5.3): SIGINT, SIGTERM and SIGUSR1 only set a flag; the current step is
finished, then every rank agrees on the flag (`sim.allreduce(flag, "max")`), so that all of them
stop after the same step: the output is flushed, a checkpoint written and the run returns with
`sim.stop_reason` set. `gsph` then exits with 85 ("checkpointed, not finished": requeue) for
SIGTERM, SIGUSR1 and the wall-time limit, and 130 for SIGINT. SIGUSR1 also prints the timing
breakdown (as GPUSPH's show_timing). A second SIGINT interrupts at once.

Timing: the kernels are wrapped so that each pass is timed by phase (neighbours = the cell
sort, forces, integration = updates and reductions, output = the callbacks); on CUDA each timed
pass is synchronised so that the times belong to their phase.
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import threading
import time

EXIT_REQUEUE = 85
EXIT_INTERRUPTED = 130

# flag codes: the largest wins in the allreduce
_CODES = {"SIGINT": 1, "wall_time_limit": 2, "SIGUSR1": 3, "SIGTERM": 4}
_NAMES = {v: k for k, v in _CODES.items()}

PHASES = ("neighbours", "forces", "integration", "output", "checkpoint")
_PHASE_OF = {"sort": "neighbours", "forces": "forces", "predict": "integration", "correct": "integration",
             "correct_symplectic": "integration", "stats": "integration", "verlet": "integration",
             "verlet_checked": "integration"}


def exit_code(reason) -> int:
    if reason is None:
        return 0
    return EXIT_INTERRUPTED if reason == "SIGINT" else EXIT_REQUEUE


class TimedKernels:
    """Delegates to the kernels, adding the wall time of each pass to its phase."""

    def __init__(self, kernels, timers, sync=None):
        object.__setattr__(self, "_k", kernels)
        object.__setattr__(self, "_timers", timers)
        object.__setattr__(self, "_sync", sync)

    def __getattr__(self, name):
        attr = getattr(self._k, name)
        phase = _PHASE_OF.get(name)
        if phase is None or not callable(attr):
            return attr
        timers, sync = self._timers, self._sync

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            out = attr(*args, **kwargs)
            if sync is not None:
                sync()
            timers[phase] = timers.get(phase, 0.0) + time.perf_counter() - t0
            return out

        return timed

    def __setattr__(self, name, value):
        setattr(self._k, name, value)


class RunControl:
    def __init__(self, sim, signals: bool = False, progress: bool = True):
        self.sim = sim
        case = sim.case
        self.signals = signals
        self.progress = progress
        self.flag = 0
        self.interrupts = 0
        self.timers = {p: 0.0 for p in PHASES}
        self.wall0 = time.perf_counter()
        self.last_ckpt_wall = self.wall0
        self.last_print = self.wall0
        self.ck = case.checkpoint
        self.wall_limit = case.run.wall_time_limit
        self.old_handlers = {}
        self.bar = None
        self.checkpoints = []
        self.after_first = None   # (wall, timers, exchange walls) at the end of the first step

    # ------------------------------------------------------------------------- lifecycle
    def begin(self):
        sim = self.sim
        sync = sim.backend.synchronize if sim.backend.name == "cuda" else None
        self.kernels = sim.kernels
        sim.kernels = TimedKernels(sim.kernels, self.timers, sync)
        if self.signals and threading.current_thread() is threading.main_thread():
            for name in ("SIGINT", "SIGTERM", "SIGUSR1"):
                sig = getattr(signal, name, None)
                if sig is not None:
                    self.old_handlers[sig] = signal.signal(sig, self._handler)
        if self.progress and sim.is_root and sys.stderr.isatty() and sim.case.output.progress_interval >= 0:
            try:
                from tqdm import tqdm

                import shutil

                # a terminal that reports no width (some ptys) would get an empty bar
                size = shutil.get_terminal_size((100, 24))
                self.bar = tqdm(total=sim.case.time.t_end, initial=sim.t, unit="s", unit_scale=False,
                                ncols=size.columns or 100, nrows=size.lines or 24,
                                bar_format="{l_bar}{bar}| t = {n:.4f}/{total:g} s [{elapsed}<{remaining}{postfix}]",
                                leave=True)
            except ImportError:  # pragma: no cover - tqdm is a dependency
                self.bar = None

    def close_bar(self):
        if self.bar is not None:
            self.bar.n = min(self.sim.t, self.sim.case.time.t_end)
            self.bar.refresh()
            self.bar.close()
            self.bar = None

    def end(self):
        sim = self.sim
        sim.kernels = self.kernels
        for sig, old in self.old_handlers.items():
            signal.signal(sig, old)
        self.old_handlers = {}
        self.close_bar()

    def _handler(self, signum, frame):
        name = signal.Signals(signum).name
        if name == "SIGINT":
            self.interrupts += 1
            if self.interrupts > 1:
                raise KeyboardInterrupt
        self.flag = max(self.flag, _CODES[name])
        if name == "SIGUSR1":
            # printed on the next step boundary, from the loop (not inside the handler)
            self.print_timing_pending = True

    # ------------------------------------------------------------------------- each step
    def report_progress(self, dt: float):
        sim = self.sim
        if not self.progress or not sim.is_root or sim.case.output.progress_interval < 0:
            return
        now = time.perf_counter()
        if self.bar is not None:
            self.bar.n = min(sim.t, sim.case.time.t_end)
            if now - self.last_print >= min(0.2, sim.case.output.progress_interval):
                self.last_print = now
                sps = sim.stats.steps_per_second()
                self.bar.set_postfix_str(f"dt {dt:.2e} s, step {sim.step}, {sps * sim.ws.n:.3e} particle-steps/s",
                                         refresh=True)
            return
        if now - self.last_print >= sim.case.output.progress_interval:
            self.last_print = now
            sim.log(sim.progress_line(dt))

    def after_step(self) -> str | None:
        """Periodic checkpoints and the stop checks; returns the stop reason or None."""
        sim = self.sim
        now = time.perf_counter()
        if sim.stats.steps == 1 and self.after_first is None:
            # the first step carries the compilation and the first exchanges' set-up: the
            # timing summary also gives the phases without it
            walls = dict(sim.decomp.wall) if sim.decomp is not None else {}
            self.after_first = (now, dict(self.timers), walls)
        flag = self.flag
        if self.wall_limit is not None and now - self.wall0 >= self.wall_limit:
            flag = max(flag, _CODES["wall_time_limit"])
        flag = int(sim.allreduce(flag, "max"))
        if getattr(self, "print_timing_pending", False) or flag == _CODES["SIGUSR1"]:
            self.print_timing_pending = False
            if sim.is_root:
                sim.log(self.timing_summary())
        if flag:
            reason = _NAMES[flag]
            self.close_bar()
            self.checkpoint(f"stop: {reason}")
            return reason
        due = (self.ck.every_steps is not None and sim.step % self.ck.every_steps == 0)
        if self.ck.wall_interval is not None:
            # rank 0's clock decides, so that every rank checkpoints at the same step
            due_wall = int(sim.allreduce(int(sim.is_root and now - self.last_ckpt_wall >= self.ck.wall_interval), "max"))
            due = due or bool(due_wall)
        if due:
            self.checkpoint("periodic")
        return None

    # ------------------------------------------------------------------------- checkpoints
    def checkpoint(self, why: str = ""):
        """Flush every output, then write this rank's state and (rank 0) the manifest."""
        from .checkpoint import checkpoint_paths, write_checkpoint, write_manifest
        from .series import SeriesCallback

        sim = self.sim
        if not sim.write_output:
            return None
        t0 = time.perf_counter()
        for cb in sim.callbacks:
            if hasattr(cb, "flush"):
                if isinstance(cb, SeriesCallback):
                    cb.flush(sim, patience=30.0)
                else:
                    cb.flush(sim)
        # A decomposed run gathers its owned particles on rank 0 (host_state is collective), so
        # the checkpoint is one file, whatever the number of ranks.
        state = sim.host_state()
        rank, nranks = 0, 1
        path, manifest = checkpoint_paths(sim.out_dir, sim.step, rank)
        extra = {"integrator": json.dumps(integrator_state(sim.integrator)),
                 "callbacks": json.dumps({cb.name: cb.state() for cb in sim.callbacks if hasattr(cb, "state")}),
                 "rank": rank, "ranks": nranks, "reason": why, "dt": float(getattr(sim, "dt", 0.0)),
                 "lost_particles": int(sim.stats.lost), "lost_fluid_mass": float(sim.stats.lost_mass)}
        if state is not None:
            write_checkpoint(path, state, t=sim.t, step=sim.step, case=sim.case, extra=extra)
        sim.allreduce(0, "max")  # every rank's file is complete before the manifest names it
        if sim.is_root:
            write_manifest(sim.out_dir, sim.step, sim.t, nranks, sim.case.checkpoint.keep)
            sim.log(f"gsph: checkpoint at step {sim.step}, t = {sim.t:.6g} s ({why}): {manifest}")
        self.checkpoints.append(manifest)
        self.last_ckpt_wall = time.perf_counter()
        self.timers["checkpoint"] += self.last_ckpt_wall - t0
        return manifest

    # ------------------------------------------------------------------------- timing
    def timing_summary(self) -> str:
        sim = self.sim
        total = time.perf_counter() - self.wall0
        parts = [f"{p} {self.timers[p]:.3f} s ({100 * self.timers[p] / total:.0f}%)" for p in PHASES if total > 0]
        other = total - sum(self.timers.values())
        if sim.decomp is not None:  # this rank's exchanges (outside the timed kernel passes)
            for name, wall in sim.decomp.wall.items():
                parts.append(f"{name} {wall:.3f} s ({100 * wall / total:.0f}%)" if total > 0 else name)
                other -= wall
        parts.append(f"other {other:.3f} s")
        text = f"gsph: timing over {sim.stats.steps} steps, wall {total:.3f} s: " + ", ".join(parts)
        if self.after_first is not None and sim.stats.steps > 1:
            t1, timers1, walls1 = self.after_first
            span = time.perf_counter() - t1
            phases = {k: v - timers1[k] for k, v in self.timers.items()}
            if sim.decomp is not None:
                phases.update({k: v - walls1.get(k, 0.0) for k, v in sim.decomp.wall.items()})
            later = [f"{k} {v:.3f} s ({100 * v / span:.0f}%)" for k, v in phases.items() if span > 0]
            later.append(f"other {span - sum(phases.values()):.3f} s")
            text += (f"\ngsph: timing after the first step ({sim.stats.steps - 1} steps), wall {span:.3f} s: "
                     + ", ".join(later))
        return text


def integrator_state(integrator) -> dict:
    """The integrator's own numbers (e.g. the symplectic scheme's last |a|max^2, |v|max^2)."""
    out = {}
    for k, v in vars(integrator).items():
        if isinstance(v, (bool, int, float)):
            out[k] = v
        elif hasattr(v, "item") and getattr(v, "shape", None) == ():
            out[k] = v.item()
    return out
