"""Analysis of gsph output with xarray: wave set-up, Hm0, zero-crossing heights and periods,
run-up R2%, dam-break front position; as functions and as the `.gsph` accessor of xarray
objects (importing gsph.analysis registers it).

    import xarray as xr, gsph.analysis
    g = xr.open_dataset("out/wavetank/gauges.nc")
    g.eta.gsph.hm0(spin_up=20.0)          # per station
    g.gsph.setup(spin_up=20.0)
"""

from .waves import (along_flume, crest_times, front_position, harmonic, hm0, incident_reflected, peak_period, runup_r2, seconds, setup, significant_height,
                    spectrum, zero_crossing)

__all__ = ["along_flume", "crest_times", "front_position", "harmonic", "incident_reflected", "hm0", "peak_period", "runup_r2", "seconds", "setup", "significant_height",
           "spectrum", "zero_crossing"]
