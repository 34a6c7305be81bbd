"""The output part of the case schema: gauges, probes, run-up lines, overtopping sections, the
output rates and the checkpoints (used by gsph.case; kept apart so that the schema of the scene
and of the output can grow without touching each other).

Coordinates follow the case axes: 2D cases are (x, y) with y up, 3D cases (x, y, z) with z up.
A gauge stands at a horizontal position (x in 2D, (x, y) in 3D) and measures along the vertical
axis; `z` of a gauge or a run-up line is always the range on the vertical axis (y in 2D).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Name = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]+$", min_length=1, max_length=64)]
Fraction = Annotated[float, Field(gt=0, lt=1)]
PROBE_QUANTITIES = ("p", "u", "v", "w", "rho")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class Gauge(_Model):
    name: Name = Field(description="Station name (station_name in gauges.nc).")
    x: float = Field(description="Position of the gauge along x, m.")
    y: float | None = Field(None, description="Position along y, m (3D cases only, where it is required).")
    z: list[float] | None = Field(None, description="[bottom, top] of the vertical measuring line, m on the vertical axis. Default: from the bed (the tank floor) to the top of the domain.")


class Probe(_Model):
    name: Name = Field(description="Station name (station_name in probes.nc).")
    x: float = Field(description="Position along x, m.")
    y: float = Field(description="Position along y, m (the height in 2D cases).")
    z: float | None = Field(None, description="Height, m (3D cases only, where it is required).")
    quantities: list[Literal["p", "u", "v", "w", "rho"]] | None = Field(
        None, min_length=1,
        description="Quantities written for this probe (Shepard-normalised kernel averages; the others are NaN for it); default: all (p, u, v, rho in 2D, with w in 3D). fluid_fraction is always written.")


class RunupGauge(_Model):
    name: Name = Field(description="Station name (station_name in runup.nc).")
    x0: float = Field(description="Seaward end of the run-up line along x, m.")
    x1: float = Field(description="Landward end of the run-up line along x, m (the shoreline is searched from x0 towards x1).")
    y: float | None = Field(None, description="Position of the line along y, m (3D cases only, where it is required).")
    z: list[float] | None = Field(None, description="[bottom, top] of the vertical columns sampled along the line, m. Default: the tank floor to the top of the domain.")
    depth_threshold: PositiveFloat | None = Field(None, description="Smallest water-column thickness counted as wet, m. Default: 2 dp.")


class OvertoppingSection(_Model):
    name: Name = Field(description="Station name (station_name in overtopping.nc).")
    x: float = Field(description="Position of the vertical section along x, m; volume crossing it towards +x counts positive.")
    y: float | None = Field(None, description="Position along y, m (3D cases only, where it is required; the result is per metre of width).")
    z_min: float | None = Field(None, description="Lower end of the section (the crest), m on the vertical axis. Default: the tank floor.")
    z_max: float | None = Field(None, description="Upper end of the section, m. Default: the top of the domain.")


class GaugeOutput(_Model):
    dt: PositiveFloat = Field(0.01, description="Sampling interval of the gauges, run-up lines, overtopping sections and transect, s.")
    threshold: Fraction | Literal["auto"] = Field("auto", description="Fluid fraction phi that marks the free surface (first downward crossing from the bed); 'auto': 0.5 in 3D, 0.4 in 2D (DualSPHysics).")
    point_spacing_dp: PositiveFloat = Field(0.5, description="Spacing of the check points along a gauge line, in units of dp.")
    csv: bool = Field(True, description="Also write gauges.csv (time and eta of every gauge, plain text).")


class ProbeOutput(_Model):
    dt: PositiveFloat = Field(0.01, description="Sampling interval of the probes, s.")
    min_fluid_fraction: Fraction | Literal["auto"] = Field("auto", description="Below this fluid fraction a probe is dry and its values are NaN; 'auto': the gauge threshold.")
    average: bool = Field(False, description="Each record is the mean over the sampling interval before it (t - dt, t] of the kernel sums taken after every time step, weighted by the step: a sensor whose data acquisition integrates over its sample interval (1/dt Hz), instead of an instantaneous value every dt. It removes the acoustic content above the sampling rate that an instantaneous sample aliases (the start-up and impact pressure waves of a weakly compressible fluid). The record at t = 0 is instantaneous; after a restart the first interval averages from the restart time.")


class TransectOutput(_Model):
    x: list[float] | None = Field(None, description="[x_start, x_end, dx] of the line of virtual gauges, m (transect.nc); none: no transect.")
    y: float | None = Field(None, description="Position of the transect along y, m (3D cases only, where it is required).")


class FieldOutput(_Model):
    dt: NonNegative = Field(0.0, description="Interval of the Eulerian field snapshots, s (0: none).")
    x: list[float] | None = Field(None, description="[start, end, spacing] of the grid along x, m.")
    y: list[float] | None = Field(None, description="[start, end, spacing] of the grid along y, m (the vertical axis in 2D).")
    z: list[float] | None = Field(None, description="[start, end, spacing] of the grid along z, m (3D cases only).")


class MeanOutput(_Model):
    spin_up: NonNegative | None = Field(None, description="Start of the averaging window, s; the window runs to the end of the run. none: no mean.nc.")
    period: PositiveFloat | None = Field(None, description="Wave period, s: the window then ends at the last whole number of periods after spin_up (none: at the last sample).")
    u_mean: bool = Field(True, description="Also average the velocity on the output.fields grid at the gauge rate (u_mean, the undertow, over the wet samples), when that grid is given.")


class VTKOutput(_Model):
    dt: NonNegative = Field(0.0, description="Interval of VTK particle files for ParaView, s (0: none).")


class ForceOutput(_Model):
    dt: PositiveFloat = Field(0.01, description="Sampling interval of forces.nc, s.")
    bodies: list[Name] = Field(default_factory=list, description="Names of the pieces whose fluid force and moment forces.nc records: [[solids]] and [[geometry]] entries of boundary particles (fill 'solid' or 'walls'; fixed, moving or floating). Empty: no forces.nc.")


class EnergyOutput(_Model):
    dt: Annotated[float, Field(ge=0)] = Field(0.0, description="Sampling interval of energy.nc, s: the fluid's kinetic, potential and compressible energy, the boundary particles' compressible energy and the mechanical energy lost since the first record (the numerical dissipation of a wave or sloshing case). 0: no energy.nc.")


class Checkpointing(_Model):
    every_steps: Annotated[int, Field(gt=0)] | None = Field(None, description="Write a checkpoint every this many steps.")
    wall_interval: PositiveFloat | None = Field(None, description="Write a checkpoint every this many wall-clock seconds.")
    keep: Annotated[int, Field(ge=1)] = Field(2, description="Number of checkpoints kept on disk (older ones are removed).")
    at_end: bool = Field(True, description="Write a checkpoint at the end of the run.")


def _axis_range(path: str, r: list[float] | None, problems: list[str]):
    if r is None:
        return
    if len(r) != 3 or not r[1] > r[0] or not r[2] > 0:
        problems.append(f"{path}: expected [start, end, spacing] with end > start and spacing > 0, got {r!r}")


def check_output(case) -> list[str]:
    """Cross-field checks of the output keys (names, dimensions, positions inside the domain)."""
    d = case.domain.dim
    v = d - 1
    lo, hi = case.bounds
    tol = 1e-9 * max(1.0, *map(abs, hi), *map(abs, lo))
    problems: list[str] = []
    allowed_box = f"lo={lo!r} hi={hi!r}"

    def inside(path, axis, value, name):
        if not (lo[axis] - tol <= value <= hi[axis] + tol):
            problems.append(f"{path}: {name} = {value!r} lies outside the domain ({'xyz'[axis]} from "
                            f"{lo[axis]!r} to {hi[axis]!r}, box {allowed_box})")

    def horizontal(path, item, need_y=True):
        inside(f"{path}.x", 0, item.x, "x")
        if d == 3:
            if item.y is None:
                if need_y:
                    problems.append(f"{path}.y: required in a 3D case (the position along y, m)")
            else:
                inside(f"{path}.y", 1, item.y, "y")
        elif item.y is not None:
            problems.append(f"{path}.y: a 2D gauge stands at x only (y is the vertical axis), remove y = {item.y!r}")

    def zrange(path, z):
        if z is not None and (len(z) != 2 or not z[1] > z[0]):
            problems.append(f"{path}: expected [bottom, top] with top > bottom, got {z!r}")

    def unique(kind, items):
        seen = set()
        for k, it in enumerate(items):
            if it.name in seen:
                problems.append(f"{kind}.{k}.name: {it.name!r} is used twice (station names must be unique)")
            seen.add(it.name)

    for k, g in enumerate(case.gauges):
        horizontal(f"gauges.{k}", g)
        zrange(f"gauges.{k}.z", g.z)
    unique("gauges", case.gauges)
    for k, p in enumerate(case.probes):
        path = f"probes.{k}"
        inside(f"{path}.x", 0, p.x, "x")
        if d == 2:
            inside(f"{path}.y", 1, p.y, "y")
            if p.z is not None:
                problems.append(f"{path}.z: a 2D probe is at (x, y) with y up, remove z = {p.z!r}")
            if p.quantities is not None and "w" in p.quantities:
                problems.append(f"{path}.quantities: 'w' does not exist in a 2D case (u along x, v up), got {p.quantities!r}")
        else:
            inside(f"{path}.y", 1, p.y, "y")
            if p.z is None:
                problems.append(f"{path}.z: required in a 3D case (the height, m)")
            elif p.z < lo[v] - tol:
                problems.append(f"{path}.z: z = {p.z!r} lies below the domain (bottom {lo[v]!r})")
        if p.quantities is not None and len(set(p.quantities)) != len(p.quantities):
            problems.append(f"{path}.quantities: repeated entries in {p.quantities!r}")
    unique("probes", case.probes)
    for k, r in enumerate(case.runup_gauges):
        path = f"runup_gauges.{k}"
        for name in ("x0", "x1"):
            inside(f"{path}.{name}", 0, getattr(r, name), name)
        if r.x0 == r.x1:
            problems.append(f"{path}: x0 and x1 must differ, got {r.x0!r}")
        if d == 3:
            if r.y is None:
                problems.append(f"{path}.y: required in a 3D case (the position along y, m)")
            else:
                inside(f"{path}.y", 1, r.y, "y")
        elif r.y is not None:
            problems.append(f"{path}.y: a 2D run-up line lies along x (y is the vertical axis), remove y = {r.y!r}")
        zrange(f"{path}.z", r.z)
    unique("runup_gauges", case.runup_gauges)
    for k, s in enumerate(case.overtopping_sections):
        horizontal(f"overtopping_sections.{k}", s)
        if s.z_min is not None and s.z_max is not None and not s.z_max > s.z_min:
            problems.append(f"overtopping_sections.{k}: z_max must exceed z_min, got z_min={s.z_min!r} z_max={s.z_max!r}")
    unique("overtopping_sections", case.overtopping_sections)

    out = case.output
    tr = out.transect
    if tr.x is not None:
        _axis_range("output.transect.x", tr.x, problems)
        if len(tr.x) == 3:
            for value in tr.x[:2]:
                inside("output.transect.x", 0, value, "x")
        if d == 3 and tr.y is None:
            problems.append("output.transect.y: required in a 3D case when output.transect.x is given")
        if d == 2 and tr.y is not None:
            problems.append(f"output.transect.y: a 2D transect lies along x, remove y = {tr.y!r}")
    elif tr.y is not None:
        problems.append("output.transect.y: given without output.transect.x")
    f = out.fields
    axes = ("x", "y", "z")[:d]
    for a in ("x", "y", "z"):
        r = getattr(f, a)
        if a not in axes and r is not None:
            problems.append(f"output.fields.{a}: a {d}D case has no {a} axis, remove it")
        _axis_range(f"output.fields.{a}", r, problems)
        if f.dt > 0 and a in axes and r is None:
            problems.append(f"output.fields.{a}: required when output.fields.dt > 0 ([start, end, spacing], m)")
    sizes = [getattr(f, a) for a in axes]
    if all(r is not None and len(r) == 3 and r[2] > 0 for r in sizes):
        npoints = math.prod(int((r[1] - r[0]) / r[2] + 1e-9) + 1 for r in sizes)
        if npoints > 5e7:
            problems.append(f"output.fields: the grid holds {npoints} points (more than 5e7), use a coarser spacing")
    pieces = [s.name for s in case.solids] + [g.name for g in case.geometry if g.fill in ("solid", "walls") and g.name]
    for k, name in enumerate(out.forces.bodies):
        if name not in pieces:
            problems.append(f"output.forces.bodies.{k}: {name!r} is not the name of a solid or of a [[geometry]] piece of "
                            f"boundary particles (fill 'solid' or 'walls'), allowed: {', '.join(map(repr, pieces)) or 'none in this case'}")
        elif pieces.count(name) > 1:
            problems.append(f"output.forces.bodies.{k}: {name!r} names {pieces.count(name)} pieces; give them distinct names")
    if len(set(out.forces.bodies)) != len(out.forces.bodies):
        problems.append(f"output.forces.bodies: repeated names in {out.forces.bodies!r}")
    if out.mean.spin_up is not None and not out.mean.spin_up < case.time.t_end:
        problems.append(f"output.mean.spin_up: {out.mean.spin_up!r} must be before time.t_end = {case.time.t_end!r}")
    grid = all(getattr(f, a) is not None for a in axes)
    if out.mean.spin_up is not None and not (case.gauges or tr.x is not None or (grid and out.mean.u_mean)):
        problems.append("output.mean.spin_up: mean.nc averages the gauges, the transect and the velocity on the "
                        "fields grid, define [[gauges]], output.transect.x or output.fields x/y/z")
    return problems
