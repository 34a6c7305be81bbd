"""The case file: a typed TOML schema with every default in one place.

A case is parsed with :mod:`tomllib`, overridden with ``--set key=value`` pairs and validated by
pydantic models (``extra="forbid"``: unknown keys are errors; ``strict``: no "5" -> 5.0 coercion).
Every problem is reported at once, each with its dotted key path, the bad value and what is
allowed, before anything is compiled or written. Units are SI throughout; 2D cases use (x, y)
with y up, 3D cases (x, y, z) with z up.
"""

from __future__ import annotations

import math
import tomllib
import types
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator, model_validator

SCHEMA_VERSION = 1

PositiveFloat = Annotated[float, Field(gt=0)]
Vector = list[float]


class CaseError(Exception):
    """Bad input: a list of messages, each naming the key, the value and what is allowed."""

    def __init__(self, messages: list[str], source: str = "case"):
        self.messages = list(messages)
        self.source = source
        super().__init__("\n".join(f"{source}: {m}" for m in self.messages))


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class CaseInfo(_Model):
    name: str = Field(description="Short name of the case; names the output directory.",
                      pattern=r"^[A-Za-z0-9_.-]+$")
    title: str = Field("", description="One-line title (ACDD `title` of every output file).")
    summary: str = Field("", description="Paragraph describing the case (ACDD `summary`).")
    reference_time: str = Field("2000-01-01T00:00:00Z",
                                description="Epoch of simulation time t = 0 for CF 'seconds since' units (ISO 8601).")


class Domain(_Model):
    dim: Literal[2, 3] = Field(description="Number of space dimensions. 2D uses (x, y) with y up; 3D (x, y, z) with z up.")
    lo: Vector | None = Field(None, description="Lower corner of the computational domain, m. Default: the tank and its walls plus a margin.")
    hi: Vector | None = Field(None, description="Upper corner of the computational domain, m. Default: the tank and its walls plus a margin (2 tank heights above an open top).")
    swl: float | None = Field(None, description="Still-water level (the reference datum of eta in the output), height on the vertical axis, m. Default: the top of the highest fluid box.")
    periodic: list[Literal["x", "y"]] = Field(default_factory=list, description="Periodic axes: a particle leaving the domain through one face re-enters through the opposite one, and neighbours are found across it. Needs domain.lo and domain.hi, no tank walls across a periodic axis (use solids as plates), and a domain at least 3 cells (about 7 h) long along it.")
    lost_particles: Literal["remove", "stop"] = Field("remove", description="Fluid particles that leave the domain box (or fall below it): 'remove' takes them out of the run (compacted out of the particle arrays, on every backend and rank) and counts them in the log, the end summary and the output (the lost_particles and lost_fluid_mass attributes of the particle files); 'stop' stops the run with a diagnosis and the checkpoint of the last good state. Wall particles outside the box and non-finite values always stop the run.")


class Tank(_Model):
    lo: Vector = Field(description="Inner lower corner of the tank, m.")
    hi: Vector = Field(description="Inner upper corner of the tank, m.")
    open_top: bool = Field(True, description="No wall on the top face of the tank.")
    wall_layers: int | Literal["auto"] = Field("auto", description="Layers of boundary particles in each wall; 'auto' fills the kernel support (ceil(2 h / dp)).")


class FluidBox(_Model):
    lo: Vector = Field(description="Lower corner of a box filled with fluid particles, m.")
    hi: Vector = Field(description="Upper corner of a box filled with fluid particles, m.")


class SolidBox(_Model):
    center: Vector = Field(description="Centre of a fixed solid box made of boundary particles, m.")
    size: Vector = Field(description="Edge lengths of the box along its own axes, m.")
    rotate_deg: float = Field(0.0, description="Rotation of the box about the vertical axis (3D: z) or about the normal of the plane (2D), degrees.")
    layers: int | Literal["auto"] = Field("auto", description="Layers of boundary particles in the box shell; 'auto' as for the tank walls.")
    name: str = Field("obstacle", description="Name of the solid (for force output).")


