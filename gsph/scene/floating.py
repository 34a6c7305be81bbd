"""Floating rigid bodies: 6 degrees of freedom (3 in 2D), orientation as a unit quaternion
(Euler parameters), driven by gravity and the fluid.

Each step, after the integrator:

1. on the backend, each particle of a body gathers the force of its fluid neighbours on it,
   f_i = -m_i sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2 + Pi_ij) grad_i W_ij (the same pair terms
   the fluid feels from it, with the opposite sign, so momentum is exchanged exactly);
2. the forces and torques about each body's centre of mass are summed per body on the backend
   (numpy on the CPU, atomics on the GPU), and only those 6 numbers per body reach the host;
3. the host integrates each body over the step (semi-implicit Euler: velocity, then position;
   angular momentum in the world frame with I_world = R I_0 R^T; quaternion q <- q + dt/2 (0, w) q,
   normalised);
4. the moving-body function of :mod:`gsph.scene.motion` places the particles and sets their
   velocities from (centre of mass, quaternion, velocity, angular velocity).

With physics.boundary = "mdbc" the bodies' particles take their density from the fluid around
their ghost nodes (normals from the shape, turned with the body), as the tank walls do; with
dynamic boundaries their density integrates the continuity equation. The scene fills the fluid
up to a floating body's face (gsph.scene.build), so that it displaces its own volume at any
orientation to the lattice (accuracy: docs/scenes.md, "Floating accuracy").

The coupling is explicit (the body's force of step n moves it in step n + 1's positions); light
bodies (density well below the fluid's) may need a smaller cfl. floating.release_time holds a body
while the fluid settles (DualSPHysics' FtPause).

Contact: a body particle closer than dp to a wall particle (fixed or prescribed-moving) or to a
particle of another floating body feels a frictionless normal spring-dashpot force
f = mu (omega^2 (dp - r) - 2 zeta omega v_n) n (never attractive), where mu is the particle's
share of its body's mass M / N (the reduced mass of both shares between two bodies, so momentum
is exchanged exactly), omega = c0 / (4 cfl h) and zeta = 0.5: since dt <= cfl h / c0, omega dt <= 1/4
and 2 zeta omega dt <= 1/4 per pair, which keeps the explicit update (the force of step n moves the
body in step n + 1) stable with several contacts per particle; a stiffer spring (omega dt = 1/2,
zeta = 0.3) kept a dropped box bouncing. Resting on the floor, a body sinks by about
g N / (N_contact omega^2) into the contact range (about 0.2 dp estimated for DamBreakObjects' sphere at dp = 0.015; up to
0.6 dp when the DamBreakObjects surge presses a body on the floor at dp = 0.03); the bodies stand on walls
rather than falling through them when no fluid is in between (DamBreakObjects' cube and sphere
before the surge arrives). No friction: the fluid's viscous pairs are the only tangential force.
"""

from __future__ import annotations

import math

import numpy as np
from numba import cuda  # module level: the CUDA simulator swaps this global inside kernels

from ..cuda.cache import jit as cached_jit
from ..physics.eos import make_tait
from ..physics.kernels import make_kernel
from ..physics.viscosity import make_viscosity
from .geometry import Shape

FLUID = 0
WALL = 1
MOVING = 2
ZETA = 0.5          # contact damping ratio per pair
# columns of the per-particle body array bf: force (3), then the particle's body (index + 1, 0 if
# not floating) and its share of the body's mass (0 if not floating: walls, gates, paddles)
BF_BODY, BF_SHARE, BF_WIDTH = 3, 4, 5


def mass_properties(shape, dp, dim, fl):
    """(mass, centre of mass (3), inertia about it (3x3, world axes at t = 0)) of a body filled
    uniformly (or as given)."""
    V = shape.volume()
    full = shape.fill_solid(0.5 * dp, None)
    if len(full) == 0:
        raise ValueError(f"floating {shape.name}: no particle at dp = {dp:g}")
    M = fl.mass if fl.mass is not None else fl.density * V
    com = np.zeros(3)
    com[:dim] = fl.center_of_mass if fl.center_of_mass is not None else full.mean(axis=0)
    r = np.zeros((len(full), 3))
    r[:, :dim] = full - com[:dim]
    dm = M / len(full)
    I = dm * (np.eye(3) * (r * r).sum() - r.T @ r)
    if fl.inertia is not None:
        I = np.diag(fl.inertia) if dim == 3 else np.diag([1.0, 1.0, fl.inertia[0]])
    if dim == 2:
        I[:2, :] = 0.0; I[:, :2] = 0.0
        I[0, 0] = I[1, 1] = 1.0          # unused: a 2D body turns about z only
    return float(M), com, I


