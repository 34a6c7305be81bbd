"""2D dam break (CPU, coarse): the surge front against the experiments in shared/data."""

import numpy as np
import pytest

from gsph.backend import CPU
from gsph.case import load_case
from gsph.simulation import Simulation

from conftest import ROOT, SHARED

A = 0.146
G = 9.81
DATA = {
    "Koshizuka & Oka 1996": "dambreak2d_koshizuka_oka1996_front_exp_pysph.csv",
    "Martin & Moyce 1952, a = 2.25 in": "dambreak2d_martin_moyce1952_front_n2eq2_a2.25in_pysph.csv",
    "Martin & Moyce 1952, a = 1.125 in": "dambreak2d_martin_moyce1952_front_n2eq2_a1.125in_pysph.csv",
}


def load_front_data():
    out = {}
    for name, fname in DATA.items():
        lines = [l for l in (SHARED / "data" / fname).read_text().splitlines() if l and not l.startswith("#")]
        arr = np.array([[float(x) for x in l.split(",")] for l in lines[1:]])  # after the header
        out[name] = arr[np.argsort(arr[:, 0])]
    return out


def front_history(case, t_end):
    """(T, Z) of the fluid's leading edge: T = t sqrt(2 g / a), Z = max x / a."""
    sim = Simulation(case, backend=CPU(), write_output=False, log=lambda m: None)
    sim.integrator.start(sim)
    T, Z = [0.0], [float(sim.host_state().posm[sim.scene.state.kind == 0, 0].max()) / A]
    while sim.t < t_end:
        sim.advance()
        if sim.step % 20 == 0:
            s = sim.host_state()
            T.append(sim.t * np.sqrt(2 * G / A))
            Z.append(float(s.posm[s.kind == 0, 0].max()) / A)
    return np.array(T), np.array(Z)


@pytest.mark.slow
def test_dambreak_front_against_experiments():
    case = load_case(ROOT / "cases" / "dambreak2d.toml")
    T, Z = front_history(case, t_end=2.6 / np.sqrt(2 * G / A))
    data = load_front_data()
    # sample times of all the data sets inside 1 <= T <= 2.5
    times = np.unique(np.concatenate([d[(d[:, 0] >= 1.0) & (d[:, 0] <= 2.5), 0] for d in data.values()]))
    assert times.size >= 6
    for t in times:
        z_sim = np.interp(t, T, Z)
        # the experiments among themselves differ by ~5%: compare with the nearest one
        z_exp = np.array([np.interp(t, d[:, 0], d[:, 1]) for d in data.values() if d[0, 0] <= t <= d[-1, 0]])
        err = np.min(np.abs(z_sim - z_exp) / z_exp)
        assert err <= 0.10, f"T = {t:.3f}: front Z = {z_sim:.3f}, experiments {z_exp.round(3)}"
    # and the surge has run well out along the floor
    assert Z[-1] > 3.0
