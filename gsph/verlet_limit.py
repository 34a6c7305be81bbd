"""How often the Verlet scheme needs its first-order step (gsph.integrators.Verlet).

The three-level recurrence y^{n+1} = y^{n-1} + 2 dt f(y^n) has, for a damping term f = -lam y,
a spurious root near -(1 + lam dt): the leapfrog is unstable for every dissipative term
(artificial or laminar viscosity, density diffusion) at any dt. The first-order step every N
steps projects the pair (y^n, y^{n-1}) back onto the physical root; a cycle of N - 1 Verlet
steps and one Euler step is stable only while mu = lam dt stays below a bound that falls with N
(0.135 for N = 40, 0.223 for N = 20, 0.358 for N = 10). `max_decay` bounds mu from the particle
lattice (the fastest-decaying lattice mode of each dissipative term, at the acoustic time-step
limit, which no step exceeds); `euler_limit` the largest stable N.
"""

from __future__ import annotations

import math

import numpy as np

MARGIN = 1.15  # on the decay rate: the lattice estimate against the disordered particles


def cycle_growth(mu: float, n: int) -> float:
    """Spectral radius of n - 1 Verlet steps and one Euler step for y' = -mu/dt y."""
    L = np.array([[-2.0 * mu, 1.0], [1.0, 0.0]])
    E = np.array([[1.0 - mu, 0.0], [1.0, 0.0]])
    return float(max(abs(np.linalg.eigvals(E @ np.linalg.matrix_power(L, n - 1)))))


def euler_limit(mu: float, n_max: int = 1000) -> int:
    """The largest N (2 <= N <= n_max) for which the cycle is stable at decay mu per step."""
    if mu <= 0:
        return n_max
    n = 2
    while n < n_max and cycle_growth(mu, n + 1) < 1.0:
        n += 1
    return n


def max_decay(case) -> tuple[float, str]:
    """(mu, which term): the largest lam dt of the dissipative terms on the initial lattice
    (spacing dp, the case's kernel and h), with dt at the acoustic limit cfl h / c0."""
    from .physics.kernels import make_kernel, norms

    d, h, dp = case.domain.dim, case.h, case.sph.dp
    p = case.physics
    dt = case.time.cfl * h / case.c0
    _, dw = make_kernel(case.sph.kernel, float)
    _, gnorm = norms(case.sph.kernel, d, h)
    m = int(math.ceil(2.0 * h / dp))
    axes = [np.arange(-m, m + 1) * dp] * d
    r = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, d)
    dist = np.linalg.norm(r, axis=1)
    keep = (dist > 0) & (dist < 2.0 * h)
    r, dist = r[keep], dist[keep]
    fgrad = np.array([gnorm * dw(q) for q in dist / h]) / dist     # grad W = fgrad r, fgrad < 0
    vol = dp**d
    eta2 = 0.01 * h * h
    ks = np.linspace(0.0, math.pi / dp, 25)
    waves = np.stack(np.meshgrid(*[ks] * d, indexing="ij"), -1).reshape(-1, d)
    one_minus_cos = 1.0 - np.cos(waves @ r.T)                      # (modes, neighbours)
    base = vol * -fgrad * dist**2 / (dist**2 + eta2)
    terms = {}
    # Antuono's term is Molteni's less the linear part of the difference, which vanishes for the
    # grid-scale modes that set this limit (their renormalised gradient is zero): Molteni's bound
    if p.diffusion in ("molteni", "fourtakas", "antuono"):
        terms["density diffusion"] = dt * 2.0 * p.delta * h * case.c0 * (one_minus_cos @ base).max()
    elif p.diffusion == "ferrari":
        terms["density diffusion"] = dt * p.delta * case.c0 * (one_minus_cos @ (vol * -fgrad * dist)).max()
    if p.viscosity == "artificial" and p.alpha > 0:
        # Monaghan's Pi for approaching pairs: a_i . e = -alpha c0 h sum V (1 - cos) (e . r)^2 |fgrad| / (r^2 + eta^2)
        best = 0.0
        for e in np.eye(d):
            proj = (r @ e) ** 2 / dist**2
            best = max(best, float((one_minus_cos @ (base * proj)).max()))
        terms["artificial viscosity"] = dt * p.alpha * case.c0 * h * best
    if p.viscosity in ("laminar", "sps"):
        terms["laminar viscosity"] = dt * 2.0 * case.nu * (one_minus_cos @ base).max()
    if not terms:
        return 0.0, "none"
    which = max(terms, key=terms.get)
    return float(terms[which]), which


def euler_interval_problem(case) -> str | None:
    """The message for an explicit time.verlet_euler_every above the stable interval, else None
    (checked with the case, before anything is compiled)."""
    value = case.time.verlet_euler_every
    if value == "auto":
        return None
    mu, which = max_decay(case)
    n_stable = euler_limit(MARGIN * mu)
    if value <= n_stable:
        return None
    return (f"time.verlet_euler_every = {value}: the Verlet scheme is unstable with it here: the {which} "
            f"decays the fastest lattice mode by mu = {mu:.3f} per step (at cfl = {case.time.cfl:g}), and a "
            f"cycle of N - 1 Verlet steps and one Euler step is stable only for N <= {n_stable} "
            f"(allowed: 2 ... {n_stable}, or \"auto\"). A smaller time.cfl or physics.delta allows more.")


def verlet_euler_every(case) -> int:
    """The Euler interval of a case: time.verlet_euler_every, or with "auto" the largest stable
    N up to 40 (DualSPHysics' default); an explicit N above the stable one is an error."""
    problem = euler_interval_problem(case)
    if problem is not None:
        raise ValueError(problem)
    value = case.time.verlet_euler_every
    if value == "auto":
        return min(40, euler_limit(MARGIN * max_decay(case)[0]))
    return int(value)