class Physics(_Model):
    rho0: PositiveFloat = Field(1000.0, description="Reference density, kg/m^3.")
    gamma: PositiveFloat = Field(7.0, description="Exponent of the Tait equation of state.")
    c0: PositiveFloat | Literal["auto"] = Field("auto", description="Reference speed of sound, m/s; 'auto' = 10 max(sqrt(2 g H), u_max) keeps Mach < 0.1.")
    u_max: Annotated[float, Field(ge=0)] = Field(0.0, description="Expected maximum flow speed for c0 = 'auto', m/s (0: from the fluid height alone).")
    gravity: Vector | None = Field(None, description="Gravity vector, m/s^2. Default: 9.81 m/s^2 down the vertical axis.")
    viscosity: Literal["artificial", "laminar", "sps", "none"] = Field("artificial", description="Viscosity model: Monaghan artificial viscosity; laminar (Morris 1997, with nu or mu); sps: laminar plus the Sub-Particle-Scale LES stress of Dalrymple & Rogers (2006); none. laminar and sps add the time-step limit 0.125 h^2 / nu.")
    alpha: Annotated[float, Field(ge=0)] = Field(0.05, description="Artificial viscosity coefficient alpha (dimensionless).")
    beta: Annotated[float, Field(ge=0)] = Field(0.0, description="Artificial viscosity coefficient beta (dimensionless).")
    nu: PositiveFloat | None = Field(None, description="Kinematic viscosity of the laminar and sps models, m^2/s. Default: 1e-6 (water), or mu / rho0 when mu is given.")
    mu: PositiveFloat | None = Field(None, description="Dynamic viscosity of the laminar and sps models, Pa s (instead of nu).")
    sps_smagorinsky: PositiveFloat = Field(0.12, description="Smagorinsky constant C_s of the sps model (eddy viscosity (C_s dp)^2 |S|).")
    sps_blin: Annotated[float, Field(ge=0)] = Field(0.0066, description="Isotropic constant C_I of the sps model (Blin et al. 2002).")
    diffusion: Literal["none", "molteni", "ferrari", "fourtakas", "antuono"] = Field("none", description="Density diffusion: none; Molteni-Colagrossi delta-SPH; Ferrari et al. (2009; delta multiplies Ferrari's term, which is delta = 1 in the paper); Fourtakas et al. (2019): Molteni-Colagrossi without its hydrostatic part; Antuono et al. (2010): Molteni-Colagrossi without the linear part of the density field (renormalised density gradients, one more neighbour pass a force evaluation), so that neither hydrostatics nor a wave's pressure is diffused at the free surface.")
    delta: Annotated[float, Field(ge=0)] = Field(0.1, description="Density diffusion coefficient delta (dimensionless).")
    shepard: bool = Field(False, description="Divide the continuity and momentum sums by the Shepard factor gamma_i = sum_j W_ij m_j / rho_j (fluid particles). Off by default: on the 2D dam break it moved the front by under 0.3% and slightly away from the experiments (benchmarks/RESULTS.md).")
    density_reinit: Literal["none", "shepard", "mls"] = Field("none", description="Density re-initialisation of the fluid every reinit_every steps: none; shepard, the zeroth-order filter rho_i = sum_j m_j W_ij / sum_j V_j W_ij; mls, the first-order moving-least-squares filter (Dilts 1999, Colagrossi & Landrini 2003) rho_i = sum_j m_j W_ij (beta . p_ij), which reproduces a linear density field (a hydrostatic column) exactly; Shepard where its matrix is ill-conditioned.")
    reinit_every: Annotated[int, Field(gt=0)] = Field(30, description="Steps between density re-initialisations.")
    xsph: Annotated[float, Field(ge=0, le=1)] = Field(0.0, description="XSPH velocity correction epsilon of the particle positions (0: off; 0.5 is usual).")
    shifting: Annotated[float, Field(ge=0, le=20)] = Field(0.0, description="Particle shifting (Lind et al. 2012, with the tensile term of Monaghan 2000 as in DualSPHysics): after every step each fluid particle moves by -A h |v| dt sum_j V_j (1 + 0.2 (W_ij / W(dp))^4) grad W_ij, down its neighbours' concentration gradient, which keeps the particles from clustering and evens out a disordered lattice (it did not lower the damping of the validation waves: docs/scenes.md); A this coefficient (0: off; 2 is usual). Near the free surface only the part along the surface is kept (see shifting_surface). The particles' density and velocity are not corrected for the move.")
    shifting_surface: Annotated[float, Field(ge=0)] | None = Field(None, description="Free-surface threshold of the particle shifting on the particle's divergence of position div r = -sum_j V_j r_ij . grad W_ij (dim in the bulk): below it the shift keeps only its part along the surface (normal from the concentration gradient), below it less 0.5 none (the surface layer itself, splashes). Default: 1.85 in 2D, 2.8 in 3D: on a lattice at h = 1.3-2 dp div r is 1.2-1.4 (2D; 1.8-2.0 in 3D) in the surface layer, 1.6-1.9 (2.6-2.9) in the second, and 1.9-2.1 (2.8-3.1) in a bulk disordered by 0.15 dp, so the second layer, whose shift points out of the water, keeps only its part along the surface (DualSPHysics' 1.5 and 2.75 left it in full: at h = 1.7 dp the layers below the surface rose); 0 shifts every fluid particle in full.")
    boundary: Literal["dynamic", "mdbc", "lennard_jones", "monaghan_kajtar"] = Field("dynamic", description="Boundary model: dynamic boundary particles (wall density from the continuity equation); mdbc: modified dynamic boundaries (English et al. 2021, as DualSPHysics): each wall particle's density is extrapolated to first order from the fluid around its ghost node (its mirror image across the wall surface), and the wall shows the fluid the no-slip or free-slip velocity extrapolated from there; the wall normals come from the tank and [[solids]] boxes and from the shapes of floating bodies (turned with them; their density only, their velocity stays the body's); other walls stay dynamic; lennard_jones: GPUSPH's repulsive walls (D ((r0/r)^12 - (r0/r)^6) / r^2); monaghan_kajtar: Monaghan & Kajtar (2009) repulsive walls. The repulsive walls push the fluid; with wall_mirror they also fill the fluid's kernel (see wall_mirror).")
    wall_slip: Literal["no_slip", "free_slip"] = Field("no_slip", description="Viscous coupling of the fluid with wall particles: no_slip (the viscosity model acts between fluid and walls, which move with their velocity) or free_slip (no viscous force from walls).")
    mdbc_continuity: Literal["impermeable", "no_slip"] = Field("impermeable", description="mdbc with no_slip walls: the wall velocity the fluid's continuity equation sees. impermeable: the extrapolated velocity with only its normal part reversed (the free-slip mirror, whose divergence is the fluid's), while the viscous terms see the no-slip velocity -v_g; no_slip: -v_g in both (gsph's form before 2026-12-25), whose mirror is not divergence-free where the flow speeds up along a wall: it compresses the fluid there (a sloshing tank at dp 0.01 went unstable, docs/scenes.md). Ignored by the other boundary models and by free-slip walls.")
    wall_strength: PositiveFloat | Literal["auto"] = Field("auto", description="Strength of the repulsive walls, m^2/s^2: Lennard-Jones D ('auto': 5 g H) or Monaghan-Kajtar K ('auto': 10 g H), H the fluid height.")
    wall_range: PositiveFloat | Literal["auto"] = Field("auto", description="Range of the repulsive walls, m: Lennard-Jones r0 ('auto': dp) or Monaghan-Kajtar d (support 2d; 'auto': dp/2 with wall_mirror, so that the push starts inside the resting fluid-wall spacing dp, else dp).")
    wall_mirror: bool = Field(True, description="Repulsive walls (lennard_jones, monaghan_kajtar) and analytic planes: fill the kernel of a fluid particle near the wall with its own state extended hydrostatically (pressure p_i + rho_i g . (x_k - x_i), at least 0; density likewise; the wall's velocity) in the continuity, pressure gradient, Shepard and density-diffusion sums, the wall particles (or the half-space behind a plane) standing for the missing neighbours. Without it (GPUSPH's form) the walls only push, and the fluid within 2h of them is 10-20% off hydrostatic (docs/models.md).")
    precision: Literal["single", "mixed", "double"] = Field("single", description="Floating-point precision of particle data and kernels. single: everything float32; mixed: positions stored and integrated in float64, the pair differences x_i - x_j formed in float64 and rounded to float32, everything else float32 (for domains far from the origin, e.g. long flumes: in float32 a displacement v dt below half the spacing of float32 at |x| is lost; docs/stability.md); double: everything float64.")


class SPH(_Model):
    dp: PositiveFloat = Field(description="Initial particle spacing, m.")
    h_over_dp: Annotated[float, Field(gt=0.5, le=3.0)] = Field(1.3, description="Smoothing length over particle spacing; support radius is 2 h.")
    kernel: Literal["wendland_c2", "cubic_spline", "quadratic", "gaussian"] = Field("wendland_c2", description="Smoothing kernel: Wendland C2, cubic spline, GPUSPH's quadratic, or a Gaussian truncated at 2h.")
    cell_skin: Annotated[float, Field(ge=0, le=1)] = Field(0.1, description="Extra cell size beyond the support 2h, as a fraction of 2h; particles may move skin/2 between rebuilds.")
    cell_size: Literal["2h", "h"] = Field("2h", description="Cell size of the neighbour search: '2h' (cells of 2h (1 + cell_skin), the particle's cell and the 3^dim around it are searched) or 'h' (cells of h (1 + cell_skin), 5^dim searched: about 0.6 of the candidates of '2h' at the same skin, more cells to visit). Under MPI the halos are as many cell columns as the search reaches (2 with 'h').")
    reuse_cells: bool = Field(True, description="Reuse the cell lists while no particle can have moved half a skin (fewer sorts; a different summation order than a sort every step, so results differ at rounding level). Decomposed runs too: migration and the halo rebuild happen at the sorts, the halo copies are refreshed by index in between. Off: sort (and, under MPI, migrate) every step.")


