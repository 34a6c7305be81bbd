"""Wavemaker validation in a 2D flat flume (CPU): piston and flap regular waves against the linear
(Biesel) transfer function and the dispersion relation, a Goring solitary wave's amplitude and
celerity, and the scheme's own damping and dispersion of a progressive wave in a periodic flume.
See docs/scenes.md, "Wave generation accuracy", for the measurements behind the bounds.

The wave settings (flume, progressive_wave): h = 1.7 dp (at 1.3 dp the first harmonic loses
20-30 % a wavelength and runs fast), Fourtakas density diffusion (Molteni's lifts the surface
layer, and the gauges then read the waves lower and lower), alpha = 0.01, the paddle 4 dp thick.
The surface is the project's gauge (gsph.io.series.Lines: kernel fluid fraction on a vertical
line) at the threshold 0.5, which puts a still surface within 0.01 dp of the true level in 2D.
A regular wave's first harmonic (least squares over whole periods) at gauges from two depths
past the paddle (evanescent modes gone) is fitted by a damped incident wave and its reflection
(gsph.analysis.incident_reflected): a0 is the generated amplitude, mu the numerical damping along
the flume, k the wavenumber, kr the sponge's reflection. The long runs (1-4 minutes each on a
core) run only with GSPH_TEST_SLOW=1; test_piston_height_near_paddle and
test_progressive_wave_damping_and_dispersion are the cheap CI variants.
"""

import math
import os

import numpy as np
import pytest

from gsph import backend as backends
from gsph.analysis.waves import crest_times, harmonic, incident_reflected
from gsph.case import case_from_dict
from gsph.scene.motion import biesel_flap, biesel_piston, stokes_wavenumber, wavenumber
from gsph.simulation import Simulation

SLOW = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long physics validation (set GSPH_TEST_SLOW=1)")
G = 9.81


@pytest.fixture(scope="module", autouse=True)
def single_thread():
    import numba

    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)


class LineGauges:
    """Surface elevation above `depth` at each x (the project's gauge lines, threshold 0.5)."""

    def __init__(self, xs, depth, every=4, threshold=0.5):
        self.xs, self.depth, self.every, self.threshold = list(xs), depth, every, threshold
        self.t, self.eta = [], []

    def start(self, sim):
        from gsph.io.series import Lines

        self.lines = Lines(sim, [(x,) for x in self.xs], [(0.0, 2.0 * self.depth)] * len(self.xs))

    def after_step(self, sim):
        from gsph.io.sampling import surface_crossing

        if sim.step % self.every:
            return
        phi = self.lines.sampler.sums(sim)[:, 0]
        self.t.append(sim.t)
        self.eta.append([surface_crossing(phi[sl], z, self.threshold)[0] - self.depth
                         for sl, z in zip(self.lines.slices, self.lines.z)])

    def finish(self, sim):
        self.t, self.eta = np.array(self.t), np.array(self.eta)


H_OVER_DP = 1.7   # the wave cases' smoothing length (docs/scenes.md): at 1.3 the first harmonic loses 20-30 % a wavelength
# and the wave cases' density diffusion is fourtakas: molteni lifts the surface layer (the gauges then read the waves
# lower and lower with time)


def flume(motion, depth, length, dp, t_end, damping=None, c0=12.0, alpha=0.01, h_over_dp=H_OVER_DP, **physics):
    th = math.ceil(2 * h_over_dp - 1e-9) * dp      # the paddle fills the kernel support
    data = {"schema_version": 1, "case": {"name": "flume"}, "domain": {"dim": 2},
            "tank": {"lo": [-th, 0.0], "hi": [length, 2.0 * depth]},
            "fluid": [{"lo": [0.0, 0.0], "hi": [length, depth]}],
            "geometry": [{"name": "paddle", "shape": "box", "fill": "solid", "layers": "full",
                          "lo": [-th, 0.0], "hi": [0.0, 1.8 * depth], "motion": motion}],
            "damping": [damping] if damping else [],
            "sph": {"dp": dp, "h_over_dp": h_over_dp}, "time": {"t_end": t_end},
            "physics": {"precision": "double", "diffusion": "fourtakas", "alpha": alpha, "c0": c0, **physics}}
    return case_from_dict(data)


