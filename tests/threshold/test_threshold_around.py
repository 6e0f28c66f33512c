"""Environment presets, closed-form limits (eqs 19-24) and regime diagnostics."""

import numpy as np
import pytest
import xarray as xr

import sedxr
from sedxr.environment import PRESETS, Environment
from sedxr.threshold import asymptotes as A
from sedxr.threshold import regimes


def test_environment_numbers_by_hand():
    env = Environment(d=200e-6, rho_p=2650.0, rho_f=1000.0, nu=1e-6, g=9.81)
    assert env.s == pytest.approx(2.65)
    assert env.Ga == pytest.approx(np.sqrt(1.65 * 9.81 * 200e-6**3) / 1e-6, rel=1e-14)
    C = 3.0**0.6 * 7e10**-0.2 * (1650 * 9.81) ** -0.4 / 200e-6
    assert env.C == pytest.approx(C, rel=1e-14)


def test_dimensional_threshold_is_consistent():
    env = Environment.earth_water(d=np.geomspace(50e-6, 5e-3, 7))
    ds = sedxr.rebound_threshold(env)
    assert ds.theta_rt.dims == ("d",)
    tau = ds.theta_rt * (env.rho_p - env.rho_f) * env.g * ds.d
    np.testing.assert_allclose(ds.tau_t, tau, rtol=1e-14)
    np.testing.assert_allclose(ds.u_star_t, np.sqrt(ds.tau_t / env.rho_f), rtol=1e-14)
    assert ds.u_star_t.attrs["units"] == "m s-1" and ds.tau_t.attrs["units"] == "Pa"
    assert "IAPWS" in ds.attrs["environment_sources"]


def test_grain_size_sweep_as_dataarray_dimension():
    d = xr.DataArray(np.array([1e-4, 1e-3]), dims="d", coords={"d": [1e-4, 1e-3]})
    ds = sedxr.rebound_threshold(Environment.mars(d=d), c_coh=1.0)
    assert ds.theta_rt.dims == ("d",) and np.all(ds.C > 0)
    # cohesion matters more for the finer grain (C ∝ 1/d)
    plain = sedxr.rebound_threshold(Environment.mars(d=d))
    ratio = ds.theta_rt / plain.theta_rt
    assert float(ratio[0]) > float(ratio[1]) > 1


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_are_documented_and_physical(name):
    env = getattr(Environment, name)(d=250e-6)
    assert env.s > 1 and env.Ga > 0
    assert getattr(Environment, name).__doc__.count("-") >= 3
    ds = sedxr.rebound_threshold(env)
    assert 1e-4 < float(ds.theta_rt) < 0.3 and 0.005 < float(ds.u_star_t) < 3.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(d=-1e-4, rho_p=2650, rho_f=1000, nu=1e-6), "d = -0.0001"),
    (dict(d=1e-4, rho_p=900, rho_f=1000, nu=1e-6), "must exceed rho_f"),
    (dict(d=1e-4, rho_p=2650, rho_f=1000, nu=0.0), "nu = 0.0"),
    (dict(d=1e-4, rho_p=2650, rho_f=1000, nu=1e-6, g=np.nan), "g = nan"),
])
def test_environment_bad_input(kwargs, message):
    with pytest.raises(ValueError) as err:
        Environment(**kwargs)
    assert message in str(err.value)


def test_unknown_preset():
    with pytest.raises(ValueError, match="unknown preset 'pluto'"):
        Environment.preset("pluto", d=1e-4)


# --- closed-form limits: the full model approaches each in its regime -------------------

def test_viscous_saltation_limit_eqs_19_20():
    # Regime: large s with sqrt(s) Ga of a few hundred (saltation, Re_zbar << 1).
    s = np.array([1e5, 1e7, 1e9])
    Ga = 300.0 / np.sqrt(s)
    ds = sedxr.rebound_threshold(s, Ga)
    err_theta = np.abs(ds.theta_rt / A.viscous_saltation_threshold(s, Ga) - 1).values
    err_Z = np.abs(ds.Z / A.viscous_saltation_thickness(s, Ga) - 1).values
    # measured: 37% at s = 1e5, 0.2% at 1e7, 0.5% at 1e9 (the limit is crossed, not approached monotonically)
    assert np.all(err_theta[1:] < 0.01) and err_theta[0] > 10 * err_theta[1:].max()
    assert np.all(err_Z[1:] < 0.02)