class Time(_Model):
    t_end: PositiveFloat = Field(description="Physical end time, s.")
    cfl: Annotated[float, Field(gt=0, le=4)] = Field(0.25, description="Factor on the acoustic and force time-step limits (the viscous limit 0.125 h^2 / nu of the laminar models carries its own factor). 0.25 is safe; 0.5 was stable on the 2D dam break; past about 1 the run goes unstable and stops with a diagnosis naming the limit (docs/stability.md).")
    acoustic_limit: Literal["c0_plus_vmax", "c0"] = Field("c0_plus_vmax", description="The acoustic time-step limit. c0_plus_vmax: cfl h / (c0 + |v|max) (Monaghan's signal speed: the sound carried by the fastest particle); c0: cfl h / c0 (GPUSPH's limit: the sound speed alone, |v|max ignored), about |v|max / c0 fewer steps where that limit sets dt (14% on the 3D dam break at c0 = 20 m/s; cost and accuracy in benchmarks/RESULTS.md).")
    integrator: Literal["predictor_corrector", "symplectic", "verlet"] = Field(
        "predictor_corrector",
        description="predictor_corrector: GPUSPH's two-pass midpoint scheme; symplectic: DualSPHysics' symplectic scheme (two passes, density by a rational update); verlet: DualSPHysics' Verlet scheme (one force pass a step, a first-order step every verlet_euler_every steps).")
    verlet_euler_every: Literal["auto"] | Annotated[int, Field(ge=2)] = Field("auto", description="verlet: a first-order (Euler) step every this many steps, which removes the spurious mode of the three-level scheme (DualSPHysics' VerletSteps, 40 there). auto: the largest stable N up to 40 for the case's dissipative terms (density diffusion, viscosity) at its cfl; a larger N than the stable one is an error (gsph/verlet_limit.py).")
    dt_max: PositiveFloat | None = Field(None, description="Upper bound on the time step, s.")
    max_steps: Annotated[int, Field(gt=0)] | None = Field(None, description="Stop after this many steps even before t_end.")


class ParticleOutput(_Model):
    dt: Annotated[float, Field(ge=0)] = Field(0.1, description="Interval of particle snapshots, s (0: only the first and the last).")


from .case_output import (Checkpointing, EnergyOutput, FieldOutput, ForceOutput, Gauge, GaugeOutput, MeanOutput,  # noqa: E402
                          OvertoppingSection, Probe, ProbeOutput, RunupGauge, TransectOutput, VTKOutput,
                          check_output)


class Output(_Model):
    dir: str = Field("out/{case.name}", description="Output directory; '{case.name}' is replaced by the case name.")
    particles: ParticleOutput = Field(default_factory=ParticleOutput, description="Particle snapshots (CF NetCDF trajectory files).")
    progress_interval: Annotated[float, Field(ge=0)] = Field(2.0, description="Wall-clock seconds between progress lines.")
    gauges: GaugeOutput = Field(default_factory=GaugeOutput, description="Wave gauges (gauges.nc), run-up (runup.nc), overtopping (overtopping.nc), transect (transect.nc).")
    probes: ProbeOutput = Field(default_factory=ProbeOutput, description="Point probes (probes.nc).")
    energy: EnergyOutput = Field(default_factory=EnergyOutput, description="The fluid's energy budget (energy.nc).")
    transect: TransectOutput = Field(default_factory=TransectOutput, description="A dense line of gauges along the flume (transect.nc).")
    fields: FieldOutput = Field(default_factory=FieldOutput, description="Eulerian grids interpolated from the particles (fields/fields_NNNNNN.nc).")
    mean: MeanOutput = Field(default_factory=MeanOutput, description="Wave-averaged output (mean.nc).")
    vtk: VTKOutput = Field(default_factory=VTKOutput, description="Particles for ParaView (vtk/particles_NNNNNN.vtu and particles.pvd).")
    forces: ForceOutput = Field(default_factory=ForceOutput, description="Force and moment of the fluid on named solids and bodies (forces.nc).")
    flush_interval: Annotated[float, Field(ge=0)] = Field(10.0, description="Wall-clock seconds between flushes of the buffered time series to their files (0: after every sample).")


class Run(_Model):
    backend: Literal["auto", "cpu", "cuda"] = Field("auto", description="Compute backend; 'auto' picks CUDA when a GPU is present.")
    wall_time_limit: PositiveFloat | None = Field(None, description="Wall-clock limit of the run, s: at the first step past it the run checkpoints, flushes and exits with code 85 (checkpointed, not finished).")


SHAPES = ("box", "rect", "disk", "cylinder", "cone", "sphere", "torus", "plane", "topography", "stl")
SURFACE_SHAPES = ("rect", "disk", "plane", "topography")
MAX_PLANES = 8   # analytic planes (compile-time count of the force kernel's plane loop)
SHAPES_3D_ONLY = ("disk", "cylinder", "cone", "torus", "stl")
# the parameters each shape needs (any of the alternatives) and may take
SHAPE_PARAMS = {
    "box": ([("center", "size"), ("lo", "hi")], ()),
    "sphere": ([("center", "radius")], ()),
    "cylinder": ([("center", "radius", "height")], ()),
    "cone": ([("center", "radius", "radius_top", "height")], ()),
    "torus": ([("center", "radius", "minor_radius")], ()),
    "disk": ([("center", "radius")], ()),
    "rect": ([("center", "size")], ()),
    "plane": ([("point", "normal")], ("lo", "hi")),
    "topography": ([("file",)], ("format", "offset")),
    "stl": ([("file",)], ("center", "scale", "inside_test")),
}
GEOMETRY_PARAMS = ("center", "size", "lo", "hi", "radius", "radius_top", "minor_radius", "height",
                   "point", "normal", "file", "format", "offset", "scale", "inside_test")


class Rotation(_Model):
    angle_deg: float = Field(0.0, description="Rotation angle, degrees (2D: counter-clockwise in the plane; 3D: about `axis`).")
    axis: Vector | None = Field(None, description="3D: the rotation axis (any length); default the vertical axis z.")
    euler_deg: Vector | None = Field(None, description="3D alternative to angle_deg/axis: rotations about x, y and z (degrees), applied in that order about the fixed axes (R = Rz Ry Rx).")


MOTION_TYPES = ("constant_velocity", "uniform_acceleration", "piston_regular", "flap_regular",
                "piston_solitary", "timeseries")


