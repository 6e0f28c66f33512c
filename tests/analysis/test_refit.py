"""Refit of μ_b^o, α, β, γ, Z_Δ (paper Section 3.2) on synthetic stages with known parameters."""

import warnings

import numpy as np
import pytest
import xarray as xr

from sedxr import rebound_threshold
from sedxr.analysis import REFIT_PARAMETERS, model_comparison, refit_parameters
from sedxr.threshold import kernels
from sedxr.threshold.bands import model_band

TRUE = {"mu_b0": 0.7, "alpha": 0.22, "beta": 1.3, "gamma": 0.86, "Z_Delta": 0.45}
KAPPA = 0.4


def synthetic(noise=0.0, seed=0):
    """Stages of 3 series obeying eqs (7b)-(7e) exactly (fixed point of the coupled relations)."""
    rng = np.random.default_rng(seed)
    s = np.array([1.1, 2.65, 10.0])
    ga = np.array([20.0, 20.0, 5.0])
    theta_rt = np.array([0.09, 0.075, 0.05])
    ratio = np.array([1.05, 1.2, 1.4, 1.7])
    theta = theta_rt[:, None] * ratio[None, :]
    mub = TRUE["mu_b0"] * (1 + 0.05 * rng.standard_normal(theta.shape))
    sq = np.sqrt(theta_rt)[:, None]
    red = ga[:, None] * sq
    wall = np.vectorize(kernels.law_of_the_wall)
    g = np.vectorize(kernels.rebound_velocity_ratio)
    vx = np.ones_like(theta)
    for _ in range(200):
        ref = (vx / mub**2)[:, :1]
        vz = TRUE["alpha"] * np.sqrt(ref * vx)
        z = TRUE["beta"] * theta / mub + s[:, None] * vz**2
        ux = sq * wall(red * (z + TRUE["Z_Delta"]), red, KAPPA)
        new = sq * g(ux / sq, TRUE["gamma"], KAPPA)
        if np.max(np.abs(new - vx)) < 1e-15:
            break
        vx = new
    else:
        raise AssertionError("the synthetic stages did not converge")
    vals = {"mu_b": mub, "Vx": vx, "Vz": vz, "Ux": ux, "Z": z}
    if noise:
        vals = {k: v * (1 + noise * rng.standard_normal(v.shape)) for k, v in vals.items()}
    ds = xr.Dataset({k: (("series", "Theta_i"), v) for k, v in vals.items()})
    # Theta is a per-series dimension here: give each series its own Theta coordinate slot
    out = []
    for i in range(3):
        one = ds.isel(series=i).rename(Theta_i="Theta").assign_coords(Theta=theta[i])
        out.append(one.expand_dims(series=[i]))
    ds = xr.concat(out, dim="series", join="outer")
    ds["s"] = ("series", s)
    ds["Ga"] = ("series", ga)
    ds["theta_rt"] = ("series", theta_rt)
    return ds


def test_noise_free_stages_give_the_parameters_back():
    fit = refit_parameters(synthetic(), kappa=KAPPA)
    assert fit.param.values.tolist() == list(REFIT_PARAMETERS)
    for name, value in TRUE.items():
        # mu_b0 is the mean of the scattered mu_b (0.05 relative): within its own standard error
        if name == "mu_b0":
            assert abs(float(fit.value.sel(param=name)) - value) < 3 * float(fit.std_error.sel(param=name))
        else:
            assert float(fit.value.sel(param=name)) == pytest.approx(value, rel=1e-7), name
            assert float(fit.rms_residual.sel(param=name)) < 1e-8
    assert fit.n_points.values.tolist() == [12] * 5
    np.testing.assert_allclose(fit.covariance.values, np.diag(fit["std_error"].values ** 2))
    assert fit.paper_value.sel(param="alpha") == 0.18 and "eq. (7b)" in fit.attrs["relation_alpha"]


def test_noisy_stages_within_their_standard_errors():
    pulls = []
    for seed in range(8):
        fit = refit_parameters(synthetic(noise=0.01, seed=seed), kappa=KAPPA)
        pulls.append([(float(fit.value.sel(param=n)) - v) / float(fit.std_error.sel(param=n)) for n, v in TRUE.items()
                      if n != "mu_b0"])
    pulls = np.array(pulls)
    # the errors are of the right size: pulls O(1), not all tiny nor large
    assert np.all(np.abs(pulls) < 5) and 0.3 < np.sqrt(np.mean(pulls**2)) < 3