def regular_run(kind, kh, d=0.25, H=0.05, n=8, length=4.0, sponge=1.5, x_last=2.0, periods=3):
    """Run a regular-wave flume; returns (fit of incident_reflected, H, k_linear, gauge x, amplitudes)."""
    omega = math.sqrt(G * kh / d * math.tanh(kh))
    T = 2 * math.pi / omega
    k = wavenumber(omega, d)
    if kind == "piston":
        motion = {"type": "piston_regular", "stroke": H / biesel_piston(kh), "period": T, "ramp": T}
    else:
        motion = {"type": "flap_regular", "stroke": H / biesel_flap(kh), "period": T, "ramp": T,
                  "hinge": [0.0, 0.0], "depth": d}
    cg = 0.5 * omega / k * (1 + 2 * kh / math.sinh(2 * kh))
    t0 = T + x_last / cg + 2 * T       # ramp, travel to the last gauge, two periods to settle
    t1 = t0 + periods * T
    case = flume(motion, d, length, d / n, t1 + 1e-6,
                 {"axis": "x", "start": length - sponge, "end": length, "strength": 3 * omega})
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    xs = np.arange(2 * d, x_last + 1e-9, 0.1)
    gauges = LineGauges(xs, d)
    sim.callbacks.append(gauges)
    sim.run(progress=False)
    amps = np.array([harmonic(gauges.t, gauges.eta[:, j], omega, t0, t1) for j in range(len(xs))])
    fit = incident_reflected(xs, amps, k, k_range=0.15, mu_max=k / math.pi, n=151, n_mu=101)
    print(f"\n{kind} kh = {kh}: a0 / Biesel {fit['a0'] / (0.5 * H):.3f}, k / k_linear {fit['k'] / k:.4f}, "
          f"k / k_Stokes {fit['k'] / stokes_wavenumber(omega, d, float(np.mean(np.abs(amps)))):.4f}, mu L {fit['mu'] * 2 * math.pi / k:.3f}, "
          f"K_r {fit['kr']:.3f}, along {np.round(np.abs(amps) / (0.5 * H), 3).tolist()}")
    return fit, H, k, xs, amps


_RUNS = {}


def cached(kind, kh):
    if (kind, kh) not in _RUNS:
        _RUNS[kind, kh] = regular_run(kind, kh)
    return _RUNS[kind, kh]


@SLOW
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["piston", "flap"])
def test_generated_height_against_biesel(kind):
    """Issue 5 (within 8 %) and issue 9 (within 5 %): the generated wave height against Biesel's
    transfer function (kh = 1, H/d = 0.2, d/8): a0, the incident first harmonic extrapolated back
    to the paddle along the flume over three periods; and the sponge reflects under 10 %."""
    fit, H, k, xs, amps = cached(kind, 1.0)
    assert abs(fit["a0"] / (0.5 * H) - 1) < 0.05, (kind, fit, np.abs(amps) / (0.5 * H))
    assert fit["kr"] < 0.10, (kind, fit)


@SLOW
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["piston", "flap"])
def test_wavelength_against_dispersion(kind):
    """Issue 9: wavelength within 2 % of the dispersion relation: Stokes' amplitude dispersion at
    the mean measured amplitude (H/d = 0.2, ka = 0.1: 1.4 % longer than linear theory), and
    within 3 % of linear theory."""
    fit, H, k, xs, amps = cached(kind, 1.0)
    omega = math.sqrt(G * 4.0 * math.tanh(1.0))
    ks = stokes_wavenumber(omega, 0.25, float(np.mean(np.abs(amps))))   # at the mean measured amplitude
    assert abs(fit["k"] / ks - 1) < 0.02, (kind, fit, ks)
    assert abs(fit["k"] / k - 1) < 0.03, (kind, fit, k)