class Motion(_Model):
    """A prescribed rigid motion: a translation d(t) and a rotation by theta(t) about a fixed
    axis through `hinge`. Named laws only (no expressions)."""

    type: Literal["constant_velocity", "uniform_acceleration", "piston_regular", "flap_regular",
                  "piston_solitary", "timeseries"] = Field(
        description="constant_velocity: `velocity` from t_start to t_stop; uniform_acceleration: from rest along `direction` with `acceleration` from t_start until it has moved `distance` (or until t_stop); piston_regular: x = S/2 r(t) sin(omega (t - t_start)) along `direction`, r a ramp; flap_regular: angle = theta0 r(t) sin(omega (t - t_start)) about `hinge`, theta0 = atan(S / (2 (depth - hinge height))); piston_solitary: Goring (1979) piston motion for a solitary wave of `amplitude` in water `depth`; timeseries: positions and angle read from a CSV file.")
    t_start: Annotated[float, Field(ge=0)] = Field(0.0, description="Time the motion starts, s (the body rests at its initial position before).")
    t_stop: PositiveFloat | None = Field(None, description="Time the motion stops, s (the body then stays where it is).")
    velocity: Vector | None = Field(None, description="constant_velocity: the velocity, m/s.")
    direction: Vector | None = Field(None, description="uniform_acceleration, piston_*: direction of the translation (any length); default: x for pistons, up for uniform_acceleration.")
    acceleration: PositiveFloat | None = Field(None, description="uniform_acceleration: the acceleration, m/s^2.")
    distance: PositiveFloat | None = Field(None, description="uniform_acceleration: the body stops after moving this far, m.")
    stroke: PositiveFloat | None = Field(None, description="piston_regular: peak-to-peak paddle excursion S, m; flap_regular: S at the still-water surface, m. Instead of it: wave_height (and depth), through the Biesel transfer function.")
    wave_height: PositiveFloat | None = Field(None, description="piston_regular, flap_regular: target wave height H, m (stroke from linear wavemaker theory, needs depth).")
    period: PositiveFloat | None = Field(None, description="piston_regular, flap_regular: wave period, s.")
    ramp: Annotated[float, Field(ge=0)] | None = Field(None, description="piston_regular, flap_regular: duration of the smooth (half-cosine) ramp-up of the amplitude, s; default two periods.")
    depth: PositiveFloat | None = Field(None, description="Still-water depth at the paddle, m (flap_regular, piston_solitary; piston_regular with wave_height).")
    amplitude: PositiveFloat | None = Field(None, description="piston_solitary: solitary wave height A above still water, m.")
    hinge: Vector | None = Field(None, description="flap_regular, timeseries: the point the body rotates about, m (flap: on the bed, at the paddle's foot).")
    axis: Vector | None = Field(None, description="3D: axis of rotation for flap_regular and timeseries (default y); 2D rotates in the plane.")
    file: str | None = Field(None, description="timeseries: CSV file with a header naming its columns: t and any of x, y, z (displacement from the initial position, m) and angle_deg (rotation about hinge/axis); linear in between, held after the last row. Relative paths are relative to the case file.")

    @field_validator("file")
    @classmethod
    def _resolve_file(cls, v, info: ValidationInfo):
        return _resolve_path(v, info)


class Floating(_Model):
    """A floating rigid body: 6 degrees of freedom (3 in 2D), orientation as a unit quaternion,
    driven by gravity and the force and torque of the fluid on its particles."""

    density: PositiveFloat | None = Field(None, description="Density of the body, kg/m^3 (mass = density x the exact volume of the shape; 2D: per metre of span).")
    mass: PositiveFloat | None = Field(None, description="Mass of the body, kg (instead of density; 2D: kg per metre of span).")
    inertia: Vector | None = Field(None, description="Principal moments of inertia about the centre of mass along the world axes at t = 0, kg m^2 (3D: [Ixx, Iyy, Izz], 2D: [Izz]); default: from the shape filled uniformly.")
    center_of_mass: Vector | None = Field(None, description="Centre of mass at t = 0, m; default: the centroid of the shape.")
    velocity: Vector | None = Field(None, description="Initial velocity, m/s (default at rest).")
    release_time: Annotated[float, Field(ge=0)] = Field(0.0, description="Hold the body at its initial position until this time while the fluid settles around it (the start-up pressure waves of a weakly compressible fluid would kick it; DualSPHysics' FtPause), s; the fluid's force on it is summed throughout. Default 0: free from the start.")


class Geometry(_Model):
    """One primitive and how it is filled."""

    shape: Literal["box", "rect", "disk", "cylinder", "cone", "sphere", "torus", "plane", "topography", "stl"] = Field(
        description="box (center+size or lo+hi), sphere (2D: circle), cylinder and cone (center of the base, axis local z), torus (center, axis local z), disk and rect (surfaces, normal local z, 2D rect: a segment with normal local y), plane (point, normal, clipped to lo..hi or the tank), topography (a DEM or x y z file), stl (a triangle mesh).")
    fill: Literal["fluid", "walls", "solid", "analytic"] = Field(
        description="fluid: fluid particles inside; solid: boundary particles in the outer `layers` of the inside (an obstacle or a body); walls: boundary layers just outside a closed shape (a container) or behind a surface; analytic (shape 'plane' only): no particles, an infinite plane that pushes the fluid with GPUSPH's Lennard-Jones plane force D ((r0/r)^12 - (r0/r)^6) / r along its normal within r0 of it (physics.wall_strength and wall_range, 'auto': 5 g H and dp/2, where the fluid starts; free slip); with physics.wall_mirror the half-space behind the plane also fills the kernel of the fluid within 2h of it. Fluid is removed where solids, walls and the half-space behind a plane lie.")
    name: str = Field("", description="Name of this piece (bodies, force output).")
    center: Vector | None = Field(None, description="Centre of the shape (cylinder, cone: of the base; stl: where the mesh's origin goes), m.")
    size: Vector | None = Field(None, description="box: edge lengths along its own axes; rect: side lengths (3D: 2 values, 2D: 1), m.")
    lo: Vector | None = Field(None, description="box: lower corner (before rotation about its centre); plane: lower corner of the clip box, m.")
    hi: Vector | None = Field(None, description="box: upper corner; plane: upper corner of the clip box, m.")
    radius: PositiveFloat | None = Field(None, description="sphere, cylinder, disk: radius; cone: base radius; torus: distance from the axis to the tube centre, m.")
    radius_top: Annotated[float, Field(ge=0)] | None = Field(None, description="cone: radius at the top (0: a sharp cone), m.")
    minor_radius: PositiveFloat | None = Field(None, description="torus: tube radius, m.")
    height: PositiveFloat | None = Field(None, description="cylinder, cone: height along the axis, m.")
    point: Vector | None = Field(None, description="plane: a point of the plane, m.")
    normal: Vector | None = Field(None, description="plane: normal towards the fluid (any length); behind it is solid.")
    file: str | None = Field(None, description="topography: ASCII DEM (header north/south/east/west/rows/cols, then rows of elevations, north first) or a plain array x y z (2D: x y) on a regular grid; stl: an ASCII or binary STL. Relative to the case file.")
    format: Literal["auto", "dem", "xyz"] = Field("auto", description="topography: file format; auto: a DEM when the file starts with a 'key: value' header.")
    offset: Vector | None = Field(None, description="topography: translation added to the file's coordinates, m.")
    scale: PositiveFloat = Field(1.0, description="stl: factor on the mesh coordinates (e.g. 0.001 for millimetres).")
    inside_test: Literal["parity", "winding"] = Field("parity", description="stl: ray parity (fast, closed meshes) or generalised winding number (robust to holes, O(points x triangles)).")
    rotation: Rotation | None = Field(None, description="Rotation of the shape about its centre (plane: use the normal).")
    layers: int | Literal["auto", "full"] = Field("auto", description="Layers of boundary particles for solid and walls; 'auto' fills the kernel support (ceil(2 h / dp)); 'full': a solid filled throughout.")
    open_top: bool = Field(False, description="walls of a closed shape: leave out the part above its top (an open container).")
    surface: float | None = Field(None, description="fluid: level of the free surface for the hydrostatic initial density, m; default the top of the shape.")
    motion: Motion | None = Field(None, description="A prescribed motion: the solid (or walls) becomes a moving body.")
    floating: Floating | None = Field(None, description="A floating rigid body (fill = 'solid' of a closed shape), moved by the fluid and gravity.")

    @field_validator("file")
    @classmethod
    def _resolve_file(cls, v, info: ValidationInfo):
        return _resolve_path(v, info)


