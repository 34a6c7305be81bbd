"""Antuono's density diffusion (physics.diffusion = "antuono", CPU, 2D): its renormalised density
gradient is exact for a linear density field at every fluid particle, the free surface and the
tank's corners included, so that neither hydrostatics nor any other linear field is diffused
(Molteni's term diffuses a linear field where the surface cuts the kernel); a noisy field is
smoothed; the pass is compiled only where a case asks for it."""

import numpy as np
import pytest

from gsph import pairs
from gsph.backend import CPU
from gsph.simulation import Simulation

from helpers import tank_case

RHO0 = 1000.0


def _rates(case, field):
    """(simulation, state, grad_rho of the pass, drho/dt less its part without diffusion, delta h c0)
    of a fluid at rest whose density is field(x) (x: (n, dim)); delta is a run-time parameter."""
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    sim.sort()
    ws, s = sim.ws, sim.ws.state
    d = sim.case.domain.dim
    s.velr[:, 3] = np.where(s.kind == 0, field(s.posm[:, :d].astype(np.float64)), RHO0)
    s.velr[:, :3] = 0.0
    out = []
    coef = float(ws.prm[pairs.P_DHC0])   # delta h c0
    for dcoef in (coef, 0.0):
        ws.prm[pairs.P_DHC0] = dcoef
        sim.forces(s.posm, s.velr, s.acc)
        out.append(s.acc[:, 3].copy())
    g0 = pairs.aux_layout(sim.phys)["grad_rho"]
    return sim, s, ws.aux[:, g0:g0 + d].copy(), out[0] - out[1], coef


def _case(dim=2, **physics):
    return tank_case(dim=dim, dp=0.02, width=0.3 if dim == 2 else 0.12, depth=0.16, precision="double",
                     physics={"precision": "double", "diffusion": "antuono", "delta": 0.1, **physics})


@pytest.mark.parametrize("dim", [2, 3])
def test_antuono_gradient_is_exact_and_leaves_a_linear_field(dim):
    G = np.array([30.0, -55.0, 20.0][:dim])   # kg/m^4: not the hydrostatic gradient, not along an axis
    sim, s, grad, diff, coef = _rates(_case(dim), lambda x: RHO0 + x @ G)
    assert "density_gradient" in sim.kernels.models.compiled
    fluid = s.kind == 0
    assert fluid.sum() > 100
    np.testing.assert_allclose(grad[fluid], np.broadcast_to(G, grad[fluid].shape), rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(grad[~fluid], 0.0)
    # delta h c0 |G| / h is the scale of Molteni's term on this field at a cut kernel
    assert np.abs(diff[fluid]).max() < 1e-9 * coef * np.linalg.norm(G) / sim.case.h
    # the surface layer is there (its kernel cut by the free surface), and the tank's corners
    top = s.posm[fluid, dim - 1].max()
    assert np.sum(s.posm[fluid, dim - 1] > top - 0.5 * sim.case.sph.dp) >= 6 ** (dim - 1)


def test_antuono_smooths_a_noisy_field():
    rng = np.random.default_rng(3)
    noise = {}

    def field(x):
        n = rng.normal(0.0, 0.5, x.shape[0])
        noise["n"] = n
        return RHO0 + n

    sim, s, grad, diff, coef = _rates(_case(), field)
    fluid = s.kind == 0
    n = noise["n"][fluid]
    d = diff[fluid]
    # diffusion: the rate opposes the perturbation at nearly every particle, and is of the order
    # delta h c0 |noise| / h^2 (a grid-scale Laplacian)
    assert np.corrcoef(n, d)[0, 1] < -0.8
    scale = coef * 0.5 / sim.case.h ** 2
    assert 0.1 * scale < np.sqrt(np.mean(d * d)) < 10.0 * scale


def test_density_gradient_pass_only_with_antuono():
    from gsph.model_passes import ModelPasses
    from gsph.physics.record import Physics

    plain = lambda fn: fn  # noqa: E731  (nothing compiled)
    for diffusion in ("none", "molteni", "ferrari", "fourtakas"):
        phys = Physics(dim=2, diffusion=diffusion)
        assert "density_gradient" not in ModelPasses(CPU(), phys, plain).compiled
        assert pairs.aux_layout(phys)["width"] == 0
    phys = Physics(dim=3, diffusion="antuono", viscosity="sps", xsph=True, shifting=True)
    assert "density_gradient" in ModelPasses(CPU(), phys, plain).compiled
    lay = pairs.aux_layout(phys)
    assert (lay["grad_rho"], lay["width"]) == (12, 15)   # after tau (6), xsph (3), shift (3)
