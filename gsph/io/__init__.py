"""Output: CF NetCDF particle snapshots (netcdf), HDF5 checkpoints (checkpoint)."""
