"""The archive of simulated cessation series (datasets/simulated_thresholds)."""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from sedxr.analysis import threshold_from_load

ARCHIVE = Path(__file__).resolve().parents[1] / "datasets" / "simulated_thresholds"
FILES = sorted(ARCHIVE.glob("*.nc"))
SHOWCASE = {"s2.65_Ga20_base": (2.65, 20.0), "s1.1_Ga20": (1.1, 20.0), "s2000_Ga10": (2000.0, 10.0)}


def test_archive_is_small_and_holds_the_showcase_series():
    assert FILES, "no NetCDF file in datasets/simulated_thresholds"
    # ~60 kB a series (stage averages, decays, histograms; no profiles): 100 series fit
    assert sum(f.stat().st_size for f in FILES) < 6_000_000
    names = {f.stem for f in FILES}
    assert set(SHOWCASE) <= names


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_series_opens_with_units_and_reproduces_its_threshold(path):
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    for name, var in {**ds.data_vars, **ds.coords}.items():
        assert "units" in var.attrs and "long_name" in var.attrs, name
    for key in ("references", "history", "s", "Ga", "length", "layers", "dt_fraction", "kn",
                "stage_duration", "seed", "column_height"):
        assert key in ds.attrs, key
    assert ds.attrs["relax_fluid"] in (1, "scale")  # every archived series started its stages afresh
    for v in ("Theta", "M", "M_sem", "time_start", "n_windows", "M_t", "theta_rt", "theta_rt_std",
              "dM_dTheta", "theta_rt_model", "wall_time", "q_min", "m_min", "M_drift", "M_drift_sem"):
        assert v in ds.variables, v
    assert "z" not in ds.dims  # summaries, not profiles
    # ceased stages (mean Q <= q_min: a static bed's M is the free-bed mass) are not in the fit;
    # series summarised after analysis.collapsed_stages existed left out collapsed stages too (their
    # "fit" attribute says so), the older ones did not
    ceased_out = ds.assign(M=ds.M.where(ds.Q > ds.q_min))
    fit = threshold_from_load(ceased_out, m_min=float(ds.m_min), m_err="M_sem", on_error="nan", ceased=None,
                              collapsed="auto" if "collapsed" in ds.attrs["fit"] else None)
    np.testing.assert_allclose(float(fit.theta_rt), float(ds.theta_rt), rtol=1e-9)
    np.testing.assert_allclose(float(fit.theta_rt_std), float(ds.theta_rt_std), rtol=1e-9)
    np.testing.assert_array_equal(fit.used.reindex(Theta=ds.Theta.values).values, ds.used.values.astype(bool))
    if path.stem in SHOWCASE:
        import sedxr

        s, ga = SHOWCASE[path.stem]
        assert (ds.attrs["s"], ds.attrs["Ga"]) == (s, ga)
        np.testing.assert_allclose(float(ds.theta_rt_model),
                                   float(sedxr.rebound_threshold(s, ga, drag="sphere").theta_rt), rtol=1e-9)