class Damping(_Model):
    """A sponge layer: fluid velocities are relaxed towards zero, u <- u / (1 + dt sigma),
    sigma = strength s^2, s going from 0 at `start` to 1 at `end`."""

    axis: Literal["x", "y", "z"] = Field("x", description="Axis along which the damping grows.")
    start: float = Field(description="Coordinate where the damping begins (sigma = 0), m.")
    end: float = Field(description="Coordinate of full damping (sigma = strength), m; beyond it the damping stays at full strength. end < start: a zone at the low end.")
    strength: PositiveFloat = Field(10.0, description="Damping rate sigma at full strength, 1/s (a few times the wave frequency absorbs well).")


def _resolve_path(v, info):
    """A relative path is taken relative to the case file's directory when that exists."""
    if v is None:
        return v
    base = (info.context or {}).get("base_dir") if info is not None else None
    p = Path(v)
    if base is not None and not p.is_absolute() and (Path(base) / p).exists():
        return str(Path(base) / p)
    return v


class Decomp(_Model):
    balance_every: Annotated[int, Field(ge=0)] = Field(20, description="MPI runs: steps between load-balance checks of the slabs along x (0: the initial slabs stay).")
    max_imbalance: Annotated[float, Field(gt=0, le=10)] = Field(0.1, description="MPI runs: move the slab bounds when max/mean particles per rank exceeds 1 + this.")
    capacity_factor: Annotated[float, Field(ge=1, le=10)] = Field(1.5, description="MPI runs: particle buffers hold this times the particles a rank has (they grow when full, particles are never dropped).")
    cuda_aware: bool = Field(False, description="MPI runs on GPUs: the halo refreshes before each force pass hand the packed device buffers to MPI (needs a CUDA-aware MPI); the migration and the halo rebuild at a sort stay staged through the host. false: every halo message staged through the host.")
    overlap: bool = Field(False, description="MPI runs: the force pass of a halo refresh (the predictor-corrector's second pass) runs first for the particles whose search reaches no halo column, while the host-staged refresh is under way (on the GPU the kernel runs meanwhile), then for the rest; the same numbers as without. Not with mDBC, SPS or decomp.cuda_aware (their passes run whole).")


