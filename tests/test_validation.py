"""The validation report's comparison functions (synthetic input with a known answer) and coarse
CPU runs of the validation scripts with loose bounds (regressions of the physics show here)."""

import math
import os
import sys

import numpy as np
import pytest

from gsph.analysis import validation as V

from conftest import ROOT

sys.path.insert(0, str(ROOT / "validation"))
import common  # noqa: E402
import dambreak2d  # noqa: E402
import report  # noqa: E402
import solitary_runup  # noqa: E402
import spheric2  # noqa: E402
import wave_setup  # noqa: E402

slow = pytest.mark.skipif(os.environ.get("GSPH_TEST_SLOW") != "1", reason="long physics validation (set GSPH_TEST_SLOW=1)")


# ------------------------------------------------------------------------------ unit tests
def test_read_data_csv(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("# source line\n# units\nT,Z\n0.0,1.0\n0.5,1.25\n")
    comments, names, arr = V.read_data_csv(p)
    assert comments == ["source line", "units"] and names == ["T", "Z"]
    np.testing.assert_array_equal(arr, [[0.0, 1.0], [0.5, 1.25]])
    (tmp_path / "e.csv").write_text("# only comments\n")
    with pytest.raises(ValueError, match="no header"):
        V.read_data_csv(tmp_path / "e.csv")


def test_errors_at_and_time_shift():
    t_ref = np.array([0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 5.0])
    f = lambda t: 1.0 + 0.4 * t ** 2
    t = np.linspace(0, 4, 401)
    T, e = V.errors_at(t_ref, f(t_ref), t, 1.1 * f(t), window=(1.0, 3.0))
    np.testing.assert_allclose(T, [1.0, 1.5, 2.0, 2.5, 3.0])       # 5.0 lies outside the curve
    np.testing.assert_allclose(e, 0.1, rtol=1e-3)
    # a computed curve ahead of the data by 0.15 in time: the best shift is -0.15
    s, rms_s, rms0 = V.best_time_shift(t_ref, f(t_ref), t, f(t + 0.15), window=(1.0, 3.0), max_shift=0.5)
    assert s == pytest.approx(-0.15, abs=2e-3)
    assert rms_s < 1e-3 < 0.05 < rms0


def test_wet_front():
    x = np.linspace(0.0, 1.0, 11)
    depth = np.array([np.maximum(0.0, 0.5 - x),          # wet bed ends where depth = 0.1: x = 0.4
                      np.full(11, 0.3),                  # wet throughout
                      np.r_[0.0, np.full(10, 0.3)]])     # dry at the wall
    fr = V.wet_front(x, depth, 0.1)
    assert fr[0] == pytest.approx(0.4) and fr[1] == 1.0 and math.isnan(fr[2])
    # a splash beyond a dry gap is not the front
    d = np.r_[np.full(5, 0.3), 0.0, 0.0, np.full(4, 0.3)]
    assert V.wet_front(x, d, 0.1)[0] == pytest.approx(0.4 + 0.1 * (0.3 - 0.1) / 0.3)


def test_series_rms_onset_peak():
    t_ref = np.arange(0, 6, 0.001)
    y_ref = 0.3 + 0.1 * np.sin(t_ref) + 0.02 * (-1) ** np.arange(len(t_ref))   # 1 kHz measurement noise
    t = np.arange(0, 6, 0.005)
    y = 0.3 + 0.1 * np.sin(t) + 0.03
    assert V.series_rms(t_ref, y_ref, t, y) == pytest.approx(0.03, abs=1e-3)
    y_dry = y.copy()
    y_dry[:100] = np.nan                                  # NaN samples are left out
    assert V.series_rms(t_ref, y_ref, t, y_dry, window=(0, 3)) == pytest.approx(0.03, abs=1e-3)
    with pytest.raises(ValueError):
        V.series_rms(t_ref, y_ref, t, y, window=(7, 8))
    ramp = np.clip(200.0 * (t - 1.0), 0, None)
    assert V.onset_time(t, ramp, 50.0) == pytest.approx(1.25, abs=1e-9)
    assert math.isnan(V.onset_time(t, ramp, 1e6))
    bump = np.exp(-((t - 2.0) / 0.05) ** 2) + 3 * np.exp(-((t - 4.0) / 0.05) ** 2)
    assert V.peak(t, bump, (1.0, 3.0)) == pytest.approx((1.0, 2.0), abs=1e-6)
    assert V.peak(t, bump)[1] == pytest.approx(4.0)


def test_synolakis():
    # R/d = 2.831 sqrt(19.85) 0.1^1.25 = 2.831 x 4.45533 x 0.0562341
    assert V.synolakis_runup(0.1, 19.85) == pytest.approx(0.709284, rel=1e-5)
    assert V.synolakis_runup([0.01, 0.3], 19.85)[1] / V.synolakis_runup([0.01, 0.3], 19.85)[0] == pytest.approx(30 ** 1.25)
    assert V.synolakis_breaking(19.85) == pytest.approx(0.818 * math.exp(-10 / 9 * math.log(19.85)))
    assert 0.029 < V.synolakis_breaking(19.85) < 0.031


def test_wavenumber_and_setdown():
    om = 2 * math.pi / 1.2
    k = V.wavenumber(om, np.array([0.002, 0.45, 50.0]))
    np.testing.assert_allclose(om ** 2, 9.81 * k * np.tanh(k * [0.002, 0.45, 50.0]), rtol=1e-12)
    assert k[2] == pytest.approx(om ** 2 / 9.81, rel=1e-9)                 # deep water
    assert k[0] == pytest.approx(om / math.sqrt(9.81 * 0.002), rel=2e-3)    # shallow water
    with pytest.raises(ValueError):
        V.wavenumber(om, [0.1, 0.0])
    # shallow limit -H^2 / (16 h); deep water: no set-down
    assert V.setdown(0.01, 1e-3, 0.1) == pytest.approx(-0.01 ** 2 / (16 * 0.1), rel=1e-5)
    assert abs(V.setdown(0.05, 5.0, 10.0)) < 1e-12
    assert V.setup_K(0.78) == pytest.approx(1.0 / (1.0 + 8.0 / (3 * 0.78 ** 2)))
    assert V.height_from_variance(0.5 ** 2 / 2 * 0.01) == pytest.approx(0.1)   # a sine of amplitude 0.05


def synthetic_beach(gamma=0.8, H0=0.06, x_b=6.8):
    """A profile with a known answer: heights that grow to H_b at x_b then follow gamma h."""
    x = np.arange(0.5, 9.0, 0.025)
    h = wave_setup.still_depth(x)
    hb = float(wave_setup.still_depth(x_b))
    H = np.where(x <= x_b, H0 + (gamma * hb - H0) * np.clip((x - 0.5) / (x_b - 0.5), 0, 1) ** 2, gamma * np.maximum(h, 0))
    return x, h, H


def test_setup_theory_known_profile():
    x, h, H = synthetic_beach()
    wet = h > 0
    th = V.setup_theory(x[wet], h[wet], H[wet], 1.2)
    j = int(np.argmin(np.abs(x[wet] - th["x_b"])))
    assert th["x_b"] == pytest.approx(6.8, abs=0.03)
    assert th["gamma"] == pytest.approx(0.8 * th["h_b"] / (th["h_b"] + th["eta_b"]), rel=1e-9)
    K = V.setup_K(th["gamma"])
    assert th["K"] == pytest.approx(K)
    eta = th["eta"]
    # set-down before the break from the local heights, slope K/13.5 after it
    k = V.wavenumber(2 * math.pi / 1.2, h[wet][:j + 1])
    np.testing.assert_allclose(eta[:j + 1], -H[wet][:j + 1] ** 2 * k / (8 * np.sinh(2 * k * h[wet][:j + 1])))
    post = np.isfinite(eta) & (np.arange(len(eta)) > j)
    np.testing.assert_allclose(np.diff(eta[post]) / np.diff(x[wet][post]), K / 13.5, rtol=1e-6)
    # the shoreline setup solves h + eta = 0 on the extended line
    s = th["shoreline_setup"]
    assert s == pytest.approx(th["eta_b"] + K * (th["h_b"] + s), rel=1e-9)
    with pytest.raises(ValueError, match="still-water depth"):
        V.setup_theory(x, h, np.where(x > 8.5, 1.0, 0.0), 1.2)


def test_wave_setup_analysis_on_synthetic_profile():
    """validation/wave_setup.py's comparison recovers the theory from a profile built from it."""
    x, h, H = synthetic_beach()
    dp = 0.01
    wet = h > 2 * dp
    th = V.setup_theory(x[wet], h[wet], H[wet], 1.2, gamma=0.8)
    eta_mean = np.full_like(x, np.nan)
    eta_mean[wet] = th["eta"]
    surf = wet & (x > th["x_b"])
    H[surf] = 0.8 * (h[surf] + eta_mean[surf])        # a saturated surf zone, H = gamma (h + eta)
    eta_var = (H / (2 * math.sqrt(2))) ** 2
    a = wave_setup.analyse(x, eta_mean, eta_var, dp)
    assert a["x_b"] == pytest.approx(th["x_b"]) and a["gamma_surf"] == pytest.approx(0.8, rel=1e-6)
    assert a["gamma_measured"] == pytest.approx(th["H_b"] / (th["h_b"] + th["eta_b"]), rel=1e-6)
    assert a["slope"] == pytest.approx(a["slope_theory"], rel=1e-5)
    assert a["setdown_min"] == pytest.approx(a["setdown_theory_min"], rel=1e-5)
    assert a["shoreline_setup_measured"] == pytest.approx(a["shoreline_setup"], rel=1e-4)
    assert a["breaks_on_beach"] and a["break_rule"] == "highest wave"
    # the at-rest bias of the surface detection comes off; a swash column (wet part of the time) is left out
    wf = np.where(surf & (x > th["x_b"] + 0.5), 0.7, 1.0)
    b = wave_setup.analyse(x, eta_mean + 0.002, eta_var, dp, wet_fraction=wf, rest=0.002)
    assert b["setdown_min"] == pytest.approx(a["setdown_min"], rel=1e-6) and not b["wet"][wf < 1].any()
    # a profile with half the setup slope is seen as such
    half = eta_mean.copy()
    half[surf] = th["eta_b"] + 0.5 * (half[surf] - th["eta_b"])
    assert wave_setup.analyse(x, half, eta_var, dp)["slope"] == pytest.approx(0.5 * a["slope_theory"], rel=1e-3)
    # a wave that only decays along the flume (highest at the paddle, gentle on the beach) has no break point
    decayed = 0.06 * np.exp(-0.2 * x)
    c = wave_setup.analyse(x, eta_mean, (decayed / (2 * math.sqrt(2))) ** 2, dp)
    assert not c["breaks_on_beach"] and not c["breaks"]
    # one that decays to 0.05 m and breaks where it reaches 0.78 of the depth: the limit rule finds its surf zone
    flat = np.where(h > 0.05 / 0.78, 0.06 - 0.01 * np.clip(x / 7.0, 0, 1), 0.78 * np.maximum(h, 0.0))
    d = wave_setup.analyse(x, np.zeros_like(x), (flat / (2 * math.sqrt(2))) ** 2, dp)
    assert not d["breaks_on_beach"] and d["breaks"] and d["break_rule"].startswith("H = 0.78")
    assert d["h_b"] == pytest.approx(0.05 / 0.78, abs=0.003) and d["gamma_surf"] == pytest.approx(0.78, rel=1e-6)


def test_spheric2_metrics_synthetic():
    data = spheric2.load_data()
    t = np.arange(0, 6, 0.001)
    # gsph = the measurement 8 ms late, its heights 0.02 m high and its pressures 10 % low
    H = {g: np.interp(t - 0.008, data["t"], data[g]) + 0.02 for g in ("H1", "H2", "H3", "H4")}
    P = {g: 0.9 * np.interp(t - 0.008, data["t"], data[g]) for g in ("P1", "P2")}
    m = spheric2.metrics(t, H, t, P, data)
    h2 = next(v for k, v in m.items() if k.startswith("H2"))
    assert 0.018 <= h2[0] < 0.03 and h2[4]
    onset = next(v for k, v in m.items() if "onset" in k)
    assert onset[2] == pytest.approx(0.008 + 0.0011, abs=0.0025) and onset[4]   # a 10 % lower signal crosses later
    pk = next(v for k, v in m.items() if "peak" in k)
    assert pk[2] == pytest.approx(-0.1, abs=0.01) and pk[4]


def test_spheric2_impact_pulse_and_running_load():
    """Fine samples: the pulse's width at half height; any samples: the 10 ms running mean keeps
    a plateau and a spike's impulse and averages a ringing away."""
    data = spheric2.load_data()
    t = np.arange(0.0, 1.0, 1e-4)
    sigma, t0 = 5e-4, 0.45
    plateau = 1.0e4 * np.clip((t - 0.42) / 0.005, 0.0, 1.0)
    spike = 8.0e4 * np.exp(-0.5 * ((t - t0) / sigma) ** 2)
    ring = 5.0e4 * np.sin(2 * np.pi * (t - 0.46) / 0.003) * (t > 0.46)
    # on the 10 kPa plateau the 90 kPa peak's half height is the spike's 35 kPa
    width = 2 * sigma * math.sqrt(2 * math.log(8.0 / 3.5))
    assert spheric2.pulse_width(t, plateau + spike, t0, 9.0e4) == pytest.approx(width, rel=0.01)
    impulse = 8.0e4 * sigma * math.sqrt(2 * math.pi) / spheric2.LOAD_WINDOW    # 10 kPa over 10 ms
    assert 1.0e4 < spheric2.running_peak(t, plateau + spike) <= 1.0e4 + 1.01 * impulse
    assert spheric2.running_peak(t, plateau + ring) < 1.0e4 + 5.0e4 * 0.003 / (math.pi * spheric2.LOAD_WINDOW) + 1.0
    H = {g: np.interp(t, data["t"], data[g]) for g in ("H1", "H2", "H3", "H4")}
    m = spheric2.metrics(t, H, t, {"P1": plateau + spike}, data)
    assert m["P1 impact pulse: width at half its peak, s"][0] == pytest.approx(width, rel=0.01)
    coarse = t[::10]
    m1 = spheric2.metrics(coarse, {g: v[::10] for g, v in H.items()}, coarse, {"P1": (plateau + spike)[::10]}, data)
    assert not any("width" in k for k in m1) and any("running mean" in k for k in m1)


def test_run_case_restart_continues_a_stopped_run(tmp_path):
    """--restart (common.run_case): a run stopped by its wall-time limit continues from its
    checkpoint to the end of an uninterrupted run (steps, t, gauge series), and run.json counts
    both segments; without a checkpoint it is an ordinary run."""
    import xarray as xr

    case = common.CASES / "standingwave2d.toml"
    ov = ["sph.dp=0.04", "time.t_end=0.1", "output.particles.dt=0.0"]
    whole = common.run_case(case, ov, "cpu", tmp_path / "whole", "whole", quiet=True, restart=True)
    assert "segments" not in common.read_run(tmp_path / "whole")
    cut = common.run_case(case, ov + ["run.wall_time_limit=1e-6"], "cpu", tmp_path / "cut", "cut", quiet=True)
    assert cut.stop_reason is not None and cut.t < 0.05
    again = common.run_case(case, ov, "cpu", tmp_path / "cut", "cut", quiet=True, restart=True)
    info, ref = common.read_run(tmp_path / "cut"), common.read_run(tmp_path / "whole")
    assert again.stop_reason is None and again.t == pytest.approx(whole.t)
    assert info["segments"] == 2 and info["steps"] == ref["steps"] and info["wall_s"] > 0
    with xr.open_dataset(tmp_path / "whole" / "gauges.nc") as a, xr.open_dataset(tmp_path / "cut" / "gauges.nc") as b:
        assert b["eta"].shape == a["eta"].shape
        np.testing.assert_allclose(b["eta"].values, a["eta"].values, atol=1e-4)
    # a finished run, asked again, starts from the beginning (not from its last stop)
    common.run_case(case, ov, "cpu", tmp_path / "cut", "cut", quiet=True, restart=True)
    assert "segments" not in common.read_run(tmp_path / "cut") and common.read_run(tmp_path / "cut")["steps"] == ref["steps"]


def test_solitary_runup_duration():
    # a higher wave is faster: it needs less time, and every run covers generation and travel
    assert solitary_runup.t_end_for(0.3) < solitary_runup.t_end_for(0.05)
    assert solitary_runup.t_end_for(0.3) > 12.0 / math.sqrt(9.81 * 1.3) + 2 * math.sqrt(19.85 ** 2 / 9.81)


# ---------------------------------------------------------------------- coarse CPU runs
def test_dambreak2d_script_coarse(tmp_path):
    """validation/dambreak2d.py at dp = a/12 to T = 3.6 with its report: the front within 20 %
    of the experiments for 1 <= T <= 3 (the finest CPU runs are within ~10 %)."""
    assert dambreak2d.main(["--resolutions", "12", "--out", str(tmp_path), "--quiet"]) == 0
    fr = dambreak2d.fronts(tmp_path / "dambreak2d" / "a12")
    assert fr["T"][-1] >= 3.5
    data = dambreak2d.load_data()
    for name, arr in data.items():
        for defn, T in (("x_max", fr["T"]), ("x_wet", fr["T_wet"])):
            _, e = V.errors_at(arr[:, 0], arr[:, 1], T, fr[defn], (1.0, 3.0))
            assert e.size >= 2 and np.all(np.abs(e) <= 0.20), (name, defn, e)
    # the wet-bed front and the farthest particle agree within a few dp
    z_wet = np.interp(fr["T"], fr["T_wet"], fr["x_wet"])
    assert np.all(np.abs(z_wet - fr["x_max"])[fr["T"] < 3.0] < 3.0 / 12)
    text = report.build([tmp_path], tmp_path / "validation.md")
    assert "| a12 | a/12 |" in text and (tmp_path / "validation" / "dambreak2d_front.png").stat().st_size > 10000
    # the targets at a glance: the dam break's 5 % at its finest (here only) run, with its verdict
    worst = max(np.max(np.abs(V.errors_at(arr[:, 0], arr[:, 1], fr["T"], fr["x_max"], (1.0, 3.0))[1]))
                for arr in data.values())
    row = next(line for line in text.splitlines() if line.startswith("| 2D dam break | front within 5%"))
    assert f"a12: largest error {100 * worst:.1f} %" in row and row.endswith("| pass |" if worst <= 0.05 else "| FAIL |")
    assert text.index("## Targets at a glance") < text.index("## 2D dam break")


def test_wave_setup_script_smoke_and_report_keep(tmp_path):
    """validation/wave_setup.py's smoke run (dp 0.05, 0.3 s): mean.nc's wet_fraction is 1 offshore
    and 0 on the dry beach, the analysis takes off the at-rest bias, and `report --keep` copies the
    sections of the cases that were not rerun from an earlier report, with their targets rows."""
    import xarray as xr

    assert wave_setup.main(["--dp", "0.05", "--t-end", "0.3", "--set", "output.mean.spin_up=0.0",
                            "--set", "output.mean.period=0.04", "--out", str(tmp_path), "--quiet"]) == 0
    d = tmp_path / "wave_setup" / "dp0.05"
    with xr.open_dataset(d / "mean.nc") as m:
        x, wf = m["x"].values, m["wet_fraction"].values[0]
    assert np.all(wf[x < 7.0] == 1.0) and np.all(wf[x > 8.5] == 0.0)
    _, em, _, wf2, rest, _ = wave_setup.read_mean(d)
    with xr.open_dataset(d / "transect.nc") as t:
        e0 = t["eta"].values[0]
    assert rest == pytest.approx(float(np.median(e0[x < 7.0])), abs=1e-6) and 0.0 < rest < 0.05
    np.testing.assert_array_equal(wf2, wf)
    old = tmp_path / "old.md"
    old.write_text("# old\n\n## Targets at a glance\n\n| case | target | result | |\n|---|---|---|---|\n"
                   "| 2D dam break | front | a60: 1 % | pass |\n| wave setup | old | old | - |\n\n"
                   "## 2D dam break: surge front\n\nkept text\n\n## Wave setup on a beach\n\nstale text\n")
    text = report.build([tmp_path], tmp_path / "validation.md", keep=old)
    assert "kept text" in text and "stale text" not in text and "| dp0.05 | 0.05 |" in text
    assert "| 2D dam break | front | a60: 1 % | pass |" in text and "| wave setup | old | old | - |" not in text
    assert "Kept from the earlier report" in text and "SPHERIC test 2: no run found" in text
    # --extend: the kept section stays whole, the new runs follow as a subsection with their own plot
    text = report.build([tmp_path], tmp_path / "ext" / "validation.md", keep=old, extend=("wave setup",),
                        extend_tag="2026-12-21")
    sub = "### Wave setup on a 1:13.5 plane beach (radiation-stress theory) -- runs of 2026-12-21"
    assert "stale text" in text and sub in text and text.index("stale text") < text.index(sub)
    assert "| dp0.05 | 0.05 | sps, nu = 1e-06 m2/s |" in text
    assert "(validation/wave_setup_2026_12_21.png)" in text and (tmp_path / "ext" / "validation" / "wave_setup_2026_12_21.png").is_file()
    assert "| wave setup | old | old | - |" in text and text.count("| wave setup |") == 2
    # extending that report again: the new subsection leaves out the prose the kept one already says
    prose = [line for line in text[text.index(sub):].splitlines()
             if line.strip() and not line.startswith(("|", "!", "#", "The case and the analysis"))]
    assert prose
    again = report.build([tmp_path], tmp_path / "ext2" / "validation.md", keep=tmp_path / "ext" / "validation.md",
                         extend=("wave setup",), extend_tag="again")
    assert "-- runs of again" in again
    assert all(again.count(line) == 1 for line in prose)
    assert report.main([str(tmp_path), "--doc", str(tmp_path / "x.md"), "--keep", str(old), "--extend", "waves"]) == 2


@slow
def test_spheric2_script_smoke(tmp_path):
    assert spheric2.main(["--dp", "0.05", "--t-end", "0.01", "--out", str(tmp_path), "--quiet"]) == 0
    t_h, H, t_p, P = spheric2.read_run(tmp_path / "spheric2" / "dp0.05_t0.01")
    assert H["H4"][0] == pytest.approx(0.55, abs=0.01) and H["H1"][0] == pytest.approx(0.0, abs=1e-6)
    assert {k for k in P if k.startswith("P")} == {f"P{k}" for k in range(1, 9)}
    assert P["interval"] == pytest.approx(0.001, rel=0.05) and P["averaged"]


@slow
def test_solitary_runup_coarse(tmp_path):
    """H/d = 0.3 at dp = d/10: a wave of about the nominal height reaches the toe and runs up
    between 0.15 d and the non-breaking law's 2.8 d (measured there on 2026-12-21 with the case's
    SPS viscosity: H/d = 0.259 at the toe, R/d = 0.473; 0.234 with the alpha = 0.05 before)."""
    assert solitary_runup.main(["--H", "0.3", "--dp", "0.1", "--out", str(tmp_path), "--quiet"]) == 0
    H_toe, rmax, t, ru = solitary_runup.read_run(tmp_path / "solitary_runup" / "H0.3_dp0.1")
    assert 0.2 <= H_toe <= 0.4
    assert 0.15 <= rmax["R_1dp"] <= V.synolakis_runup(0.3, 19.85)
