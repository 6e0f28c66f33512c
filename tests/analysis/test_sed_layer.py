"""Transport-layer quantities on synthetic profiles with known answers (paper Section 2.2, 3.2).

The reference dataset (``_synthetic_sed.exponential_bed``) has exact bin averages of an
exponential concentration rho0 exp(-(z - z0)/lam) above the bed top z0 = 5 d, a hydrostatic
P_zz, a linear <v_x> and u_x above z0, P_zx = -0.63 P_zz, and a contact share c = 0.3 of
P_zz in the transport layer.  With the grid top 15 lam above z0 the truncation of the
infinite integrals is exp(-15) ~ 3e-7 relative, below every tolerance used here.
"""

import numpy as np
import pytest
import xarray as xr

from sedxr import analysis as A

import _synthetic_sed as syn

DZ = syn.DZ
LAM = syn.LAM
SQS = np.sqrt(syn.S_RATIO)
ZR = 6.0 + 0.3 * DZ  # an off-grid bed surface inside the exponential part


@pytest.fixture(scope="module")
def bed():
    return syn.exponential_bed().isel(time=0)


def test_layer_integral_exact_for_bin_averages(bed):
    """Whole bins are exact sums; the cut bin is reconstructed linearly, error O(h^3 rho'')
    with h <= dz: at most rho dz^3/(6 lam^2) ~ 2e-5 absolute, 1e-4 relative; measured 1e-7 for
    this cut, so the tolerance 2e-6 relative is tight and still 20 x the measured error."""
    mr = A.M_r(bed, z_r=ZR)
    exact = syn.RHO0 * LAM * np.exp(-(ZR - syn.Z0) / LAM)
    assert float(mr) == pytest.approx(exact, rel=2e-6)
    # on a bin edge there is no reconstruction at all: exact to round-off (and truncation 3e-7)
    assert float(A.M_r(bed, z_r=6.0)) == pytest.approx(syn.RHO0 * LAM * np.exp(-1.0), rel=1e-6)
    assert mr.attrs["units"] == "1" and "M_r" in mr.name and "rho_p d" in mr.attrs["long_name"]
    # the slope term matters: piecewise-constant bins would be off by
    # rho' ((e - c)^2 - (z_r - c)^2)/2 = 5.8e-5, i.e. 2.7e-4 relative
    j = int(ZR // DZ)
    pc = float(bed.rho[j + 1:].sum()) * DZ + float(bed.rho[j]) * ((j + 1) * DZ - ZR)
    assert abs(pc / exact - 1) > 1e-4


def test_layer_averages_analytic(bed):
    """Eq. (6) with the analytic profiles: V_x = a + b (z_r - z0) + b lam, V_z = sqrt(sig2),
    Z = lam, Z_c = c lam, S = 1 - c, U_x = u0 + u1 (z_r - z0) + u1 lam (velocities / sqrt(s)).

    Tolerances: V_x uses exact bin averages of rho v_x (reconstruction error 2e-6 relative,
    tolerance 1e-5); Z and U_x weight point values z_k, u_k with bin-averaged rho, the
    engine's convention "a grain counts at its bin centre", which differs from the exact
    average by rho'' dz^2/24-type terms: dz^2/(12 lam^2) = 2.1e-4 relative (tolerance 3e-4).
    Z_c and sV_z^2 are ratios of proportional profiles: exact to round-off."""
    lay = A.transport_layer(bed, z_r=ZR)
    vx_ref = syn.A_VX + syn.B_VX * (ZR - syn.Z0 + LAM)
    assert float(lay.Vx) * SQS == pytest.approx(vx_ref, rel=1e-5)
    assert float(lay.Vz) * SQS == pytest.approx(np.sqrt((1 - syn.C_CONTACT) * LAM), rel=1e-12)
    assert float(lay.Z) == pytest.approx(LAM, rel=3e-4)
    assert float(lay.zbar) == pytest.approx(ZR + LAM, rel=3e-4)
    assert float(lay.Zc) == pytest.approx(syn.C_CONTACT * LAM, rel=1e-12)
    assert float(lay.Zt) == pytest.approx((1 - syn.C_CONTACT) * LAM, rel=1e-12)
    assert float(lay.Z_P) == pytest.approx(LAM, rel=1e-12)   # eq. (11): hydrostatic P_zz = lam rho
    assert float(lay.S) == pytest.approx(1 - syn.C_CONTACT, rel=3e-4)
    ux_ref = syn.U0 + syn.U1 * (ZR - syn.Z0 + LAM)
    assert float(lay.Ux) * SQS == pytest.approx(ux_ref, rel=3e-4)
    assert float(lay.Q_r_star) == pytest.approx(float(lay.M_r) * vx_ref / SQS, rel=1e-5)
    for name, v in lay.data_vars.items():
        assert v.attrs.get("units") is not None and v.attrs.get("long_name"), name
    assert "sqrt((s-1) g d)" in lay.Vx.attrs["long_name"]


def test_layer_average_inference_and_explicit(bed):
    """rho_* names are mass-weighted; plain fields are multiplied by rho."""
    a = A.layer_average(bed, "rho_vx", z_r=ZR)
    b = A.layer_average(bed, bed.rho_vx / bed.rho.where(bed.rho > 0).fillna(0), z_r=ZR)
    c = A.layer_average(bed, bed.rho_vx, z_r=ZR, mass_weighted=True)
    np.testing.assert_allclose(float(a), float(c), rtol=1e-14)
    np.testing.assert_allclose(float(a), float(b), rtol=1e-12)
    # a constant field averages to itself exactly
    assert float(A.layer_average(bed, xr.ones_like(bed.rho) * 2.5, z_r=ZR)) == pytest.approx(2.5, rel=1e-14)
    with pytest.raises(TypeError, match="variable name or a DataArray"):
        A.layer_average(bed, 3.0, z_r=ZR)


def _tanh_bed(offset):
    """Exponential bed with <v_x> = V (1 + tanh((z - z1)/w))/2: the production rate P_zz d<v_x>/dz
    (hydrostatic P_zz = lam rho above z0) peaks where d ln/dz = -1/lam - (2/w) tanh(u) = 0,
    z* = z1 - w artanh(w/(2 lam))."""
    e, zc, rho, rho_vx, pzz, _ = syn.exponential_profiles()
    w, V = 0.5, 3.0
    zstar = 5.5 + offset * DZ
    z1 = zstar + w * np.arctanh(w / (2 * LAM))
    vx = V * (1 + np.tanh((zc - z1) / w)) / 2
    return syn.assemble(zc, rho=rho, rho_vx=rho * vx, pzz=pzz).isel(time=0), zstar


@pytest.mark.parametrize("offset", [0.0, 0.3, 0.5, 0.8])
def test_bed_surface_subgrid(offset):
    """z_r from the analytic maximum within 0.05 dz (measured: <= 0.034 dz across a bin, the
    O(dz^2) error of the centred difference of <v_x> and of the parabola); the grid maximum
    alone is off by |offset - 1/2| dz (bin centres lie at offset 1/2), up to dz/2."""
    ds, zstar = _tanh_bed(offset)
    zr = A.bed_surface(ds, smooth=None)
    assert abs(float(zr) - zstar) < 0.05 * DZ
    grid = float(A.bed_surface(ds, refine=False, smooth=None))
    assert grid in ds.z.values
    if abs(offset - 0.5) > 0.2:
        assert abs(grid - zstar) > 0.2 * DZ  # so the refinement is what passes the test above
    assert zr.name == "z_r" and zr.attrs["units"] == "1"


def test_bed_surface_window_and_smoothing():
    ds, zstar = _tanh_bed(0.3)
    # excluding the peak moves the maximum to the window edge
    assert float(A.bed_surface(ds, z_max=5.0)) <= 5.0
    # the default running mean over 0.5 d (10 bins) changes a smooth peak by far less than a
    # bin: a box of width b shifts it by O(b^2/24 d^3 ln f/dz^3 / d^2 ln f/dz^2) ~ 4e-3 d here
    assert abs(float(A.bed_surface(ds)) - zstar) < 0.3 * DZ
    with pytest.raises(ValueError, match="smooth"):
        A.bed_surface(ds, smooth=-1.0)


def test_bed_surface_empty_is_nan(bed):
    ds = bed.copy()
    ds["rho"] = ds.rho * 0
    assert np.isnan(float(A.bed_surface(ds)))


def test_friction_linear_stress_profile():
    """Linear P_zz = A (H - z) and P_zx = -(B0 + B1 z): mu(z) = (B0 + B1 z)/(A (H - z)) at every
    centre, and mu_b at an off-grid z_r is exact because linear interpolation of linear
    stresses is exact (tolerance 1e-12, round-off)."""
    e, zc = syn.grid()
    H, a, b0, b1 = 20.0, 0.8, 0.2, 0.05
    rho = np.full(zc.size, 0.5)
    pzz = a * (H - zc)
    pzx = -(b0 + b1 * zc)
    ds = syn.assemble(zc, rho=rho, rho_vx=rho, pzz=pzz, pzx=pzx).isel(time=0)
    mu = A.friction_profile(ds)
    np.testing.assert_allclose(mu.values, (b0 + b1 * zc) / (a * (H - zc)), rtol=1e-12)
    z_r = 7.3333
    assert float(A.mu_b(ds, z_r=z_r)) == pytest.approx((b0 + b1 * z_r) / (a * (H - z_r)), rel=1e-12)
    # outside the grid centres there is nothing to interpolate
    assert np.isnan(float(A.mu_b(ds, z_r=-1.0)))


def test_mu_b_and_mu_bar_constant_ratio(bed):
    """P_zx = -0.63 P_zz everywhere: mu_b = mu_bar = 0.63 (the paper's mu_b^o) to round-off."""
    assert float(A.mu_b(bed, z_r=ZR)) == pytest.approx(syn.MU0, rel=1e-12)
    assert float(A.mu_bar(bed, z_r=ZR)) == pytest.approx(syn.MU0, rel=1e-12)


def test_updown_and_alpha(bed):
    """<v_x>_up/down = <v_x> -/+ dvx and <v_z>_up/down = +/- cvz at every height:
    alpha = dvx / vbar_x (eq. 9) and dvz = cvz/sqrt(s) exactly (round-off and the 2e-6
    V_x reconstruction error: tolerance 1e-5)."""
    ud = A.updown_averages(bed, z_r=ZR)
    vx_ref = syn.A_VX + syn.B_VX * (ZR - syn.Z0 + LAM)
    assert float(ud.alpha) == pytest.approx(syn.DVX / vx_ref, rel=1e-5)
    assert float(ud.dvz) == pytest.approx(syn.CVZ / SQS, rel=1e-12)
    assert float(ud.vx_down - ud.vx_up) == pytest.approx(2 * syn.DVX / SQS, rel=1e-5)
    ar = A.alpha_ratio(bed, z_r=ZR)
    # a single run is its own reference: x_S3b = V_x / mu_b, so alpha_S3b = mu_b V_z / V_x
    lay = A.transport_layer(bed, z_r=ZR)
    assert float(ar.alpha_S3b) == pytest.approx(float(lay.mu_b * lay.Vz / lay.Vx), rel=1e-12)
    assert float(ar.alpha_S3a) == pytest.approx(float(lay.mu_bar * ud.dvz / lay.Vx), rel=1e-12)


def test_alpha_reference_in_a_sweep():
    """In a sweep the reference [mu_b^-2 V_x] is taken at the smallest Theta."""
    sw = A.time_average(syn.sweep(noise=0.0), start=0)
    ar = A.alpha_ratio(sw)
    lay = A.transport_layer(sw)
    ref = (lay.Vx / lay.mu_b**2).isel(Theta=0)
    np.testing.assert_allclose(ar.x_S3b.values, np.sqrt(ref * lay.Vx).transpose(*ar.x_S3b.dims).values,
                               rtol=1e-12)
    near = A.alpha_ratio(sw, reference=0.12)
    np.testing.assert_allclose(near.x_S3b.values,
                               np.sqrt((lay.Vx / lay.mu_b**2).sel(Theta=0.12) * lay.Vx)
                               .transpose(*near.x_S3b.dims).values, rtol=1e-12)


def test_transport_rate_load_and_velocity(bed):
    """Series and profile integrals agree (all grains on the grid in the synthetic data, as in
    the engine's own test): Q* = Q/sqrt(s), M = Q^2/int rho v_x^2 dz."""
    q = float((bed.rho_vx * DZ).sum())
    qq = float((bed.rho_vxvx * DZ).sum())
    for src in ("series", "profiles", "auto"):
        assert float(A.transport_rate(bed, source=src)) == pytest.approx(q / SQS, rel=1e-12)
        assert float(A.flux_weighted_velocity(bed, source=src)) == pytest.approx(qq / q / SQS, rel=1e-12)
        assert float(A.load(bed, source=src)) == pytest.approx(q * q / qq, rel=1e-12)
    no_series = bed.drop_vars(["Q", "M", "vq"])
    assert A.load(no_series).attrs["source"] == "profiles"
    with pytest.raises(ValueError, match="source"):
        A.load(bed, source="nope")


def test_velocity_distribution_units(bed):
    """p(v_hat) with v_hat = v sqrt((s + 1/2)/s): still normalised, mean scaled by that factor
    (the sums are exact: tolerance 1e-12)."""
    vd = A.velocity_distribution(bed)
    f = np.sqrt((syn.S_RATIO + 0.5) / syn.S_RATIO)
    dvh = 0.1 * f
    assert float((vd.p_vx * dvh).sum()) == pytest.approx(1.0, rel=1e-12)
    mean_code = float((bed.vx_count * bed.vx_bin).sum() / bed.vx_count.sum())
    assert float((vd.p_vx * vd.vx_hat * dvh).sum()) == pytest.approx(mean_code * f, rel=1e-12)
    assert "ghat" in vd.p_vx.attrs["long_name"]


@pytest.mark.parametrize("drop, func, hint", [
    ("Pc_zz", lambda ds: A.bed_surface(ds, stress="direct"), "contacts=True"),
    ("rho_az", lambda ds: A.mu_b(ds, z_r=ZR, stress="balance"), "non-contact"),
    ("ux", A.Ux, "fluid=True"),
    ("rho_vx_up", A.updown_averages, "ascending"),
    ("vx_count", A.velocity_distribution, "hist_edges"),
    ("rho_az", A.momentum_balance, "non-contact"),
])
def test_missing_variable_errors(bed, drop, func, hint):
    with pytest.raises(A.MissingVariableError, match=rf"'{drop}'.*{hint}"):
        func(bed.drop_vars(drop))


def test_missing_s_coordinate(bed):
    with pytest.raises(A.MissingVariableError, match="'s'"):
        A.Vx(bed.drop_vars("s"), z_r=ZR)


def test_default_smoothing_ignores_a_single_grain_spike():
    """Engine runs near threshold leave bins between grain layers that a grain visits rarely
    (measured: rho = 0.003 with <v_x> = 0.02 inside a static bed at z = 2.7 d); deep in the
    bed P_zz is large, so the unsmoothed production rate peaks there.  The default running
    mean (0.5 d) dilutes the spike by the bin's small mass and keeps z_r at the surface."""
    ds, zstar = _tanh_bed(0.3)
    k = int(2.7 // DZ)
    rho = ds.rho.values.copy()
    mvx = ds.rho_vx.values.copy()
    rho[k] = 0.003
    mvx[k] = 0.003 * 2.0   # <v_x> = 2 in that bin, while the bed around is at rest
    ds["rho"] = ("z", rho)
    ds["rho_vx"] = ("z", mvx)
    assert float(A.bed_surface(ds, smooth=None, z_min=None)) < 3.0
    assert abs(float(A.bed_surface(ds, z_min=None)) - zstar) < 0.3 * DZ


def test_rarely_visited_edge_bin_above_the_glued_layer_is_ignored():
    """Measured on a 200 d bed (s = 2.65, Theta = 0.13): just above the glued layer a bin
    with rho = 1e-5 and <v_x> = -0.07 (a few grain-centre visits) borders empty bins; the
    smoothed <v_x> there has a one-sided difference quotient of ~1/d that, times the full
    bed weight P_zz, won the maximum (z_r = 1.08 d instead of 9.7 d).  Densities below
    rho_min = 1e-3 leave <v_x> undefined, so z_r stays at the surface."""
    ds, zstar = _tanh_bed(0.3)
    rho = ds.rho.values.copy()
    mvx = ds.rho_vx.values.copy()
    k = int(1.1 // DZ)
    rho[: k + 1] = 0.0
    mvx[: k + 1] = 0.0
    rho[k] = 1e-5
    mvx[k] = 1e-5 * -0.07
    ds["rho"] = ("z", rho)
    ds["rho_vx"] = ("z", mvx)
    assert float(A.bed_surface(ds, rho_min=0.0, z_min=None)) < 1.5
    assert abs(float(A.bed_surface(ds, z_min=None)) - zstar) < 0.3 * DZ
    # the default floor (1 d below the top of the dense bed) excludes it as well
    assert abs(float(A.bed_surface(ds, rho_min=0.0)) - zstar) < 0.3 * DZ
    with pytest.raises(ValueError, match="rho_min"):
        A.bed_surface(ds, rho_min=-1.0)


def test_floor_excludes_a_deep_maximum():
    """A ceased stage: creep deep in the bed under the full bed weight wins the unbounded
    maximum (measured: z_r = 1.94 d for a surface at 11.3 d, s = 2000, Θ = 0.0058).  The
    default floor, 1 d below the top of the dense bed, keeps the search at the surface."""
    ds, zstar = _tanh_bed(0.3)
    top = float(A.dense_bed_top(ds))
    assert top - 1.0 < zstar < top + 1.0
    mvx = ds.rho_vx.values.copy()
    k = int(1.5 // DZ)
    mvx[k:k + 20] += ds.rho.values[k:k + 20] * np.linspace(0.0, 0.5, 20)   # creep, 1 d thick
    ds["rho_vx"] = ("z", mvx)
    assert float(A.bed_surface(ds, z_min=None)) < 3.0
    assert abs(float(A.bed_surface(ds)) - zstar) < 0.3 * DZ
    with pytest.raises(ValueError, match="z_min"):
        A.bed_surface(ds, z_min="top")
    with pytest.raises(ValueError, match="fraction"):
        A.dense_bed_top(ds, fraction=0.0)


def test_balance_stresses_equal_direct_ones_in_steady_state_and_errors(bed):
    """Engine-like data obey the momentum balance: P from -int rho<a> equals P^t + P^c to
    round-off (the synthetic sources are the exact inverse of the bin-average integral)."""
    for comp in ("zx", "zz"):
        d = A.particle_stress(bed, comp, stress="direct")
        b = A.particle_stress(bed, comp, stress="balance")
        np.testing.assert_allclose(b.values, d.values, rtol=1e-9, atol=1e-12 * float(abs(d).max()))
        assert A.particle_stress(bed, comp).identical(b)                          # auto: balance
        assert A.particle_stress(bed.drop_vars(f"rho_a{comp[1]}"), comp).identical(d)   # auto: direct
    assert float(A.mu_b(bed, z_r=ZR, stress="balance")) == pytest.approx(float(A.mu_b(bed, z_r=ZR, stress="direct")),
                                                                        rel=1e-9)
    with pytest.raises(ValueError, match="stress='sampled'"):
        A.mu_b(bed, z_r=ZR, stress="sampled")
    with pytest.raises(ValueError, match="comp='xx'"):
        A.particle_stress(bed, "xx")


def test_layer_integral_ignores_undefined_values_below_z_r(bed):
    """A profile undefined in the bed (e.g. a velocity where rho = 0) does not poison the
    integral above z_r; undefined values above z_r do."""
    prof = bed.rho.where(bed.z > 5.5)
    assert float(A.layer_integral(prof, ZR)) == pytest.approx(float(A.layer_integral(bed.rho, ZR)), rel=1e-12)
    assert np.isnan(float(A.layer_integral(bed.rho.where(bed.z < 8.0), ZR)))


def test_a_grid_that_cuts_the_layer_is_measured_and_warned_about(bed):
    """grid_top_share is eq. (11)'s boundary term at the grid's top, (H - z_r) P_zz(H) over
    int_{z_r}^H P_zz dz.  For the exponential layer cut at H = z_r + h lam it is
    h e^-h / (1 - e^-h) (0.157 at h = 3); the whole grid (15 lam) has 15 e^-15 ~ 5e-6.  The
    bin-centre value P_zz(H - dz/2) stands for P_zz(H): 1.2 dz/lam = 2.5 % relative, the
    tolerance 3 %.  A cut grid warns (SedxrWarning) and names sample_height; the whole one not."""
    import warnings

    from sedxr import SedxrWarning

    assert float(A.grid_top_share(bed, z_r=ZR)) < 1e-4
    with warnings.catch_warnings():
        warnings.simplefilter("error", SedxrWarning)
        assert float(A.transport_layer(bed, z_r=ZR).grid_top_share) < A.GRID_TOP_SHARE_MAX
    h = 3.0
    cut = bed.where(bed.z < ZR + h * LAM, drop=True)
    top = float(cut.z.max()) + DZ / 2
    h = (top - ZR) / LAM
    share = float(A.grid_top_share(cut, z_r=ZR))
    assert share == pytest.approx(h * np.exp(-h) / (1 - np.exp(-h)), rel=0.03)
    with pytest.warns(SedxrWarning, match=r"cuts the transport layer.*raise sample_height"):
        lay = A.transport_layer(cut, z_r=ZR)
    assert float(lay.grid_top_share) == share
    assert float(lay.Z) < LAM * (1 - 0.5 * share)  # the cut layer's Z misses its highest grains
