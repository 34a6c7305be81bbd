"""CF-1.11 / ACDD-1.3 NetCDF writers (the conventions: shared design OUTPUT.md).

Particle snapshots are `featureType = "trajectory"` files, one per snapshot: variables over
(time = 1, particle), `particle` holding the sorted int64 ids (cf_role trajectory_id), so that
`xr.open_mfdataset(files, combine="nested", concat_dim="time")` stacks them. Each file is
written to a temporary name and renamed: a killed run never leaves a half-written snapshot.
"""

from __future__ import annotations

import datetime as _dt
import os
from pathlib import Path

import numpy as np

CONVENTIONS = "CF-1.11, ACDD-1.3"


def _version() -> str:
    from .. import __version__

    return __version__


def time_units(case) -> str:
    ref = case.case.reference_time.replace("T", " ").replace("Z", "")
    return f"seconds since {ref}"


def global_attributes(case, meta: dict, feature_type: str | None = None) -> dict:
    from ..case import resolved_toml

    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    attrs = {
        "Conventions": CONVENTIONS,
        "title": case.case.title or case.case.name,
        "summary": case.case.summary or f"gsph weakly-compressible SPH run of case {case.case.name}",
        "keywords": "SPH, WCSPH, free surface, coastal engineering",
        "source": f"gsph {_version()} ({meta.get('backend', '')})",
        "history": f"{now} created by gsph {_version()}",
        "date_created": now,
        "creator_name": "gsph",
        "institution": "gsph",
        "product_version": _version(),
        "gsph_version": _version(),
        "case_name": case.case.name,
        "case_toml": resolved_toml(case),
        "physics": meta.get("physics", ""),
        "dimensions": np.int32(case.domain.dim),
        "dp": case.sph.dp,
        "h": case.h,
        "kernel": case.sph.kernel,
        "c0": meta.get("c0", case.c0),
        "rho0": case.physics.rho0,
        "mpi_ranks": np.int32(meta.get("mpi_ranks", 1)),
        "processing_level": "model output",
        "standard_name_vocabulary": "CF Standard Name Table v93",
        "time_coverage_start": case.case.reference_time,
        "total_fluid_volume_initial": meta.get("fluid_volume", 0.0),
    }
    if feature_type:
        attrs["featureType"] = feature_type
    return attrs


def acdd_roles(ds) -> None:
    """ACDD coverage_content_type of every variable of an open netCDF4 Dataset (advice of the
    ACDD-1.3 check): coordinates, quality flags, static reference data and model results."""
    coords = set()
    for v in ds.variables.values():
        coords.update(getattr(v, "coordinates", "").split())
    for name, v in ds.variables.items():
        if "coverage_content_type" in v.ncattrs():
            continue
        if name in coords or name in ds.dimensions or name == "time_bnds" or "axis" in v.ncattrs() \
                or "cf_role" in v.ncattrs():
            role = "coordinate"
        elif "flag_values" in v.ncattrs() and "time" in v.dimensions:
            role = "qualityInformation"
        elif "time" not in v.dimensions:
            role = "referenceInformation"
        else:
            role = "modelResult"
        v.coverage_content_type = role


