"""Prescribed motions of boundary bodies (particle kind 2).

A body moves rigidly: a particle with initial position p0 is at

    p(t) = h + d(t) + R(theta(t)) (p0 - h),      v(t) = u(t) + w(t) x R(theta) (p0 - h)

with d the translation (u = d'), R the rotation by theta about the unit axis a through the
hinge point h, w the angular velocity (a theta' for a fixed axis; any vector for a floating body,
see :mod:`gsph.scene.floating`). The laws (:func:`make_law`) are named types with parameters, no
expressions; each gives (d, u, theta, omega) at a time t on the host, from a few scalars. Every
step the host packs 20 numbers per body, and one per-particle function (:func:`make_move_body`,
compiled for the backend like the rest of the physics) sets the positions and velocities of the
body's particles on the backend from their initial positions. The force pass then sees each
moving particle's velocity in velr (continuity and viscosity terms).

Particles are found by id: a body's particles have a contiguous range of ids (see
:mod:`gsph.scene.build`), so the reference positions are a table indexed by id - first id, which
survives sorting and the particle exchange between ranks.
"""

from __future__ import annotations

import math

import numpy as np

MOVING = 2
NB = 20   # numbers per body: d(3) u(3) cos sin pad axis(3) hinge(3) w(3) pad
B_D, B_U, B_COS, B_SIN, B_AXIS, B_HINGE, B_W = 0, 3, 6, 7, 9, 12, 15


# --------------------------------------------------------------------------- wave theory

def wavenumber(omega: float, depth: float, g: float = 9.81) -> float:
    """k of the linear dispersion relation omega^2 = g k tanh(k d) (Newton)."""
    k = omega * omega / g / math.sqrt(math.tanh(omega * omega * depth / g))
    for _ in range(50):
        t = math.tanh(k * depth)
        f = g * k * t - omega * omega
        df = g * t + g * k * depth * (1.0 - t * t)
        step = f / df
        k -= step
        if abs(step) < 1e-14 * k:
            break
    return k


def stokes_wavenumber(omega: float, depth: float, a: float, g: float = 9.81) -> float:
    """k of Stokes' amplitude dispersion (third order, no mean current):
    omega^2 = g k tanh(k d) (1 + (k a)^2 D), D = (cosh 4kd + 8 - 2 tanh^2 kd) / (8 sinh^4 kd),
    a the first-harmonic amplitude (deep water: omega = sqrt(g k) (1 + (k a)^2 / 2)). Waves of
    finite height are longer than linear theory's at the same period."""
    k = wavenumber(omega, depth, g)
    for _ in range(100):
        kd = k * depth
        D = 1.0 if kd > 20.0 else (math.cosh(4 * kd) + 8.0 - 2.0 * math.tanh(kd) ** 2) / (8.0 * math.sinh(kd) ** 4)
        k_new = wavenumber(omega / math.sqrt(1.0 + (k * a) ** 2 * D), depth, g)
        if abs(k_new - k) < 1e-13 * k:
            return k_new
        k = k_new
    return k


def biesel_piston(kh: float) -> float:
    """Wave height over piston stroke, H/S = 2 (cosh 2kh - 1) / (sinh 2kh + 2kh)."""
    return 2.0 * (math.cosh(2 * kh) - 1.0) / (math.sinh(2 * kh) + 2 * kh)


def biesel_flap(kh: float) -> float:
    """Wave height over the stroke at the still-water surface of a flap hinged at the bed,
    H/S = 4 (sinh kh / kh) (kh sinh kh - cosh kh + 1) / (sinh 2kh + 2kh)."""
    return 4.0 * (math.sinh(kh) / kh) * (kh * math.sinh(kh) - math.cosh(kh) + 1.0) / (math.sinh(2 * kh) + 2 * kh)


# --------------------------------------------------------------------------- laws

def _unit(v, dim, default_axis):
    if v is None:
        u = np.zeros(3)
        u[default_axis] = 1.0
        return u
    u = np.zeros(3)
    u[:dim] = v
    return u / np.linalg.norm(u)


def _ramp(tau, Tr):
    """Half-cosine ramp r(tau) from 0 to 1 over Tr, and its derivative."""
    if Tr <= 0 or tau >= Tr:
        return 1.0, 0.0
    if tau <= 0:
        return 0.0, 0.0
    x = math.pi * tau / Tr
    return 0.5 * (1.0 - math.cos(x)), 0.5 * math.pi / Tr * math.sin(x)


