"""Wave and flow analysis of gsph output (xarray in, xarray or numbers out).

Conventions: `eta` is the free-surface elevation above the still-water level (gauges.nc,
transect.nc), on a `time` dimension; times are taken from the `elapsed_time` coordinate when
there is one (seconds since the start of the run), else from `time` (datetime or seconds).

    setup(eta, spin_up)           mean water level after spin-up (wave set-up, negative: set-down)
    spectrum(eta, spin_up)        one-sided variance density S(f), m2 Hz-1, on `wave_frequency`
    hm0(eta, spin_up)             spectral significant height 4 sqrt(m0); a sine of height H: sqrt(2) H
    peak_period(eta, spin_up)     1 / frequency of the spectral peak
    zero_crossing(eta, spin_up)   individual waves (zero down-crossing): heights H and periods T
    significant_height(eta)       H1/3 of the zero-crossing waves
    runup_r2(runup)               R2%: the run-up exceeded by 2 % of the run-up maxima
    front_position(particles)     dam-break surge front: largest x of the connected fluid
"""

from __future__ import annotations

import numpy as np
import xarray as xr


def seconds(da, dim: str = "time") -> np.ndarray:
    """The times of `da` along `dim` in seconds (elapsed_time, datetime from the first, or numbers)."""
    if "elapsed_time" in da.coords and dim in da["elapsed_time"].dims:
        return np.asarray(da["elapsed_time"].values, float)
    t = da[dim].values if dim in da.coords else np.arange(da.sizes[dim], dtype=float)
    if np.issubdtype(np.asarray(t).dtype, np.datetime64):
        return (t - t[0]) / np.timedelta64(1, "s")
    return np.asarray(t, float)


def _window(eta, spin_up, dim):
    if spin_up is None:
        return eta
    t = seconds(eta, dim)
    return eta.isel({dim: np.nonzero(t >= spin_up - 1e-12)[0]})


def _as_da(x, dim="time"):
    if isinstance(x, xr.DataArray):
        return x
    return xr.DataArray(np.asarray(x, float), dims=(dim,))


def setup(eta, spin_up=None, dim: str = "time"):
    """Mean of eta over t >= spin_up (the wave set-up where positive, set-down where negative).
    Works on gauges (time, station), transect (time, x) or a plain series."""
    eta = _window(_as_da(eta, dim), spin_up, dim)
    out = eta.mean(dim, skipna=True)
    out.attrs = {"long_name": "wave set-up (mean free-surface elevation above the still-water level)", "units": "m"}
    return out


def _uniform(da, dim):
    """The series resampled on a uniform time grid (gauge files are uniform already)."""
    t = seconds(da, dim)
    if len(t) < 2:
        raise ValueError(f"need at least two samples along {dim!r}, got {len(t)}")
    dt = np.median(np.diff(t))
    if np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        return da.transpose(dim, ...).values, dt
    tu = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
    vals = np.apply_along_axis(lambda y: np.interp(tu, t, y), 0, da.transpose(dim, ...).values)
    return vals, dt


def spectrum(eta, spin_up=None, dim: str = "time"):
    """One-sided variance density S(f) (periodogram of the de-meaned series, no window), so that
    sum S df = variance: m2 Hz-1 on `wave_frequency` (Hz)."""
    eta = _window(_as_da(eta, dim), spin_up, dim)
    vals, dt = _uniform(eta, dim)
    vals = np.where(np.isfinite(vals), vals, np.nan)
    vals = vals - np.nanmean(vals, axis=0)
    vals = np.nan_to_num(vals)
    n = vals.shape[0]
    X = np.fft.rfft(vals, axis=0)
    f = np.fft.rfftfreq(n, dt)
    df = 1.0 / (n * dt)
    power = (np.abs(X) ** 2) / (n * n)
    power[1:] *= 2.0
    if n % 2 == 0:
        power[-1] /= 2.0  # the Nyquist term appears once
    S = power / df
    other = [d for d in eta.transpose(dim, ...).dims if d != dim]
    coords = {k: v for k, v in eta.coords.items() if dim not in v.dims}
    out = xr.DataArray(S, dims=("wave_frequency", *other), coords={"wave_frequency": f, **coords})
    out["wave_frequency"].attrs = {"standard_name": "wave_frequency", "units": "Hz"}
    out.attrs = {"standard_name": "sea_surface_wave_variance_spectral_density", "units": "m2 s"}
    return out


