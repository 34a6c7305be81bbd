"""Plots of a sweep: error against cost with the Pareto front marked."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def pareto(cost, error) -> np.ndarray:
    """Mask of the non-dominated runs (no other run is at most as costly and at most as wrong,
    and better in one); NaNs are never on the front."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    ok = np.isfinite(cost) & np.isfinite(error)
    front = np.zeros(len(cost), bool)
    for i in np.nonzero(ok)[0]:
        dominated = ok & (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        front[i] = not dominated.any()
    return front


def label(rec) -> str:
    return ", ".join(f"{k.split('.')[-1]}={v}" for k, v in rec["settings"].items())


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_error_cost(records, out: Path, reference=None, cost_key="compute_s", title=None, dpi=110):
    """Error against cost (log-log), the Pareto front joined; None when no run has both."""
    cost = np.array([float(r.get(cost_key, math.nan) or math.nan) for r in records])
    err = np.array([float(r.get("metrics", {}).get("error", math.nan)) for r in records])
    ok = np.isfinite(cost) & np.isfinite(err) & (cost > 0) & (err > 0)
    if not ok.any():
        return None
    plt = _mpl()
    front = pareto(np.where(ok, cost, np.nan), np.where(ok, err, np.nan))
    fig, ax = plt.subplots(figsize=(8.0, 4.8))
    ax.scatter(cost[ok & ~front], err[ok & ~front], c="0.55", s=28, label="runs")
    o = np.argsort(cost[front])
    ax.plot(cost[front][o], err[front][o], "o-", c="C3", ms=7, label="Pareto front")
    # the front's runs by their settings, the others by their run index (the table's rows)
    rank = {i: k for k, i in enumerate(np.nonzero(front)[0][np.argsort(cost[front])])}
    for i in np.nonzero(ok)[0]:
        text = label(records[i]) if front[i] else str(records[i].get("index", i))
        dy = 3 - 10 * (rank[i] % 2) if front[i] else 3   # neighbours on the front alternate above/below
        ax.annotate(text, (cost[i], err[i]), fontsize=6.5, xytext=(4, dy), textcoords="offset points",
                    color="C3" if front[i] else "0.3")
    from matplotlib.ticker import NullFormatter

    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel({"compute_s": "compute wall time (s, first step left out)",
                   "particle_steps": "particle-steps"}.get(cost_key, cost_key))
    ax.set_ylabel(f"error ({reference})" if reference else "error")
    ax.set_title(title or f"error against cost ({reference or 'no reference'})", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
