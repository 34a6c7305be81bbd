"""validation/gpusph_waves.py: coarse 2D twins of the GPUSPH WaveTank and SolitaryWave cases on
the CPU (dp = 0.05, ~1 700 particles each, ~50 s together) through the script and its report,
with loose bounds on the statistics (the GPU runs are the comparison: docs/validation.md)."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation"))
import gpusph_waves  # noqa: E402


def test_linear_theory_pieces():
    # linear shoaling conserves the energy flux; the Miche limit in deep water is 0.142 L
    H, Hmax = gpusph_waves.linear_heights(np.array([0.5, 3.0]), 0.1, 0.8, 0.45, 0.75, 0.0741176)
    assert H[0] == pytest.approx(0.1)
    _, cg0 = gpusph_waves.group_velocity(2 * math.pi / 0.8, 0.45)
    _, cg1 = gpusph_waves.group_velocity(2 * math.pi / 0.8, 0.45 - 2.25 * 0.0741176)
    assert H[1] == pytest.approx(0.1 * math.sqrt(cg0 / cg1))
    L0 = 9.81 * 0.8 ** 2 / (2 * math.pi)                         # nearly deep water here (kh = 2.85)
    assert Hmax[0] == pytest.approx(0.142 * L0 * math.tanh(2 * math.pi / L0 * 0.45) ** 2, rel=0.01)
    # group front at the shallow-water speed sqrt(g h) for a long wave on a flat bed
    t = gpusph_waves.arrival_time(10.0, 0.0, 200.0, 0.45, 100.0, 0.0)
    assert t == pytest.approx(10.0 / math.sqrt(9.81 * 0.45), rel=1e-3)


def test_coarse_wavetank_and_solitary_runs(tmp_path):
    out = tmp_path / "v"
    assert gpusph_waves.main(["--case", "wavetank", "--dim", "2", "--dp", "0.05", "--t-end", "6", "--out", str(out),
                              "--quiet"]) == 0
    assert gpusph_waves.main(["--case", "solitarywave", "--dim", "2", "--dp", "0.05", "--t-end", "6", "--out",
                              str(out), "--quiet"]) == 0
    wt = gpusph_waves.analyse_wavetank(out / "gpusph_waves" / "wavetank2d_dp0.05")
    assert wt["H0"] == pytest.approx(0.263, abs=0.002)              # Biesel, S = 0.2 m, kh = 2.85
    g1 = wt["gauges"][0]
    assert g1["n_waves"] >= 2
    # the flap's waves at the first gauge: the steepness limit caps the linear height (loose: 30 %)
    assert abs(g1["H_mean"] / min(g1["H_lin"], g1["H_max"]) - 1) < 0.3
    assert "mean" in wt and "runup" in wt
    # the mean-level comparison keeps only columns that were wet at every sample (no swash)
    import xarray as xr

    with xr.open_dataset(out / "gpusph_waves" / "wavetank2d_dp0.05" / "mean.nc") as m:
        wf = np.asarray(m["wet_fraction"].values[-1], float)
    keep = wt["mean"]["keep"]
    assert keep.any() and np.all(wf[keep] >= 1.0 - 1e-9)
    sw = gpusph_waves.analyse_solitary(out / "gpusph_waves" / "solitarywave2d_dp0.05")
    crest = np.array([g["crest"] for g in sw["gauges"][1:5]])       # the flat bed and the lower beach
    assert np.all(np.abs(crest / sw["A"] - 1) < 0.25), crest
    # the breaking wave runs up, less than the non-breaking law
    assert 0.1 < sw["runup_max"] < sw["law"]
    text = gpusph_waves.report([out], tmp_path / "fig")
    assert "wavetank2d_dp0.05" in text and "solitarywave2d_dp0.05" in text
    assert (tmp_path / "fig" / "gpusph_waves_wavetank2d_dp0.05.png").exists()
