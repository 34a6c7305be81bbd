"""`gsph plot`: PNG pictures of gsph output (matplotlib, Agg backend: no display needed).

    gsph plot out/case                        particles (last snapshot, by speed), gauges, set-up
    gsph plot out/case/particles/particles_000010.nc --color p -o p.png
    gsph plot out/case/gauges.nc              eta of every gauge against time
    gsph plot out/case/mean.nc                set-up profile (or transect.nc: its time mean)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

COLORS = ("speed", "p", "rho")


def add_parser(sub):
    p = sub.add_parser("plot", help="PNG pictures of particles, gauge series or the set-up profile")
    p.add_argument("path", help="an output directory, or one particles_*.nc, gauges.nc, probes.nc, transect.nc or mean.nc")
    p.add_argument("--color", choices=COLORS, default="speed", help="particle colouring (default speed)")
    p.add_argument("--spin-up", type=float, default=None, help="start of the set-up average for transect.nc, s")
    p.add_argument("-o", "--output", default=None,
                   help="PNG file (one input file) or folder (a directory; default DIR/plots)")
    p.add_argument("--dpi", type=int, default=120)
    return p


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _names(ds):
    return [n.decode() if isinstance(n, bytes) else str(n) for n in ds["station_name"].values]


def plot_particles(path, out, color="speed", dpi=120) -> Path:
    import xarray as xr

    plt = _mpl()
    ds = xr.open_dataset(path)
    dim = int(ds.attrs.get("dimensions", 2))
    t = float(ds["elapsed_time"].values[0])
    x = ds["x"].values[0]
    vert = "y" if dim == 2 else "z"
    z = ds[vert].values[0]
    if color == "speed":
        comps = ["u", "v"] + (["w"] if dim == 3 else [])
        c = np.sqrt(sum(ds[k].values[0].astype(float) ** 2 for k in comps))
        label = "speed (m/s)"
    elif color == "p":
        c = ds["p"].values[0]
        label = "pressure (Pa)"
    else:
        c = ds["rho"].values[0]
        label = "density (kg/m3)"
    kind = ds["kind"].values
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=dpi)
    size = float(np.clip(4e4 / max(len(x), 1), 0.5, 30.0))  # markers that about tile the picture
    ax.scatter(x[kind != 0], z[kind != 0], s=size, c="0.55", marker="s", linewidths=0, label="boundary")
    sc = ax.scatter(x[kind == 0], z[kind == 0], s=size, c=c[kind == 0], cmap="viridis", linewidths=0)
    fig.colorbar(sc, ax=ax, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel(f"{vert} (m)")
    ax.set_title(f"{ds.attrs.get('case_name', '')}  t = {t:.4f} s")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return Path(out)


def plot_series(path, out, dpi=120) -> Path:
    """gauges.nc (eta), probes.nc (p), runup.nc (runup) or overtopping.nc (volume) per station."""
    import xarray as xr

    plt = _mpl()
    ds = xr.open_dataset(path)
    var = next(v for v in ("eta", "runup", "overtopping_volume", "p") if v in ds)
    t = ds["elapsed_time"].values
    fig, ax = plt.subplots(figsize=(8, 4), dpi=dpi)
    for k, name in enumerate(_names(ds)):
        ax.plot(t, ds[var].isel(station=k).values, lw=1, label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{ds[var].attrs.get('long_name', var)} ({ds[var].attrs.get('units', '')})")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    ax.set_title(f"{ds.attrs.get('case_name', '')}: {Path(path).name}")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return Path(out)


def plot_setup(path, out, spin_up=None, dpi=120) -> Path:
    """Set-up profile: eta_mean(x) of mean.nc, or the time mean of transect.nc after spin_up."""
    import xarray as xr

    from .waves import setup

    plt = _mpl()
    ds = xr.open_dataset(path)
    if "eta_mean" in ds:
        prof = ds["eta_mean"].isel(time=0)
        hm = ds["hm0"].isel(time=0)
    else:
        prof = setup(ds["eta"], spin_up)
        hm = None
    fig, ax = plt.subplots(figsize=(8, 4), dpi=dpi)
    ax.plot(prof["x"].values, prof.values, "o-", ms=3, label="set-up (mean eta)")
    if hm is not None:
        ax.plot(hm["x"].values, hm.values, "s--", ms=3, label="Hm0")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("m")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return Path(out)


def plot_path(path, output=None, color="speed", spin_up=None, dpi=120) -> list[Path]:
    path = Path(path)
    if path.is_dir():
        outdir = Path(output) if output else path / "plots"
        outdir.mkdir(parents=True, exist_ok=True)
        made = []
        snaps = sorted((path / "particles").glob("particles_[0-9]*.nc"))
        if snaps:
            made.append(plot_particles(snaps[-1], outdir / f"{snaps[-1].stem}_{color}.png", color, dpi))
        for name in ("gauges", "probes", "runup", "overtopping"):
            if (path / f"{name}.nc").exists():
                made.append(plot_series(path / f"{name}.nc", outdir / f"{name}.png", dpi))
        if (path / "mean.nc").exists() and "x" in _dims(path / "mean.nc"):
            made.append(plot_setup(path / "mean.nc", outdir / "setup.png", dpi=dpi))
        elif (path / "transect.nc").exists():
            made.append(plot_setup(path / "transect.nc", outdir / "setup.png", spin_up, dpi))
        return made
    out = Path(output) if output else path.with_suffix(".png")
    stem = path.name
    if stem.startswith("particles"):
        return [plot_particles(path, out, color, dpi)]
    if stem in ("mean.nc", "transect.nc"):
        return [plot_setup(path, out, spin_up, dpi)]
    return [plot_series(path, out, dpi)]


def _dims(path):
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return set(ds.dims)


def main(args) -> int:
    try:
        made = plot_path(args.path, args.output, args.color, args.spin_up, args.dpi)
    except (OSError, KeyError, ValueError, StopIteration) as exc:
        print(f"gsph: error: plot {args.path}: {exc}", file=sys.stderr)
        return 2
    if not made:
        print(f"gsph: error: plot {args.path}: nothing to plot there", file=sys.stderr)
        return 2
    for p in made:
        print(f"gsph: wrote {p}")
    return 0
