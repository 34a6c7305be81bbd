"""energy.nc: the fluid's energy budget (output.energy), the measure of numerical dissipation.

For the fluid particles (sums over the particles each rank owns, then over the ranks):

    kinetic        E_k = sum_i m_i |v_i|^2 / 2
    potential      E_p = -sum_i m_i g . x_i                         (datum: the origin)
    compressible   E_c = sum_i m_i e(rho_i),   e' = p / rho^2,  e(rho0) = 0

With the Tait law p = B ((rho/rho0)^gamma - 1), e(rho) = B/rho0 [((rho/rho0)^(gamma-1) - 1)/(gamma-1)
+ rho0/rho - 1], evaluated in float64 through expm1/log1p (e is of order (rho/rho0 - 1)^2). The
boundary particles' own compressible energy (dynamic walls store energy in their density) is a
separate variable. Without viscosity, density diffusion, damping zones or moving walls, SPH in
this form conserves E_k + E_p + E_c (the boundary's share included) up to the time integration;
`mechanical_energy_loss` = E(t0) - E(t) of the fluid and boundary together is what the
dissipative terms took (or the paddles put in, if negative). In 2D the values are per metre of
width. The loss also holds any drift of the hydrostatic background: Molteni's diffusion moves the
column's density field itself (8 J/m in 2 s on cases/standingwave2d.toml, against a wave of
0.8 J/m), Fourtakas' slightly; the same case at rest gives that drift.

The sums run on the backend: work item k of K adds up particles k, k + K, k + 2K, ... (coalesced
loads), and only the (K, 5) partial sums come to the host.
"""

from __future__ import annotations

import math

import numpy as np

from ..pairs import FLUID, P_B, P_GX, P_GY, P_GZ, P_RHO0
from .series import SeriesCallback
from .timeseries import SeriesFile, Var

NSUM = 5          # kinetic, potential, compressible (fluid); compressible (boundary); fluid particles
PARTIALS = 8192   # work items of the reduction (the partial sums copied to the host: 320 kB)
COLUMNS = ("kinetic_energy", "potential_energy", "compressible_energy", "boundary_compressible_energy")


def _plain(fn):
    return fn


def make_specific_compressible_energy(gamma: float, jit=_plain):
    """e(rho, rho0, B): the Tait fluid's compressible energy per unit mass, J/kg (float64)."""
    G1 = float(gamma) - 1.0
    LOG_LAW = abs(G1) < 1e-12     # gamma = 1: the first term is log(rho/rho0)

    def specific_energy(rho, rho0, B):
        eps = rho / rho0 - 1.0
        lg = math.log1p(eps)
        # ((rho/rho0)^(gamma-1) - 1)/(gamma-1) - eps/(1 + eps), both O(eps): their difference O(eps^2)
        if LOG_LAW:
            return B / rho0 * (lg - eps / (1.0 + eps))
        return B / rho0 * (math.expm1(G1 * lg) / G1 - eps / (1.0 + eps))

    return jit(specific_energy)


def make_energy_partials(gamma: float, jit=_plain):
    """The per-work-item function partials(k, K, n, posm, velr, kind, prm, own, out): out[k, :]
    = the NSUM sums over particles k, k + K, ... < n with own[0] <= x < own[1]."""
    specific = make_specific_compressible_energy(gamma, jit)
    FLUID_K = np.uint8(FLUID)
    U0 = np.uint32(0); U1 = np.uint32(1); U2 = np.uint32(2); U3 = np.uint32(3); U4 = np.uint32(4)

    def partials(k, K, n, posm, velr, kind, prm, own, out):
        B = np.float64(prm[P_B]); rho0 = np.float64(prm[P_RHO0])
        gx = np.float64(prm[P_GX]); gy = np.float64(prm[P_GY]); gz = np.float64(prm[P_GZ])
        x_lo = own[U0]; x_hi = own[U1]
        ek = 0.0; ep = 0.0; ec = 0.0; eb = 0.0; nf = 0.0
        i = np.uint32(k)
        while i < n:
            x = np.float64(posm[i, U0])
            if x >= x_lo and x < x_hi:
                m = np.float64(posm[i, U3])
                e = m * specific(np.float64(velr[i, U3]), rho0, B)
                if kind[i] == FLUID_K:
                    u = np.float64(velr[i, U0]); v = np.float64(velr[i, U1]); w = np.float64(velr[i, U2])
                    ek += 0.5 * m * (u * u + v * v + w * w)
                    ep -= m * (gx * x + gy * np.float64(posm[i, U1]) + gz * np.float64(posm[i, U2]))
                    ec += e
                    nf += 1.0
                else:
                    eb += e
            i = np.uint32(i + np.uint32(K))
        out[k, U0] = ek; out[k, U1] = ep; out[k, U2] = ec; out[k, U3] = eb; out[k, U4] = nf

    return jit(partials)


