"""Communicator setup: is this an MPI run, which rank am I on my node, which GPU is mine.

`gsph` runs as one rank without mpirun: MPI is initialised only when a launcher's environment
says this process is one of several ranks (so a plain `gsph case.toml` never touches MPI).
Rank -> GPU by node-local rank, as shared/design/OUTPUT.md section 5.1 describes: SLURM_LOCALID
(srun), OMPI_COMM_WORLD_LOCAL_RANK (Open MPI), MPI_LOCALRANKID / PMI_LOCAL_RANK (MPICH, Intel
MPI), else a shared-memory split of the communicator; device = local_rank % n_gpus, so a site
that binds one GPU per task (n_gpus = 1) works too.
"""

from __future__ import annotations

import os
import socket
import sys
import traceback

# Variables a launcher sets in every rank, with the number of ranks where the launcher gives it.
_SIZE_VARS = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS", "SLURM_NTASKS")
_RANK_VARS = ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK", "SLURM_PROCID")
LOCAL_RANK_VARS = ("SLURM_LOCALID", "OMPI_COMM_WORLD_LOCAL_RANK", "MPI_LOCALRANKID", "PMI_LOCAL_RANK")


class MPILaunchError(RuntimeError):
    """The launcher started several ranks but MPI does not see them (mismatched MPIs)."""


def launcher_size(env=None):
    """(variable, ranks) of the first launcher variable that says this process is one of
    several ranks, else None."""
    env = os.environ if env is None else env
    for var in _SIZE_VARS:
        try:
            n = int(env.get(var, "1"))
        except ValueError:
            continue
        # SLURM_NTASKS alone is also set in a batch shell: only trust it inside a step
        if n > 1 and not (var == "SLURM_NTASKS" and "SLURM_STEP_ID" not in env):
            return var, n
    return None


def launched_by_mpi(env=None) -> bool:
    """True when a launcher started this process as one of several ranks (or GSPH_MPI=1)."""
    env = os.environ if env is None else env
    if env.get("GSPH_MPI") in ("0", "1"):
        return env["GSPH_MPI"] == "1"
    return launcher_size(env) is not None


def check_world_size(size: int, library: str, env=None) -> None:
    """Refuse a run whose launcher started several ranks that each see an MPI of one rank: the
    launcher (mpiexec, srun's MPI plugin) belongs to another MPI than the library mpi4py loaded,
    and every process would run the whole case alone, writing the same files."""
    env = os.environ if env is None else env
    got = launcher_size(env)
    if got is None or size > 1 or env.get("GSPH_MPI") == "1":
        return
    var, n = got
    lib = library.strip().splitlines()[0] if library.strip() else "unknown"
    raise MPILaunchError(
        f"this process was started as one of {n} ranks ({var}={n}) but MPI sees 1 rank: the launcher "
        f"belongs to another MPI than the library mpi4py loaded ({lib}). Launch with that MPI's "
        f"mpiexec/mpirun (or srun --mpi= its plugin), or load the launcher's MPI in mpi4py "
        f"(MPI4PY_LIBMPI=/path/to/its/libmpi.so). Nothing was run.")


def world():
    """MPI.COMM_WORLD when this is a run of several ranks, else None (one rank, no MPI).
    Raises MPILaunchError when the launcher and mpi4py's MPI disagree on the number of ranks."""
    if not launched_by_mpi():
        return None
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    check_world_size(comm.Get_size(), MPI.Get_library_version())
    return comm if comm.Get_size() > 1 else None


def local_rank(comm=None, env=None) -> int:
    """This rank's index among the ranks of its node."""
    env = os.environ if env is None else env
    for var in LOCAL_RANK_VARS:
        if var in env:
            try:
                return int(env[var])
            except ValueError:
                pass
    if comm is None:
        return 0
    from mpi4py import MPI

    node = comm.Split_type(MPI.COMM_TYPE_SHARED, key=comm.Get_rank())
    try:
        return node.Get_rank()
    finally:
        node.Free()


def device_for_rank(comm=None, n_gpus: int | None = None, env=None) -> int:
    """local_rank % n_gpus (0 without GPUs)."""
    if n_gpus is None:
        n_gpus = visible_gpus()
    return local_rank(comm, env) % n_gpus if n_gpus > 0 else 0


def visible_gpus() -> int:
    try:
        from numba import cuda

        from ..backend import simulator_active

        if simulator_active() or not cuda.is_available():
            return 0
        return len(cuda.gpus)
    except Exception:
        return 0


def describe_rank(comm, backend) -> str:
    rank = comm.Get_rank() if comm is not None else 0
    size = comm.Get_size() if comm is not None else 1
    text = f"rank {rank}/{size} on {socket.gethostname()}, local rank {local_rank(comm)}, {backend.describe()}"
    if getattr(backend, "name", "") == "cuda":
        try:
            from numba import cuda

            from ..backend import simulator_active

            if not simulator_active():
                dev = cuda.get_current_device()
                uuid = getattr(dev, "uuid", None)
                text += f", GPU {backend.device}" + (f" ({uuid})" if uuid else "")
        except Exception:
            pass
    return text


def abort(comm, exc: BaseException, code: int = 1):
    """An unexpected error on one rank: print it with the rank, then stop every rank (no rank is
    left waiting in a collective call)."""
    rank = comm.Get_rank() if comm is not None else 0
    print(f"gsph: error on rank {rank}: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
    traceback.print_exception(exc, file=sys.stderr)
    sys.stderr.flush()
    sys.stdout.flush()
    if comm is not None:
        import time

        time.sleep(0.5)  # let the launcher forward the message before it kills the ranks
        comm.Abort(code)
    raise exc