class Case(_Model):
    """A whole case. `schema_version` must match the version gsph understands."""

    schema_version: Literal[1] = Field(description="Version of this schema; 1.")
    case: CaseInfo
    domain: Domain
    sph: SPH
    time: Time
    tank: Tank | None = Field(None, description="A box tank with walls of boundary particles.")
    fluid: list[FluidBox] = Field(default_factory=list, description="Boxes filled with fluid (at least one fluid box or a [[geometry]] with fill = 'fluid').")
    solids: list[SolidBox] = Field(default_factory=list, description="Fixed solid boxes made of boundary particles (fluid inside them is removed).")
    geometry: list[Geometry] = Field(default_factory=list, description="Geometry primitives filled as fluid, walls or solids, optionally moving (see gsph.scene).")
    damping: list[Damping] = Field(default_factory=list, description="Sponge layers that absorb waves (e.g. at the far end of a flume).")
    physics: Physics = Field(default_factory=Physics)
    output: Output = Field(default_factory=Output)
    run: Run = Field(default_factory=Run)
    gauges: list[Gauge] = Field(default_factory=list, description="Wave gauges: free-surface elevation on a vertical line (gauges.nc).")
    probes: list[Probe] = Field(default_factory=list, description="Point probes of pressure, velocity and density (probes.nc).")
    runup_gauges: list[RunupGauge] = Field(default_factory=list, description="Run-up lines along a beach (runup.nc).")
    overtopping_sections: list[OvertoppingSection] = Field(default_factory=list, description="Vertical sections through which the overtopping discharge is measured (overtopping.nc).")
    checkpoint: Checkpointing = Field(default_factory=Checkpointing, description="Restart checkpoints (checkpoint/).")
    decomp: Decomp = Field(default_factory=Decomp, description="MPI slab decomposition along x (used only under mpirun/srun).")

    @model_validator(mode="after")
    def _check_geometry(self) -> "Case":
        d = self.domain.dim
        problems: list[str] = []

        def vec(path: str, v: list[float] | None) -> None:
            if v is not None and len(v) != d:
                problems.append(f"{path}: expected {d} components for a {d}D case, got {len(v)} ({v!r})")

        vec("domain.lo", self.domain.lo)
        vec("domain.hi", self.domain.hi)
        vec("physics.gravity", self.physics.gravity)
        if self.tank is not None:
            vec("tank.lo", self.tank.lo)
            vec("tank.hi", self.tank.hi)
        for k, f in enumerate(self.fluid):
            vec(f"fluid.{k}.lo", f.lo)
            vec(f"fluid.{k}.hi", f.hi)
        for k, s in enumerate(self.solids):
            vec(f"solids.{k}.center", s.center)
            vec(f"solids.{k}.size", s.size)
        if problems:
            raise ValueError("; ".join(problems))

        def box_ok(path: str, lo: list[float], hi: list[float]) -> None:
            for a in range(d):
                if not hi[a] > lo[a]:
                    problems.append(f"{path}: hi must exceed lo on every axis, got lo={lo!r} hi={hi!r}")
                    return

        if self.tank is not None:
            box_ok("tank", self.tank.lo, self.tank.hi)
        for k, f in enumerate(self.fluid):
            box_ok(f"fluid.{k}", f.lo, f.hi)
            if self.tank is not None:
                tol = 1e-9 * max(1.0, *map(abs, self.tank.hi))
                inside = all(self.tank.lo[a] - tol <= f.lo[a] and f.hi[a] <= self.tank.hi[a] + tol for a in range(d))
                if not inside:
                    problems.append(
                        f"fluid.{k}: the fluid box lo={f.lo!r} hi={f.hi!r} lies outside the tank "
                        f"lo={self.tank.lo!r} hi={self.tank.hi!r}; fluid must be inside the tank")
        for k, s in enumerate(self.solids):
            if any(x <= 0 for x in s.size):
                problems.append(f"solids.{k}.size: every edge must be > 0, got {s.size!r}")
        if self.domain.lo is not None and self.domain.hi is not None:
            box_ok("domain", self.domain.lo, self.domain.hi)
        for axis in self.domain.periodic:
            if self.domain.lo is None or self.domain.hi is None:
                problems.append(f"domain.periodic: periodic axis {axis!r} needs domain.lo and domain.hi (the periodic length)")
            if self.tank is not None:
                problems.append(f"domain.periodic: the tank has walls across the periodic axis {axis!r}; use solids as plates instead")
            elif self.domain.lo is not None and self.domain.hi is not None:
                a = "xy".index(axis)
                reach = 2 if self.sph.cell_size == "h" else 1
                cell = 2.0 * self.h * (1.0 + self.sph.cell_skin) / reach
                if math.floor((self.domain.hi[a] - self.domain.lo[a]) / cell) < 2 * reach + 1:
                    problems.append(f"domain.periodic: the domain is {self.domain.hi[a] - self.domain.lo[a]!r} m long along {axis!r}; "
                                    f"a periodic axis needs at least {2 * reach + 1} cells of "
                                    f"{self.sph.cell_size} (1 + sph.cell_skin) = {cell:.4g} m (sph.cell_size = {self.sph.cell_size!r})")
        if len(set(self.domain.periodic)) != len(self.domain.periodic):
            problems.append(f"domain.periodic: an axis is repeated in {self.domain.periodic!r}")
        if self.physics.nu is not None and self.physics.mu is not None:
            problems.append(f"physics: give nu ({self.physics.nu!r}) or mu ({self.physics.mu!r}), not both")
        if self.physics.boundary == "mdbc" and self.tank is None and not self.solids:
            problems.append("physics.boundary: 'mdbc' takes its wall normals from the [tank] and [[solids]] boxes, "
                            "and this case has neither; use boundary = 'dynamic' for walls of [[geometry]] shapes")
        for k, f in enumerate(self.fluid):
            n = 1
            for a in range(d):
                n *= max(0, round((f.hi[a] - f.lo[a]) / self.sph.dp))
            if n == 0:
                problems.append(f"fluid.{k}: the box is thinner than sph.dp = {self.sph.dp!r}; it would hold no particle")
        if problems:
            raise ValueError("; ".join(problems))
        if self.time.integrator == "verlet":
            from .verlet_limit import euler_interval_problem

            problem = euler_interval_problem(self)
            if problem is not None:
                raise ValueError(problem)
        return self

    @model_validator(mode="after")
    def _check_output(self) -> "Case":
        problems = check_output(self)
        if problems:
            raise ValueError("; ".join(problems))
        return self

    @model_validator(mode="after")
    def _check_scene(self) -> "Case":
        """[[geometry]], motions and [[damping]]: parameters that fit the shape and the dimension."""
        d = self.domain.dim
        problems: list[str] = []
        if not self.fluid and not any(g.fill == "fluid" for g in self.geometry):
            problems.append("fluid: required: at least one [[fluid]] box or a [[geometry]] with fill = 'fluid'")
        for k, g in enumerate(self.geometry):
            at = f"geometry.{k}"
            if g.shape in SHAPES_3D_ONLY and d != 3:
                problems.append(f"{at}.shape: {g.shape!r} exists in 3D only (domain.dim = {d}); in 2D use box, sphere (a circle), rect (a segment), plane or topography")
                continue
            if g.fill == "analytic":
                if g.shape != "plane":
                    problems.append(f"{at}.fill: 'analytic' is for shape 'plane' only (a plane with a repulsive force and no particles), got shape {g.shape!r}")
                for p in ("lo", "hi", "motion", "floating"):
                    if getattr(g, p) is not None:
                        problems.append(f"{at}.{p}: an analytic plane is infinite and fixed; remove {p} (value {getattr(g, p)!r})")
            if g.fill == "fluid" and g.shape in SURFACE_SHAPES:
                problems.append(f"{at}.fill: a {g.shape!r} is a surface with no inside to fill with fluid; fill = 'walls' or 'solid'")
            if g.layers == "full" and (g.fill != "solid" or g.shape in SURFACE_SHAPES):
                problems.append(f"{at}.layers: 'full' fills a closed solid throughout; not for fill = {g.fill!r} of a {g.shape!r}")
            if isinstance(g.layers, int) and g.layers < 1:
                problems.append(f"{at}.layers: at least 1, got {g.layers!r}")
            alternatives, optional = SHAPE_PARAMS[g.shape]
            given = {p for p in GEOMETRY_PARAMS if getattr(g, p) is not None and p not in ("format", "inside_test", "scale")}
            if g.format != "auto":
                given.add("format")
            if g.inside_test != "parity":
                given.add("inside_test")
            if g.scale != 1.0:
                given.add("scale")
            allowed = set(optional).union(*alternatives)
            for p in sorted(given - allowed):
                problems.append(f"{at}.{p}: does not apply to shape {g.shape!r} (value {getattr(g, p)!r}); it takes {', '.join(sorted(allowed))}")
            if not any(set(alt) <= given for alt in alternatives):
                want = " or ".join("+".join(alt) for alt in alternatives)
                missing = sorted(set(alternatives[0]) - given)
                problems.append(f"{at}: shape {g.shape!r} needs {want}; missing {', '.join(missing)}")
            for p in ("center", "lo", "hi", "point", "normal", "offset"):
                v = getattr(g, p)
                if v is not None and len(v) != d:
                    problems.append(f"{at}.{p}: expected {d} components for a {d}D case, got {len(v)} ({v!r})")
            if g.size is not None:
                n = d if g.shape == "box" else d - 1
                if len(g.size) != n:
                    problems.append(f"{at}.size: a {g.shape!r} takes {n} edge lengths in {d}D, got {len(g.size)} ({g.size!r})")
                elif any(not x > 0 for x in g.size):
                    problems.append(f"{at}.size: every edge must be > 0, got {g.size!r}")
            if g.shape == "box" and g.lo is not None and g.hi is not None and len(g.lo) == d == len(g.hi):
                if any(not g.hi[a] > g.lo[a] for a in range(d)):
                    problems.append(f"{at}: hi must exceed lo on every axis, got lo={g.lo!r} hi={g.hi!r}")
            if g.shape == "torus" and g.radius is not None and g.minor_radius is not None and not g.minor_radius < g.radius:
                problems.append(f"{at}.minor_radius: must be smaller than radius = {g.radius!r}, got {g.minor_radius!r}")
            if g.shape == "cone" and g.radius_top is not None and g.radius is not None and g.radius_top > 0 and g.radius == 0:
                problems.append(f"{at}.radius: must be > 0")
            if g.normal is not None and not any(x != 0 for x in g.normal):
                problems.append(f"{at}.normal: must be non-zero, got {g.normal!r}")
            if g.shape == "plane" and g.fill != "analytic" and (g.lo is None or g.hi is None) and self.tank is None:
                problems.append(f"{at}: a plane needs a clip box lo+hi (or a [tank] to clip it to)")
            if g.file is not None and g.shape in ("topography", "stl"):
                what = "STL" if g.shape == "stl" else "topography (DEM)"
                if not Path(g.file).is_file():
                    problems.append(f"{at}.file: {what} file {g.file!r} not found")
            r = g.rotation
            if r is not None:
                if d == 2 and (r.axis is not None or r.euler_deg is not None):
                    problems.append(f"{at}.rotation: 2D shapes rotate in the plane by angle_deg only (no axis, no euler_deg)")
                if d == 3:
                    if r.euler_deg is not None and (r.angle_deg != 0.0 or r.axis is not None):
                        problems.append(f"{at}.rotation: give euler_deg or angle_deg+axis, not both")
                    if r.euler_deg is not None and len(r.euler_deg) != 3:
                        problems.append(f"{at}.rotation.euler_deg: expected 3 angles, got {r.euler_deg!r}")
                    if r.axis is not None and (len(r.axis) != 3 or not any(x != 0 for x in r.axis)):
                        problems.append(f"{at}.rotation.axis: expected a non-zero 3-vector, got {r.axis!r}")
                if g.shape in ("plane", "topography"):
                    problems.append(f"{at}.rotation: a {g.shape!r} is placed by its {'normal' if g.shape == 'plane' else 'file and offset'}, not rotated")
            if g.motion is not None:
                if g.fill == "fluid":
                    problems.append(f"{at}.motion: only a solid or walls can move (fill = {g.fill!r})")
                problems.extend(_motion_problems(f"{at}.motion", g.motion, d))
            fl = g.floating
            if fl is not None:
                if g.motion is not None:
                    problems.append(f"{at}.floating: a body either floats or follows a motion, not both")
                if g.fill != "solid" or g.shape in SURFACE_SHAPES:
                    problems.append(f"{at}.floating: only a closed solid can float (shape {g.shape!r}, fill {g.fill!r})")
                if (fl.density is None) == (fl.mass is None):
                    problems.append(f"{at}.floating: give density or mass (exactly one)")
                n_i = 3 if d == 3 else 1
                if fl.inertia is not None and (len(fl.inertia) != n_i or any(not x > 0 for x in fl.inertia)):
                    problems.append(f"{at}.floating.inertia: {n_i} positive principal moment(s) in {d}D, got {fl.inertia!r}")
                for p in ("center_of_mass", "velocity"):
                    v = getattr(fl, p)
                    if v is not None and len(v) != d:
                        problems.append(f"{at}.floating.{p}: expected {d} components for a {d}D case, got {len(v)} ({v!r})")
        for k, z in enumerate(self.damping):
            at = f"damping.{k}"
            if "xyz".index(z.axis) >= d:
                problems.append(f"{at}.axis: {z.axis!r} is not an axis of a {d}D case")
            if z.start == z.end:
                problems.append(f"{at}: start and end must differ, got {z.start!r}")
        n_planes = sum(g.fill == "analytic" for g in self.geometry)
        if n_planes > MAX_PLANES:
            problems.append(f"geometry: at most {MAX_PLANES} analytic planes (fill = 'analytic'), got {n_planes}")
        if problems:
            raise ValueError("; ".join(problems))
        return self

    # Derived values in one place --------------------------------------------------------------
    @property
    def vertical(self) -> int:
        return self.domain.dim - 1

    @property
    def gravity(self) -> tuple[float, ...]:
        if self.physics.gravity is not None:
            return tuple(self.physics.gravity)
        g = [0.0] * self.domain.dim
        g[self.vertical] = -9.81
        return tuple(g)

    @property
    def nu(self) -> float:
        """Kinematic viscosity of the laminar models, m^2/s."""
        p = self.physics
        if p.nu is not None:
            return float(p.nu)
        return float(p.mu) / p.rho0 if p.mu is not None else 1e-6

    @property
    def h(self) -> float:
        return self.sph.h_over_dp * self.sph.dp

    @property
    def wall_layers(self) -> int:
        wl = self.tank.wall_layers if self.tank is not None else "auto"
        return self.auto_layers if wl == "auto" else int(wl)

    @property
    def auto_layers(self) -> int:
        return max(1, math.ceil(2.0 * self.h / self.sph.dp - 1e-9))

    @property
    def fluid_height(self) -> float:
        v = self.vertical
        tops = [f.hi[v] for f in self.fluid]
        bottoms = [f.lo[v] for f in self.fluid]
        for g in self.geometry:
            if g.fill == "fluid":
                lo, hi = _rough_extent(g, v)
                tops.append(hi if g.surface is None else g.surface)
                bottoms.append(lo)
        top = max(tops)
        bottom = min(bottoms)
        if self.tank is not None:
            bottom = min(bottom, self.tank.lo[v])
        return top - bottom

    @property
    def c0(self) -> float:
        if self.physics.c0 != "auto":
            return float(self.physics.c0)
        g = math.sqrt(sum(x * x for x in self.gravity))
        return 10.0 * max(math.sqrt(2.0 * g * self.fluid_height), self.physics.u_max)

    @property
    def swl(self) -> float:
        if self.domain.swl is not None:
            return float(self.domain.swl)
        return max(f.hi[self.vertical] for f in self.fluid)

    @property
    def bounds(self) -> tuple[list[float], list[float]]:
        """The box gauges and probes must lie in: domain lo/hi, else the tank, else the fluid."""
        d = self.domain.dim
        if self.tank is not None:
            lo, hi = list(self.tank.lo), list(self.tank.hi)
        elif self.fluid:
            lo = [min(f.lo[a] for f in self.fluid) for a in range(d)]
            hi = [max(f.hi[a] for f in self.fluid) for a in range(d)]
        else:  # fluid from [[geometry]] only: domain.lo/hi below (or the scene's extent)
            lo, hi = [-math.inf] * d, [math.inf] * d
        if self.domain.lo is not None:
            lo = list(self.domain.lo)
        if self.domain.hi is not None:
            hi = list(self.domain.hi)
        return lo, hi

    @property
    def output_dir(self) -> Path:
        return Path(self.output.dir.replace("{case.name}", self.case.name))


