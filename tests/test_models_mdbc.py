"""mDBC walls, the MLS density re-initialisation and how often the re-initialisation runs.

- The re-initialisation pass runs exactly every N steps, and is compiled when the run is set up
  (not inside the N-th step), on the CPU and in the CUDA simulator.
- MLS reproduces a linear density field exactly (double), Shepard does not.
- mDBC: the CUDA simulator gives the CPU's state (2D and 3D, no-slip and free-slip, with MLS);
  a wall particle's density is the first-order extrapolation of a linear fluid density
  (its ghost node mirrored across the wall); with no-slip walls the continuity equation sees the
  impermeable mirror (fluid sped up along a wall reads the bulk's d rho/dt); bad input names the key.
The 2 s hydrostatic column and the dam break with mDBC are in test_models_walls.py and
test_models_dambreak.py."""

import os

import numpy as np
import pytest

from gsph.backend import CPU, CUDA
from gsph.case import CaseError
from gsph.physics.record import Physics
from gsph.simulation import Simulation

from helpers import tank_case
from test_backends import _run

SLOW = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long (set GSPH_TEST_SLOW=1)")


def _count(obj, name, counts):
    """Replace the launcher obj.<name> by one that counts its launches and its compile-ahead
    (`warm`) calls in counts[name] = [launches, warms]."""
    run = getattr(obj, name)
    counts[name] = [0, 0]

    def counted(n, *args):
        counts[name][0] += 1
        run(n, *args)

    def warm(*args):
        counts[name][1] += 1
        run.warm(*args)

    counted.warm = warm
    return counted


def _reinit_case(reinit, every, steps, dim=2):
    return tank_case(dim=dim, dp=0.04, width=0.4, depth=0.2, height=0.4, fluid_hi=[0.2, 0.2],
                     time={"t_end": 10.0, "max_steps": steps},
                     physics={"precision": "double", "density_reinit": reinit, "reinit_every": every})


@pytest.mark.parametrize("backend,every,steps", [(CPU, 4, 9), (CUDA, 2, 5)])
def test_reinit_runs_exactly_every_n_steps(backend, every, steps, monkeypatch):
    case = _reinit_case("shepard", every, steps)
    b = backend()
    kernels = b.kernels(Physics.from_case(case))   # the cached kernels the Simulation will use
    counts = {}
    for obj, name in ((kernels.models, "launch_reinit"), (kernels.models, "launch_set_density"),
                      (kernels, "launch_forces")):
        monkeypatch.setattr(obj, name, _count(obj, name, counts))
    sim = Simulation(case, backend=b, write_output=False, log=lambda m: None)
    # compiled for the run's arrays when it was set up: the N-th step carries no compilation
    assert counts["launch_reinit"] == [0, 1] and counts["launch_set_density"] == [0, 1]
    sim.integrator.start(sim)
    for k in range(1, steps + 1):
        sim.advance()
        assert counts["launch_reinit"][0] == k // every, k
        assert counts["launch_set_density"][0] == k // every, k
        assert sim.ws.reinit_count == k // every
    assert counts["launch_forces"][0] == 2 * steps


def _linear_density_state(sim, slope):
    """Every particle (walls too) at rho = rho0 (1 + slope y / H) with its mass m = rho dp^dim:
    the volumes are dp^dim, and a first-order estimate must return rho exactly."""
    st = sim.ws.state
    posm = np.array(sim.backend.to_host(st.posm)); velr = np.array(sim.backend.to_host(st.velr))
    d = sim.case.domain.dim
    y = posm[:, d - 1]
    rho = 1000.0 * (1.0 + slope * y / 0.2)
    posm[:, 3] = rho * sim.case.sph.dp ** d
    velr[:, 3] = rho
    velr[:, :3] = 0.0
    sim.ws.state.posm = sim.backend.to_device(posm)
    sim.ws.state.velr = sim.backend.to_device(velr)
    return rho


@pytest.mark.parametrize("dim", [2, pytest.param(3, marks=SLOW)])
def test_mls_reproduces_a_linear_density_field_and_shepard_does_not(dim):
    out = {}
    for reinit in ("mls", "shepard"):
        if dim == 2:
            case = _reinit_case(reinit, 1, 1)
        else:
            case = tank_case(dim=3, dp=0.04, width=0.24, depth=0.2, height=0.32, fluid_hi=[0.24, 0.24, 0.2],
                             time={"t_end": 1.0, "max_steps": 1},
                             physics={"precision": "double", "density_reinit": reinit, "reinit_every": 1})
        sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
        sim.sort()
        rho = _linear_density_state(sim, 0.05)
        ws = sim.ws
        s = ws.state
        m = sim.kernels.models
        m.launch_reinit(ws.n, s.posm, s.velr, s.kind, ws.cellid, ws.offset, ws.gridn, ws.prm, ws.aux, ws.rho_buf)
        fluid = np.asarray(s.kind) == 0
        out[reinit] = np.abs(np.asarray(ws.rho_buf)[fluid] - rho[fluid]) / rho[fluid]
    print(f"{dim}D linear density: max relative error MLS {out['mls'].max():.2e}, Shepard {out['shepard'].max():.2e}")
    assert out["mls"].max() < 1e-12
    assert out["shepard"].max() > 1e-3      # at the free surface the zeroth-order filter is off


