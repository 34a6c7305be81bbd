"""Periodic boundaries (CPU, 2D): a uniform lattice at rest stays at rest (neighbours across the
faces are found), a uniform stream leaves one side and re-enters the other, count and mass kept."""

import numpy as np
import pytest

from gsph.backend import CPU
from gsph.case import case_from_dict
from gsph.simulation import Simulation


def periodic_box(axes=("x", "y"), dp=0.02, n=12, **physics):
    L = n * dp
    data = {
        "schema_version": 1,
        "case": {"name": "periodic"},
        "domain": {"dim": 2, "lo": [0.0, 0.0], "hi": [L, L], "periodic": list(axes)},
        "fluid": [{"lo": [0.0, 0.0], "hi": [L, L]}],
        "sph": {"dp": dp},
        "time": {"t_end": 0.2},
        "physics": {"precision": "double", "gravity": [0.0, 0.0], "c0": 10.0, "diffusion": "molteni",
                    **physics},
    }
    return case_from_dict(data)


def _sim(case):
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    sim.integrator.start(sim)
    return sim


@pytest.mark.parametrize("kernel", ["wendland_c2", "quadratic"])
def test_periodic_lattice_at_rest_stays_at_rest(kernel):
    case = periodic_box()
    case = case.model_copy(update={"sph": case.sph.model_copy(update={"kernel": kernel})})
    sim = _sim(case)
    s0 = sim.host_state().sorted_by_id()
    # every particle sees a full neighbourhood: the rates vanish to rounding
    acc = sim.ws.state.acc
    assert np.abs(acc[:, :2]).max() < 1e-9 and np.abs(acc[:, 3]).max() < 1e-9
    for _ in range(40):
        sim.advance()
    s = sim.host_state().sorted_by_id()
    assert np.abs(s.velr[:, :2]).max() < 1e-9
    np.testing.assert_allclose(s.posm[:, :2], s0.posm[:, :2], atol=1e-12)
    np.testing.assert_allclose(s.velr[:, 3], s0.velr[:, 3], rtol=1e-12)


def test_stream_leaves_and_reenters():
    U = 0.5
    case = periodic_box(axes=("x", "y"))
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    s = sim.ws.state
    s.velr[:, 0] = U
    s.velr[:, 1] = 0.3 * U
    sim.integrator.start(sim)
    s0 = sim.host_state().sorted_by_id()
    L = 12 * 0.02
    n0, m0 = s0.posm.shape[0], s0.posm[:, 3].sum()
    while sim.t < 0.6:     # U t = 1.25 L along x: every particle has crossed the x faces
        sim.advance()
    sim.sort()              # wraps the last positions
    s = sim.host_state().sorted_by_id()
    assert s.posm.shape[0] == n0 and s.posm[:, 3].sum() == pytest.approx(m0, rel=1e-15)
    np.testing.assert_array_equal(s.pid, s0.pid)
    x, y = s.posm[:, 0], s.posm[:, 1]
    assert x.min() >= 0.0 and x.max() < L and y.min() >= 0.0 and y.max() < L
    # a uniform stream stays uniform: each particle moved by (U t, 0.3 U t) modulo L
    for c, speed in ((0, U), (1, 0.3 * U)):
        moved = (s0.posm[:, c] + speed * sim.t) % L
        d = np.abs(s.posm[:, c] - moved)
        d = np.minimum(d, L - d)
        assert d.max() < 1e-9, d.max()
    np.testing.assert_allclose(s.velr[:, 0], U, atol=1e-9)
    np.testing.assert_allclose(s.velr[:, 3], s0.velr[:, 3], rtol=1e-9)


def test_periodic_case_errors():
    from gsph.case import CaseError

    data = periodic_box().model_dump(mode="json", exclude_none=True)
    data["domain"]["hi"] = [0.05, 0.24]   # shorter than three cells along x
    data["domain"]["lo"] = [0.0, 0.0]
    data["fluid"] = [{"lo": [0.0, 0.0], "hi": [0.05, 0.24]}]
    with pytest.raises(CaseError, match="at least 3 cells"):
        case_from_dict(data)
    data = periodic_box().model_dump(mode="json", exclude_none=True)
    del data["domain"]["lo"]
    with pytest.raises(CaseError, match="needs domain.lo"):
        case_from_dict(data)