def _motion_problems(at: str, m: Motion, d: int) -> list[str]:
    need = {
        "constant_velocity": ("velocity",),
        "uniform_acceleration": ("acceleration",),
        "piston_regular": ("period",),
        "flap_regular": ("period", "hinge", "depth"),
        "piston_solitary": ("amplitude", "depth"),
        "timeseries": ("file",),
    }[m.type]
    takes = {
        "constant_velocity": ("velocity", "t_stop"),
        "uniform_acceleration": ("acceleration", "direction", "distance", "t_stop"),
        "piston_regular": ("period", "stroke", "wave_height", "depth", "ramp", "direction", "t_stop"),
        "flap_regular": ("period", "stroke", "wave_height", "depth", "ramp", "hinge", "axis", "t_stop"),
        "piston_solitary": ("amplitude", "depth", "direction"),
        "timeseries": ("file", "hinge", "axis"),
    }[m.type]
    out = []
    for p in need:
        if getattr(m, p) is None:
            out.append(f"{at}.{p}: required for motion type {m.type!r}")
    for p in ("velocity", "direction", "acceleration", "distance", "stroke", "wave_height", "period",
              "ramp", "depth", "amplitude", "hinge", "axis", "file", "t_stop"):
        if getattr(m, p) is not None and p not in takes:
            out.append(f"{at}.{p}: does not apply to motion type {m.type!r} (value {getattr(m, p)!r}); it takes {', '.join(takes)}")
    if m.type == "uniform_acceleration" and m.distance is None and m.t_stop is None:
        out.append(f"{at}: uniform_acceleration needs distance or t_stop (where it stops)")
    if m.type in ("piston_regular", "flap_regular"):
        if (m.stroke is None) == (m.wave_height is None):
            out.append(f"{at}: {m.type} needs either stroke or wave_height (with depth), not both")
        if m.wave_height is not None and m.depth is None:
            out.append(f"{at}.depth: required with wave_height (the stroke comes from the Biesel transfer function)")
    for p in ("velocity", "direction", "hinge"):
        v = getattr(m, p)
        if v is not None and len(v) != d:
            out.append(f"{at}.{p}: expected {d} components for a {d}D case, got {len(v)} ({v!r})")
    if m.direction is not None and not any(x != 0 for x in m.direction):
        out.append(f"{at}.direction: must be non-zero, got {m.direction!r}")
    if m.axis is not None and (d != 3 or len(m.axis) != 3 or not any(x != 0 for x in m.axis)):
        out.append(f"{at}.axis: a non-zero 3-vector, and only in 3D (2D rotates in the plane), got {m.axis!r}")
    if m.t_stop is not None and not m.t_stop > m.t_start:
        out.append(f"{at}.t_stop: must be after t_start = {m.t_start!r}, got {m.t_stop!r}")
    if m.file is not None and not Path(m.file).is_file():
        out.append(f"{at}.file: motion time series {m.file!r} not found")
    if m.type == "flap_regular" and m.hinge is not None and m.depth is not None and len(m.hinge) == d:
        if not m.depth > m.hinge[d - 1]:
            out.append(f"{at}.depth: the still-water level depth = {m.depth!r} must be above the hinge (height {m.hinge[d - 1]!r})")
    return out


