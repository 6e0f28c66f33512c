"""The cessation protocol (paper Sections 3.1.2 and 4.1)."""

import numpy as np
import pytest
import xarray as xr

from sedxr import analysis as A
from sedxr import dem
from sedxr.analysis import threshold_from_load
from sedxr.testing import assert_cf_compliant

THETAS = [0.25, 0.17, 0.12]
# a small bed needs ~100 time units to erode to its mobile state (measured: with 60 the load
# still grows through the stages); the stages are short, so this tests the protocol, not physics
# (every stage runs, though near 0.1 this bed may cease: the point is the protocol)
KW = dict(stage_duration=30.0, sample_every=1.0, stop_ratio=0.0)
SPINUP = 120.0


def small_bed():
    return dem.sediment_bed(2.65, 20, THETAS[0], length=30, layers=6, seed=1, settle_time=10)


@pytest.fixture(scope="module")
def series():
    return dem.cessation(small_bed(), THETAS, spinup=SPINUP, progress=False, **KW)


def test_one_stage_per_theta_with_decays(series):
    assert series.Theta.values.tolist() == THETAS
    assert series.M_t.dims == ("Theta", "stage_time") and series.sizes["stage_time"] == 30
    assert np.all(series.M > 0) and series.M.attrs["units"] == "1"
    # each stage's steady average is the mean of its own series after the detected start
    for th in THETAS:
        st = series.sel(Theta=th)
        kept = st.Q_t.where(st.stage_time >= float(st.time_start) - 1e-9).mean()
        assert float(st.Q) == pytest.approx(float(kept), rel=1e-10)
        # and its drift check is the one of the same part of the M series
        ref = A.steady_drift(st.M_t, start=float(st.time_start) - 1e-9, dim="stage_time")
        np.testing.assert_allclose([float(st.M_drift), float(st.M_drift_sem)],
                                   [float(ref.drift), float(ref.drift_sem)], rtol=1e-10)


def test_threshold_from_the_series(series):
    assert series.M.values[0] > series.M.values[1:].max()  # the load falls from the mobile stage
    fit = threshold_from_load(series)
    # too short and small for a physical value; the fit must still be well defined
    assert np.isfinite(float(fit.theta_rt)) and float(fit.theta_rt) < THETAS[-1]


def test_resume_from_checkpoint_equals_uninterrupted(series, tmp_path):
    # a run stopped after two stages and resumed gives bitwise the same stages (serial kernels)
    dem.cessation(small_bed(), THETAS[:2], spinup=SPINUP, progress=False, checkpoint=tmp_path, **KW)
    resumed = dem.cessation(small_bed(), THETAS, spinup=SPINUP, progress=False, checkpoint=tmp_path, **KW)
    np.testing.assert_array_equal(resumed.M.values, series.M.values)
    np.testing.assert_array_equal(resumed.M_t.values, series.M_t.values)
    assert_cf_compliant(tmp_path / "stages.nc")
    with pytest.raises(ValueError, match="not a prefix"):
        dem.cessation(small_bed(), [0.25, 0.1], progress=False, checkpoint=tmp_path, **KW)


def test_stages_record_their_cpu_time(series, tmp_path):
    """Each stage records the CPU time of the thread that ran it (one core's work, at most its
    wall time); a checkpoint written before it was recorded resumes with NaN for its stages."""
    cpu, wall = series.stage_cpu_time.values, series.stage_wall_time.values
    assert np.all(cpu > 0) and np.all(cpu <= wall + 1e-3) and series.stage_cpu_time.attrs["units"] == "s"
    dem.cessation(small_bed(), THETAS[:2], spinup=SPINUP, progress=False, checkpoint=tmp_path, **KW)
    with xr.open_dataset(tmp_path / "stages.nc") as done:
        old = done.load().drop_vars("stage_cpu_time")
    old.to_netcdf(tmp_path / "stages.nc")
    resumed = dem.cessation(small_bed(), THETAS, spinup=SPINUP, progress=False, checkpoint=tmp_path, **KW)
    assert np.isnan(resumed.stage_cpu_time.values[:2]).all() and resumed.stage_cpu_time.values[2] > 0
    np.testing.assert_array_equal(resumed.M.values, series.M.values)
    # the series summary carries them, and their sum only where every stage recorded it
    from sedxr.sweep.thresholds import series_summary

    kw = dict(m_min=0.0, q_min=0.0, setup=0.0, theta_rt_model=0.07)
    whole = series_summary(series, threshold_from_load(series), **kw)
    assert float(whole.stages_cpu_time) == pytest.approx(cpu.sum()) and whole.stages_cpu_time.attrs["units"] == "s"
    assert np.isnan(float(series_summary(resumed, threshold_from_load(resumed), **kw).stages_cpu_time))
    assert "stage_cpu_time" not in series_summary(series.drop_vars("stage_cpu_time"), threshold_from_load(series), **kw)


def test_resume_after_the_spinup_equals_uninterrupted(series, tmp_path, monkeypatch):
    # interrupted during the first stage: the spin-up is kept and the rerun starts from it
    import sedxr.dem.protocol as P

    real = P.run_stage

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(P, "run_stage", interrupted)
    with pytest.raises(KeyboardInterrupt, match="before the first stage"):
        dem.cessation(small_bed(), THETAS, spinup=SPINUP, progress=False, checkpoint=tmp_path, **KW)
    assert (tmp_path / "spinup.npz").exists() and not (tmp_path / "stages.nc").exists()
    with pytest.raises(ValueError, match="holds a spin-up"):
        dem.cessation(small_bed(), THETAS, spinup=SPINUP / 2, progress=False, checkpoint=tmp_path, **KW)
    monkeypatch.setattr(P, "run_stage", real)
    resumed = dem.cessation(small_bed(), THETAS, spinup=SPINUP, progress=False, checkpoint=tmp_path, **KW)
    np.testing.assert_array_equal(resumed.M_t.values, series.M_t.values)
    assert not (tmp_path / "spinup.npz").exists()  # superseded by the stages


