"""Prescribed motions (laws, the per-particle function on both backends), the gate case, sponges."""

import math

import numpy as np
import pytest

from gsph import backend as backends
from gsph.case import case_from_dict
from gsph.scene.damping import make_damp
from gsph.scene.motion import (NB, biesel_flap, biesel_piston, body_numbers, make_law, make_move_body,
                               rigid_positions, wavenumber)
from gsph.simulation import Simulation


def _motion(**kw):
    from gsph.case import Motion

    return Motion.model_validate(kw)


def test_uniform_acceleration_law():
    law = make_law(_motion(type="uniform_acceleration", direction=[0.0, 0.0, 2.0], acceleration=4.0,
                           distance=0.4, t_start=0.1), 3)
    for t in (0.0, 0.1, 0.3, 0.5):
        d, u, th, om = law(t)
        tau = max(t - 0.1, 0.0)
        assert np.allclose(d, [0, 0, 2.0 * tau * tau]) and np.allclose(u, [0, 0, 4.0 * tau])
    t_stop = 0.1 + math.sqrt(0.2)
    d, u, _, _ = law(t_stop + 1.0)
    assert np.allclose(d, [0, 0, 0.4]) and np.allclose(u, 0.0)


def test_regular_piston_flap_and_biesel():
    # linear dispersion and the Biesel transfer functions at known values
    k = wavenumber(2 * math.pi / 2.0, 0.5)
    assert abs((2 * math.pi / 2.0) ** 2 - 9.81 * k * math.tanh(k * 0.5)) < 1e-10
    assert abs(biesel_piston(1.0) - 2 * (math.cosh(2) - 1) / (math.sinh(2) + 2)) < 1e-14
    assert biesel_flap(1.0) < biesel_piston(1.0)
    assert abs(biesel_piston(50.0) - 2.0) < 1e-6 and abs(biesel_flap(50.0) - 2.0) < 0.05
    law = make_law(_motion(type="piston_regular", stroke=0.2, period=1.0, ramp=2.0, t_start=0.5), 2)
    assert np.allclose(law(0.4)[0], 0.0)
    d, u, _, _ = law(0.5 + 2.25)          # after the ramp, at a quarter period: full amplitude
    assert abs(d[0] - 0.1) < 1e-12 and abs(u[0]) < 1e-9
    # velocity is the derivative of the position, ramp included
    for t in (0.9, 1.7, 3.1):
        e = 1e-6
        assert abs((law(t + e)[0][0] - law(t - e)[0][0]) / (2 * e) - law(t)[1][0]) < 1e-6
    # a stroke from the wave height through Biesel
    law_h = make_law(_motion(type="piston_regular", wave_height=0.05, depth=0.3, period=1.2, ramp=0.0), 2)
    kh = wavenumber(2 * math.pi / 1.2, 0.3) * 0.3
    assert abs(law_h(0.3)[0][0] - 0.5 * 0.05 / biesel_piston(kh)) < 1e-12
    flap = make_law(_motion(type="flap_regular", stroke=0.2, period=0.8, depth=0.45, hinge=[0.25, 0.0],
                            ramp=0.0), 2)
    th = flap(0.2)[2]
    assert abs(th - math.atan(0.1 / 0.45)) < 1e-12
    # 2D flap: a positive angle tilts the top of the paddle towards +x
    p, _ = rigid_positions(flap, np.array([[0.25, 0.45]]), 0.2)
    assert abs(p[0, 0] - 0.25 - 0.45 * math.sin(th)) < 1e-12


def test_goring_solitary_motion():
    A, d = 0.2, 0.45
    law = make_law(_motion(type="piston_solitary", amplitude=A, depth=d, t_start=0.2), 2)
    assert abs(law.stroke - math.sqrt(16 * A * d / 3)) < 1e-12
    assert np.allclose(law(0.1)[0], 0.0)
    end = law(0.2 + law.duration + 1.0)[0][0]
    assert abs(end - law.stroke) < 2e-3 * law.stroke
    # the paddle speed at the middle of the motion is c A / (d + A) (Goring's u = c eta / (d + eta))
    c = math.sqrt(9.81 * (d + A))
    u_mid = law(0.2 + 0.5 * law.duration)[1][0]
    assert abs(u_mid - c * A / (d + A)) < 1e-6
    for t in (0.5, 1.0, 1.3):
        e = 1e-6
        assert abs((law(t + e)[0][0] - law(t - e)[0][0]) / (2 * e) - law(t)[1][0]) < 1e-5