def hm0(eta, spin_up=None, dim: str = "time", fmin: float = 0.0, fmax: float | None = None):
    """Spectral significant wave height 4 sqrt(m0), m0 = integral of S(f) over (fmin, fmax]."""
    S = spectrum(eta, spin_up, dim)
    f = S["wave_frequency"]
    band = (f > fmin) & (f <= (np.inf if fmax is None else fmax))
    df = float(f[1] - f[0]) if f.size > 1 else 0.0
    m0 = (S.where(band, 0.0)).sum("wave_frequency") * df
    out = 4.0 * np.sqrt(m0)
    out.attrs = {"standard_name": "sea_surface_wave_significant_height", "units": "m",
                 "long_name": "spectral significant wave height Hm0 = 4 sqrt(m0)"}
    return out


def peak_period(eta, spin_up=None, dim: str = "time"):
    S = spectrum(eta, spin_up, dim)
    fp = S["wave_frequency"].isel(wave_frequency=S.isel(wave_frequency=slice(1, None)).argmax("wave_frequency") + 1)
    out = 1.0 / fp
    out.attrs = {"standard_name": "sea_surface_wave_period_at_variance_spectral_density_maximum", "units": "s"}
    return out.drop_vars("wave_frequency", errors="ignore")


def zero_crossing(eta, spin_up=None, dim: str = "time", kind: str = "down"):
    """Individual waves of one series by zero down-crossing (kind='down') or up-crossing
    analysis about the mean: a Dataset with H (crest to trough, m) and T (s) over `wave`.
    Crossing times are linearly interpolated."""
    eta = _window(_as_da(eta, dim), spin_up, dim)
    if eta.ndim != 1:
        raise ValueError(f"zero_crossing takes one series; select a station first (dims {eta.dims})")
    t = seconds(eta, dim)
    y = np.asarray(eta.values, float)
    ok = np.isfinite(y)
    t, y = t[ok], y[ok] - np.mean(y[ok])
    if kind == "down":
        idx = np.nonzero((y[:-1] > 0) & (y[1:] <= 0))[0]
    elif kind == "up":
        idx = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    else:
        raise ValueError(f"kind {kind!r}: allowed 'down', 'up'")
    tc = t[idx] + (t[idx + 1] - t[idx]) * y[idx] / (y[idx] - y[idx + 1])
    H, T = [], []
    for a, b, ta, tb in zip(idx[:-1], idx[1:], tc[:-1], tc[1:]):
        seg = y[a + 1:b + 1]
        H.append(seg.max() - seg.min())
        T.append(tb - ta)
    ds = xr.Dataset({"H": ("wave", np.asarray(H)), "T": ("wave", np.asarray(T))})
    ds["H"].attrs = {"long_name": "zero-crossing wave height", "units": "m"}
    ds["T"].attrs = {"long_name": "zero-crossing wave period", "units": "s"}
    return ds


