"""Metastable stages (paper Section 4.1): a stage whose load collapsed is left out of the fit."""

import numpy as np
import pytest
import xarray as xr

from sedxr.analysis import collapsed_stages, threshold_from_load

T = np.arange(2.0, 301.0, 2.0)


def _series(collapse_at=None):
    """Four stages on M = 0.5 (Θ - 0.05); the stage at ``collapse_at`` collapses after 100 t."""
    theta = np.array([0.2, 0.15, 0.1, 0.075])
    rng = np.random.default_rng(0)
    m_eq = 0.5 * (theta - 0.05)
    mt = m_eq[:, None] * (1 + 0.1 * rng.standard_normal((theta.size, T.size)))
    if collapse_at is not None:
        i = int(np.argmin(abs(theta - collapse_at)))
        mt[i, T > 100.0] = 1e-4
    ds = xr.Dataset({"M_t": (("Theta", "stage_time"), mt), "time_start": ("Theta", np.zeros(theta.size))},
                    coords={"Theta": theta, "stage_time": T})
    ds["M"] = ds.M_t.mean("stage_time")
    ds["M_sem"] = ("Theta", 0.05 * m_eq)  # batch-means errors do not see a collapse between batches
    ds["Q"] = ds.M
    return ds


def test_a_collapsed_stage_is_found_and_left_out():
    ds = _series(collapse_at=0.075)  # metastable: the stage nearest the threshold
    assert collapsed_stages(ds).values.tolist() == [False, False, False, True]
    fit = threshold_from_load(ds, m_err="M_sem", levels=None)
    assert not bool(fit.used.sel(Theta=0.075)) and int(fit.n_used) == 3
    assert float(fit.theta_rt) == pytest.approx(0.05, abs=0.003)
    # kept, the collapsed stage's low mean load biases the threshold upwards
    kept = threshold_from_load(ds, m_err="M_sem", levels=None, collapsed=None)
    assert bool(kept.used.sel(Theta=0.075)) and float(kept.theta_rt) > 0.06
    assert "did not collapse" in fit.attrs["point_selection"]


def test_continuous_stages_are_all_kept():
    ds = _series()
    assert not bool(collapsed_stages(ds).any())
    a = threshold_from_load(ds, m_err="M_sem", levels=None)
    b = threshold_from_load(ds, m_err="M_sem", levels=None, collapsed=None)
    assert float(a.theta_rt) == float(b.theta_rt)


def test_the_averaged_part_only_counts():
    ds = _series(collapse_at=0.1)
    ds["time_start"] = xr.where(ds.Theta == 0.1, 200.0, 0.0)  # the collapse before the averaged part
    # collapsed from 100 t on: the averaged part (200-300 t) is all collapsed, a steady low load
    assert not bool(collapsed_stages(ds).sel(Theta=0.1))


def test_bad_arguments_are_refused():
    ds = _series()
    with pytest.raises(ValueError, match="fraction"):
        collapsed_stages(ds, fraction=1.5)
    with pytest.raises(ValueError, match="span"):
        collapsed_stages(ds, span=0.0)
    with pytest.raises(ValueError, match="needs M_t"):
        threshold_from_load(ds.drop_vars("M_t"), collapsed=0.3)
    with pytest.raises(ValueError, match="collapsed applies to a Dataset"):
        threshold_from_load(ds.M, collapsed=0.3)