def test_timeseries_law(tmp_path):
    path = tmp_path / "motion.csv"
    path.write_text("t,x,angle_deg\n0,0,0\n1,0.1,10\n2,0.1,0\n")
    law = make_law(_motion(type="timeseries", file=str(path), hinge=[0.0, 0.0, 0.0]), 3)
    d, u, th, om = law(0.5)
    assert np.allclose(d, [0.05, 0, 0]) and np.allclose(u, [0.1, 0, 0])
    assert abs(th - math.radians(5)) < 1e-12 and abs(om - math.radians(10)) < 1e-12
    d, u, th, om = law(5.0)
    assert np.allclose(d, [0.1, 0, 0]) and th == 0.0 and om == 0.0


@pytest.mark.parametrize("name", ["cpu", "cuda"])
def test_move_body_kernel_matches_the_host_reference(tmp_path, name):
    """The per-particle function (CPU njit, and CUDA in the simulator) against numpy."""
    b = backends.CPU() if name == "cpu" else backends.CUDA()
    F = np.float64
    path = tmp_path / "m.csv"
    path.write_text("t,x,z,angle_deg\n0,0,0,0\n1,0.2,0.1,30\n")
    law = make_law(_motion(type="timeseries", file=str(path), hinge=[0.1, 0.2, 0.0], axis=[0.0, 1.0, 1.0]), 3)
    rng = np.random.default_rng(1)
    n = 64
    ref = rng.uniform(0, 1, (n, 3))
    posm = np.zeros((n + 3, 4), F); velr = np.zeros((n + 3, 4), F)
    kind = np.zeros(n + 3, np.uint8); kind[3:] = 2
    pid = np.arange(100, 103 + n, dtype=np.int64)        # three fluid particles first
    perm = rng.permutation(n + 3)                        # sorted arrays: any order
    kind, pid = kind[perm], pid[perm]
    refa = np.zeros((n, 4), F); refa[:, :3] = ref
    refbody = np.zeros(n, np.uint32)
    bodyp = body_numbers(law, 0.6).reshape(1, NB).astype(F)
    fn = make_move_body(F, lambda f: b.jit(f, fastmath=False))
    launch = b.launcher(fn)
    dev = [b.to_device(a) for a in (posm, velr, kind, pid, refa, refbody, bodyp)]
    launch(n + 3, *dev, np.int64(103), np.int64(n))
    posm, velr = b.to_host(dev[0]), b.to_host(dev[1])
    want_p, want_v = rigid_positions(law, ref, 0.6)
    k = pid - 103
    m = k >= 0
    assert np.allclose(posm[m, :3], want_p[k[m]], atol=1e-12)
    assert np.allclose(velr[m, :3], want_v[k[m]], atol=1e-12)
    assert np.all(posm[~m] == 0)
    # the velocity is the time derivative of the position
    e = 1e-6
    fd = (rigid_positions(law, ref, 0.6 + e)[0] - rigid_positions(law, ref, 0.6 - e)[0]) / (2 * e)
    assert np.allclose(fd, want_v, atol=1e-6)


def test_damping_function():
    F = np.float64
    damp = make_damp(F)
    posm = np.array([[0.5, 0, 0, 1], [1.5, 0, 0, 1], [3.0, 0, 0, 1], [1.5, 0, 0, 1]], F)
    velr = np.ones((4, 4), F)
    kind = np.array([0, 0, 0, 1], np.uint8)
    zones = np.array([[0, 1.0, 1.0 / (2.0 - 1.0), 10.0]], F)
    for i in range(4):
        damp(np.uint32(i), posm, velr, kind, zones, np.uint32(1), F(0.01))
    assert velr[0, 0] == 1.0 and velr[3, 0] == 1.0                 # before the zone; a wall
    assert abs(velr[1, 0] - 1 / (1 + 0.01 * 10 * 0.25)) < 1e-15    # s = 1/2
    assert abs(velr[2, 1] - 1 / (1 + 0.01 * 10)) < 1e-15          # beyond the end: full
    assert np.all(velr[:, 3] == 1.0)                              # density untouched