def wall_normals(shape, pts):
    """(count, 4): for each particle of a body (world positions at t = 0) the unit normal of
    the body's surface nearest to it, pointing out into the fluid (world axes at t = 0), and its
    depth below that surface: mDBC's wall geometry (gsph.pairs.make_mdbc_wall), from the
    gradient of the shape's signed distance."""
    pts = np.asarray(pts, float)
    d = shape.dim
    if type(shape).sdf is Shape.sdf:
        raise ValueError(f"floating {shape.name}: physics.boundary = 'mdbc' needs the body's surface normals, "
                         f"which a {shape.name} does not give (no signed distance); use boundary = 'dynamic'")
    q = shape.to_local(pts)
    lo, hi = shape.local_bounds()
    eps = 1e-6 * float(np.max(np.asarray(hi, float) - np.asarray(lo, float)))
    grad = np.zeros_like(q)
    for a in range(d):
        e = np.zeros(d); e[a] = eps
        grad[:, a] = (shape.sdf(q + e) - shape.sdf(q - e)) / (2.0 * eps)
    norm = np.linalg.norm(grad, axis=1)
    if np.any(norm == 0.0):
        raise ValueError(f"floating {shape.name}: a particle without a surface normal (at {pts[np.argmax(norm == 0.0)]!r})")
    out = np.zeros((len(pts), 4))
    out[:, :d] = (grad / norm[:, None]) @ shape.R.T
    out[:, 3] = np.maximum(-shape.sdf(q), 0.0)
    return out