_LAUNCHERS: dict = {}


def energy_launcher(backend, gamma: float):
    key = (repr(backend), float(gamma))
    if key not in _LAUNCHERS:
        fn = make_energy_partials(gamma, lambda f: backend.jit(f, fastmath=False))
        _LAUNCHERS[key] = backend.launcher(fn)
    return _LAUNCHERS[key]


def energy_sums(sim, partials=PARTIALS, out=None) -> np.ndarray:
    """The NSUM float64 sums of the whole run (every rank gets them: a collective call). out: a
    (partials, NSUM) float64 backend array to reuse (the sums of every sample)."""
    b, ws = sim.backend, sim.ws
    s = ws.state
    K = int(max(1, min(partials, ws.n)))
    if out is None or out.shape[0] < K:
        out = b.zeros((K, NSUM), np.float64)
    lo, hi = getattr(sim, "owned_x_range", (-math.inf, math.inf))
    own = b.to_device(np.array([lo, hi], np.float64))
    energy_launcher(b, sim.phys.gamma)(K, np.uint32(K), np.uint32(ws.n), s.posm, s.velr, s.kind, ws.prm, own, out)
    local = np.ascontiguousarray(np.asarray(b.to_host(out), np.float64)[:K].sum(axis=0))
    return np.asarray(sim.allreduce(local, "sum"), np.float64)


class EnergyBudget(SeriesCallback):
    """energy.nc: E_k, E_p, E_c of the fluid, the boundary's E_c, the loss since the first sample."""

    name = "energy"

    def __init__(self, case):
        super().__init__(case.output.energy.dt)
        self.e0: float | None = None     # E_k + E_p + E_c + E_c(boundary) at the first sample

    def build(self, sim):
        self.partials = sim.backend.zeros((PARTIALS, NSUM), np.float64)   # reused by every sample
        d = sim.case.domain.dim
        unit = "J" if d == 3 else "J m-1"
        per = "" if d == 3 else " per metre of width"
        coords = "time elapsed_time"

        def var(long_name, comment, dtype="f8"):
            return Var((), {"long_name": long_name + per, "units": unit, "comment": comment,
                            "coordinates": coords}, dtype, np.nan)

        variables = {
            "kinetic_energy": var("kinetic energy of the fluid", "sum of m |v|^2 / 2 over the fluid particles"),
            "potential_energy": var("gravitational potential energy of the fluid",
                                    "-sum of m g . x over the fluid particles (datum: the origin of the case "
                                    "coordinates)"),
            "compressible_energy": var("compressible (elastic) energy of the fluid",
                                       "sum of m e(rho), e(rho) = integral of p / rho^2 from rho0 (Tait law)"),
            "boundary_compressible_energy": var("compressible energy of the boundary particles",
                                                "as compressible_energy, over the wall, moving and floating particles"),
            "mechanical_energy_loss": var("mechanical energy lost since the first record",
                                          "E(t0) - E(t), E = kinetic + potential + compressible of the fluid + "
                                          "boundary_compressible_energy: what viscosity, density diffusion, damping "
                                          "zones and lost particles took (negative: work of moving walls and "
                                          "paddles put in)"),
            "fluid_particles": Var((), {"long_name": "fluid particles", "units": "1", "coordinates": coords}, "f8", np.nan),
        }
        return SeriesFile(sim.out_dir / "energy.nc", sim.case, sim.meta(), {}, {}, variables, feature_type=None)

    def sample(self, sim):
        s = energy_sums(sim, out=self.partials)
        total = float(s[0] + s[1] + s[2] + s[3])
        if self.e0 is None:
            self.e0 = total
        out = {c: np.float64(s[k]) for k, c in enumerate(COLUMNS)}
        out["mechanical_energy_loss"] = np.float64(self.e0 - total)
        out["fluid_particles"] = np.float64(s[4])
        return out

    def state(self) -> dict:
        out = super().state()
        out["e0"] = self.e0      # the loss keeps its reference across a restart
        return out

    def _restore_extra(self, state):
        e0 = state.get("e0")
        self.e0 = None if e0 is None else float(e0)