class Law:
    """d(t), u(t) (3-vectors), theta(t), omega(t); hinge and axis (3-vectors)."""

    def __init__(self, dim):
        self.dim = dim
        self.hinge = np.zeros(3)
        self.axis = np.array([0.0, 0.0, 1.0])

    def __call__(self, t):
        raise NotImplementedError


class Translation(Law):
    """Translation along a unit direction with a scalar displacement s(t)."""

    def __init__(self, dim, direction, s):
        super().__init__(dim)
        self.e = direction
        self.s = s

    def __call__(self, t):
        x, v = self.s(t)
        return self.e * x, self.e * v, 0.0, 0.0


class Rotation(Law):
    def __init__(self, dim, hinge, axis, angle):
        super().__init__(dim)
        self.hinge = hinge
        self.axis = axis
        self.angle = angle

    def __call__(self, t):
        th, om = self.angle(t)
        return np.zeros(3), np.zeros(3), th, om


class TimeSeries(Law):
    def __init__(self, dim, t, cols, hinge, axis):
        super().__init__(dim)
        self.t = t
        self.cols = cols         # (n, 4): x y z angle_rad
        self.hinge = hinge
        self.axis = axis

    def __call__(self, t):
        ts, c = self.t, self.cols
        if t <= ts[0]:
            val, rate = c[0], np.zeros(4)
        elif t >= ts[-1]:
            val, rate = c[-1], np.zeros(4)
        else:
            k = int(np.searchsorted(ts, t, "right")) - 1
            w = (t - ts[k]) / (ts[k + 1] - ts[k])
            val = (1 - w) * c[k] + w * c[k + 1]
            rate = (c[k + 1] - c[k]) / (ts[k + 1] - ts[k])
        return val[:3].copy(), rate[:3].copy(), float(val[3]), float(rate[3])


def read_timeseries(path):
    """CSV with a header naming its columns: t and any of x, y, z, angle_deg."""
    import csv

    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ValueError(f"{path}: empty time series")
    names = [h.strip().lower() for h in rows[0]]
    allowed = {"t", "x", "y", "z", "angle_deg"}
    bad = [h for h in names if h not in allowed]
    if "t" not in names or bad:
        raise ValueError(f"{path}: the header must name t and any of x, y, z, angle_deg; got {rows[0]!r}")
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:]], float)
    except ValueError as exc:
        raise ValueError(f"{path}: not numeric ({exc})") from None
    if data.ndim != 2 or len(data) < 2 or data.shape[1] != len(names):
        raise ValueError(f"{path}: needs at least two rows of {len(names)} numbers")
    t = data[:, names.index("t")]
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"{path}: times must increase")
    cols = np.zeros((len(t), 4))
    for j, nm in enumerate(("x", "y", "z")):
        if nm in names:
            cols[:, j] = data[:, names.index(nm)]
    if "angle_deg" in names:
        cols[:, 3] = np.radians(data[:, names.index("angle_deg")])
    return t, cols


def stroke_of(m, g, kind):
    """The stroke of a regular wavemaker motion: given, or from the wave height (Biesel)."""
    if m.stroke is not None:
        return m.stroke
    omega = 2 * math.pi / m.period
    kh = wavenumber(omega, m.depth, g) * m.depth
    ratio = biesel_piston(kh) if kind == "piston" else biesel_flap(kh)
    return m.wave_height / ratio