def make_body_force(phys, jit=lambda f: f):
    """body_force(i, posm, velr, kind, cellid, offset, gridn, prm, contact, bf): force of the
    fluid, and of contact with walls and other bodies, on particle i of a body (kind 2, or any
    boundary particle tagged bf[i, BF_BODY] < 0: gsph.io.forces) into bf[i, 0:3]; other particles
    get zero. contact = (range dp, omega, zeta); bf[:, BF_BODY] and
    bf[:, BF_SHARE] are set before the launch (FloatingForces.tag)."""
    from ..pairs import P_ALPHA, P_B, P_BETA, P_C0, P_ETA2, P_GNORM, P_H, P_INV_H, P_INV_RHO0, make_gather

    F = phys.float_type
    ZERO = F(0.0); TWO = F(2.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    UB = np.uint32(BF_BODY); US = np.uint32(BF_SHARE)
    VISCOSITY = phys.viscosity != "none"
    FLUID_K = np.uint8(FLUID); MOVING_K = np.uint8(MOVING)
    w, dw = make_kernel(phys.kernel, F, jit)
    pressure = make_tait(F, phys.gamma, jit)
    visc = make_viscosity(phys.viscosity, F, jit)

    def contact_force(ctx, j, rx, ry, rz, r2, velr, kind, aux):
        """Normal spring-dashpot force on i from wall or other-body particle j (zero if none)."""
        rc, om, zeta, bi, mi_share = ctx[15], ctx[16], ctx[17], ctx[18], ctx[19]
        if kind[j] == FLUID_K or r2 >= rc * rc:
            return ZERO
        mu = mi_share
        if kind[j] == MOVING_K:
            bj = aux[j, UB]
            if bj == bi:
                return ZERO                 # the same body
            mj_share = aux[j, US]
            if mj_share > ZERO:             # another floating body: the reduced mass
                mu = mi_share * mj_share / (mi_share + mj_share)
        r = math.sqrt(r2)
        vn = ((ctx[2] - velr[j, U0]) * rx + (ctx[3] - velr[j, U1]) * ry + (ctx[4] - velr[j, U2]) * rz) / r
        f = mu * (om * om * (rc - r) - TWO * zeta * om * vn)
        if f <= ZERO:
            return ZERO                     # contact never pulls
        return f / r

    contact_force = jit(contact_force)

    def pair(ctx, j, rx, ry, rz, r2, posm, velr, kind, aux, acc):
        if kind[j] != FLUID_K:
            s = contact_force(ctx, j, rx, ry, rz, r2, velr, kind, aux)
            return (acc[0] + s * rx, acc[1] + s * ry, acc[2] + s * rz)
        mi, pri, ui, vi, wi, rhoi, h, inv_h, gnorm, inv_rho0, B, c0, alpha, beta, eta2 = ctx[:15]
        r = math.sqrt(r2)
        fgrad = gnorm * dw(r * inv_h) / r
        mj = F(posm[j, U3]); rhoj = velr[j, U3]
        pij = pri + pressure(rhoj, inv_rho0, B) / (rhoj * rhoj)
        if VISCOSITY:
            vr = (ui - velr[j, U0]) * rx + (vi - velr[j, U1]) * ry + (wi - velr[j, U2]) * rz
            pij += visc(vr, r2, rhoi, rhoj, h, c0, alpha, beta, eta2)
        s = -mi * mj * pij * fgrad
        return (acc[0] + s * rx, acc[1] + s * ry, acc[2] + s * rz)

    # the one neighbour walk of gsph.pairs (periodic faces and MPI slabs included)
    gather = make_gather(phys, jit(pair), jit)

    def body_force(i, posm, velr, kind, cellid, offset, gridn, prm, contact, bf):
        bf[i, U0] = ZERO; bf[i, U1] = ZERO; bf[i, U2] = ZERO
        if kind[i] != MOVING_K and bf[i, UB] >= ZERO:
            return                          # (a negative tag: a fixed piece whose force is recorded)
        rhoi = velr[i, U3]
        ctx = (F(posm[i, U3]), pressure(rhoi, prm[P_INV_RHO0], prm[P_B]) / (rhoi * rhoi),
               velr[i, U0], velr[i, U1], velr[i, U2], rhoi, prm[P_H], prm[P_INV_H], prm[P_GNORM],
               prm[P_INV_RHO0], prm[P_B], prm[P_C0], prm[P_ALPHA], prm[P_BETA], prm[P_ETA2],
               contact[U0], contact[U1], contact[U2], bf[i, UB], bf[i, US])
        fx, fy, fz = gather(i, posm, velr, kind, bf, cellid, offset, gridn, prm, ctx, (ZERO, ZERO, ZERO))
        bf[i, U0] = fx; bf[i, U1] = fy; bf[i, U2] = fz

    return jit(body_force)


def contact_parameters(case, c0: float) -> np.ndarray:
    """(range, omega, zeta) of the body contact force: range dp, omega = c0 / (4 cfl h)."""
    return np.array([case.sph.dp, c0 / (4.0 * case.time.cfl * case.h), ZETA])


_COMPILED: dict = {}


def body_force_launcher(sim):
    """The compiled body-force pass of this backend and physics (shared with gsph.io.forces)."""
    b = sim.backend
    key = (repr(b), sim.phys)
    if key not in _COMPILED:
        _COMPILED[key] = b.launcher(make_body_force(sim.phys, lambda f: b.jit(f, fastmath=False)))
    return _COMPILED[key]


@cuda.jit(device=True)
def atomic_force_torque(sums, b, fx, fy, fz, rx, ry, rz):
    """sums[b, 0:3] += f and sums[b, 3:6] += r x f, atomically."""
    cuda.atomic.add(sums, (b, 0), fx)
    cuda.atomic.add(sums, (b, 1), fy)
    cuda.atomic.add(sums, (b, 2), fz)
    cuda.atomic.add(sums, (b, 3), ry * fz - rz * fy)
    cuda.atomic.add(sums, (b, 4), rz * fx - rx * fz)
    cuda.atomic.add(sums, (b, 5), rx * fy - ry * fx)


def host_force_torque(index, f, r, n) -> np.ndarray:
    """(n, 6): per group index, the sum of the forces f (m, 3) and of r x f (r: (m, 3))."""
    out = np.zeros((n, 6))
    np.add.at(out[:, :3], index, f)
    np.add.at(out[:, 3:], index, np.cross(r, f))
    return out


def _cuda_tag():
    @cached_jit
    def tag_kernel(kind, pid, refbody, pid0, nref, share, bf):
        i = cuda.grid(1)
        if i < kind.shape[0]:
            b = 0
            m = 0.0
            if kind[i] == np.uint8(MOVING):
                k = pid[i] - pid0
                if k >= 0 and k < nref:
                    m = share[refbody[k]]
                    if m > 0.0:
                        b = refbody[k] + 1
            bf[i, BF_BODY] = b
            bf[i, BF_SHARE] = m

    return tag_kernel


def _cuda_reduce():
    @cached_jit
    def reduce_kernel(posm, kind, pid, bf, refbody, pid0, nref, com, owned, use_owned, sums):
        i = cuda.grid(1)
        if i < posm.shape[0] and kind[i] == np.uint8(MOVING) and (use_owned == 0 or owned[i] != 0):
            k = pid[i] - pid0
            if k >= 0 and k < nref:
                b = refbody[k]
                atomic_force_torque(sums, b, bf[i, 0], bf[i, 1], bf[i, 2],
                                    posm[i, 0] - com[b, 0], posm[i, 1] - com[b, 1], posm[i, 2] - com[b, 2])

    return reduce_kernel


def quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def quat_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class RigidBody:
    """Host state of one floating body: centre of mass X, velocity V, quaternion q, angular
    velocity w (world frame); mass M and inertia I0 (world axes at t = 0)."""

    def __init__(self, body, dim, gravity):
        self.dim = dim
        self.M = body.mass
        self.I0 = body.inertia
        self.X0 = body.com.copy()
        self.X = body.com.copy()
        self.V = np.zeros(3)
        if body.floating.velocity is not None:
            self.V[:dim] = body.floating.velocity
        self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.w = np.zeros(3)
        self.g = np.zeros(3)
        self.g[:dim] = gravity
        self.force = np.zeros(3)
        self.torque = np.zeros(3)
        self.release = float(body.floating.release_time)

    def advance(self, dt, force, torque, t=None):
        """Move the body over a step of dt that ends at time t under the fluid's force and torque
        (about the centre of mass) and gravity; until floating.release_time it stays put."""
        self.force, self.torque = force, torque
        if t is not None and t <= self.release:
            return
        self.V = self.V + dt * (force / self.M + self.g)
        self.X = self.X + dt * self.V
        if self.dim == 2:
            self.V[2] = 0.0; self.X[2] = self.X0[2]
            self.w = np.array([0.0, 0.0, self.w[2] + dt * torque[2] / self.I0[2, 2]])
        else:
            R = quat_matrix(self.q)
            Iw = R @ self.I0 @ R.T
            L = Iw @ self.w + dt * torque
            self.w = np.linalg.solve(Iw, L)
        dq = quat_mul(np.array([0.0, *self.w]), self.q)
        self.q = self.q + 0.5 * dt * dq
        self.q /= np.linalg.norm(self.q)

    def numbers(self, out):
        """The moving-body numbers (see gsph.scene.motion): hinge = X0, d = X - X0, rotation
        by q as an angle about an axis, u = V, w."""
        from .motion import B_AXIS, B_COS, B_D, B_HINGE, B_SIN, B_U, B_W

        w_, v = self.q[0], self.q[1:]
        s = np.linalg.norm(v)
        angle = 2.0 * math.atan2(s, w_)
        axis = v / s if s > 1e-15 else np.array([0.0, 0.0, 1.0])
        out[:] = 0.0
        out[B_D:B_D + 3] = self.X - self.X0
        out[B_U:B_U + 3] = self.V
        out[B_COS] = math.cos(angle)
        out[B_SIN] = math.sin(angle)
        out[B_AXIS:B_AXIS + 3] = axis
        out[B_HINGE:B_HINGE + 3] = self.X0
        out[B_W:B_W + 3] = self.w

    def euler_deg(self):
        """Roll, pitch, yaw (about x, y, z; R = Rz Ry Rx), degrees."""
        R = quat_matrix(self.q)
        pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
        return np.degrees([roll, pitch, yaw])


class FloatingForces:
    """The backend side: per-particle forces and their sums per body."""

    def __init__(self, sim, pid0, nref, refbody_host, ref_dev, refbody_dev, nbodies):
        b = sim.backend
        F = sim.kernels.F
        self.launch = body_force_launcher(sim)
        self.backend = b
        self.F = F
        self.bf = b.zeros((sim.ws.n, BF_WIDTH), F)
        self.pid0, self.nref = pid0, nref
        self.refbody_host = refbody_host
        self.refbody = refbody_dev
        self.nb = nbodies
        # each floating body's mass per particle (0: walls, gates and paddles do not yield)
        share = np.zeros(nbodies, F)
        for body in sim.scene.bodies:
            if body.floating is not None:
                share[body.index] = body.mass / body.count
        self.share_host = share
        self.share = b.to_device(share)
        self.contact = b.to_device(contact_parameters(sim.case, sim.c0).astype(F))
        # mDBC: the floating bodies' normals (world axes at t = 0, by id from pid0) turn with them
        self.normals = None
        if sim.phys.boundary == "mdbc":
            self.normals = np.zeros((nref, 4))
            for body in sim.scene.bodies:
                if body.floating is not None:
                    k = body.pid_start - pid0
                    self.normals[k:k + body.count] = body.normals
        if b.name == "cuda":
            self.tag_kernel = _cuda_tag()
            self.reduce_kernel = _cuda_reduce()
            # in the positions' type (float64 in mixed precision): x_i - com is formed there
            self.P = sim.phys.pos_type
            self.sums = b.zeros((nbodies, 6), self.P)
            self.com = b.zeros((nbodies, 3), self.P)

    def tag(self, sim):
        """bf[:, BF_BODY] and bf[:, BF_SHARE] of every particle (the order changes at each sort)."""
        ws, s = sim.ws, sim.ws.state
        if self.bf.shape[0] < ws.n:
            self.bf = self.backend.zeros((ws.n + ws.n // 8, BF_WIDTH), self.F)
        if self.backend.name == "cuda":
            n = ws.n
            self.tag_kernel[(n + 127) // 128, 128](s.kind, s.pid, self.refbody, self.pid0, self.nref,
                                                    self.share, self.bf)
            return
        n = ws.n
        k = s.pid[:n].astype(np.int64) - self.pid0
        ok = (s.kind[:n] == MOVING) & (k >= 0) & (k < self.nref)
        body = np.where(ok, self.refbody_host[np.clip(k, 0, self.nref - 1)], 0)
        m = np.where(ok, self.share_host[body], 0.0)
        self.bf[:n, BF_BODY] = np.where(m > 0, body + 1, 0)
        self.bf[:n, BF_SHARE] = m

    def place_normals(self, sim, bodies, rigid):
        """mDBC: the wall normals of the floating bodies' particles at their orientation now."""
        if self.normals is None:
            return
        rows = self.normals.copy()
        for body in bodies:
            if body.index in rigid:
                k = body.pid_start - self.pid0
                R = quat_matrix(rigid[body.index].q)
                rows[k:k + body.count, :3] = self.normals[k:k + body.count, :3] @ R.T
        a, b = int(self.pid0), int(self.pid0 + self.nref)
        rows = rows.astype(self.F)
        if self.backend.name == "cuda":
            sim.ws.wgeo[a:b].copy_to_device(rows)
        else:
            sim.ws.wgeo[a:b] = rows

    def sums_per_body(self, sim, com):
        """(nbodies, 6): force and torque about com (nbodies, 3) of the fluid and of contact on
        each body."""
        ws = sim.ws
        s = ws.state
        m = sim.kernels.models
        if sim.decomp is not None:
            # the halo copies as their owners end the step (each rank integrated its copies from
            # a partial neighbourhood): the sums near a slab face match one rank's
            sim.decomp.refresh((s.posm, s.velr))
        if m.mdbc:
            # the bodies' densities from the fluid around them now (the step's cells still hold)
            m.launch_mdbc(ws.n, s.posm, s.velr, s.kind, ws.offset, ws.gridn, ws.gridf, ws.prm,
                          s.pid, ws.wgeo, ws.aux)
        self.tag(sim)
        self.launch(ws.n, s.posm, s.velr, s.kind, ws.cellid, ws.offset, ws.gridn, ws.prm, self.contact, self.bf)
        if self.backend.name == "cuda":
            self.sums.copy_to_device(np.zeros((self.nb, 6), self.P))
            self.com.copy_to_device(com.astype(self.P))
            n = ws.n
            # under MPI only the particles this rank owns (a halo copy is its owner's)
            owned = ws.dd_owned if sim.decomp is not None else s.kind
            self.reduce_kernel[(n + 127) // 128, 128](s.posm, s.kind, s.pid, self.bf, self.refbody,
                                                       self.pid0, self.nref, self.com, owned,
                                                       np.int32(sim.decomp is not None), self.sums)
            return self.sums.copy_to_host().astype(float)
        n = ws.n
        m = s.kind[:n] == MOVING
        if sim.decomp is not None:
            m &= np.asarray(ws.dd_owned[:n]) != 0
        k = s.pid[:n][m] - self.pid0
        ok = (k >= 0) & (k < self.nref)
        idx = np.flatnonzero(m)[ok]
        body = self.refbody_host[k[ok]]
        f = self.bf[idx, :3].astype(float)
        r = s.posm[idx, :3].astype(float) - com[body]
        return host_force_torque(body, f, r, self.nb)
