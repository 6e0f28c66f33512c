"""The fluid column and its coupling (docs/dem_model.md Verification 3 and 4)."""

import math

import numpy as np
import pytest

from sedxr import SedxrWarning, dem
from sedxr.dem.kernels import stepper as K
from sedxr.dem.kernels.fluid import (
    deposit,
    deposit2,
    gather,
    march_mixing_length,
    slice_fraction,
    slice_fractions,
    steady_profile,
)

from restart_check import assert_restart_is_bitwise
from static_check import assert_stays_static


def test_guo_julien_limits():
    """Eq. (A1): u+ = z+ in the viscous sublayer, (1/kappa) ln(9 z+) in the smooth log layer."""
    assert dem.guo_julien_f(0.1, 0.0) == pytest.approx(0.1, rel=1e-3)
    assert dem.guo_julien_f(1e5, 0.0) == pytest.approx(math.log(9e5) / 0.4, abs=1e-3)


@pytest.mark.parametrize("Ga,Theta", [(20.0, 1.0), (100.0, 0.1)])
def test_smooth_wall_law_of_the_wall(Ga, Theta):
    """Particle-free column from rest, relaxed with the run's implicit update: the profile
    matches Guo & Julien (2007) eq. (A1) with Re_d = 0 (smooth wall).

    The improved mixing length with R_c = 7 gives a maximum error of 3.8 % (in the buffer
    layer, z+ ~ 7) over z+ in [0.5, 2e3]; R_c = 7 minimises this maximum (6.5: 4.4 %,
    7.5: 4.3 %), so it is kept uncalibrated.  Bound: 4 %.
    """
    s = 2.65
    sc = dem.fluid_column(s, Ga, Theta, height=100.0)
    sc.u[:] = 0.0
    sc.lf[:] = 0.0
    sc.relax_fluid(tol=1e-11, max_iter=200000)
    us = math.sqrt(s * Theta)
    zp = sc.zc * us / sc.nu
    up = sc.u / us
    m = (zp > 0.5) & (zp < 2e3)
    gj = dem.guo_julien_f(zp[m], 0.0)
    err = np.abs(up[m] - gj) / gj
    assert err.max() < 0.04, (err.max(), zp[m][err.argmax()])
    # above the sublayer the shear stress is Theta throughout (steady, no grains)
    uf = np.zeros(sc.zf.size)
    lf = np.zeros(sc.zf.size)
    steady_profile(sc.zf, sc.nu, 0.4, 7.0, s * Theta, uf, lf)
    # time-stepped cells vs. the independent upward march: same model, O(dz^2) apart
    assert np.max(np.abs(sc.u - np.interp(sc.zc, sc.zf, uf))) < 2e-3 * uf.max()


@pytest.fixture(scope="module")
def glued_bed():
    bed = dem.sediment_bed(2.65, 20.0, 0.5, length=40, layers=5, fluid=False, seed=1)
    return bed


def _rough_column(bed, Ga, Theta=1.0, params=None):
    return dem.Scene(bed.x, bed.z, bed.d, glued=np.ones(bed.n, bool), length=bed.length, s=2.65,
                     Ga=Ga, Theta=Theta, contacts=False, gravity=False, drag=True, fluid=True,
                     column_height=150.0, params=params)


def test_rough_bed_log_layer(glued_bed):
    """Over a glued 5-row bed: a log layer with slope u*/kappa above a zero plane inside
    the top grain row (within 1 d of the bed surface), z0 constant along it (1 %)."""
    sc = _rough_column(glued_bed, 20.0)
    slope, zd, z0 = dem.log_layer(sc, glued_bed.bed_top + 5, glued_bed.bed_top + 19)
    assert slope == pytest.approx(0.4, rel=1e-3)
    assert abs(zd - glued_bed.bed_top) < 1.0
    assert z0.std() < 0.01 * z0.mean()


def test_log_layer_refuses_what_it_cannot_fit(glued_bed):
    """A range without fluid cells, or a dry scene, is refused by name (not a polyfit warning)."""
    sc = _rough_column(glued_bed, 20.0)
    with pytest.raises(ValueError, match="z_lo, z_hi"):
        dem.log_layer(sc, 500.0, 600.0)
    with pytest.raises(ValueError, match="fluid column"):
        dem.log_layer(glued_bed, 5.0, 19.0)