def _mdbc_case(dim, slip="no_slip", reinit="none", steps=5):
    if dim == 2:
        return tank_case(dim=2, dp=0.025, width=0.3, depth=0.2, height=0.3, fluid_hi=[0.125, 0.2],
                         tank={"wall_layers": 3}, time={"t_end": 1.0, "max_steps": steps},
                         physics={"precision": "double", "boundary": "mdbc", "wall_slip": slip,
                                  "diffusion": "molteni", "density_reinit": reinit, "reinit_every": 2})
    return tank_case(dim=3, dp=0.025, width=0.125, depth=0.1, height=0.125, fluid_hi=[0.05, 0.125, 0.1],
                     tank={"wall_layers": 2}, time={"t_end": 1.0, "max_steps": steps},
                     physics={"precision": "double", "boundary": "mdbc", "wall_slip": slip,
                              "density_reinit": reinit, "reinit_every": 2})


@pytest.mark.parametrize("dim,slip,reinit", [(2, "no_slip", "mls"), pytest.param(2, "free_slip", "shepard", marks=SLOW),
                                             pytest.param(3, "no_slip", "mls", marks=SLOW)])
def test_mdbc_cuda_simulator_matches_cpu(dim, slip, reinit):
    case = _mdbc_case(dim, slip, reinit, steps=4)
    cpu_sim, cpu = _run(case, CPU())
    gpu_sim, gpu = _run(case, CUDA())
    assert cpu_sim.step == gpu_sim.step == 4
    np.testing.assert_array_equal(cpu.pid, gpu.pid)
    fluid = cpu.kind == 0
    assert np.abs(cpu.velr[fluid, :dim]).max() > 1e-3
    walls = ~fluid
    # the walls took their density from the fluid (some above rho0) and show it a velocity
    assert cpu.velr[walls, 3].max() > 1000.5
    assert np.abs(cpu.velr[walls, :dim]).max() > 1e-4
    for arr in ("posm", "velr"):
        a, b = getattr(cpu, arr).astype(np.float64), getattr(gpu, arr).astype(np.float64)
        for c in range(4):
            scale = max(np.abs(a[:, c]).max(), 1e-30)
            err = np.abs(a[:, c] - b[:, c]).max() / scale
            assert err <= 1e-10, f"{arr}[:, {c}] differs by {err:.2e} (relative)"


@pytest.mark.parametrize("backend", [CPU, CUDA])
def test_mdbc_wall_density_is_the_first_order_extrapolation(backend):
    """A linear density field in the fluid: each wall particle whose ghost node has a full
    neighbourhood gets the field's value at its own position (below the floor: rho0 (1 + s y / H)
    with y < 0), clamped at rho0; free-surface walls fall back or clamp."""
    case = tank_case(dim=2, dp=0.02, width=0.4, depth=0.3, height=0.4,
                     time={"t_end": 1.0, "max_steps": 1}, physics={"precision": "double", "boundary": "mdbc"})
    sim = Simulation(case, backend=backend(), write_output=False, log=lambda m: None)
    sim.sort()
    slope = -0.3   # density falling upwards: above rho0 below the floor (y < 0)
    rho = _linear_density_state(sim, slope)
    ws = sim.ws
    s = ws.state
    sim.kernels.models.before_forces(ws, s.posm, s.velr)
    host = s.host_copy()
    pos = np.asarray(host.posm); kind = np.asarray(host.kind)
    got = np.asarray(host.velr)[:, 3]
    # floor particles away from the side walls: their ghost nodes lie 1..5 dp deep in the fluid
    floor = (kind != 0) & (pos[:, 1] < 0) & (pos[:, 0] > 0.1) & (pos[:, 0] < 0.3)
    assert floor.sum() >= 30
    expected = np.maximum(rho[floor], 1000.0)
    err = np.abs(got[floor] - expected) / expected
    print(f"mDBC floor density: max relative error {err.max():.2e} over {floor.sum()} particles")
    assert err.max() < 1e-10
    assert (got[floor] > 1000.0 + 1e-3).all()    # the extrapolation, not the rho0 clamp