@pytest.mark.parametrize("kwargs, message", [
    (dict(thetas=[0.1, 0.2]), "must decrease strictly"),
    (dict(thetas=[0.2]), "at least two"),
    (dict(thetas=[0.2, -0.1]), "finite and > 0"),
    (dict(thetas=[0.2, 0.1], stage_duration=5.0), "at least 10 sampling windows"),
    (dict(thetas=[0.2, 0.1], stop_ratio=1.5), "stop_ratio = 1.5"),
    (dict(thetas=[0.2, 0.1], relax_fluid="soft"), "relax_fluid = 'soft'"),
    (dict(thetas=[0.2, 0.1], spinup=-1.0), "spinup = -1.0"),
])
def test_bad_protocol_input(kwargs, message):
    args = {**KW, **kwargs}
    with pytest.raises(ValueError, match=message):
        dem.cessation(None, args.pop("thetas"), progress=False, **args)


def _fluid_stress(sc):
    """tau = rho_f (nu + l^2 |u'|) u' on the interior faces (the implicit update's flux)."""
    du = np.diff(sc.u) / np.diff(sc.zc)
    lf = sc.lf[1:-1]
    return sc.zf[1:-1], sc.rho_f * (sc.nu + lf * lf * np.abs(du)) * du


def test_stage_start_relaxes_the_fluid_to_the_new_theta():
    """Without the relaxation the new top stress reaches the bed only by diffusion through
    the column: 10 time units after Theta 0.13 -> 0.08 the stress above the grains is
    still near 0.13; relaxed, it is the new Theta above the grains at once (1e-6)."""
    bed = small_bed()
    bed.set_theta(0.13)
    bed.step(int(20.0 / bed.params.dt))
    top = float((bed.z + 0.5 * bed.d).max())
    lagging = bed.copy()
    lagging.set_theta(0.08)
    lagging.step(int(10.0 / bed.params.dt))
    z, tau = _fluid_stress(lagging)
    assert np.all(tau[(z > top + 1) & (z < top + 10)] > 0.11)
    bed.set_theta(0.08)
    bed.relax_fluid()
    z, tau = _fluid_stress(bed)
    above = z > top + 0.5
    np.testing.assert_allclose(tau[above], 0.08, rtol=1e-6)


def test_scaled_stage_start_carries_the_new_stress():
    """Over a glued bed in a turbulent column (Re_d = 40 -> 28), scaling u by sqrt(Θ2/Θ1) is close
    to the steady column at Θ2: the mixing-length stress scales exactly, but the wall damping of
    the mixing length depends on u, so the shear rate 2 d above the bed is 4 % below (measured
    0.958-0.998 of it above 2 d, u 0.973-0.980).  Θ unchanged, the scaled start is the run
    without one, bit for bit."""
    bed = dem.sediment_bed(2.65, 20.0, 0.5, length=40, layers=5, fluid=False, seed=1)

    def column(theta):
        return dem.Scene(bed.x, bed.z, bed.d, glued=np.ones(bed.n, bool), length=bed.length, s=2.65, Ga=40.0,
                         Theta=theta, contacts=False, gravity=False, drag=True, fluid=True, column_height=60.0)

    a, b = column(1.0), column(0.5)
    a.scale_fluid(np.sqrt(0.5))
    far = (a.zc > bed.bed_top + 2.0) & (a.zc < a.zc[-1] - 2.0)
    np.testing.assert_allclose(np.gradient(a.u, a.zc)[far], np.gradient(b.u, b.zc)[far], rtol=0.05)
    np.testing.assert_allclose(a.u[far], b.u[far], rtol=0.03)
    with pytest.raises(ValueError, match="factor"):
        a.scale_fluid(0.0)
    kw = dict(KW, stage_duration=20.0)
    plain = dem.cessation(small_bed(), THETAS[:2], spinup=20.0, progress=False, relax_fluid=False, **kw)
    scaled = dem.cessation(small_bed(), [THETAS[0], THETAS[0] * 0.999999], spinup=20.0, progress=False,
                           relax_fluid="scale", **kw)
    assert scaled.attrs["relax_fluid"] == "scale" and plain.attrs["relax_fluid"] == 0
    np.testing.assert_array_equal(scaled.M_t.isel(Theta=0).values, plain.M_t.isel(Theta=0).values)


def test_a_series_dead_from_its_first_stage_stops_there():
    """Spun up mobile, then every stage far below threshold: the first stage's own Q is no
    reference, the spin-up's is; the series stops after one stage and records both."""
    bed = dem.sediment_bed(2.65, 20, 0.25, length=30, layers=6, seed=1, settle_time=10)
    dead = dem.cessation(bed, [0.02, 0.015, 0.01], spinup=SPINUP, spinup_theta=0.25, progress=False,
                         stage_duration=30.0, sample_every=1.0, stop_ratio=0.02)
    assert dead.sizes["Theta"] == 1 and dead.attrs["stages_run"] == 1
    assert dead.attrs["spinup_Q"] > 0 and float(dead.Q[0]) < 0.02 * dead.attrs["spinup_Q"]
