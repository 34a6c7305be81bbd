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

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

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
    periodic: list[Literal["x", "y"]] = Field(default_factory=list, description="Periodic axes: a particle leaving the domain through one face re-enters through the opposite one, and neighbours are found across it. Needs domain.lo and domain.hi, no tank walls across a periodic axis (use solids as plates), and a domain at least 3 cells (about 7 h) long along it.")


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
    diffusion: Literal["none", "molteni", "ferrari", "fourtakas"] = Field("none", description="Density diffusion: none; Molteni-Colagrossi delta-SPH; Ferrari et al. (2009; delta multiplies Ferrari's term, which is delta = 1 in the paper); Fourtakas et al. (2019): Molteni-Colagrossi without its hydrostatic part.")
    delta: Annotated[float, Field(ge=0)] = Field(0.1, description="Density diffusion coefficient delta (dimensionless).")
    shepard: bool = Field(False, description="Divide the continuity and momentum sums by the Shepard factor gamma_i = sum_j W_ij m_j / rho_j (fluid particles).")
    density_reinit: Literal["none", "shepard"] = Field("none", description="Density re-initialisation of the fluid every reinit_every steps: none, or the Shepard filter rho_i = sum_j m_j W_ij / sum_j V_j W_ij.")
    reinit_every: Annotated[int, Field(gt=0)] = Field(30, description="Steps between density re-initialisations.")
    xsph: Annotated[float, Field(ge=0, le=1)] = Field(0.0, description="XSPH velocity correction epsilon of the particle positions (0: off; 0.5 is usual).")
    boundary: Literal["dynamic", "lennard_jones", "monaghan_kajtar"] = Field("dynamic", description="Boundary model: dynamic boundary particles (wall density from the continuity equation); lennard_jones: GPUSPH's repulsive walls (D ((r0/r)^12 - (r0/r)^6) / r^2); monaghan_kajtar: Monaghan & Kajtar (2009) repulsive walls. The repulsive walls take no part in the SPH sums.")
    wall_slip: Literal["no_slip", "free_slip"] = Field("no_slip", description="Viscous coupling of the fluid with wall particles: no_slip (the viscosity model acts between fluid and walls, which move with their velocity) or free_slip (no viscous force from walls).")
    wall_strength: PositiveFloat | Literal["auto"] = Field("auto", description="Strength of the repulsive walls, m^2/s^2: Lennard-Jones D ('auto': 5 g H) or Monaghan-Kajtar K ('auto': 10 g H), H the fluid height.")
    wall_range: PositiveFloat | Literal["auto"] = Field("auto", description="Range of the repulsive walls, m: Lennard-Jones r0 or Monaghan-Kajtar d (support 2d); 'auto': dp.")
    precision: Literal["single", "double"] = Field("single", description="Floating-point precision of particle data and kernels.")


class SPH(_Model):
    dp: PositiveFloat = Field(description="Initial particle spacing, m.")
    h_over_dp: Annotated[float, Field(gt=0.5, le=3.0)] = Field(1.3, description="Smoothing length over particle spacing; support radius is 2 h.")
    kernel: Literal["wendland_c2", "cubic_spline", "quadratic", "gaussian"] = Field("wendland_c2", description="Smoothing kernel: Wendland C2, cubic spline, GPUSPH's quadratic, or a Gaussian truncated at 2h.")
    cell_skin: Annotated[float, Field(ge=0, le=1)] = Field(0.1, description="Extra cell size beyond the support 2h, as a fraction of 2h; particles may move skin/2 between rebuilds.")


class Time(_Model):
    t_end: PositiveFloat = Field(description="Physical end time, s.")
    cfl: Annotated[float, Field(gt=0, le=1)] = Field(0.25, description="Factor on the acoustic and force time-step limits (the viscous limit 0.125 h^2 / nu of the laminar models carries its own factor).")
    integrator: Literal["predictor_corrector", "symplectic"] = Field(
        "predictor_corrector",
        description="predictor_corrector: GPUSPH's two-pass midpoint scheme; symplectic: kick-drift-kick leapfrog, one force pass per step.")
    dt_max: PositiveFloat | None = Field(None, description="Upper bound on the time step, s.")
    max_steps: Annotated[int, Field(gt=0)] | None = Field(None, description="Stop after this many steps even before t_end.")


class ParticleOutput(_Model):
    dt: Annotated[float, Field(ge=0)] = Field(0.1, description="Interval of particle snapshots, s (0: only the first and the last).")


class Output(_Model):
    dir: str = Field("out/{case.name}", description="Output directory; '{case.name}' is replaced by the case name.")
    particles: ParticleOutput = Field(default_factory=ParticleOutput, description="Particle snapshots (CF NetCDF trajectory files).")
    progress_interval: Annotated[float, Field(ge=0)] = Field(2.0, description="Wall-clock seconds between progress lines.")


class Run(_Model):
    backend: Literal["auto", "cpu", "cuda"] = Field("auto", description="Compute backend; 'auto' picks CUDA when a GPU is present.")


class Case(_Model):
    """A whole case. `schema_version` must match the version gsph understands."""

    schema_version: Literal[1] = Field(description="Version of this schema; 1.")
    case: CaseInfo
    domain: Domain
    sph: SPH
    time: Time
    tank: Tank | None = Field(None, description="A box tank with walls of boundary particles.")
    fluid: list[FluidBox] = Field(description="Boxes filled with fluid (at least one).", min_length=1)
    solids: list[SolidBox] = Field(default_factory=list, description="Fixed solid boxes made of boundary particles (fluid inside them is removed).")
    physics: Physics = Field(default_factory=Physics)
    output: Output = Field(default_factory=Output)
    run: Run = Field(default_factory=Run)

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
                cell = 2.0 * self.h * (1.0 + self.sph.cell_skin)
                if math.floor((self.domain.hi[a] - self.domain.lo[a]) / cell) < 3:
                    problems.append(f"domain.periodic: the domain is {self.domain.hi[a] - self.domain.lo[a]!r} m long along {axis!r}; "
                                    f"a periodic axis needs at least 3 cells of 2h (1 + sph.cell_skin) = {cell:.4g} m")
        if len(set(self.domain.periodic)) != len(self.domain.periodic):
            problems.append(f"domain.periodic: an axis is repeated in {self.domain.periodic!r}")
        if self.physics.nu is not None and self.physics.mu is not None:
            problems.append(f"physics: give nu ({self.physics.nu!r}) or mu ({self.physics.mu!r}), not both")
        for k, f in enumerate(self.fluid):
            n = 1
            for a in range(d):
                n *= max(0, round((f.hi[a] - f.lo[a]) / self.sph.dp))
            if n == 0:
                problems.append(f"fluid.{k}: the box is thinner than sph.dp = {self.sph.dp!r}; it would hold no particle")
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
        top = max(f.hi[v] for f in self.fluid)
        bottom = min(f.lo[v] for f in self.fluid)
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
    def output_dir(self) -> Path:
        return Path(self.output.dir.replace("{case.name}", self.case.name))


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


def case_from_dict(data: dict[str, Any], source: str = "case") -> Case:
    try:
        return Case.model_validate(data)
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
    return case_from_dict(data, str(path))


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