def _atomic(path: Path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(f".{path.name}.tmp{os.getpid()}")


AXES = ("x", "y", "z")
VELOCITIES = (("u", "sea_water_x_velocity", "velocity along x"),
              ("v", "sea_water_y_velocity", "velocity along y"),
              ("w", "upward_sea_water_velocity", "velocity along z (up)"))


def write_particles(path, state, t: float, case, meta: dict) -> Path:
    """One particle snapshot (host ParticleState, any order) at simulation time t."""
    import netCDF4

    from ..physics.eos import tait_B

    path = Path(path)
    tmp = _atomic(path)
    d = case.domain.dim
    order = np.argsort(state.pid, kind="stable")
    posm = np.asarray(state.posm)[order]
    velr = np.asarray(state.velr)[order]
    kind = np.asarray(state.kind)[order]
    rho = velr[:, 3].astype(np.float64)
    rho0 = case.physics.rho0
    B = tait_B(rho0, meta.get("c0", case.c0), case.physics.gamma)
    p = B * ((rho / rho0) ** case.physics.gamma - 1.0)
    with netCDF4.Dataset(tmp, "w", format="NETCDF4") as ds:
        ds.setncatts(global_attributes(case, meta, "trajectory"))
        # fluid particles removed up to this snapshot because they left the domain box
        # (domain.lost_particles), and their mass
        ds.setncatts({"lost_particles": np.int64(meta.get("lost_particles", 0)),
                      "lost_fluid_mass": float(meta.get("lost_mass", 0.0))})
        ds.createDimension("time", None)
        ds.createDimension("particle", len(order))
        tv = ds.createVariable("time", "f8", ("time",))
        tv.setncatts({"standard_name": "time", "long_name": "time", "units": time_units(case),
                      "calendar": "standard", "units_metadata": "leap_seconds: none", "axis": "T"})
        tv[0] = t
        et = ds.createVariable("elapsed_time", "f8", ("time",))
        et.setncatts({"long_name": "simulated time since the start of the run", "units": "s"})
        et[0] = t
        pv = ds.createVariable("particle", "i8", ("particle",))
        pv.setncatts({"long_name": "particle id", "cf_role": "trajectory_id"})
        pv[:] = np.asarray(state.pid)[order]
        coords = "time elapsed_time particle"
        vertical = AXES[d - 1]
        # float64 positions in mixed precision (chosen for domains far from the origin, where
        # float32 resolves positions to 6e-4 dp or worse); float32 otherwise
        pos_f = "f8" if case.physics.precision == "mixed" else "f4"
        for a in range(d):
            name = AXES[a]
            var = ds.createVariable(name, pos_f, ("time", "particle"), zlib=True, complevel=1, shuffle=True)
            attrs = {"long_name": f"particle position {name}" + (" (up)" if name == vertical else ""),
                     "units": "m", "coordinates": coords}
            if name == vertical:
                attrs["positive"] = "up"
            var.setncatts(attrs)
            var[0, :] = posm[:, a]
        vel_names = list(VELOCITIES)
        if d == 2:
            vel_names = [VELOCITIES[0], ("v", "upward_sea_water_velocity", "velocity along y (up)")]
        for a, (name, std, long) in enumerate(vel_names):
            var = ds.createVariable(name, "f4", ("time", "particle"), zlib=True, complevel=1, shuffle=True)
            var.setncatts({"standard_name": std, "long_name": long, "units": "m s-1", "coordinates": coords})
            var[0, :] = velr[:, a]
        var = ds.createVariable("rho", "f4", ("time", "particle"), zlib=True, complevel=1, shuffle=True)
        var.setncatts({"standard_name": "sea_water_density", "long_name": "density", "units": "kg m-3",
                       "coordinates": coords})
        var[0, :] = rho
        var = ds.createVariable("p", "f4", ("time", "particle"), zlib=True, complevel=1, shuffle=True)
        var.setncatts({"standard_name": "sea_water_pressure_due_to_sea_water",
                       "long_name": "pressure (Tait equation of state)", "units": "Pa", "coordinates": coords})
        var[0, :] = p
        var = ds.createVariable("mass", "f4", ("particle",), zlib=True, complevel=1)
        var.setncatts({"long_name": "particle mass", "units": "kg"})
        var[:] = posm[:, 3]
        var = ds.createVariable("kind", "i1", ("particle",))
        var.setncatts({"long_name": "particle kind", "flag_values": np.array([0, 1, 2], np.int8),
                       "flag_meanings": "fluid fixed_boundary moving_boundary"})
        var[:] = kind.astype(np.int8)
        acdd_roles(ds)
    os.replace(tmp, path)
    return path


class ParticleSnapshots:
    """Simulation callback: particles/particles_NNNNNN.nc at t = 0, every `dt` and at the end
    (dt = 0: only the first and the last)."""

    def __init__(self, dt: float):
        self.dt = dt
        self.index = 0
        self.next_t = 0.0
        self.last_t = None

    def _write(self, sim):
        path = sim.out_dir / "particles" / f"particles_{self.index:06d}.nc"
        state = sim.host_state()  # under MPI: gathered on rank 0 (every rank calls), None elsewhere
        if state is not None:
            write_particles(path, state, sim.t, sim.case, sim.meta())
        self.index += 1
        self.last_t = sim.t
        if self.dt > 0:
            while self.next_t <= sim.t + 1e-12:
                self.next_t += self.dt

    name = "particles"

    def start(self, sim):
        self._write(sim)

    def state(self) -> dict:
        return {"index": self.index, "next_t": self.next_t, "last_t": self.last_t}

    def restore(self, sim, state):
        self.index, self.next_t, self.last_t = int(state["index"]), float(state["next_t"]), state["last_t"]

    def after_step(self, sim):
        if self.dt > 0 and sim.t + 1e-12 >= self.next_t:
            self._write(sim)

    def finish(self, sim):
        if self.last_t is None or self.last_t < sim.t:
            self._write(sim)
