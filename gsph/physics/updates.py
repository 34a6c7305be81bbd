"""Per-particle time-integration updates (the particle math of the integrators).

Fluid particles move; fixed boundary particles (dynamic boundary condition) keep position and
zero velocity and only integrate their density, which is kept >= rho0 so that walls never pull
fluid in (as DualSPHysics does for its dynamic boundaries).
"""

import numpy as np

FLUID = 0


def make_updates(F, jit=lambda f: f):
    HALF = F(0.5); TWO = F(2.0)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3)
    FLUID_K = np.uint8(FLUID)

    def predict(i, posm, velr, acc, kind, dt, rho0, posm_p, velr_p):
        """Predictor of the predictor-corrector: the state at t + dt/2 into (posm_p, velr_p)."""
        hdt = HALF * dt
        posm_p[i, U3] = posm[i, U3]
        if kind[i] == FLUID_K:
            posm_p[i, U0] = posm[i, U0] + hdt * velr[i, U0]
            posm_p[i, U1] = posm[i, U1] + hdt * velr[i, U1]
            posm_p[i, U2] = posm[i, U2] + hdt * velr[i, U2]
            velr_p[i, U0] = velr[i, U0] + hdt * acc[i, U0]
            velr_p[i, U1] = velr[i, U1] + hdt * acc[i, U1]
            velr_p[i, U2] = velr[i, U2] + hdt * acc[i, U2]
            velr_p[i, U3] = velr[i, U3] + hdt * acc[i, U3]
        else:
            posm_p[i, U0] = posm[i, U0]; posm_p[i, U1] = posm[i, U1]; posm_p[i, U2] = posm[i, U2]
            velr_p[i, U0] = velr[i, U0]; velr_p[i, U1] = velr[i, U1]; velr_p[i, U2] = velr[i, U2]
            velr_p[i, U3] = max(velr[i, U3] + hdt * acc[i, U3], rho0)

    def move(i, posm, velr, acc_p, dt):
        """Velocity from the midpoint rates, position from the mean of old and new velocity."""
        u0 = velr[i, U0]; v0 = velr[i, U1]; w0 = velr[i, U2]
        u1 = u0 + dt * acc_p[i, U0]; v1 = v0 + dt * acc_p[i, U1]; w1 = w0 + dt * acc_p[i, U2]
        posm[i, U0] += HALF * dt * (u0 + u1)
        posm[i, U1] += HALF * dt * (v0 + v1)
        posm[i, U2] += HALF * dt * (w0 + w1)
        velr[i, U0] = u1; velr[i, U1] = v1; velr[i, U2] = w1

    move = jit(move)

    def correct(i, posm, velr, acc_p, kind, dt, rho0):
        """Corrector: from the state at t with the rates at t + dt/2 to t + dt (in place)."""
        rho1 = velr[i, U3] + dt * acc_p[i, U3]
        if kind[i] == FLUID_K:
            move(i, posm, velr, acc_p, dt)
            velr[i, U3] = rho1
        else:
            velr[i, U3] = max(rho1, rho0)

    def correct_symplectic(i, posm, velr, acc_p, velr_p, kind, dt, rho0):
        """DualSPHysics' symplectic corrector: as `correct`, with the density advanced by
        rho1 = rho0 (2 - eps) / (2 + eps), eps = -(drho/dt / rho) dt at the half step."""
        eps = -acc_p[i, U3] / velr_p[i, U3] * dt
        rho1 = velr[i, U3] * (TWO - eps) / (TWO + eps)
        if kind[i] == FLUID_K:
            move(i, posm, velr, acc_p, dt)
            velr[i, U3] = rho1
        else:
            velr[i, U3] = max(rho1, rho0)

    def verlet(i, posm, velr, prev, acc, kind, dt, dtv, euler, rho0):
        """DualSPHysics' Verlet step (one force pass): with the rates a^n at t^n,
            r^{n+1} = r^n + dt v^n + dt^2/2 a^n,
            v^{n+1} = v^{n-1} + dtv a^n,  rho^{n+1} = rho^{n-1} + dtv (drho/dt)^n,
        dtv = dt_{n-1} + dt_n (2 dt at a constant step; the two-step recurrence stays centred
        when the step changes), or the first-order step from v^n, rho^n when euler != 0.
        prev holds (u, v, w, rho) at t^{n-1} on entry and at t^n on exit. Fixed boundaries
        integrate only their density (kept >= rho0)."""
        u = velr[i, U0]; v = velr[i, U1]; w = velr[i, U2]; r = velr[i, U3]
        if euler != U0:
            bu = u; bv = v; bw = w; br = r; step = dt
        else:
            bu = prev[i, U0]; bv = prev[i, U1]; bw = prev[i, U2]; br = prev[i, U3]; step = dtv
        rho1 = br + step * acc[i, U3]
        if kind[i] == FLUID_K:
            hdt2 = HALF * dt * dt
            posm[i, U0] += dt * u + hdt2 * acc[i, U0]
            posm[i, U1] += dt * v + hdt2 * acc[i, U1]
            posm[i, U2] += dt * w + hdt2 * acc[i, U2]
            velr[i, U0] = bu + step * acc[i, U0]
            velr[i, U1] = bv + step * acc[i, U1]
            velr[i, U2] = bw + step * acc[i, U2]
            velr[i, U3] = rho1
        else:
            velr[i, U3] = max(rho1, rho0)
        prev[i, U0] = u; prev[i, U1] = v; prev[i, U2] = w; prev[i, U3] = r

    return jit(predict), jit(correct), jit(correct_symplectic), jit(verlet)
