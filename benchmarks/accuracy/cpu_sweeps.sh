#!/bin/bash
# The CPU sweeps behind docs/accuracy.md (2D, coarse). Then: python -m gsph.sweep.report
#   OMP_WAIT_POLICY=passive NUMBA_NUM_THREADS=1 bash benchmarks/accuracy/cpu_sweeps.sh [OUT_ROOT]
set -u
OUT=${1:-out/accuracy}
S="python -m gsph sweep --in-process"
DB="cases/dambreak2d.toml --set time.t_end=0.23 --set output.particles.dt=0.01"
A30=0.0048666667   # a / 30
$S $DB --vary sph.dp=0.0073,$A30,0.00365 --vary physics.precision=double,single --out $OUT/dambreak2d_dp_precision
$S $DB --set sph.dp=$A30 --vary physics.diffusion=none,molteni,fourtakas --out $OUT/dambreak2d_diffusion
$S $DB --set sph.dp=$A30 --vary physics.boundary=dynamic,lennard_jones,monaghan_kajtar,mdbc --out $OUT/dambreak2d_boundary
$S $DB --set sph.dp=$A30 --vary sph.h_over_dp=1.0,1.3,1.6 --out $OUT/dambreak2d_h
$S cases/poiseuille2d.toml --vary sph.dp=0.0001,0.00005,0.000025 --out $OUT/poiseuille2d_dp
$S cases/hydrostatic2d.toml --set time.t_end=0.5 --vary sph.dp=0.02,0.01,0.005 --vary physics.precision=double,single --keep-done --out $OUT/hydrostatic2d_dp_precision
$S cases/hydrostatic2d.toml --set time.t_end=0.5 --set sph.dp=0.01 --vary physics.boundary=dynamic,lennard_jones,monaghan_kajtar,mdbc --vary physics.precision=double --out $OUT/hydrostatic2d_boundary
$S cases/standingwave2d.toml --vary physics.precision=double,single --out $OUT/standingwave2d_precision
# the later, longer CPU rows (minutes to ~35 min each on 2 cores; wall times in each sweep's table)
$S $DB --set sph.dp=$A30 --vary physics.boundary=mdbc --out $OUT/dambreak2d_boundary_mdbc
$S $DB --set sph.dp=0.001825 --vary physics.diffusion=none,molteni,ferrari,fourtakas --out $OUT/dambreak2d_diffusion_a80
$S $DB --set sph.dp=0.001825 --vary physics.precision=single,double --out $OUT/dambreak2d_precision_a80
$S cases/standingwave2d.toml --vary sph.dp=0.02,0.01,0.005 --keep-done --out $OUT/standingwave2d_dp_cpu
$S cases/wavemaker2d.toml --vary sph.dp=0.04,0.03,0.015 --out $OUT/wavemaker2d_dp_cpu
$S cases/spheric_test2.toml --vary sph.dp=0.04 --vary physics.precision=single,double --out $OUT/spheric2_dp_precision_cpu