def make_law(m, dim, g=9.81) -> Law:
    """The host-side law of a case's Motion."""
    t0 = m.t_start
    t1 = m.t_stop if m.t_stop is not None else math.inf
    vert = dim - 1

    def clipped(f):
        # s(t): at rest before t_start, frozen after t_stop
        def s(t):
            if t <= t0:
                return f(0.0)[0], 0.0
            if t >= t1:
                return f(t1 - t0)[0], 0.0
            return f(t - t0)
        return s

    if m.type == "constant_velocity":
        v = np.zeros(3)
        v[:dim] = m.velocity
        speed = float(np.linalg.norm(v))
        e = v / speed if speed > 0 else np.array([1.0, 0.0, 0.0])
        return Translation(dim, e, clipped(lambda tau: (speed * tau, speed)))
    if m.type == "uniform_acceleration":
        e = _unit(m.direction, dim, vert)
        a = m.acceleration
        tau_stop = math.sqrt(2.0 * m.distance / a) if m.distance is not None else math.inf

        def s(tau):
            if tau >= tau_stop:
                return 0.5 * a * tau_stop * tau_stop, 0.0
            return 0.5 * a * tau * tau, a * tau
        return Translation(dim, e, clipped(s))
    if m.type == "piston_regular":
        e = _unit(m.direction, dim, 0)
        amp = 0.5 * stroke_of(m, g, "piston")
        om = 2 * math.pi / m.period
        Tr = m.ramp if m.ramp is not None else 2.0 * m.period

        def s(tau):
            r, dr = _ramp(tau, Tr)
            return amp * r * math.sin(om * tau), amp * (dr * math.sin(om * tau) + r * om * math.cos(om * tau))
        return Translation(dim, e, clipped(s))
    if m.type == "flap_regular":
        hinge = np.zeros(3)
        hinge[:dim] = m.hinge
        # positive angles tilt the top of the paddle towards +x
        axis = _unit(m.axis, 3, 1) if dim == 3 else np.array([0.0, 0.0, -1.0])
        arm = m.depth - m.hinge[vert]
        th0 = math.atan(0.5 * stroke_of(m, g, "flap") / arm)
        om = 2 * math.pi / m.period
        Tr = m.ramp if m.ramp is not None else 2.0 * m.period

        def ang(tau):
            r, dr = _ramp(tau, Tr)
            return th0 * r * math.sin(om * tau), th0 * (dr * math.sin(om * tau) + r * om * math.cos(om * tau))
        return Rotation(dim, hinge, axis, clipped(ang))
    if m.type == "piston_solitary":
        e = _unit(m.direction, dim, 0)
        A, d = m.amplitude, m.depth
        k = math.sqrt(3.0 * A / (4.0 * d ** 3))
        c = math.sqrt(g * (d + A))
        a = A / (k * d)                        # half the stroke, sqrt(4 A d / 3)
        T = 2.0 / (k * c) * (3.8 + A / d)      # Goring's duration of the motion

        def X(tau):
            x = 0.0
            for _ in range(60):
                th = k * (c * tau - x)
                f = x - a * math.tanh(th)
                sech2 = 1.0 - math.tanh(th) ** 2
                x_new = x - f / (1.0 + a * k * sech2)
                if abs(x_new - x) < 1e-13 * (abs(a) + 1e-30):
                    x = x_new
                    break
                x = x_new
            sech2 = 1.0 - math.tanh(k * (c * tau - x)) ** 2
            u = c * (A / d) * sech2 / (1.0 + (A / d) * sech2)
            return x, u

        x_first = X(-0.5 * T)[0]

        def s(tau):
            if tau >= T:
                return X(0.5 * T)[0] - x_first, 0.0
            x, u = X(tau - 0.5 * T)
            return x - x_first, u
        law = Translation(dim, e, clipped(s))
        law.duration = T
        law.stroke = 2.0 * a
        return law
    if m.type == "timeseries":
        t, cols = read_timeseries(m.file)
        hinge = np.zeros(3)
        if m.hinge is not None:
            hinge[:dim] = m.hinge
        axis = _unit(m.axis, 3, 1) if dim == 3 else np.array([0.0, 0.0, 1.0])
        return TimeSeries(dim, t, cols, hinge, axis)
    raise ValueError(f"motion type {m.type!r}: allowed constant_velocity, uniform_acceleration, piston_regular, flap_regular, piston_solitary, timeseries")


def body_numbers(law: Law, t: float) -> np.ndarray:
    """The NB numbers of one body at time t (float64)."""
    d, u, th, om = law(t)
    out = np.zeros(NB)
    out[B_D:B_D + 3] = d
    out[B_U:B_U + 3] = u
    out[B_COS] = math.cos(th)
    out[B_SIN] = math.sin(th)
    out[B_AXIS:B_AXIS + 3] = law.axis
    out[B_HINGE:B_HINGE + 3] = law.hinge
    out[B_W:B_W + 3] = om * np.asarray(law.axis, float)
    return out