def significant_height(eta, spin_up=None, dim: str = "time"):
    """H1/3: the mean of the highest third of the zero-crossing waves."""
    H = np.sort(zero_crossing(eta, spin_up, dim)["H"].values)[::-1]
    if len(H) == 0:
        return np.nan
    return float(np.mean(H[: max(1, len(H) // 3)]))


def runup_r2(runup, spin_up=None, dim: str = "time"):
    """R2%: the 98th percentile of the individual run-up maxima (one per swash event: from an
    up-crossing of the mean run-up level to the next down-crossing)."""
    r = _window(_as_da(runup, dim), spin_up, dim)
    if r.ndim == 2:
        other = next(d for d in r.dims if d != dim)
        return xr.concat([runup_r2(r.isel({other: k}), None, dim) for k in range(r.sizes[other])], dim=other)
    y = np.asarray(r.values, float)
    y = y[np.isfinite(y)]
    if len(y) == 0:
        return xr.DataArray(np.nan)
    m = y.mean()
    up = np.nonzero((y[:-1] < m) & (y[1:] >= m))[0]
    down = np.nonzero((y[:-1] >= m) & (y[1:] < m))[0]
    maxima = []
    for a in up:  # one swash event: from an up-crossing of the mean to the next down-crossing
        after = down[down > a]
        if len(after):
            maxima.append(y[a:after[0] + 2].max())
    if not maxima:
        maxima = [y.max()]
    out = xr.DataArray(float(np.quantile(maxima, 0.98)))
    out.attrs = {"long_name": "run-up exceeded by 2 % of the run-up maxima (R2%)", "units": "m"}
    return out


def front_of(xs, max_gap: float) -> float:
    """The largest of the fluid coordinates xs reached from the smallest without a gap wider
    than max_gap (NaN when there is none)."""
    xs = np.sort(np.asarray(xs, float)[np.isfinite(xs)])
    if len(xs) == 0:
        return float("nan")
    gaps = np.nonzero(np.diff(xs) > max_gap)[0]
    return float(xs[gaps[0]] if len(gaps) else xs[-1])


def front_position(particles, axis: str = "x", max_gap: float | None = None):
    """Surge front of a dam break: for each time, the largest `axis` coordinate of the fluid
    particles (kind == 0) that is connected to the body of the fluid (gaps along the axis
    smaller than max_gap, default 2 dp from the file's attributes: lone splashes are ignored).
    `particles`: a particle Dataset (one snapshot or several stacked along time)."""
    ds = particles
    if max_gap is None:
        max_gap = 2.0 * float(ds.attrs.get("dp", 0.0)) or np.inf
    x = ds[axis]
    if "time" not in x.dims:
        x = x.expand_dims("time")
    kind = ds["kind"].values if "kind" in ds else np.zeros(x.shape[-1], np.int8)
    fronts = []
    for k in range(x.sizes["time"]):
        fronts.append(front_of(np.asarray(x.isel(time=k).values, float)[kind == 0], max_gap))
    coords = {"time": x["time"]} if "time" in x.coords else {}
    if "elapsed_time" in ds.coords or "elapsed_time" in ds:
        coords["elapsed_time"] = ("time", np.atleast_1d(ds["elapsed_time"].values))
    out = xr.DataArray(np.asarray(fronts), dims=("time",), coords=coords)
    out.attrs = {"long_name": f"surge front position along {axis}", "units": "m"}
    return out


@xr.register_dataarray_accessor("gsph")
class GsphArrayAccessor:
    """`eta.gsph.hm0()`, `.setup(spin_up)`, `.spectrum()`, `.peak_period()`, `.zero_crossing()`,
    `.significant_height()`, `.runup_r2()`, `.seconds()`."""

    def __init__(self, da):
        self._da = da

    def seconds(self, dim="time"):
        return seconds(self._da, dim)

    def setup(self, spin_up=None, dim="time"):
        return setup(self._da, spin_up, dim)

    def spectrum(self, spin_up=None, dim="time"):
        return spectrum(self._da, spin_up, dim)

    def hm0(self, spin_up=None, dim="time", **kw):
        return hm0(self._da, spin_up, dim, **kw)

    def peak_period(self, spin_up=None, dim="time"):
        return peak_period(self._da, spin_up, dim)

    def zero_crossing(self, spin_up=None, dim="time", kind="down"):
        return zero_crossing(self._da, spin_up, dim, kind)

    def significant_height(self, spin_up=None, dim="time"):
        return significant_height(self._da, spin_up, dim)

    def runup_r2(self, spin_up=None, dim="time"):
        return runup_r2(self._da, spin_up, dim)


@xr.register_dataset_accessor("gsph")
class GsphDatasetAccessor:
    """`gauges.gsph.setup(spin_up)` / `.hm0()` (of `eta`), `particles.gsph.front_position()`,
    `runup.gsph.r2()`, `gauges.gsph.station("WG01")`."""

    def __init__(self, ds):
        self._ds = ds

    def station(self, name):
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in self._ds["station_name"].values]
        return self._ds.isel(station=names.index(name))

    def setup(self, spin_up=None, var="eta"):
        return setup(self._ds[var], spin_up)

    def hm0(self, spin_up=None, var="eta"):
        return hm0(self._ds[var], spin_up)

    def r2(self, spin_up=None, var="runup"):
        return runup_r2(self._ds[var], spin_up)

    def front_position(self, axis="x", max_gap=None):
        return front_position(self._ds, axis, max_gap)
