"""gsph.analysis recovers known answers from synthetic series."""

import math

import numpy as np
import pytest
import xarray as xr

import gsph.analysis as ga


def _series(H=0.1, T=2.0, offset=0.0, dt=0.02, duration=40.0, noise=0.0):
    t = np.arange(0.0, duration, dt)
    rng = np.random.default_rng(1)
    eta = offset + 0.5 * H * np.sin(2 * np.pi * t / T) + noise * rng.standard_normal(len(t))
    return xr.DataArray(eta, dims=("time",), coords={"elapsed_time": ("time", t)})


def test_hm0_of_a_sine():
    for H in (0.05, 0.2):
        eta = _series(H=H)
        # for a sine of height H: m0 = var = H^2 / 8, Hm0 = 4 sqrt(m0) = sqrt(2) H
        assert float(ga.hm0(eta)) == pytest.approx(math.sqrt(2) * H, rel=1e-6)
        assert float(eta.gsph.hm0()) == pytest.approx(math.sqrt(2) * H, rel=1e-6)
    S = ga.spectrum(_series())
    df = float(S.wave_frequency[1] - S.wave_frequency[0])
    assert float(S.sum()) * df == pytest.approx(0.1**2 / 8, rel=1e-6)
    assert float(ga.peak_period(_series(T=2.5, duration=50.0))) == pytest.approx(2.5, rel=1e-6)


def test_zero_crossing_heights_and_periods():
    eta = _series(H=0.12, T=1.6, dt=0.01, duration=32.0, offset=0.03)
    waves = ga.zero_crossing(eta)
    assert waves.sizes["wave"] >= 18
    np.testing.assert_allclose(waves["T"], 1.6, rtol=1e-3)
    np.testing.assert_allclose(waves["H"], 0.12, rtol=2e-3)
    assert ga.significant_height(eta) == pytest.approx(0.12, rel=2e-3)
    up = ga.zero_crossing(eta, kind="up")
    np.testing.assert_allclose(up["T"], 1.6, rtol=1e-3)


def test_setup_and_spin_up():
    eta = _series(H=0.1, T=2.0, offset=0.015, duration=40.0)
    # before spin-up a different level: excluded by the window
    t = eta.elapsed_time.values
    eta = eta.where(t >= 10.0, 0.2)
    assert float(ga.setup(eta, spin_up=10.0)) == pytest.approx(0.015, abs=1e-9)
    assert float(eta.gsph.setup(10.0)) == pytest.approx(0.015, abs=1e-9)
    assert float(ga.hm0(eta, spin_up=10.0)) == pytest.approx(math.sqrt(2) * 0.1, rel=1e-6)
    # gauge-file layout: (time, station), datetime time, dataset accessor
    times = np.datetime64("2000-01-01") + (np.arange(len(t)) * 20).astype("timedelta64[ms]")
    ds = xr.Dataset({"eta": (("time", "station"), np.stack([eta.values, eta.values - 0.01], 1))},
                    coords={"time": times, "station_name": ("station", ["A", "B"])})
    s = ds.gsph.setup(spin_up=10.0)
    np.testing.assert_allclose(s.values, [0.015, 0.005], atol=1e-9)
    np.testing.assert_allclose(ds.gsph.hm0(spin_up=10.0).values, math.sqrt(2) * 0.1, rtol=1e-6)
    assert float(ds.gsph.station("B").eta.isel(time=-1)) == pytest.approx(float(eta[-1]) - 0.01)


def test_runup_r2():
    # swash maxima 0.3, 0.4, ..., 1.2 m (one per 2 s, all above the mean level): R2% is near the top
    t = np.arange(0.0, 20.0, 0.01)
    peaks = 0.1 * (3 + np.floor(t / 2.0))
    r = xr.DataArray(peaks * np.maximum(np.sin(np.pi * t), 0.0) ** 2, dims=("time",),
                     coords={"elapsed_time": ("time", t)})
    r2 = float(ga.runup_r2(r))
    maxima = np.arange(3, 13) * 0.1  # one swash event per 2 s
    assert r2 == pytest.approx(np.quantile(maxima, 0.98), rel=1e-3)
    r_two = xr.concat([r, 0.5 * r], dim="station")
    np.testing.assert_allclose(ga.runup_r2(r_two.transpose("time", "station")).values, [r2, 0.5 * r2], rtol=1e-9)


def test_front_position():
    dp = 0.01
    x = np.concatenate([np.arange(0.0, 0.3, dp), [0.5]])  # a lone splash at 0.5 m
    ds = xr.Dataset({"x": (("time", "particle"), np.stack([x, x + 0.1])),
                     "kind": ("particle", np.zeros(len(x), np.int8))},
                    coords={"elapsed_time": ("time", [0.0, 0.1])}, attrs={"dp": dp})
    front = ga.front_position(ds)
    np.testing.assert_allclose(front.values, [0.29, 0.39])
    np.testing.assert_allclose(ds.gsph.front_position(max_gap=1.0).values, [0.5, 0.6])
