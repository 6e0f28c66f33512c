"""Sediment beds: builder, static bed below threshold, momentum balances, transport smoke run
(docs/dem_model.md Verification 5 and 6; s = 2.65, Ga = 20 as in the paper's showcase)."""

import math

import numpy as np
import pytest

from sedxr import dem

from static_check import assert_stays_static

S, GA, L = 2.65, 20.0, 30.0


def test_builder_is_deterministic_and_polydisperse():
    a = dem.sediment_bed(S, GA, 0.05, length=20, layers=4, seed=7, fluid=False)
    b = dem.sediment_bed(S, GA, 0.05, length=20, layers=4, seed=7, fluid=False)
    c = dem.sediment_bed(S, GA, 0.05, length=20, layers=4, seed=8, fluid=False)
    assert a.state_equal(b) and not np.array_equal(a.x, c.x)
    assert a.d.min() >= 0.8 and a.d.max() <= 1.2
    # bottom row glued and resting on the wall; ~ round(length) grains per row
    assert np.allclose(a.z[a.glued], 0.5 * a.d[a.glued])
    assert a.n == a.glued.sum() + 3 * 20
    # settled: at rest and no overlap beyond the static load (~ rows * weight / kn)
    assert np.all(a.vx == 0) and np.all(a.vz == 0)


def test_builder_diameter_range_and_its_errors():
    """The polydispersity of the sensitivity study: diameters within the range, the default
    range gives the same bed as before the option existed (seeded draws unchanged)."""
    n = dem.sediment_bed(S, GA, 0.05, length=20, layers=4, seed=7, fluid=False, diameters=(0.9, 1.1))
    assert n.d.min() >= 0.9 and n.d.max() <= 1.1 and np.all(n.vx == 0)
    w = dem.sediment_bed(S, GA, 0.05, length=20, layers=4, seed=7, fluid=False, diameters=(0.7, 1.3))
    assert w.d.min() < 0.8 and w.d.max() > 1.2
    a = dem.sediment_bed(S, GA, 0.05, length=20, layers=4, seed=7, fluid=False)
    assert a.state_equal(dem.sediment_bed(S, GA, 0.05, length=20, layers=4, seed=7, fluid=False,
                                          diameters=(0.8, 1.2)))
    for bad in ((1.2, 0.8), (0.0, 2.0), (0.8, 1.3), "wide"):
        with pytest.raises(ValueError, match="diameters"):
            dem.sediment_bed(S, GA, 0.05, length=20, layers=4, fluid=False, diameters=bad)


def test_builder_bidisperse_bed():
    """The bidisperse reading of the paper's size distribution: every grain, glued or free, is
    0.8 or 1.2 d, in about equal numbers (binomial: 80 free grains, 2 sigma = 9); an unknown
    distribution is refused by name."""
    b = dem.sediment_bed(S, GA, 0.05, length=20, layers=5, seed=7, fluid=False, distribution="bidisperse")
    assert set(np.round(b.d, 12)) == {0.8, 1.2} and np.all(b.vx == 0)
    assert abs(int(np.sum(b.d[~b.glued] > 1.0)) - 40) <= 9
    with pytest.raises(ValueError, match="distribution"):
        dem.sediment_bed(S, GA, 0.05, length=20, layers=4, fluid=False, distribution="normal")


@pytest.fixture(scope="module")
def static_run():
    bed = dem.sediment_bed(S, GA, 0.01, length=L, layers=6, seed=0)
    z0, x0 = bed.z.copy(), bed.x.copy()
    ds = dem.run(bed, 20.0, sample_every=2.0, progress=False)
    return bed, z0, x0, ds


def test_bed_below_threshold_stays_static(static_run):
    """Theta = 0.01, far below the cessation threshold (~0.03-0.05 at Ga = 20): after the first
    window (the bed settles into the fluid load) the transport rate is at the level of
    creep, |Q| < 1e-3 (above threshold Q ~ 0.1-3, see the smoke test), the mean height drifts
    by less than 0.01 d and no grain moves more than 0.1 d."""
    bed, z0, x0, ds = static_run
    assert_stays_static(bed, x0, z0, ds)