def rigid_positions(law: Law, ref: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Host reference of the motion (tests, domain envelope): positions and velocities."""
    dim = ref.shape[1]
    p0 = np.zeros((len(ref), 3))
    p0[:, :dim] = ref
    d, u, th, om = law(t)
    a, h = law.axis, law.hinge
    q = p0 - h
    c, s = math.cos(th), math.sin(th)
    rq = q * c + np.cross(a, q) * s + np.outer(q @ a, a) * (1 - c)
    pos = h + d + rq
    vel = u + om * np.cross(a, rq)
    return pos[:, :dim], vel[:, :dim]


# --------------------------------------------------------------------------- the particle function

def make_move_body(F, jit=lambda f: f):
    """move_body(i, posm, velr, kind, pid, ref, refbody, bodyp, pid0, nref): place moving
    particle i (kind 2) from its initial position ref[pid - pid0] by its body's numbers."""
    ONE = F(1.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2)
    MOVING_K = np.uint8(MOVING)
    I0 = np.int64(0)
    D0 = np.uint32(B_D); D1 = np.uint32(B_D + 1); D2 = np.uint32(B_D + 2)
    V0 = np.uint32(B_U); V1 = np.uint32(B_U + 1); V2 = np.uint32(B_U + 2)
    C = np.uint32(B_COS); S = np.uint32(B_SIN)
    W0 = np.uint32(B_W); W1 = np.uint32(B_W + 1); W2 = np.uint32(B_W + 2)
    A0 = np.uint32(B_AXIS); A1 = np.uint32(B_AXIS + 1); A2 = np.uint32(B_AXIS + 2)
    H0 = np.uint32(B_HINGE); H1 = np.uint32(B_HINGE + 1); H2 = np.uint32(B_HINGE + 2)

    def move_body(i, posm, velr, kind, pid, ref, refbody, bodyp, pid0, nref):
        if kind[i] != MOVING_K:
            return
        k = pid[i] - pid0
        if k < I0 or k >= nref:
            return
        kk = np.uint32(k)
        b = np.uint32(refbody[kk])
        hx = bodyp[b, H0]; hy = bodyp[b, H1]; hz = bodyp[b, H2]
        qx = ref[kk, U0] - hx; qy = ref[kk, U1] - hy; qz = ref[kk, U2] - hz
        ax = bodyp[b, A0]; ay = bodyp[b, A1]; az = bodyp[b, A2]
        c = bodyp[b, C]; s = bodyp[b, S]
        cx = ay * qz - az * qy; cy = az * qx - ax * qz; cz = ax * qy - ay * qx
        aq = (ax * qx + ay * qy + az * qz) * (ONE - c)
        rx = qx * c + cx * s + ax * aq
        ry = qy * c + cy * s + ay * aq
        rz = qz * c + cz * s + az * aq
        posm[i, U0] = hx + bodyp[b, D0] + rx
        posm[i, U1] = hy + bodyp[b, D1] + ry
        posm[i, U2] = hz + bodyp[b, D2] + rz
        wx = bodyp[b, W0]; wy = bodyp[b, W1]; wz = bodyp[b, W2]
        velr[i, U0] = bodyp[b, V0] + (wy * rz - wz * ry)
        velr[i, U1] = bodyp[b, V1] + (wz * rx - wx * rz)
        velr[i, U2] = bodyp[b, V2] + (wx * ry - wy * rx)

    return jit(move_body)


_COMPILED: dict = {}


def _launcher(backend, F):
    key = (repr(backend), np.dtype(F).name)
    if key not in _COMPILED:
        fn = make_move_body(F, lambda f: backend.jit(f, fastmath=False))
        _COMPILED[key] = backend.launcher(fn)
    return _COMPILED[key]


class Motions:
    """Simulation callback: sets the moving bodies at the current time, on the backend.

    start: at t = 0; before_step: at the step's start time if not already there; after_step: at
    the new time (before the writers that follow it see the state)."""

    def __init__(self, sim):
        scene = sim.scene
        self.bodies = scene.bodies
        dim = sim.case.domain.dim
        g = float(np.linalg.norm(sim.case.gravity))
        self.laws = [make_law(b.motion, dim, g) if b.floating is None else None for b in self.bodies]
        self.rigid = {}
        if any(b.floating is not None for b in self.bodies):
            from .floating import RigidBody

            self.rigid = {b.index: RigidBody(b, dim, sim.case.gravity) for b in self.bodies if b.floating is not None}
        b = sim.backend
        F = sim.phys.pos_type     # the positions' type: float64 in mixed precision
        self.F = F
        pid0 = self.bodies[0].pid_start
        nref = sum(x.count for x in self.bodies)
        ref = np.zeros((nref, 4), F)
        refbody = np.zeros(nref, np.uint32)
        for body in self.bodies:
            k = body.pid_start - pid0
            ref[k:k + body.count, :dim] = body.ref
            refbody[k:k + body.count] = body.index
        self.pid0 = np.int64(pid0)
        self.nref = np.int64(nref)
        self.ref = b.to_device(ref)
        self.refbody = b.to_device(refbody)
        self.host = np.zeros((len(self.bodies), NB), F)
        self.bodyp = b.to_device(self.host)
        self.backend = b
        self.launch = _launcher(b, F)
        self.t_set = None
        self.t_prev = 0.0
        self.forces = None
        # per body: the largest distance of its particles from its hinge (fixed for a prescribed
        # law and for a floating body's X0), found at the first apply: see speed_bound
        self.reach = None
        if self.rigid:
            from .floating import FloatingForces

            self.forces = FloatingForces(sim, self.pid0, self.nref, refbody, self.ref, self.refbody, len(self.bodies))

    def apply(self, sim, t):
        row = np.zeros(NB)
        for k, law in enumerate(self.laws):
            if law is not None:
                self.host[k] = body_numbers(law, t)
            else:
                self.rigid[k].numbers(row)
                self.host[k] = row
        if hasattr(self.bodyp, "copy_to_device"):
            self.bodyp.copy_to_device(self.host)
        else:
            self.bodyp[:] = self.host
        sim.body_speed = self.speed_bound()
        s = sim.ws.state
        self.launch(sim.ws.n, s.posm, s.velr, s.kind, s.pid, self.ref, self.refbody, self.bodyp,
                    self.pid0, self.nref)
        if self.forces is not None:
            self.forces.place_normals(sim, self.bodies, self.rigid)
        self.t_set = t

    def speed_bound(self) -> float:
        """The fastest moving-body particle now, bounded by |u| + |w| R (R: the largest distance
        of a body's particles from its hinge, which a rigid motion keeps): the cell skin's drift
        counts it (Simulation.time_step), since the fluid's |v|max need not cover a gate or a flap
        tip moving faster than the water around it. The same on every rank (host numbers)."""
        rows = np.asarray(self.host, np.float64)
        if self.reach is None:
            self.reach = [float(np.linalg.norm(np.asarray(b.ref, np.float64) - r[B_HINGE:B_HINGE + b.ref.shape[1]],
                                               axis=1).max()) if b.count else 0.0
                          for b, r in zip(self.bodies, rows)]
        u = np.linalg.norm(rows[:, B_U:B_U + 3], axis=1)
        w = np.linalg.norm(rows[:, B_W:B_W + 3], axis=1)
        return float(np.max(u + w * np.asarray(self.reach), initial=0.0))

    def advance_floating(self, sim):
        """Sum the fluid's force and torque on each floating body and move it over the step."""
        dt = sim.t - self.t_prev
        if not self.rigid or dt <= 0:
            return
        com = np.zeros((len(self.bodies), 3))
        for k, rb in self.rigid.items():
            com[k] = rb.X
        sums = sim.allreduce(self.forces.sums_per_body(sim, com))   # over ranks (identity on one)
        for k, rb in self.rigid.items():
            rb.advance(dt, sums[k, :3], sums[k, 3:], sim.t)

    def start(self, sim):
        self.t_prev = sim.t
        self.apply(sim, sim.t)

    def before_step(self, sim):
        if self.t_set != sim.t:
            self.apply(sim, sim.t)

    def after_step(self, sim):
        self.advance_floating(sim)
        self.t_prev = sim.t
        self.apply(sim, sim.t)

    def finish(self, sim):
        pass


def swept_points(bodies, dim, t_end, g=9.81, samples=400) -> np.ndarray:
    """Corners of each body's bounding box along its motion over [0, t_end] (domain envelope)."""
    out = []
    for body in bodies:
        law = make_law(body.motion, dim, g)
        lo, hi = body.ref.min(axis=0), body.ref.max(axis=0)
        corners = np.array(np.meshgrid(*[[lo[a], hi[a]] for a in range(dim)], indexing="ij")).reshape(dim, -1).T
        ts = np.linspace(0.0, t_end, samples)
        for t in ts:
            out.append(rigid_positions(law, corners, float(t))[0])
    return np.concatenate(out) if out else np.zeros((0, dim))