@SLOW
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["piston", "flap"])
def test_height_along_flume(kind):
    """Issue 5: the wave keeps its height along the flume (2 to 8 depths from the paddle, one
    wavelength): the numerical damping under 0.1 e-fold per wavelength (0.2-0.3 at h = 1.3 dp,
    0.06 measured), the mean first harmonic of the 16 gauges within 10 % of Biesel and every one
    within 15 % (at d/8, H/dp = 1.6, the last gauges read 0.89 of Biesel: 5 % is for finer runs,
    docs/validation.md)."""
    fit, H, k, xs, amps = cached(kind, 1.0)
    ratio = np.abs(amps) / (0.5 * H)
    assert fit["mu"] * 2 * math.pi / k < 0.1, (kind, fit)
    assert abs(np.mean(ratio) - 1) < 0.10, (kind, fit, ratio)
    assert np.all(np.abs(ratio - 1) < 0.15), (kind, fit, ratio)


def progressive_wave(n, h_over_dp=H_OVER_DP, kh=1.0, d=0.25, H=0.05, periods=2.0, **physics):
    """A linear progressive wave (Airy: particle displacements, velocities and pressures at t = 0)
    in a periodic flume one wavelength long over a bed of boundary particles: no paddle, no
    sponge. Returns (times, complex amplitude of the wave's Fourier mode along the flume, omega)
    from 16 gauge lines spread over the wavelength."""
    from gsph.io.sampling import surface_crossing
    from gsph.io.series import Lines
    from gsph.physics.eos import tait_B

    k = kh / d
    omega = math.sqrt(G * k * math.tanh(kh))
    L = 2 * math.pi / k
    dp = L / round(L / (d / n))                     # a whole number of particles along the period
    th = math.ceil(2 * h_over_dp - 1e-9) * dp
    ph = {"precision": "double", "diffusion": "fourtakas", "alpha": 0.01, "c0": 12.0, **physics}
    case = case_from_dict({
        "schema_version": 1, "case": {"name": "progressive"},
        "domain": {"dim": 2, "lo": [0.0, -th], "hi": [L, 2.0 * d], "periodic": ["x"]},
        "fluid": [{"lo": [0.0, 0.0], "hi": [L, d]}],
        # the bed just below z = 0, so that the first fluid row (dp/2) is kept
        "geometry": [{"name": "bed", "shape": "box", "fill": "solid", "layers": "full",
                      "lo": [0.0, -th - 0.01 * dp], "hi": [L, -0.01 * dp]}],
        "sph": {"dp": dp, "h_over_dp": h_over_dp}, "time": {"t_end": periods * 2 * math.pi / omega},
        "physics": ph})
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    s, nn = sim.ws.state, sim.ws.n
    fl = np.asarray(s.kind[:nn]) == 0
    x0, z0 = s.posm[:nn, 0][fl], s.posm[:nn, 1][fl]
    a, sh = 0.5 * H, math.sinh(kh)
    xn = np.mod(x0 - a * np.cosh(k * z0) / sh * np.sin(k * x0), L)
    zn = z0 + a * np.sinh(k * z0) / sh * np.cos(k * x0)
    p = 1000.0 * G * (d - zn + a * np.cosh(k * zn) / math.cosh(kh) * np.cos(k * xn))
    rho = 1000.0 * (1 + np.maximum(p, 0.0) / tait_B(1000.0, sim.c0, 7.0)) ** (1 / 7)
    for col, v in ((0, xn), (1, zn)):
        s.posm[:nn, col][fl] = v
    for col, v in ((0, a * omega * np.cosh(k * z0) / sh * np.cos(k * x0)),
                   (1, a * omega * np.sinh(k * z0) / sh * np.sin(k * x0)), (3, rho)):
        s.velr[:nn, col][fl] = v
    xs = (np.arange(16) + 0.5) * L / 16
    t, A = [], []

    class Record:
        def start(self, sim):
            self.lines = Lines(sim, [(x,) for x in xs], [(0.0, 2.0 * d)] * len(xs))

        def after_step(self, sim):
            if sim.step % 4:
                return
            phi = self.lines.sampler.sums(sim)[:, 0]
            eta = np.array([surface_crossing(phi[sl], z, 0.5)[0] - d for sl, z in zip(self.lines.slices, self.lines.z)])
            t.append(sim.t)
            A.append(2 * np.mean(eta * np.exp(1j * k * xs)))

        def finish(self, sim):
            pass

    sim.callbacks.append(Record())
    sim.run(progress=False)
    return np.array(t), np.array(A), omega