def test_an_unfitted_static_stage_is_left_out_without_warnings():
    """A stage of a static or creeping bed (V_x <= 0, M = 0) outside the fit changes nothing."""
    ds = synthetic()
    lowest = ds.isel(Theta=[0]).assign_coords(Theta=[0.01])
    static = lowest.assign(Vx=lowest.Vx * 0 - 0.002, Vz=lowest.Vz * 0.0, mu_b=lowest.mu_b * 0.01)
    with_static = xr.concat([static, ds], dim="Theta", join="outer", data_vars="minimal")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        fit = refit_parameters(with_static, stages=with_static.Theta > 0.01, kappa=KAPPA)
    np.testing.assert_allclose(fit.value.values, refit_parameters(ds, kappa=KAPPA).value.values, rtol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        cmp = model_comparison(with_static, theta_rt=with_static.theta_rt)
    # Figure 4b's abscissa is undefined at the static stage (V_x < 0): NaN, not a warning
    assert bool(cmp.Vz_scale.sel(Theta=0.01, series=0).isnull())


def test_stage_selection_and_bad_input():
    ds = synthetic()
    near = ds.Theta / ds.theta_rt < 1.3
    fit = refit_parameters(ds, near_threshold=near, kappa=KAPPA)
    assert fit.n_points.sel(param="gamma") == 6 and fit.n_points.sel(param="alpha") == 12
    assert float(fit.value.sel(param="gamma")) == pytest.approx(TRUE["gamma"], rel=1e-7)
    with pytest.raises(ValueError, match="near_threshold: 0 usable stages"):
        refit_parameters(ds, near_threshold=ds.Theta < 0, kappa=KAPPA)
    with pytest.raises(Exception, match="needs the variable 'Vz'"):
        refit_parameters(ds.drop_vars("Vz"))


def test_residuals_in_the_coordinates_of_each_figure():
    """``residuals="relative"`` divides by the ordinate: with 1 % multiplicative noise the rms of
    eq. (7b)'s residual is of that size whatever V_z is; absolute residuals are in V_z's units,
    and so are the default's (Figure 4b plots V_z), while its eq. (7c) residual is relative to Z
    (log axes).  Every choice recovers exact stages."""
    exact = synthetic()
    for residuals in ("figure", "relative", "absolute"):
        fit = refit_parameters(exact, kappa=KAPPA, residuals=residuals)
        for name in ("alpha", "beta", "gamma", "Z_Delta"):
            assert float(fit.value.sel(param=name)) == pytest.approx(TRUE[name], rel=1e-7), (residuals, name)
        assert residuals in fit.attrs["method"]
    noisy = synthetic(noise=0.01, seed=3)
    rel = refit_parameters(noisy, kappa=KAPPA, residuals="relative")
    ab = refit_parameters(noisy, kappa=KAPPA, residuals="absolute")
    fig = refit_parameters(noisy, kappa=KAPPA)
    vz = float(np.sqrt((noisy.Vz**2).mean()))
    assert 0.004 < float(rel.rms_residual.sel(param="alpha")) < 0.03
    assert float(ab.rms_residual.sel(param="alpha")) == pytest.approx(
        float(rel.rms_residual.sel(param="alpha")) * vz, rel=0.5)
    assert float(fig.value.sel(param="alpha")) == float(ab.value.sel(param="alpha"))
    assert float(fig.value.sel(param="beta")) == float(rel.value.sel(param="beta"))
    assert float(fig.value.sel(param="Z_Delta")) == pytest.approx(float(rel.value.sel(param="Z_Delta")), rel=1e-9)
    with pytest.raises(ValueError, match=r"residuals='log' is invalid: valid values are \('figure', 'relative', "):
        refit_parameters(noisy, residuals="log")


def test_the_refit_is_a_covariance_for_the_model_bands():
    fit = refit_parameters(synthetic(noise=0.01), kappa=KAPPA)
    band = model_band(2.65, 20.0, fit, drag="sphere")
    params = {n: float(fit.value.sel(param=n)) for n in REFIT_PARAMETERS}
    from sedxr.threshold.model import ModelParameters

    direct = rebound_threshold(2.65, 20.0, drag="sphere", params=ModelParameters(**params)).theta_rt
    assert float(band.theta_rt) == pytest.approx(float(direct), rel=1e-10)


def test_stages_indexed_by_number_need_their_shields_numbers():
    """Series of different Θ on a common stage index: the fit takes Θ from ``theta``, and an
    index dimension without it (stage numbers 0, 1, ... as Shields numbers) is refused."""
    ds = synthetic(noise=0.01)
    parts = []
    for i in range(ds.sizes["series"]):
        one = ds.isel(series=[i]).dropna("Theta", how="all", subset=["Z"])
        one = one.assign(Theta_value=one.Theta.broadcast_like(one.Z)).swap_dims(Theta="stage")
        parts.append(one.drop_vars("Theta").assign_coords(stage=np.arange(one.sizes["stage"])))
    by_stage = xr.concat(parts, "series")
    a = refit_parameters(ds, kappa=KAPPA)
    b = refit_parameters(by_stage, dim="stage", theta=by_stage.Theta_value, kappa=KAPPA)
    np.testing.assert_allclose(b.value.values, a.value.values, rtol=1e-10)
    with pytest.raises(ValueError, match="theta: the Shields numbers"):
        refit_parameters(by_stage, dim="stage", kappa=KAPPA)


def test_the_model_closes_on_each_bundled_series_with_its_own_parameters():
    """The model's equations (7a)-(7f) describe the engine's transport layer once the five
    parameters are the series' own (``own_parameter_thresholds``, benchmarks/campaign_report.py
    --attribution): refitted to one bundled campaign series at a time, the model gives its
    simulated threshold within 25 % (measured 0.84-1.18 over the campaign's series; the paper's
    parameters miss by up to 1.54x).  A series whose own parameters lie outside the model's
    range has no such model (NaN; s = 100, Ga = 20: Z_Delta < 0, a disturbed flow; s = 2000,
    Ga = 10: beta < 0, no contact layer); at most two may, at least ten must enter."""
    from sedxr.analysis import model_comparison, own_parameter_thresholds, threshold_from_load
    from sedxr.datasets import load_simulated

    ds = load_simulated("simulated_campaign")
    ratios, skipped = {}, []
    for s in ds.s.values:
        for ga in ds.Ga.values:
            c = ds.sel(s=s, Ga=ga).dropna("Theta", how="all", subset=["M"])
            if c.sizes["Theta"] < 3 or s > 2000:  # the Figure 2c series are not cessation series
                continue
            fit = threshold_from_load(c, on_error="nan")
            if not np.isfinite(float(fit.theta_rt)):
                continue
            lay = model_comparison(c, theta_rt="model")[["mu_b", "Vx", "Vz", "Ux", "Z"]]
            own = own_parameter_thresholds(lay.assign(s=float(s), Ga=float(ga)), theta_rt=float(fit.theta_rt),
                                           stages=fit.used.reindex_like(lay.Theta, fill_value=False))
            if np.isfinite(float(own.theta_rt_own)):
                ratios[(float(s), float(ga))] = float(own.theta_rt / own.theta_rt_own)
            else:
                skipped.append((float(s), float(ga)))
            # one own parameter at a time: all five, and the all-own model, as solved here
            assert own.theta_rt_one.sizes["param"] == len(REFIT_PARAMETERS)
    assert len(ratios) >= 10 and len(skipped) <= 2, (ratios, skipped)
    bad = {k: round(v, 3) for k, v in ratios.items() if not 0.8 <= v <= 1.25}
    assert not bad, bad


def test_own_parameter_thresholds_on_a_series_with_known_parameters_and_bad_input():
    """One synthetic series obeying eqs (7b)-(7e) with known parameters: the own parameters are
    refit_parameters' on that series (eqs (7d), (7e) on its stages below 1.5 theta_rt), close to
    the true ones (mu_b scatters by 5 % per stage), and each model threshold is the model solved
    with them: one own parameter at a time, the others the paper's, and all five.  A
    non-positive threshold or near_factor <= 1 is refused by name."""
    from sedxr import ModelParameters
    from sedxr.analysis import own_parameter_thresholds

    one = synthetic().isel(series=0)
    own = own_parameter_thresholds(one)
    near = one.mu_b.notnull() & (one.Theta < 1.5 * one.theta_rt)
    ref = refit_parameters(one, near_threshold=near)
    np.testing.assert_array_equal(own.value.values, ref.value.values)
    assert int(own.n_near) == 3
    values = {p: float(v) for p, v in zip(REFIT_PARAMETERS, own.value.values)}
    for p, v in TRUE.items():
        assert values[p] == pytest.approx(v, rel=0.05), p
    s, ga = float(one.s), float(one.Ga)

    def model(**kw):
        return float(rebound_threshold(s, ga, drag="sphere", params=ModelParameters(**kw)).theta_rt)

    assert float(own.theta_rt_own) == model(**values)
    assert float(own.theta_rt_paper) == model()
    for p in REFIT_PARAMETERS:
        assert float(own.theta_rt_one.sel(param=p)) == model(**{p: values[p]})
    assert float(own.theta_rt_own) == pytest.approx(model(**TRUE), rel=0.1)
    for kw, name in (({"theta_rt": 0.0}, "theta_rt"), ({"near_factor": 1.0}, "near_factor")):
        with pytest.raises(ValueError, match=name):
            own_parameter_thresholds(one, **kw)