@pytest.mark.parametrize("backend", [CPU, CUDA])
def test_mdbc_no_slip_continuity_sees_the_impermeable_mirror(backend):
    """Fluid moving up a wall faster the higher it is, v = (0, a y): the no-slip wall shows
    -v_g = (0, -a y), a mirror whose divergence is -a, so with it in the continuity equation
    the fluid next to the wall reads d rho/dt far from the bulk's -rho a (this compressed the
    fluid at the walls of a sloshing tank until it went unstable, docs/scenes.md). The
    impermeable form shows the continuity equation v_g with its normal part reversed, the
    field's own continuation: the particles next to the wall read the bulk's value."""
    dp, h_over_dp, depth, a = 0.02, 1.3, 0.5, 1.0
    h = h_over_dp * dp
    got = {}
    for mode in ("impermeable", "no_slip"):
        case = tank_case(dim=2, dp=dp, width=0.4, depth=depth, height=0.6, time={"t_end": 1.0, "max_steps": 1},
                         physics={"precision": "double", "boundary": "mdbc", "wall_slip": "no_slip",
                                  "mdbc_continuity": mode, "viscosity": "laminar"})
        sim = Simulation(case, backend=backend(), write_output=False, log=lambda m: None)
        sim.sort()
        st = sim.ws.state
        b = sim.backend
        posm = np.array(b.to_host(st.posm)); velr = np.array(b.to_host(st.velr))
        fluid = np.asarray(b.to_host(st.kind)) == 0
        x, y = posm[:, 0], posm[:, 1]
        velr[:, :3] = 0.0
        velr[fluid, 1] = a * y[fluid]
        velr[:, 3] = 1000.0
        posm[:, 3] = 1000.0 * dp ** 2
        st.posm = b.to_device(posm); st.velr = b.to_device(velr)
        acc = b.to_device(np.zeros((sim.ws.n, 4)))
        sim.kernels.forces(sim.ws, st.posm, st.velr, acc)
        rate = np.asarray(b.to_host(acc))[:, 3] / (1000.0 * a)
        # rows whose wall neighbours' ghost nodes see a whole kernel of fluid (no floor, no surface)
        mid = (y > 5 * h) & (y < depth - 5 * h)
        near = fluid & mid & (x < 2 * h)
        bulk = fluid & mid & (x > 3 * h) & (x < 0.4 - 3 * h)
        assert near.sum() >= 12 and bulk.sum() >= 40
        got[mode] = (rate[near], rate[bulk])
    near, bulk = got["impermeable"]
    print(f"d rho/dt / (rho a): bulk {bulk.mean():.6f}, next to the wall impermeable "
          f"{near.min():.6f}..{near.max():.6f}, no-slip {got['no_slip'][0].min():.6f}..{got['no_slip'][0].max():.6f}")
    assert -1.1 < bulk.mean() < -0.9 and np.ptp(bulk) < 1e-10
    np.testing.assert_allclose(near, bulk.mean(), rtol=0.0, atol=1e-10)
    # the no-slip mirror in the continuity equation: the first column reads under 0.7 of it
    assert got["no_slip"][0].max() > 0.7 * bulk.mean()
    np.testing.assert_allclose(got["no_slip"][1], bulk, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("physics,key,words", [
    ({"boundary": "mdbx"}, "physics.boundary", "mdbc"),
    ({"density_reinit": "moving_least_squares"}, "physics.density_reinit", "mls"),
])
def test_bad_model_choices_are_named(physics, key, words):
    with pytest.raises(CaseError) as e:
        tank_case(dim=2, dp=0.04, width=0.2, depth=0.1, height=0.2, physics=physics)
    text = str(e.value)
    assert key in text and words in text, text


def test_mdbc_without_tank_or_solid_boxes_is_refused():
    from gsph.case import case_from_dict

    data = {"schema_version": 1, "case": {"name": "t"}, "domain": {"dim": 2, "lo": [0.0, 0.0], "hi": [1.0, 1.0]},
            "geometry": [{"shape": "box", "fill": "walls", "lo": [0.1, 0.1], "hi": [0.9, 0.9], "open_top": True},
                         {"shape": "box", "fill": "fluid", "lo": [0.1, 0.1], "hi": [0.9, 0.5]}],
            "sph": {"dp": 0.05}, "time": {"t_end": 0.1}, "physics": {"boundary": "mdbc"}}
    with pytest.raises(CaseError) as e:
        case_from_dict(data)
    text = str(e.value)
    assert "physics.boundary" in text and "'mdbc'" in text and "[[solids]]" in text, text