def _z0_ratio(bed, Ga, params=None):
    sc = _rough_column(bed, Ga, params=params)
    _, _, z0 = dem.log_layer(sc, bed.bed_top + 5, bed.bed_top + 19)
    return z0.mean() / dem.guo_julien_z0(Ga * math.sqrt(sc.Theta))


@pytest.fixture(scope="module")
def glued_beds():
    return [dem.sediment_bed(2.65, 20.0, 0.5, length=40, layers=5, fluid=False, seed=k) for k in range(4)]


@pytest.mark.parametrize("Ga", [10.0, 20.0, 50.0])
def test_rough_bed_z0_near_d_over_30(glued_beds, Ga):
    """z0 over the glued bed against Guo & Julien at the same Re_d (-> d/30 when rough).

    z0 of one 40 d bed depends on its top row: over four realisations the ratio to Guo &
    Julien spans 1.5-2.2, 1.6-3.1 and 1.8-3.6 at Re_d = 10, 20, 50, with means 1.8, 2.3 and
    2.5 (30 z0/d = 1.2, 1.6, 2.3).  Bound on the mean: a factor 3 (the roughness of a
    quasi-2D slab of spheres is not Nikuradse's sand, and z0 is an exponential of the
    velocity offset: a factor 3 in z0 is 1.1 u* in velocity, 8 % of u at 10 d above the
    bed); the mean has to rise with Re_d as Guo & Julien's roughness function does not."""
    ratios = [_z0_ratio(bed, Ga) for bed in glued_beds]
    assert 0.5 < np.mean(ratios) < 3.0, ratios


def test_paper_closure_warns_beyond_its_verified_range(glued_bed):
    """Over a bed at Re_d > 50 the paper's closure lets turbulence into the bed: a warning
    naming the remedy, and the measured deviation it states (z0 = 10 d/30 at Re_d = 200)."""
    with pytest.warns(SedxrWarning, match="mixing_phi_max=0.6"):
        sc = _rough_column(glued_bed, 200.0)
    _, zd, z0 = dem.log_layer(sc, glued_bed.bed_top + 5, glued_bed.bed_top + 19)
    assert 8.0 < 30.0 * z0.mean() < 13.0
    assert zd < glued_bed.bed_top - 0.5  # the zero plane has sunk into the bed


@pytest.mark.parametrize("Ga", [400.0, 1000.0, 3000.0])
def test_rough_bed_z0_fully_rough_hindered_mixing(glued_beds, Ga):
    """With the mixing length hindered by the solid (mixing_phi_max = 0.6, the bed's packing
    fraction) the fully rough law of the wall holds: over four bed realisations the mean z0
    is within a factor 2 of Guo & Julien's (-> d/30; measured mean ratios 0.97, 1.14, 1.32 at
    Re_d = 400, 1e3, 3e3, single beds 0.46-1.76), above a zero plane in the top grain row
    (measured -0.03 to 0.17 d from the bed surface)."""
    params = dem.Params(mixing_phi_max=0.6)
    ratios = []
    for bed in glued_beds:
        sc = _rough_column(bed, Ga, params=params)
        _, zd, z0 = dem.log_layer(sc, bed.bed_top + 5, bed.bed_top + 19)
        ratios.append(_z0_ratio(bed, Ga, params=params))
        assert abs(zd - bed.bed_top) < 0.5
    assert 0.5 < np.mean(ratios) < 2.0, ratios


def test_hindered_mixing_in_the_coupled_step():
    """The coupled fluid update marches l with the current phi (same as the free kernel),
    and l is hindered in the bed: below the bed surface it is smaller than without."""
    out = {}
    for phim in (0.0, 0.6):
        bed = dem.sediment_bed(2.65, 20.0, 0.6, length=20, layers=4, seed=2,
                               params=dem.Params(mixing_phi_max=phim, fluid_interval=10))
        bed.step(200)  # ends on a fluid update
        lf = np.zeros_like(bed.lf)
        march_mixing_length(bed.u, bed.zf, bed.nu, 0.4, 7.0, bed.volume_fraction(), phim, lf)
        np.testing.assert_array_equal(bed.lf, lf)
        out[phim] = bed.lf[np.searchsorted(bed.zf, bed.bed_top - 0.5)]
    assert out[0.6] < 0.5 * out[0.0]