def gate_case(dp=0.02, t_end=0.22, t_start=0.05):
    th = 3 * dp
    return case_from_dict({
        "schema_version": 1, "case": {"name": "gate2d"}, "domain": {"dim": 2},
        "tank": {"lo": [0.0, 0.0], "hi": [1.0, 0.6]}, "fluid": [{"lo": [0.0, 0.0], "hi": [0.4, 0.4]}],
        "geometry": [{"name": "gate", "shape": "box", "fill": "solid", "layers": "full",
                      "lo": [0.4, 0.0], "hi": [0.4 + th, 0.6],
                      "motion": {"type": "uniform_acceleration", "direction": [0.0, 1.0], "acceleration": 4.0,
                                 "distance": 0.4, "t_start": t_start}}],
        "sph": {"dp": dp}, "time": {"t_end": t_end},
        "physics": {"precision": "double", "diffusion": "molteni"}})


class Recorder:
    def __init__(self, every):
        self.every = every
        self.states = []

    def start(self, sim):
        self.states.append((sim.t, sim.host_state()))

    def after_step(self, sim):
        if sim.step % self.every == 0:
            self.states.append((sim.t, sim.host_state()))

    def finish(self, sim):
        self.states.append((sim.t, sim.host_state()))


def test_gate_follows_its_law_and_holds_the_water(single_thread):
    dp = 0.02
    case = gate_case(dp)
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    rec = Recorder(25)
    sim.callbacks.append(rec)
    sim.run(progress=False)
    body = sim.scene.bodies[0]
    assert body.count == 3 * 30 and sim.scene.n_moving == body.count
    for t, h in rec.states:
        lift = 0.5 * 4.0 * max(t - 0.05, 0.0) ** 2
        m = h.kind == 2
        order = np.argsort(h.pid[m])
        pos = h.posm[m][order][:, :2]
        assert np.abs(pos - (body.ref + [0.0, lift])).max() < 1e-12, t     # exactly on its law
        assert np.allclose(h.velr[m][:, 1], 4.0 * max(t - 0.05, 0.0))
        f = h.kind == 0
        # no water through the gate: downstream of its front face only under its bottom edge
        if t <= 0.05:
            assert h.posm[f, 0].max() < 0.4 + 0.1 * dp, t
        past = f & (h.posm[:, 0] > 0.4)
        assert np.all(h.posm[past, 1] < lift + 1.0 * dp), (t, h.posm[past, :2])
    # and the water does go under it once it is up: the front has moved on
    t, h = rec.states[-1]
    assert h.posm[h.kind == 0, 0].max() > 0.4 + dp


class SkinWatch:
    """The largest displacement of a moving-body particle, since the last cell sort, at the
    start of a step that reuses the cell lists (what that step's force pass searches with)."""

    def __init__(self):
        self.ref = None
        self.at_start = None
        self.sorts = 0
        self.worst = 0.0
        self.fastest = 0.0

    @staticmethod
    def _moving(sim):
        h = sim.host_state()
        m = h.kind == 2
        return h.posm[m][np.argsort(h.pid[m])][:, :2].astype(float)

    def start(self, sim):
        pass

    def before_step(self, sim):
        self.at_start = self._moving(sim)
        self.fastest = max(self.fastest, sim.body_speed)

    def after_step(self, sim):
        if sim.stats.sorts > self.sorts:     # sorted at this step's start
            self.sorts = sim.stats.sorts
            self.ref = self.at_start
        elif self.ref is not None:
            self.worst = max(self.worst, float(np.sqrt(((self.at_start - self.ref) ** 2).sum(axis=1)).max()))

    def finish(self, sim):
        pass


def test_a_gate_faster_than_the_water_stays_within_the_cell_skin(single_thread):
    """A gate lifted at 60 m/s^2 out of still water moves faster than any fluid particle: the
    cell skin's drift counts the bodies' speed, so no gate particle has moved more than half the
    skin since the sort whose cell lists a step searches with (the fluid's |v|max alone let it
    move ~5x that: 12.9 mm against 2.7 mm)."""
    case = gate_case(dp=0.02, t_end=0.12, t_start=0.0)
    case = case.model_copy(update={
        "geometry": [case.geometry[0].model_copy(update={"motion": case.geometry[0].motion.model_copy(
            update={"acceleration": 60.0})})],
        "time": case.time.model_copy(update={"integrator": "verlet"})})
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    watch = SkinWatch()
    sim.callbacks.append(watch)
    sim.run(progress=False)
    assert watch.fastest > 5.0    # (60 m/s^2 until it has risen 0.4 m: 6.9 m/s)
    assert 0 < watch.worst <= 0.5 * sim.skin * (1 + 1e-9), (watch.worst, 0.5 * sim.skin)
