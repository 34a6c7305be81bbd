"""energy.nc: the fluid's energy budget (output.energy), on both backends."""

import numpy as np
import pytest
import xarray as xr

from gsph import backend as backends
from gsph.case import case_from_dict
from gsph.io.energy import energy_sums, make_specific_compressible_energy
from gsph.physics.eos import tait_B
from gsph.simulation import Simulation

RHO0, C0 = 1000.0, 20.0


@pytest.mark.parametrize("gamma", [7.0, 1.0, 1.4])
def test_specific_compressible_energy_is_the_integral_of_p_over_rho_squared(gamma):
    from scipy.integrate import quad

    e = make_specific_compressible_energy(gamma)
    B = tait_B(RHO0, C0, gamma)
    for rho in (980.0, 999.9, 1000.0, 1000.02, 1013.0):
        exact, _ = quad(lambda r: B * ((r / RHO0) ** gamma - 1.0) / r ** 2, RHO0, rho, epsabs=0, epsrel=1e-12)
        assert e(rho, RHO0, B) == pytest.approx(exact, rel=1e-7, abs=1e-15), rho
        assert e(rho, RHO0, B) >= 0.0


def _sloshing_case(viscosity, diffusion, t_end=0.4, dt=0.01, alpha=0.05):
    """2D: water 0.2 m deep in a 0.4 m tank whose surface starts tilted by +-0.02 m."""
    return case_from_dict({
        "schema_version": 1, "case": {"name": "energy2d"}, "domain": {"dim": 2, "swl": 0.2},
        "tank": {"lo": [0.0, 0.0], "hi": [0.4, 0.35]},
        "geometry": [{"name": "level", "shape": "box", "fill": "fluid", "lo": [0.0, 0.0], "hi": [0.4, 0.16],
                      "surface": 0.2},
                     {"name": "tilted", "shape": "box", "fill": "fluid", "center": [0.2, 0.18], "size": [0.4, 0.08],
                      "rotation": {"angle_deg": -5.71}, "surface": 0.2}],
        "sph": {"dp": 0.01, "h_over_dp": 1.7}, "time": {"t_end": t_end},
        "physics": {"precision": "double", "c0": C0, "viscosity": viscosity, "diffusion": diffusion, "alpha": alpha},
        "output": {"particles": {"dt": 0.0}, "energy": {"dt": dt}}})


def _numpy_sums(sim):
    """kinetic, potential, compressible of the fluid, compressible of the boundary, fluid count."""
    h = sim.host_state()
    fluid = h.kind == 0
    m = h.posm[:, 3].astype(float)
    v = h.velr[:, :3].astype(float)
    rho = h.velr[:, 3].astype(float)
    g = np.zeros(3)
    g[:2] = sim.case.gravity
    B = tait_B(RHO0, C0, 7.0)
    e = m * B / RHO0 * (((rho / RHO0) ** 6 - 1.0) / 6.0 + RHO0 / rho - 1.0)
    return np.array([0.5 * np.sum(m[fluid] * np.sum(v[fluid] ** 2, axis=1)),
                     -np.sum(m[fluid] * (h.posm[fluid, :3].astype(float) @ g)),
                     e[fluid].sum(), e[~fluid].sum(), fluid.sum()])


def test_energy_budget_conserved_without_dissipation_and_lost_with_it(tmp_path, single_thread):
    """Without viscosity and density diffusion the sloshing tank keeps its energy: the loss over
    0.25 s (before the particle noise of the bare scheme grows) is a small fraction of the wave's
    energy, which moves between potential and kinetic. The artificial viscosity takes a share."""
    runs = {}
    for name, visc in (("bare", "none"), ("viscous", "artificial")):
        out = tmp_path / name
        sim = Simulation(_sloshing_case(visc, "none", t_end=0.25), backend=backends.CPU(), out_dir=out,
                         log=lambda m: None)
        sim.run(progress=False)
        assert np.allclose(energy_sums(sim), _numpy_sums(sim), rtol=1e-10, atol=1e-9)
        with xr.open_dataset(out / "energy.nc") as ds:
            assert ds["kinetic_energy"].attrs["units"] == "J m-1"
            assert ds["mechanical_energy_loss"].values[0] == 0.0
            runs[name] = {k: ds[k].values for k in ("kinetic_energy", "potential_energy", "mechanical_energy_loss",
                                                    "fluid_particles")}
    bare, viscous = runs["bare"], runs["viscous"]
    wave = bare["kinetic_energy"].max()          # the wave's energy, all kinetic a quarter period in
    assert wave > 0.05                           # J/m: (1/6) rho g A^2 L ~ 0.26 J/m for the tilt
    assert np.all(bare["fluid_particles"] == bare["fluid_particles"][0])
    assert abs(bare["mechanical_energy_loss"][-1]) < 0.02 * wave, bare["mechanical_energy_loss"][-1] / wave
    assert viscous["mechanical_energy_loss"][-1] > 0.05 * wave
    assert viscous["mechanical_energy_loss"][-1] > 5 * abs(bare["mechanical_energy_loss"][-1])


def test_energy_sums_cuda_simulator_match_cpu():
    case = _sloshing_case("artificial", "fourtakas")
    cpu, cuda = (energy_sums(Simulation(case, backend=b, write_output=False, log=lambda m: None))
                 for b in (backends.CPU(), backends.CUDA()))
    assert np.allclose(cpu, cuda, rtol=1e-10, atol=1e-9) and cpu[1] != 0 and cpu[2] > 0 and cpu[4] > 100


def test_energy_loss_reference_survives_a_restart(tmp_path, single_thread):
    """The loss is measured from the first record of the run, also after a restart."""
    from gsph.io.checkpoint import resolve_restart

    def run(out, steps, restart=None):
        case = _sloshing_case("artificial", "none", t_end=1.0, dt=0.002)
        case = case.model_copy(update={"time": case.time.model_copy(update={"max_steps": steps})})
        sim = Simulation(case, backend=backends.CPU(), out_dir=out, log=lambda m: None)
        if restart is not None:
            sim.restore(restart)
        sim.run(progress=False)

    run(tmp_path / "straight", 120)
    run(tmp_path / "split", 60)
    ckpt, _ = resolve_restart("auto", tmp_path / "split")
    run(tmp_path / "split", 120, restart=ckpt)
    with xr.open_dataset(tmp_path / "straight" / "energy.nc") as a, xr.open_dataset(tmp_path / "split" / "energy.nc") as b:
        assert a.sizes["time"] == b.sizes["time"] > 10
        # the same states to rounding (the particle order differs after the restart)
        np.testing.assert_allclose(b["mechanical_energy_loss"].values, a["mechanical_energy_loss"].values,
                                   rtol=1e-8, atol=1e-12)
        assert float(b["mechanical_energy_loss"].values[-1]) > 0.0