def test_mixing_phi_max_validated():
    with pytest.raises(ValueError, match="mixing_phi_max"):
        dem.Params(mixing_phi_max=1.5)


def test_slice_fractions_partition_a_sphere():
    """Exact spherical segments: fractions over any partition sum to one (1e-14)."""
    edges = np.array([-3.0, 0.1, 0.13, 0.4, 0.77, 1.2, 5.0])
    f = [slice_fraction(0.5, 0.45, a, b) for a, b in zip(edges[:-1], edges[1:])]
    assert sum(f) == pytest.approx(1.0, abs=1e-14)
    # a hemisphere is half the volume
    assert slice_fraction(0.0, 1.0, 0.0, 2.0) == pytest.approx(0.5, abs=1e-15)


def test_deposit_conserves_total():
    rng = np.random.default_rng(0)
    n = 200
    z = rng.uniform(0.4, 30.0, n)
    d = rng.uniform(0.8, 1.2, n)
    w = rng.normal(size=n)
    sc = dem.fluid_column(2.65, 20.0, 0.1, height=60.0)
    out = np.zeros(sc.zc.size)
    deposit(z, d, w, sc.zf, sc.n_uniform, sc.params.dz, 7.0, out)
    assert np.sum(out * np.diff(sc.zf)) * 7.0 == pytest.approx(w.sum(), rel=1e-12)
    # gather is its transpose: sum_i w_i (f field)_i = sum_k field_k (deposit w)_k area h_k
    field = rng.normal(size=sc.zc.size)
    got = np.empty(n)
    gather(z, d, field, sc.zf, sc.n_uniform, sc.params.dz, w, got)
    assert got.sum() == pytest.approx(np.sum(field * out * np.diff(sc.zf)) * 7.0, rel=1e-12)
    ones = np.empty(n)
    gather(z, d, np.ones(sc.zc.size), sc.zf, sc.n_uniform, sc.params.dz, np.ones(n), ones)
    np.testing.assert_allclose(ones, 1.0, rtol=1e-13)  # a grain's fractions sum to one


