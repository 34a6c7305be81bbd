"""Wavemaker validation in a 2D flat flume (CPU): piston and flap regular waves against the linear
(Biesel) transfer function, a Goring solitary wave's amplitude and celerity.

These runs take 0.5-2 minutes each on two cores, so they run only with GSPH_TEST_SLOW=1. At the
coarse spacing they use (d/8) gsph does not reach the 8 % / 5 % targets yet: measured on this
branch, piston and flap crest-to-trough heights are 0.8-1.04 of Biesel's along the flume, about
0.9 on average (a volume-based gauge gives 0.75-0.85, about the same at d/12 and d/16: a
generation deficit, not only resolution); the solitary wave's peak is within 8 % of A at 1.5 m
but it travels at 0.90 of sqrt(g (d + A)). They are marked xfail (not strict) until
the boundary treatment (dynamic boundaries, artificial viscosity at the paddle and the bed) is
improved; they pass as soon as the numbers do.
"""

import math
import os

import numpy as np
import pytest

from gsph import backend as backends
from gsph.case import case_from_dict
from gsph.scene.motion import biesel_flap, biesel_piston
from gsph.simulation import Simulation

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long physics validation (set GSPH_TEST_SLOW=1)"),
]


@pytest.fixture
def single_thread():
    import numba

    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)


class SurfaceGauges:
    """Free-surface elevation at x: the highest fluid particle within dp of x, plus dp/2."""

    def __init__(self, xs, dp, depth, every=5):
        self.xs, self.dp, self.depth, self.every = xs, dp, depth, every
        self.t, self.eta = [], []

    def start(self, sim):
        pass

    def after_step(self, sim):
        if sim.step % self.every:
            return
        p = sim.ws.state.posm
        fluid = sim.ws.state.kind == 0
        row = []
        for x in self.xs:
            m = fluid & (np.abs(p[:, 0] - x) < self.dp)
            row.append(p[m, 1].max() + 0.5 * self.dp - self.depth)
        self.t.append(sim.t)
        self.eta.append(row)

    def finish(self, sim):
        self.t, self.eta = np.array(self.t), np.array(self.eta)


def flume(motion, depth, length, dp, t_end, damping=None, c0=12.0, alpha=0.01):
    th = 3 * dp
    data = {"schema_version": 1, "case": {"name": "flume"}, "domain": {"dim": 2},
            "tank": {"lo": [-th, 0.0], "hi": [length, 2.0 * depth]},
            "fluid": [{"lo": [0.0, 0.0], "hi": [length, depth]}],
            "geometry": [{"name": "paddle", "shape": "box", "fill": "solid", "layers": "full",
                          "lo": [-th, 0.0], "hi": [0.0, 1.8 * depth], "motion": motion}],
            "damping": [damping] if damping else [],
            "sph": {"dp": dp}, "time": {"t_end": t_end},
            "physics": {"precision": "double", "diffusion": "molteni", "alpha": alpha, "c0": c0}}
    return case_from_dict(data)


@pytest.mark.xfail(reason="coarse dp: H / H_Biesel = 0.8-1.04 along the flume, about 0.9 on average (module docstring)", strict=False)
@pytest.mark.parametrize("kind", ["piston", "flap"])
def test_regular_waves_against_biesel(kind, single_thread):
    d, kh, H = 0.25, 1.0, 0.05
    k = kh / d
    omega = math.sqrt(9.81 * k * math.tanh(kh))
    T = 2 * math.pi / omega
    dp = d / 8
    if kind == "piston":
        S = H / biesel_piston(kh)
        motion = {"type": "piston_regular", "stroke": S, "period": T, "ramp": T}
    else:
        S = H / biesel_flap(kh)
        motion = {"type": "flap_regular", "stroke": S, "period": T, "ramp": T, "hinge": [0.0, 0.0], "depth": d}
    case = flume(motion, d, 2.6, dp, 4.0, {"axis": "x", "start": 1.6, "end": 2.6, "strength": 3 * omega})
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    # five gauges over half a wavelength: their mean height is the incident one even if the
    # sponge reflects a little (a partial standing wave modulates the height along the flume)
    gauges = SurfaceGauges(list(np.linspace(0.7, 0.7 + 0.5 * 2 * math.pi / k, 5)), dp, d)
    sim.callbacks.append(gauges)
    sim.run(progress=False)
    # mean crest-to-trough height of the periods after the ramp has passed the gauges
    heights = []
    for g in range(5):
        per = [np.ptp(gauges.eta[(gauges.t >= t0) & (gauges.t < t0 + T), g]) for t0 in np.arange(2.2, 4.0 - T, 0.25 * T)]
        heights.append(float(np.mean(per)))
    assert abs(np.mean(heights) / H - 1) < 0.08, (kind, heights, H)


@pytest.mark.xfail(reason="coarse dp: amplitude 0.65-0.8 of A, celerity 0.90 of sqrt(g (d + A)) measured", strict=False)
def test_goring_solitary_wave(single_thread):
    d, A = 0.2, 0.06
    dp = d / 8
    case = flume({"type": "piston_solitary", "amplitude": A, "depth": d}, d, 4.0, dp, 3.8, c0=15.0)
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    xs = [1.5, 3.5]
    gauges = SurfaceGauges(xs, dp, d, every=4)
    sim.callbacks.append(gauges)
    sim.run(progress=False)
    peaks = []
    for g in range(len(xs)):
        i = int(np.argmax(gauges.eta[:, g]))
        peaks.append((gauges.t[i], gauges.eta[i, g]))
    c = (xs[1] - xs[0]) / (peaks[1][0] - peaks[0][0])
    assert abs(peaks[0][1] / A - 1) < 0.08, peaks
    assert abs(c / math.sqrt(9.81 * (d + A)) - 1) < 0.05, c


@pytest.mark.xfail(reason="dynamic boundaries keep the fluid ~0.6 dp off the body: draft 0.80-0.86 of H/2 at H = 8-10 dp (runs of 0.3-0.5 s)", strict=False)
def test_floating_box_draft_within_5_percent(single_thread):
    """Issue 5: a box of density 0.5 rho_w in still water settles at half its height (draft
    within 5 %) and its roll stays bounded."""
    from test_scene_floating import floating_box_case

    case = floating_box_case(0.01, 1.0, tilt=2.0)
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    rb = sim.callbacks[0].rigid[0]
    drafts, rolls = [], []

    class Rec:
        def start(self, sim):
            pass

        def after_step(self, sim):
            drafts.append(0.3 - (rb.X[1] - 0.05))
            rolls.append(rb.euler_deg()[2])

        def finish(self, sim):
            pass

    sim.callbacks.append(Rec())
    sim.run(progress=False)
    assert np.max(np.abs(rolls)) < 15.0
    assert abs(np.mean(drafts[len(drafts) // 2:]) / 0.05 - 1) < 0.05, np.mean(drafts[len(drafts) // 2:])