def _rough_extent(g: Geometry, v: int) -> tuple[float, float]:
    """Vertical extent of a fluid shape, conservatively (for c0 = 'auto' and the domain)."""
    if g.lo is not None and g.hi is not None and g.rotation is None:
        return g.lo[v], g.hi[v]
    c = g.center[v] if g.center is not None else 0.0
    if g.lo is not None and g.hi is not None:
        c = 0.5 * (g.lo[v] + g.hi[v])
        r = 0.5 * math.dist(g.lo, g.hi)
    else:
        r = math.sqrt(sum(x * x for x in (g.size or []))) / 2.0
        r = max(r, (g.radius or 0.0) + (g.minor_radius or 0.0), g.height or 0.0)
    return c - r, c + r


# ------------------------------------------------------------------------------------ loading
def _format_loc(loc: tuple[Any, ...]) -> str:
    return ".".join(str(p) for p in loc) if loc else "(top level)"


def _allowed_keys(loc: tuple[Any, ...]) -> list[str] | None:
    """Field names of the model at `loc` (the parent of an unknown key), or None."""
    model: Any = Case
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return None
        ann = field.annotation
        model = _model_in(ann)
        if model is None:
            return None
    return sorted(getattr(model, "model_fields", {}).keys())


def _model_in(ann: Any) -> Any:
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for arg in getattr(ann, "__args__", ()) or ():
        m = _model_in(arg)
        if m is not None:
            return m
    return None


def _messages(err: ValidationError) -> list[str]:
    out = []
    for e in err.errors():
        loc = tuple(e["loc"])
        # pydantic appends the union member or the function name to the path; drop those parts
        loc = tuple(p for p in loc if not (isinstance(p, str) and ("[" in p or p in ("function-after", "literal"))))
        path = _format_loc(loc)
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            allowed = _allowed_keys(loc)
            extra = f"; allowed keys: {', '.join(allowed)}" if allowed else ""
            out.append(f"{path}: unknown key (value {e['input']!r}){extra}")
        elif e["type"] == "missing":
            out.append(f"{path}: required key is missing")
        elif e["type"] == "value_error":
            text = msg.removeprefix("Value error, ")
            out.extend(p.strip() for p in text.split("; "))
        else:
            ctx = e.get("ctx") or {}
            allowed = f" (allowed: {ctx['expected']})" if "expected" in ctx else ""
            out.append(f"{path}: {msg}, got {e['input']!r}{allowed}")
    # several union branches can report the same key: keep the first message for each path
    seen, unique = set(), []
    for m in out:
        if m not in seen:
            seen.add(m)
            unique.append(m)
    return unique


def parse_override(item: str) -> tuple[str, Any]:
    """`a.b.c=value` -> ("a.b.c", value), the value read as TOML (a bare word stays a string)."""
    if "=" not in item:
        raise CaseError([f"--set {item!r}: expected KEY=VALUE, e.g. sph.dp=0.01"], "command line")
    key, text = item.split("=", 1)
    key = key.strip()
    if not key:
        raise CaseError([f"--set {item!r}: empty key"], "command line")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text
    return key, value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    for item in overrides:
        key, value = parse_override(item)
        node: Any = data
        parts = key.split(".")
        for k, part in enumerate(parts[:-1]):
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise CaseError([f"--set {key}: {'.'.join(parts[:k + 1])} is not an index of a list of {len(node)}"], "command line")
                node = node[int(part)]
            else:
                if part not in node:
                    node[part] = {}
                node = node[part]
                if not isinstance(node, (dict, list)):
                    raise CaseError([f"--set {key}: {'.'.join(parts[:k + 1])} is a value, not a table"], "command line")
        last = parts[-1]
        if isinstance(node, list):
            if not last.isdigit() or int(last) >= len(node):
                raise CaseError([f"--set {key}: {last!r} is not an index of a list of {len(node)}"], "command line")
            node[int(last)] = value
        else:
            node[last] = value
    return data


def case_from_dict(data: dict[str, Any], source: str = "case", base_dir: str | Path | None = None) -> Case:
    """Validate a case; relative file paths in it are looked up under base_dir first."""
    try:
        return Case.model_validate(data, context={"base_dir": str(base_dir)} if base_dir is not None else None)
    except ValidationError as err:
        raise CaseError(_messages(err), source) from None


def load_case(path: str | Path, overrides: list[str] | None = None) -> Case:
    """Read, override and validate a case file; raises CaseError with every problem found."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CaseError([f"cannot read the case file: {exc.strerror}"], str(path)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError([f"TOML syntax error: {exc}"], str(path)) from None
    data = apply_overrides(data, overrides or [])
    return case_from_dict(data, str(path), base_dir=path.parent)


def resolved_toml(case: Case) -> str:
    """The case with every default filled in, as TOML text (saved beside the output)."""
    import tomli_w

    data = case.model_dump(mode="json", exclude_none=True)
    return tomli_w.dumps(data)


def json_schema() -> dict[str, Any]:
    schema = Case.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "gsph case file"
    return schema


def reference_markdown() -> str:
    """docs/case-reference.md: every key with its type, default and description."""
    lines = ["# Case file reference", "",
             "Generated from `gsph/case.py` by `gsph schema --markdown`; a test keeps it in sync.",
             "SI units throughout. Unknown keys are errors.", ""]

    def type_name(ann: Any) -> str:
        origin, args = get_origin(ann), get_args(ann)
        if origin is Annotated:
            return type_name(args[0])
        if origin in (Union, types.UnionType):
            return " or ".join(type_name(a) for a in args)
        if origin is Literal:
            return "one of " + ", ".join(f"`{a!r}`" for a in args)
        if origin is list:
            return f"list of {type_name(args[0])}"
        if ann is type(None):
            return "none"
        return getattr(ann, "__name__", str(ann))

    def walk(model: type[BaseModel], prefix: str) -> None:
        rows = []
        subs = []
        for name, field in model.model_fields.items():
            sub = _model_in(field.annotation)
            key = f"{prefix}{name}"
            if sub is not None:
                subs.append((sub, key, field))
                continue
            if field.is_required():
                default = "required"
            elif field.default_factory is not None:
                default = "[]"
            else:
                default = f"`{field.default!r}`"
            meta = []
            for m in field.metadata:
                for attr in ("gt", "ge", "lt", "le", "min_length", "pattern"):
                    if getattr(m, attr, None) is not None:
                        meta.append(f"{attr} {getattr(m, attr)}")
            allowed = (" (" + ", ".join(meta) + ")") if meta else ""
            rows.append(f"| `{key}` | {type_name(field.annotation)}{allowed} | {default} | {field.description or ''} |")
        if rows:
            lines.extend([f"## `[{prefix.rstrip('.') or 'top level'}]`", "",
                          "| key | type | default | description |", "|---|---|---|---|", *rows, ""])
        for sub, key, field in subs:
            many = "list[" in str(field.annotation)
            walk(sub, f"{key}.{'N.' if many else ''}")

    walk(Case, "")
    return "\n".join(lines) + "\n"
