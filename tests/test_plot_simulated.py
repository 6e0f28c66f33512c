"""Figures 3, 4, 5, 8, 9 from sedxr's simulated series (sedxr diagram --simulated)."""

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from sedxr.analysis import threshold_from_load
from sedxr.datasets import load_simulated
from sedxr.plot import simulated
from sedxr.threshold import rebound_threshold


def test_figure_data_are_the_fits_of_the_bundled_series():
    data = simulated.simulated_figure_data()
    fit = threshold_from_load(load_simulated(), m_err="M_sem", levels=None, on_error="nan")
    f3 = data["figure3"]
    assert f3.sizes["sim"] == 3
    for i in range(3):
        s, ga = float(f3.sim_s[i]), float(f3.sim_Ga[i])
        assert float(f3.sim_theta_rt[i]) == float(fit.theta_rt.sel(s=s, Ga=ga))
    # the model line of a simulated s passes through the model threshold at its Ga
    line = f3.sim_model_line.isel(sim=0)
    assert line.dims == ("Ga",) and bool((line > 0).all())
    cmp = data["figure4_5"]
    # only the stages of the threshold fits enter Figures 4 and 5
    assert int(cmp.Vx.notnull().sum()) == int(fit.used.sum()) == int(cmp.used.sum())
    np.testing.assert_array_equal(cmp.theta_rt.values, fit.theta_rt.values)
    f8 = data["figure8"]
    assert float(f8.M.sel(s=1.1, Ga=20.0, Theta=0.084)) == 0.0  # the ceased stage: no load
    # Figure 9: the series that kept their histograms, each stage's distribution normalised
    f9 = data["figure9"]
    # the campaign's series of each condition (s = 2000: the paper's domain, the grid that holds the layer)
    assert "saltation_1181_tall_s2000_Ga10_L1181_seed2" in set(f9.series.values)
    assert {(float(s), float(g)) for s, g in zip(f9.s.values, f9.Ga.values, strict=True)} <= {(2000.0, 10.0),
                                                                                             (1.1, 20.0)}
    dv = f9.vx_hat.diff("vx_bin").mean("vx_bin")
    norm = (f9.p_vx * dv).sum("vx_bin").where(f9.n_samples > 0)
    np.testing.assert_allclose(norm.stack(k=("series", "Theta")).dropna("k").values, 1.0, rtol=1e-9)
    model = [float(rebound_threshold(float(s), float(g), drag="sphere").theta_rt)
             for s, g in zip(f9.s.values, f9.Ga.values, strict=True)]
    np.testing.assert_allclose(f9.theta_rt_model.values, model, rtol=1e-12)


def test_cli_writes_png_and_netcdf(tmp_path):
    out = tmp_path / "figs"
    r = subprocess.run([sys.executable, "-m", "sedxr", "diagram", "--simulated", "--out", str(out)],
                       capture_output=True, text=True, check=True)
    names = ["figure3_simulated", "figure4_simulated", "figure5_simulated", "figure8_simulated",
             "figure9_simulated", "figure2c_simulated"]
    for n in names:
        assert (out / f"{n}.png").stat().st_size > 10_000
        with xr.open_dataset(out / f"{n}.nc") as ds:
            assert "references" in ds.attrs
    assert "not drawn" not in r.stdout  # every figure, Figure 2c included (its series are bundled)


def test_campaign_set_gives_every_condition_with_a_threshold():
    """The campaign's grid (one series per condition): every finite simulated threshold becomes a
    star of Figure 3, and a condition whose transport stopped before a fit (NaN) is left out, as
    are the Figure 2c series (Q(Θ) far above threshold: Ho's extrapolates to 2.5x the model)."""
    data = simulated.simulated_figure_data("simulated_campaign")
    ds = load_simulated("simulated_campaign")
    fit = threshold_from_load(ds, levels=None, on_error="nan")
    q_only = ds.series.astype(str).str.startswith(simulated.FIGURE2C_GROUP)
    assert int(q_only.sum()) == 2 and int((fit.theta_rt.notnull() & q_only).sum()) == 1
    finite = fit.theta_rt.where(~q_only).stack(c=("s", "Ga")).dropna("c")
    f3 = data["figure3"]
    assert f3.sizes["sim"] == finite.sizes["c"] >= 6
    assert sorted(zip(f3.sim_s.values.tolist(), f3.sim_Ga.values.tolist(), strict=True)) == sorted(
        (float(s), float(g)) for s, g in finite.c.values)


def test_figure2c_pairs_the_engine_with_the_aeolian_measurements():
    """Figure 2c: the engine's series at the conditions of Creyssels 2009 and Ho 2011 (their s
    and Ga, as sedxr.compare gives them) beside those measurements, in the same Q* unit."""
    from sedxr.datasets import load_dataset

    f2c = simulated.simulated_figure_data("simulated_campaign")["figure2c"]
    every = load_simulated("simulated_thresholds_all")
    sims = every.isel(series=np.asarray(every.group.values == simulated.FIGURE2C_GROUP))
    assert f2c.sizes["sim"] == sims.sizes["series"] == 2
    for j, name in enumerate(simulated.FIGURE2C_DATA):
        meas = load_dataset(name)
        assert float(f2c.sim_s[j]) == pytest.approx(float(meas.s[0]), rel=1e-12)
        assert float(f2c.sim_Ga[j]) == pytest.approx(float(meas.Ga[0]), rel=1e-12)
        sel = f2c.meas_dataset.values == name
        np.testing.assert_array_equal(f2c.meas_Q_star.values[sel], meas.Q_star.values)
        # Q* = Q/(rho_p d sqrt((s-1) g d)) = Q_code/sqrt(s) (code velocity unit sqrt(g~ d), g~ = (1 - 1/s) g)
        mine = sims.isel(series=int(np.argmin(np.abs(sims.s.values - float(meas.s[0])))))
        np.testing.assert_allclose(f2c.Q_star.isel(sim=j).values, (mine.Q / np.sqrt(float(mine.s))).values,
                                   rtol=1e-12)
        assert int(np.isfinite(f2c.Q_star.isel(sim=j)).sum()) >= 4