def test_progressive_wave_damping_and_dispersion():
    """The scheme's own damping and dispersion, without paddle or sponge: a linear wave (kh = 1,
    H/d = 0.2, d/8, h = 1.7 dp) in a periodic flume for two periods. It loses ~4 % of its height
    a period and its frequency is Stokes' (1.1 % above linear at ka = 0.1) within 1 %. At
    GPUSPH's h = 1.3 dp the same wave loses 18 % a period and runs 6 % fast (docs/scenes.md)."""
    t, A, omega = progressive_wave(8)
    T = 2 * math.pi / omega
    m = t > 0.5 * T
    decay = -np.polyfit(t[m], np.log(np.abs(A[m])), 1)[0] * T          # e-folds per period
    om = abs(np.polyfit(t[m], np.unwrap(np.angle(A[m])), 1)[0])
    stokes = 1 + 0.5 * (4.0 * 0.025) ** 2 * 2.2383                     # omega / omega_linear (Stokes, kh = 1)
    assert decay < 0.07, decay
    assert abs(om / omega / stokes - 1) < 0.01, (om / omega, stokes)


def test_piston_height_near_paddle():
    """CI variant of the generated height (issue 5: within 8 % of Biesel): piston, kh = 1, d/8 in
    a 2.2 m flume (sponge from 1.1 m, 0.7 wavelength: reflects ~6 %); the incident first harmonic
    a0 from ten gauges 2 to 3.8 depths from the paddle (measured 0.97 of Biesel)."""
    d, kh, H = 0.25, 1.0, 0.05
    omega = math.sqrt(G * kh / d * math.tanh(kh))
    T = 2 * math.pi / omega
    k = wavenumber(omega, d)
    xs = np.arange(0.5, 0.951, 0.05)
    t0 = T + 0.95 / 1.06 + 2 * T
    t1 = t0 + 2 * T
    case = flume({"type": "piston_regular", "stroke": H / biesel_piston(kh), "period": T, "ramp": T},
                 d, 2.2, d / 8, t1 + 1e-6, {"axis": "x", "start": 1.1, "end": 2.2, "strength": 3 * omega})
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    gauges = LineGauges(xs, d)
    sim.callbacks.append(gauges)
    sim.run(progress=False)
    amps = np.array([harmonic(gauges.t, gauges.eta[:, j], omega, t0, t1) for j in range(len(xs))])
    fit = incident_reflected(xs, amps, k, k_range=0.15, mu_max=k / math.pi, n=151, n_mu=101)
    assert abs(fit["a0"] / (0.5 * H) - 1) < 0.08, (fit, np.abs(amps) / (0.5 * H))
    assert fit["kr"] < 0.15, fit


@SLOW
@pytest.mark.slow
def test_goring_solitary_wave():
    """Issue 5: a Goring solitary wave (A/d = 0.3, d/8): crest height within 8 % of A (mean of
    11 gauges 2.5 to 15 depths from the paddle; 1.07 A at 2.5-3.75 depths while it forms, then
    0.91-0.97 A: the wave keeps its height, where at h = 1.3 dp with Molteni diffusion it fell to
    0.7 A at 14 depths), celerity within 5 % of sqrt(g (d + A)) from the crest times of the 7
    gauges 1.5-3 m (7.5-15 depths: the crest of the forming wave runs 20-30 % fast over the first
    5 depths, and a fit through those reads 1.06), 1 m clear of the end wall (a gauge near it sees
    the reflection)."""
    d, A = 0.2, 0.06
    case = flume({"type": "piston_solitary", "amplitude": A, "depth": d}, d, 4.0, d / 8, 3.5, c0=15.0)
    sim = Simulation(case, backend=backends.CPU(), write_output=False, log=lambda m: None)
    xs = np.arange(0.5, 3.01, 0.25)
    gauges = LineGauges(xs, d)
    sim.callbacks.append(gauges)
    sim.run(progress=False)
    tc, a = crest_times(gauges.t, gauges.eta)
    far = xs >= 1.5 - 1e-9
    c = np.polyfit(tc[far], xs[far], 1)[0]
    assert abs(np.mean(a) / A - 1) < 0.08, a / A
    assert np.min(a[far]) > 0.85 * A, a / A
    assert abs(c / math.sqrt(G * (d + A)) - 1) < 0.05, (c, a / A)