def test_deposit_and_gather_match_the_slice_fractions():
    """The walks of deposit, deposit2 and gather equal their definition, the sum over cells of
    slice_fraction (each overlap computed on its own), to 1e-13: grains cut by the wall,
    grains across the end of the uniform cells, grains far up in the stretched cells."""
    sc = dem.fluid_column(2.65, 20.0, 0.1, height=60.0)
    zf, nu_, dz, area = sc.zf, sc.n_uniform, sc.params.dz, 7.0
    rng = np.random.default_rng(3)
    z = np.concatenate([rng.uniform(0.1, 0.6, 20), zf[nu_] + rng.uniform(-0.7, 0.7, 20),
                        rng.uniform(0.5, 55.0, 60)])
    d = rng.uniform(0.8, 1.2, z.size)
    w, w2, field = rng.normal(size=z.size), rng.normal(size=z.size), rng.normal(size=sc.zc.size)
    lo = np.concatenate([[-1e300], zf[1:-1]])
    hi = np.concatenate([zf[1:-1], [1e300]])
    f = np.array([[slice_fraction(zi, 0.5 * di, a, b) for a, b in zip(lo, hi)] for zi, di in zip(z, d)])
    vol = area * np.diff(zf)
    want, want2 = (w @ f) / vol, (w2 @ f) / vol
    out, out2, one = np.zeros(zf.size - 1), np.zeros(zf.size - 1), np.zeros(zf.size - 1)
    deposit2(z, d, w, w2, zf, nu_, dz, area, out, out2)
    deposit(z, d, w, zf, nu_, dz, area, one)
    scale = np.abs(want).max()
    np.testing.assert_allclose(out, want, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(out2, want2, rtol=0, atol=1e-13 * np.abs(want2).max())
    np.testing.assert_array_equal(one, out)  # deposit2's first field is deposit's
    got = np.empty(z.size)
    gather(z, d, field, zf, nu_, dz, w, got)
    np.testing.assert_allclose(got, w * (f @ field), rtol=1e-13, atol=1e-13 * np.abs(w * (f @ field)).max())


def test_slice_fractions_are_the_dense_fractions():
    """The stored fractions that a fluid update shares between its deposits and its gather
    are slice_fraction's, cell by cell, also for grains centred on a face, grains whose
    bottom lies on a face and grains of several cell widths; none is cut off."""
    sc = dem.fluid_column(2.65, 20.0, 0.1, height=60.0)
    zf, nu_, dz = sc.zf, sc.n_uniform, sc.params.dz
    rng = np.random.default_rng(5)
    d = np.concatenate([rng.uniform(0.8, 1.2, 30), [1.0, 1.0, 3.0, 0.3]])
    z = np.concatenate([rng.uniform(0.2, 58.0, 30), [zf[40], zf[60] + 0.5, 10.0, zf[nu_]]])
    lo = np.concatenate([[-1e300], zf[1:-1]])
    hi = np.concatenate([zf[1:-1], [1e300]])
    want = np.array([[slice_fraction(zi, 0.5 * di, a, b) for a, b in zip(lo, hi)] for zi, di in zip(z, d)])
    k0, nk, frac = slice_fractions(z, d, zf, nu_, dz)
    dense = np.zeros_like(want)
    for i in range(z.size):
        dense[i, k0[i]:k0[i] + nk[i]] = frac[i, :nk[i]]
    np.testing.assert_allclose(dense, want, rtol=0, atol=1e-13)
    np.testing.assert_allclose(dense.sum(axis=1), 1.0, rtol=1e-13)


def _moving_bed(**params):
    bed = dem.sediment_bed(2.65, 20.0, 0.6, length=20, layers=4, seed=2, params=dem.Params(**params))
    bed.step(2000)  # let the strong flow set grains in motion
    return bed


@pytest.fixture(scope="module")
def moving_bed():
    return _moving_bed()


BUDGET_CASES = {"plain": None, "absorbing_bed": dict(absorb_height=2.5, absorb_rate=300.0),
                "implicit_drag": dict(drag_coupling="implicit", fluid_interval=40)}


@pytest.mark.parametrize("case", list(BUDGET_CASES))
def test_momentum_bookkeeping(moving_bed, case):
    """Discrete x-momentum budget of the column, exact to round-off (1e-10 relative):
    fluid momentum change = top stress impulse - wall stress impulse - drag impulse, and the
    drag impulse given to the fluid equals the drag impulse on the grains.  Also with the
    absorbing bottom zone, whose damping is a force between grain and wall, not on the fluid,
    and with the implicit drag coupling, whose correction the grains receive as a kick."""
    sc = moving_bed if BUDGET_CASES[case] is None else _moving_bed(**BUDGET_CASES[case])
    nc = sc.params.fluid_interval
    sc.step((sc.ist[K.S_SUBSTEP] and nc - sc.ist[K.S_SUBSTEP]) or 0)
    h = np.diff(sc.zf)
    p0 = sc.rho_f * np.sum(h * sc.u)
    b0 = sc.bud.copy()
    sc.step(50 * nc)
    db = sc.bud - b0
    p1 = sc.rho_f * np.sum(h * sc.u)
    assert db[K.B_DRAG_FLUID] == pytest.approx(db[K.B_DRAG_GRAINS], rel=1e-10)
    assert abs((p1 - p0) - (db[K.B_TOP] - db[K.B_WALL] - db[K.B_DRAG_FLUID])) < 1e-10 * db[K.B_TOP]
    # the budget is not trivial: grains carry a sizeable part of the imposed stress
    assert db[K.B_DRAG_GRAINS] > 0.1 * db[K.B_TOP]


def _heavy_bed(**params):
    """s = 2000, Ga = 10 at rest: the pore fluid of a dense bed is tied to the grains by a drag
    rate of ~70 per time unit, so explicit updates longer than ~0.03 t oscillate and blow up."""
    return dem.sediment_bed(2000.0, 10.0, 0.01, length=20, layers=4, seed=2, params=dem.Params(**params))


def test_implicit_drag_coupling_is_stable_where_the_explicit_one_blows_up():
    ref = _heavy_bed(fluid_interval=1)
    ref.step(3000)
    # 100 steps (0.089 t) between updates: refused for the explicit coupling, and rightly
    with pytest.raises(ValueError, match="fluid_interval"):
        _heavy_bed(fluid_interval=100)
    explicit = _heavy_bed(fluid_interval=1)
    explicit.flg[K.F_NC] = 100  # past the check, to show what it guards against
    with pytest.raises(dem.SimulationError):
        explicit.step(3000)
    for nc in (100, 300):
        sc = _heavy_bed(fluid_interval=nc, drag_coupling="implicit")
        sc.step(3000)
        # the column after 2.7 t agrees with updates at every step (measured 2.5e-6, 5.4e-6)
        assert np.abs(sc.u - ref.u).max() < 1e-4 * np.abs(ref.u).max()
    # "auto" intervals: the implicit coupling is limited by nothing but the cap
    p = dem.Params(drag_coupling="implicit")
    assert dem.scene.stable_fluid_interval(p, 2000.0, 10.0, 0.02) == 10
    assert dem.scene.stable_fluid_interval(p.replace(drag_coupling="explicit"), 2000.0, 10.0, 0.02) < 10


def test_coarse_saltation_configuration_keeps_a_static_bed_and_restarts_bitwise(tmp_path):
    """The thin bed of examples/saltation_1181_fast.toml (absorbing zone, dt = t_c/15, implicit
    drag every 10 steps) below threshold: it carries its load as in tests/dem/test_bed.py
    (|Q| < 1e-3 after the first window, mean height drift < 0.01 d, no grain moves 0.1 d in
    20 t), and a saved scene resumes bit for bit (the coupling keeps no state between updates)."""
    p = dem.Params(kn=30000.0, dt_fraction=1.0 / 15.0, drag_coupling="implicit", fluid_interval=10,
                   absorb_height=2.8, absorb_rate=300.0)
    bed = dem.sediment_bed(2000.0, 10.0, 0.002, length=30, layers=5, seed=0, params=p)
    x0, z0 = bed.x.copy(), bed.z.copy()
    assert_stays_static(bed, x0, z0, dem.run(bed, 20.0, sample_every=2.0, progress=False))
    bed.set_theta(0.02)
    dem.kick_surface(bed, 6.0)
    bed.step(505)  # mid-interval: the checkpoints fall between fluid updates
    assert_restart_is_bitwise(bed, tmp_path)


def test_drag_coupling_validated():
    with pytest.raises(ValueError, match="drag_coupling"):
        dem.Params(drag_coupling="semi")
    with pytest.raises(ValueError, match="drag_coupling.*fluid_fraction"):
        dem.Params(drag_coupling="implicit", force_weighting="fluid_fraction")


def test_fluid_fraction_weighting_is_not_silent(moving_bed):
    """The (1-phi) variant changes the flow and breaks the momentum balance, as documented."""
    a = moving_bed.copy()
    b = dem.Scene._from_state({**a._meta(), "params": a.params.replace(force_weighting="fluid_fraction").to_dict()},
                              {k: getattr(a, k).copy() for k in a._STATE})
    a.step(200)
    b0 = b.bud.copy()
    h = np.diff(b.zf)
    p0 = b.rho_f * np.sum(h * b.u)
    b.step(200)
    assert not np.array_equal(a.u, b.u)
    db = b.bud - b0
    # the fluid loses sum F/(1-phi) > sum F: the budget with the grains' drag no longer closes
    assert db[K.B_DRAG_FLUID] > db[K.B_DRAG_GRAINS] * (1 + 1e-3)
    assert b.rho_f * np.sum(h * b.u) - p0 == pytest.approx(db[K.B_TOP] - db[K.B_WALL] - db[K.B_DRAG_FLUID],
                                                          abs=1e-10 * db[K.B_TOP])


def test_particle_free_column_steps_and_runs():
    """No grains at all: the column alone is stepped (from rest) and sampled; its momentum
    grows exactly by the top stress impulse minus the wall stress impulse (1e-12)."""
    sc = dem.fluid_column(2.65, 20.0, 0.5, height=40.0)
    assert sc.n == 0
    sc.u[:] = 0.0
    sc.lf[:] = 0.0
    h = np.diff(sc.zf)
    ds = dem.run(sc, 0.5, sample_every=0.25, progress=False)
    p1 = sc.rho_f * np.sum(h * sc.u)
    assert p1 > 0 and abs(p1 - (sc.bud[K.B_TOP] - sc.bud[K.B_WALL])) < 1e-12 * sc.bud[K.B_TOP]
    assert float(ds.ux.isel(time=-1).max()) > 0 and float(ds.rho.max()) == 0.0