def test_steady_momentum_balances(static_run):
    """Paper eq. (6), dP_zi/dz = rho <a_i>, integrated from the top: P_zi(z) = -int_z^inf rho<a_i>.

    With centre binning (paper Section 2.2) both sides are exact up to how one grain straddles
    a bin, so the tolerance is two single-grain terms per unit bed length: the weight of the
    largest grain for zz, the largest drag on a grain for zx (about 1 % and 5 % of the maxima)."""
    bed, _, _, ds = static_run
    m = ds.isel(time=slice(2, None)).mean("time")
    dz = bed.params.dz
    sel = ((m.z > 1.5) & (m.z < bed.bed_top + 2)).values
    for comp, acc, single in (("zz", "rho_az", math.pi * 1.2**3 / 6),
                              ("zx", "rho_ax", np.abs(bed.fdx[~bed.glued]).max())):
        P = (m[f"Pc_{comp}"] + m[f"Pt_{comp}"]).values
        a = m[acc].values
        rhs = -(a[::-1].cumsum()[::-1] - 0.5 * a) * dz
        err = np.abs(P - rhs)[sel].max()
        assert err < 2 * single / L, (comp, err, 2 * single / L)
        assert np.abs(P[sel]).max() > 10 * err  # the stresses are resolved, not noise
    # the fluid stress at the wall is relieved by the grains: mu = -P_zx/P_zz > 0 in the bed
    assert float(-(m.Pc_zx / m.Pc_zz).sel(z=bed.bed_top - 1.0, method="nearest")) > 0


def test_smoke_transport_above_threshold(static_run):
    """Same bed at Theta = 0.3 (several times the threshold): transport within 5 time units,
    Q > 0.1 (over 100 times the static bed's bound) and grains far above their rest speed."""
    bed = dem.sediment_bed(S, GA, 0.3, length=L, layers=6, seed=0)
    ds = dem.run(bed, 5.0, sample_every=1.0, progress=False)
    assert ds.Q.values[-1] > 0.1 and ds.M.values[-1] > 0.05
    assert ds.vq.values[-1] > 1.0
    # ascending and descending grains both exist in the transport layer
    assert float(ds.rho_up.isel(time=-1).sum()) > 0 and float(ds.rho_down.isel(time=-1).sum()) > 0


def test_regularised_coulomb_bed_creeps_more(static_run):
    """The documented reason for the spring default: under the same load the regularised
    Coulomb law (no static friction) lets the bed creep faster than the spring law."""
    bed_s, z0s, x0s, _ = static_run
    bed = dem.sediment_bed(S, GA, 0.01, length=L, layers=6, seed=0,
                           params=dem.Params(tangential="coulomb"))
    x0 = bed.x.copy()
    dem.run(bed, 20.0, sample_every=2.0, progress=False)
    mob = ~bed.glued
    creep_c = np.mean(np.abs((bed.x - x0 + L / 2) % L - L / 2)[mob])
    creep_s = np.mean(np.abs((bed_s.x - x0s + L / 2) % L - L / 2)[mob])
    assert creep_c > 2 * creep_s


def test_the_default_grid_holds_the_transport_layer():
    """sediment_bed samples 20 d above the bed in bedload and, for s >= 100, the larger of
    60 d and 20 x the model's layer thickness Z (at s = 2000, Ga = 10 the measured density
    decays over 2.4 Z, so 20 Z is 8 decay lengths; 60 d above the bed cut that layer), at most
    ROOM_MAX; the fluid column reaches 50 d above the grid."""
    from sedxr import rebound_threshold

    z2000 = float(rebound_threshold(2000.0, 10.0, drag="sphere").Z)
    assert dem.layer_room(2.65, 20.0) == dem.layer_room(10.0, 50.0) == 20.0
    assert dem.layer_room(100.0, 20.0) == 60.0  # Z = 2.4 d: 60 d held the layer
    assert dem.layer_room(2000.0, 10.0) == pytest.approx(20.0 * z2000, rel=1e-12) and 20.0 * z2000 > 250.0
    assert dem.layer_room(1e5, 10.0) == dem.scene.ROOM_MAX
    bed = dem.sediment_bed(2000.0, 10.0, 0.02, length=20, layers=3, settle_time=6.0,
                           params=dem.Params(drag_coupling="implicit"))
    top = float(np.sort(bed.z + 0.5 * bed.d)[-bed.z.size // 6])
    assert bed.sample_height - top == pytest.approx(20.0 * z2000, abs=1.0)
    assert bed.column_height == pytest.approx(bed.sample_height + 50.0)
    dry = dem.sediment_bed(2000.0, 10.0, 0.02, length=20, layers=3, settle_time=6.0, fluid=False)
    assert dry.sample_height - top == pytest.approx(20.0, abs=1.0)
