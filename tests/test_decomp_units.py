"""gsph.decomp pieces without MPI: slab bounds, rank -> GPU, packing, sub-grid cell indices."""

import numpy as np
import pytest

from gsph.backend import CPU
from gsph.decomp.comm import MPILaunchError, check_world_size, device_for_rank, launched_by_mpi, local_rank
from gsph.decomp.halo import pack, row_bytes, specs_of, unpack
from gsph.decomp.ops import column_ranges
from gsph.decomp.slabs import balanced_bounds, imbalance, local_columns, rank_of_column, slab_counts
from gsph.grid import Grid
from gsph.physics.record import Physics

from helpers import tank_case


def test_bounds_follow_particle_quantiles_not_lengths():
    hist = np.array([100] * 14 + [5] * 40)         # a dam break: the water at one end
    b = balanced_bounds(hist, 4)
    assert b[0] == 0 and b[-1] == len(hist) and (np.diff(b) >= 1).all()
    assert imbalance(slab_counts(hist, b)) == 0.0
    assert list(rank_of_column([0, 3, 5, 9])) == [0, 0, 0, 1, 1, 2, 2, 2, 2]
    assert local_columns([0, 3, 5, 9], 1) == (2, 4) and local_columns([0, 3, 5, 9], 0) == (0, 4)
    # every rank gets a column even where there are no particles
    assert (np.diff(balanced_bounds(np.array([0, 0, 50, 0, 0]), 5)) == 1).all()
    with pytest.raises(ValueError, match="at least 4 cell columns"):
        balanced_bounds(np.ones(3), 4)


def test_local_rank_precedence_and_device():
    env = {"SLURM_LOCALID": "3", "OMPI_COMM_WORLD_LOCAL_RANK": "1", "MPI_LOCALRANKID": "2"}
    assert local_rank(env=env) == 3
    assert local_rank(env={"OMPI_COMM_WORLD_LOCAL_RANK": "1", "MPI_LOCALRANKID": "2"}) == 1
    assert local_rank(env={"MPI_LOCALRANKID": "2", "PMI_LOCAL_RANK": "0"}) == 2
    assert local_rank(env={"PMI_LOCAL_RANK": "5"}) == 5
    assert local_rank(env={}) == 0                   # one rank, no MPI
    assert device_for_rank(n_gpus=4, env={"SLURM_LOCALID": "6"}) == 2
    assert device_for_rank(n_gpus=1, env={"SLURM_LOCALID": "3"}) == 0   # per-task binding
    assert not launched_by_mpi({})
    assert not launched_by_mpi({"PMI_SIZE": "1"})
    assert launched_by_mpi({"PMI_SIZE": "2"}) and launched_by_mpi({"OMPI_COMM_WORLD_SIZE": "4"})
    assert not launched_by_mpi({"SLURM_NTASKS": "4"})      # a batch shell, not a step
    assert launched_by_mpi({"SLURM_NTASKS": "4", "SLURM_STEP_ID": "0"})


def test_mismatched_launcher_and_mpi_library_refused():
    """Open MPI's mpi4py under MPICH's mpiexec (seen on the device image): each of the N
    processes sees a world of one rank and would run the whole case alone."""
    lib = "Open MPI v4.1.6, package: Debian OpenMPI\nmore lines"
    with pytest.raises(MPILaunchError, match=r"one of 2 ranks \(PMI_SIZE=2\) but MPI sees 1 rank.*Open MPI v4.1.6"):
        check_world_size(1, lib, env={"PMI_SIZE": "2"})
    check_world_size(2, lib, env={"PMI_SIZE": "2"})                  # agreed
    check_world_size(1, lib, env={})                                 # no launcher
    check_world_size(1, lib, env={"SLURM_NTASKS": "4"})              # a batch shell
    check_world_size(1, lib, env={"PMI_SIZE": "2", "GSPH_MPI": "1"}) # forced on, one rank


def test_pack_roundtrip():
    rng = np.random.default_rng(1)
    arrays = [rng.random((7, 4)), rng.integers(0, 2, 7).astype(np.uint8), np.arange(7, dtype=np.int64) << 40]
    buf = pack(arrays)
    assert buf.dtype == np.uint8 and buf.nbytes == 7 * row_bytes(specs_of(arrays))
    for a, b in zip(arrays, unpack(buf, 7, specs_of(arrays))):
        assert np.array_equal(a, b) and a.dtype == b.dtype


def test_column_ranges_are_sorted_row_by_row():
    # 3 columns x 2 rows; cells (x fastest) hold 2, 0, 1 | 3, 1, 0 particles
    counts = np.array([2, 0, 1, 3, 1, 0])
    offset = np.concatenate([[0], np.cumsum(counts)]).astype(np.uint32)
    assert list(column_ranges(offset, 3, 2, 0)) == [0, 1, 3, 4, 5]
    assert list(column_ranges(offset, 3, 2, 1)) == [6]
    assert list(column_ranges(offset, 3, 2, 2)) == [2]


@pytest.mark.parametrize("precision", ["double", "single"])
def test_slab_cells_are_global_cells_shifted(precision):
    """A particle's cell in a slab's grid is its global cell with the column shifted: the
    property that makes N ranks sort (and sum) like one rank."""
    case = tank_case(dim=2, dp=0.01, width=0.5, precision=precision)
    phys = Physics.from_case(case)
    F = phys.float_type
    grid = Grid.cover((0.0, 0.0), (0.5, 0.45), 2, 0.0286)
    k = CPU().kernels(phys)
    rng = np.random.default_rng(0)
    posm = np.zeros((2000, 4), F)
    posm[:, 0] = rng.random(2000) * 0.5
    posm[:, 1] = rng.random(2000) * 0.45
    # include positions on (rounded) cell edges
    posm[:50, 0] = (np.arange(50) % grid.ncell[0]) * grid.cell[0]
    gf = grid.gridf.astype(F)
    glob = np.empty(2000, np.uint32)
    k.launch_cells(2000, posm, gf, grid.gridn, glob)
    gx, gy = glob % grid.ncell[0], glob // grid.ncell[0]
    for x0, nx in [(0, 5), (4, 6), (grid.ncell[0] - 3, 3)]:
        sub = grid.slab(x0, nx)
        inside = (gx >= x0) & (gx < x0 + nx)
        loc = np.empty(2000, np.uint32)
        k.launch_cells(2000, posm, gf, sub.gridn, loc)
        assert np.array_equal((loc % nx)[inside], gx[inside] - x0)
        assert np.array_equal((loc // nx)[inside], gy[inside])


def test_bounds_keep_slabs_at_least_the_halo_wide():
    hist = np.array([0] * 10 + [500, 500] + [0] * 10)   # all particles in two columns
    b = balanced_bounds(hist, 3, min_width=4)
    assert b[0] == 0 and b[-1] == len(hist) and (np.diff(b) >= 4).all()
    assert local_columns(b, 1, width=4) == (b[1] - 4, b[2] - b[1] + 8)
    with pytest.raises(ValueError, match="at least 12 cell columns"):
        balanced_bounds(np.ones(11), 3, min_width=4)
    g = Grid.cover([0.0, 0.0], [1.0, 1.0], 2, 0.1)
    w = g.with_ghost_columns(2)
    assert w.ncell[0] == g.ncell[0] + 4 and w.lo[0] == pytest.approx(-0.2) and w.xwrap == (0.0, 1.0)
