"""gsph: weakly-compressible SPH for coastal engineering on GPUs (numba.cuda) and CPUs (numba).

    from gsph.case import load_case
    from gsph.simulation import run_case
    sim = run_case(load_case("cases/dambreak2d.toml"))
"""

__version__ = "0.1.0"