def test_rough_saltation_limit_eqs_22_23():
    # Regime: Ga -> inf and s -> inf; the neglected V_x/U_x decays only like 1/ln s, so
    # the ratio approaches 1 slowly (1.96 at s = 1e2, 1.18 at s = 1e12).
    s = np.array([1e2, 1e4, 1e6, 1e9, 1e12])
    ds = sedxr.rebound_threshold(s, 1e8)
    ratio_theta = (ds.theta_rt / A.rough_saltation_threshold(s)).values
    ratio_Z = (ds.Z / A.rough_saltation_thickness(s)).values
    assert np.all(np.diff(ratio_theta) < 0) and 1.0 < ratio_theta[-1] < 1.2
    assert np.all(np.diff(ratio_Z) < 0) and 1.0 < ratio_Z[-1] < 1.2
    # the closed form solves its own implicit equation (22) exactly
    th = A.rough_saltation_threshold(2000.0)
    p = sedxr.ModelParameters()
    rhs = 4 * p.kappa**2 * p.mu_b0 / (3 * np.log(120 * p.alpha**2 * 2000.0 * th / (p.kappa**2 * p.mu_b0**2)) ** 2)
    assert th == pytest.approx(rhs, rel=1e-13)


def test_rough_saltation_limits_keep_dataarray_labels():
    """A labelled s gives labelled limits, equal to the plain-array values."""
    s = xr.DataArray([1e2, 2e3, 1e5], dims="s", coords={"s": [1e2, 2e3, 1e5]}, name="s")
    for func in (A.rough_saltation_threshold, A.rough_saltation_thickness):
        out = func(s)
        assert isinstance(out, xr.DataArray) and out.dims == ("s",)
        np.testing.assert_array_equal(out["s"].values, s.values)
        np.testing.assert_allclose(out.values, func(s.values), rtol=1e-15)


def test_minimum_estimate_eq_21_and_location_eq_24():
    Ga = np.geomspace(1e-2, 1e6, 2001)
    for s in (10.0, 1e3, 1e5, 1e7):
        ds = sedxr.rebound_threshold(s, Ga)
        i = int(np.argmin(ds.theta_rt.values))
        # eq. (21) is an order-of-magnitude estimate ("≳"): within a factor 2 (0.63-1.66 measured)
        assert 0.5 < float(ds.theta_rt[i]) / A.minimum_threshold(s) < 2.0
        # eq. (24) estimates Re_zbar at the minimum: within a factor 2.5 of the full model
        assert 0.4 < A.reynolds_zbar_smooth(s, Ga[i]) / float(ds.Re_zbar[i]) < 2.5


# --- regimes --------------------------------------------------------------------------

def test_transport_regime_labels():
    ds = sedxr.rebound_threshold(xr.DataArray([2.65, 2000.0], dims="s"), 20.0)
    assert list(regimes.transport_regime(ds.S).values) == ["bedload", "saltation"]
    assert regimes.transport_regime(0.95) == "saltation"
    with pytest.raises(ValueError, match="threshold = 1.5"):
        regimes.is_saltation(ds.S, 1.5)


def test_intermittency_regimes():
    theta_rt = 0.01
    Theta = xr.DataArray([0.005, 0.012, 0.016, 0.025], dims="Theta")
    air = regimes.intermittency_regime(Theta, theta_rt, s=2000.0)  # Θ_e = 1.5 Θ_r
    water = regimes.intermittency_regime(Theta, theta_rt, s=2.65)  # Θ_e = 2 Θ_r
    assert list(air.values) == [1, 2, 3, 3]
    assert list(water.values) == [1, 2, 2, 3]
    assert list(regimes.intermittency_regime(Theta, theta_rt, ratio=3.0).values) == [1, 2, 2, 2]
    with pytest.raises(ValueError, match="needs s"):
        regimes.intermittency_regime(Theta, theta_rt)
    with pytest.raises(ValueError, match="must be > 1"):
        regimes.intermittency_regime(Theta, theta_rt, ratio=0.5)
