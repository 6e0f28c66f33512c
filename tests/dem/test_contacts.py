"""Binary collisions against the contact law's analytic values (docs/dem_model.md Verification 1)."""

import math

import numpy as np
import pytest

from sedxr import dem


def _collide(scene, max_steps=2000):
    """Step one at a time; return (relative normal velocity before/after, contact time).

    The contact time is the duration of geometric overlap, with the two zero crossings of
    the overlap located by linear interpolation between steps (sub-step resolution).
    """
    d1, d2 = scene.d
    rs = 0.5 * (d1 + d2)

    def overlap():
        return rs - math.hypot(scene.x[1] - scene.x[0], scene.z[1] - scene.z[0])

    def rel():
        n = np.array([scene.x[1] - scene.x[0], scene.z[1] - scene.z[0]])
        n /= np.linalg.norm(n)
        dv = np.array([scene.vx[0] - scene.vx[1], scene.vz[0] - scene.vz[1]])
        return dv, n

    dv0, n0 = rel()
    prev = overlap()
    t_in = t_out = None
    for _ in range(max_steps):
        scene.step(1)
        cur = overlap()
        if t_in is None and cur > 0:
            t_in = scene.time - scene.params.dt * cur / (cur - prev)
        elif t_in is not None and cur <= 0:
            t_out = scene.time - scene.params.dt * cur / (cur - prev)
            break
        prev = cur
    assert t_out is not None, "grains did not separate"
    dv1, n1 = rel()
    return dv0, n0, dv1, n1, t_out - t_in


@pytest.mark.parametrize("d1,d2", [(1.0, 1.0), (0.8, 1.2), (1.2, 0.8), (0.8, 0.8), (1.2, 1.2)])
@pytest.mark.parametrize("speed", [0.5, 3.0])
def test_head_on_restitution_and_contact_time(d1, d2, speed):
    p = dem.Params()
    sc = dem.binary_collision(d1, d2, normal_speed=speed, params=p)
    dv0, n0, dv1, n1, tc = _collide(sc)
    e = -np.dot(dv1, n1) / np.dot(dv0, n0)
    # 1 %: docs/dem_model.md Verification 1; per-unit-effective-mass forces make e and t_c the
    # same for every size pair and (linear spring) every speed.
    assert abs(e - p.e) / p.e < 0.01, e
    assert abs(tc - p.t_c) / p.t_c < 0.01, tc


# Issue 10: at the default settings e must come out right for every e in [0.01, 1], every
# size pair in [0.8, 1.2] and approach speeds 0.1-10 (within 1 %, or 0.002 where 1 % of e is
# smaller).  Before the first-touch impulse and the damping bound of the step, e = 0.01 gave
# 1.05 and e = 0.5 gave 0.493; measured now: at most 0.8 of the tolerance (e = 0.03, five
# contact phases, benchmarks/restitution_table.py).
@pytest.mark.parametrize("e", [1.0, 0.9, 0.7, 0.5, 0.3, 0.1, 0.03, 0.01])
@pytest.mark.parametrize("d1,d2", [(0.8, 1.2), (1.2, 1.2)])
def test_restitution_exact_at_defaults(e, d1, d2):
    p = dem.Params(e=e)
    for speed, gap in [(0.1, 0.0021), (1.0, 0.0213), (10.0, 0.2371)]:
        dv0, n0, dv1, n1, tc = _collide(dem.binary_collision(d1, d2, speed, gap=gap, params=p), max_steps=5000)
        got = -np.dot(dv1, n1) / np.dot(dv0, n0)
        assert abs(got - e) <= max(0.01 * e, 0.002), (speed, got)
        # the overlap ends at t* + delta(t*)/(e v): below e = 0.1 its tail is ill-conditioned
        # (the grains part at e v), so the bound on the overlap time is 3 % there (2 % measured)
        assert abs(tc - p.t_c) < (0.01 if e >= 0.1 else 0.03) * p.t_c, (speed, tc)


def test_coarse_step_is_measured_and_refused_where_e_comes_out_wrong():
    """A step coarser than the default is measured (binary collisions through the engine's own
    step) and refused where e is off by more than max(1 %, 0.002): e = 0.5 at t_c/15 rebounds at
    0.490 (2 %), e = 0.1 at t_c/25 at 0.095; e = 0.9 at t_c/15 (0.6 % off) is accepted, and so
    is a coarse dt_fraction that the damping bound overrides (e = 0.01), and the strongly damped
    settling of a sediment_bed at any step."""
    coarse = dict(kn=30000.0, dt_fraction=1.0 / 15.0, drag_coupling="implicit", fluid_interval=10)
    with pytest.raises(ValueError, match=r"parameter dt_fraction=0.0666.*e=0.5 .*rebound with e = 0.49"):
        dem.binary_collision(params=dem.Params(e=0.5, **coarse))
    with pytest.raises(ValueError, match=r"parameter dt_fraction=0.04 .*e=0.1 "):
        dem.sediment_bed(2.65, 20.0, 0.1, length=20, layers=3, params=dem.Params(e=0.1, dt_fraction=0.04))
    ok = dem.Params(e=0.9, **coarse)
    dem.binary_collision(params=ok)
    dem.sediment_bed(2000.0, 10.0, 0.02, length=20, layers=3, params=ok)  # its damped settling (e = 0.1) is exempt
    dem.binary_collision(params=dem.Params(e=0.01, **coarse))
    # the measurement agrees with this file's own collision (an independent stepping loop)
    dv0, n0, dv1, n1, _ = _collide(dem.binary_collision(0.8, 1.2, 1.0, gap=(0.02 + 0.4 * ok.dt), params=ok))
    assert dem.binary_restitution(ok, 0.8, 1.2, phase=0.4) == pytest.approx(-np.dot(dv1, n1) / np.dot(dv0, n0),
                                                                             rel=1e-12)
    with pytest.raises(ValueError, match=r"parameter phase=1.0 is invalid: valid range is \[0, 1\)"):
        dem.binary_restitution(ok, phase=1.0)


def test_step_bounded_by_damping():
    """The explicit dashpot needs gamma_n dt <= damping_step: it binds at e = 0.01 only."""
    weak, strong = dem.Params(e=0.9), dem.Params(e=0.01)
    assert weak.dt == pytest.approx(weak.t_c / 50)
    assert strong.dt == pytest.approx(0.5 / strong.gamma_n)
    assert strong.dt < strong.t_c / 50 and strong.dt > 0.8 * weak.dt
    with pytest.raises(ValueError, match="damping_step"):
        dem.Params(damping_step=0.0)


def test_gamma_n_close_to_textbook_for_weak_damping():
    """For e = 0.9 the non-tensile correction of gamma_n is small (docs/dem_model.md quotes
    gamma_n ~ 4.7 and t_c ~ 0.044 for kn = 5000); 4 % and 1 % bound the correction."""
    p = dem.Params()
    le = math.log(0.9)
    textbook = -2 * le * math.sqrt(p.kn) / math.sqrt(math.pi**2 + le**2)
    assert abs(p.gamma_n - textbook) / textbook < 0.04
    assert abs(p.t_c - 0.0444) / 0.0444 < 0.01


def _wall_impact(d, vx, vz, params, om=0.0):
    """A grain hits the flat bottom wall (no gravity); returns the scene after rebound."""
    sc = dem.Scene([5.0], [0.5 * d + 0.01], [d], [vx], [vz], [om], length=12.0, contacts=False,
                   gravity=False, wall=True, params=params)
    steps = 0
    while sc.z[0] < 0.5 * d + 0.011 and steps < 10000:
        sc.step(1)
        steps += 1
    return sc


@pytest.mark.parametrize("law", ["spring", "coulomb"])
@pytest.mark.parametrize("d", [0.8, 1.2])
def test_oblique_wall_impact_slides_with_mu(law, d):
    """Tangential speed 5x the normal one: the contact slides throughout (sticking would need
    a contact-speed change of 3.5 mu (1+e) v_n = 3.3 v_n for mu = 0.5, I = m d^2/10), so the
    tangential impulse is mu_c times the normal one and the spin follows the torque."""
    p = dem.Params(tangential=law)
    sc = _wall_impact(d, 5.0, -1.0, p)
    jn = sc.vz[0] - (-1.0)
    jt = sc.vx[0] - 5.0
    # 1 %: the Coulomb limit is enforced at every step of the contact; the only error is
    # the dashpot's O(gamma_n dt) onset, which affects jn and jt alike
    assert abs(-jt / jn - p.mu_c) < 0.01 * p.mu_c
    assert abs(jn - (1 + p.e)) < 0.01 * (1 + p.e)
    # I domega = -r J_t (torque r_z F_x with r = (0, -d/2)), per unit mass: 5 jt/d
    assert sc.omega[0] == pytest.approx(-5.0 * jt / d, rel=1e-9)


def _spring_impulse(p):
    """mu_c int k_n delta dt over the overlap of a wall impact at unit normal speed, per unit
    mass, from an independent integration of delta'' = -max(0, k_n delta + gamma_n delta')."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        return [y[1], -max(0.0, p.kn * y[0] + p.gamma_n * y[1]), p.kn * y[0]]

    def parted(t, y):
        return y[0]
    parted.terminal, parted.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 10 * p.t_c), [0.0, 1.0, 0.0], events=parted, rtol=1e-10, atol=1e-12,
                    max_step=p.t_c / 200)
    return p.mu_c * sol.y_events[0][0][2]


@pytest.mark.parametrize("e", [0.9, 0.3, 0.01])
@pytest.mark.parametrize("law", ["spring", "coulomb"])
def test_elastic_friction_limit_slides_with_the_spring_impulse(e, law):
    """friction_limit="elastic": sliding throughout, the tangential impulse is mu_c times the
    spring's impulse int m k_n delta dt over the whole overlap (the dashpot's part of the normal
    impulse no longer counts), while the normal rebound keeps e.  That is 0.54 of mu_c (1 + e)
    at e = 0.01, 0.89 at e = 0.3 and 0.999 at e = 0.9 (measured within 0.8 %, 0.05 %, 0.02 %)."""
    p = dem.Params(e=e, tangential=law, friction_limit="elastic")
    sc = _wall_impact(1.0, 5.0, -1.0, p)
    jt = 5.0 - sc.vx[0]
    # 1 %: as the total-force test above (the onset of the contact is resolved to O(dt))
    assert jt == pytest.approx(_spring_impulse(p), rel=0.01)
    assert sc.vz[0] == pytest.approx(e, rel=0.01, abs=0.002)
    total = _wall_impact(1.0, 5.0, -1.0, dem.Params(e=e, tangential=law))
    assert 5.0 - total.vx[0] == pytest.approx(p.mu_c * (1 + e), rel=0.01)


def test_friction_limit_refused_unless_known():
    with pytest.raises(ValueError, match="friction_limit.*total.*elastic"):
        dem.Params(friction_limit="viscous")


def test_slow_oblique_impact_regularised_coulomb_arrests_slip():
    """Slow tangential speed: viscous friction below the Coulomb limit brings the contact
    point to rest (rolling exit), |v_x - omega r| < 1 % of the initial slip."""
    sc = _wall_impact(1.0, 0.2, -1.0, dem.Params(tangential="coulomb"))
    assert abs(sc.vx[0] - sc.omega[0] * 0.5) < 0.01 * 0.2


@pytest.mark.parametrize("vt", [0.05, 0.2, 1.0, 5.0])
def test_spring_law_respects_coulomb_limit(vt):
    """Cundall-Strack: the tangential spring may stick, rebound or slide, but its impulse
    never exceeds mu_c times the normal one (1e-9 relative: the limit is applied exactly)."""
    p = dem.Params(tangential="spring")
    sc = _wall_impact(1.0, vt, -1.0, p)
    jn = sc.vz[0] + 1.0
    assert abs(sc.vx[0] - vt) <= p.mu_c * jn * (1 + 1e-9)


def test_frictionless_impact_has_no_tangential_impulse():
    sc = dem.binary_collision(1.0, 1.0, 1.0, tangential_speed=2.0, params=dem.Params(mu_c=0.0))
    dv0, n0, dv1, n1, _ = _collide(sc)
    assert np.all(sc.omega == 0.0)


def test_blowup_names_step_and_grains():
    # far too soft for the impact speed: overlap beyond the bound
    sc = dem.binary_collision(1.0, 1.0, normal_speed=200.0, params=dem.Params(kn=100.0))
    with pytest.raises(dem.SimulationError, match=r"step \d+.*grains 0 and 1.*kn"):
        sc.step(5000)


@pytest.mark.parametrize("kw,name", [
    (dict(e=0.0), "e"), (dict(e=1.2), "e"), (dict(mu_c=-0.1), "mu_c"), (dict(kn=-1.0), "kn"),
    (dict(dt_fraction=0.5), "dt_fraction"), (dict(tangential="foo"), "tangential"),
    (dict(fluid_interval=0), "fluid_interval"), (dict(dz=0.0), "dz"),
    (dict(force_weighting="x"), "force_weighting"), (dict(tangential="coulomb", gamma_t=1e6), "gamma_t"),
])
def test_invalid_parameters_raise(kw, name):
    with pytest.raises(ValueError, match=rf"parameter {name}=.*valid range"):
        dem.Params(**kw)


def test_invalid_scene_parameters_raise():
    with pytest.raises(ValueError, match=r"parameter s=1.0 .*valid range"):
        dem.settling_grain(1.0, 10.0)
    with pytest.raises(ValueError, match=r"parameter Ga=-1"):
        dem.settling_grain(2.65, -1.0)
    with pytest.raises(ValueError, match=r"parameter fluid_interval=2000 .*\[1, \d+\].*unstable"):
        dem.sediment_bed(2.65, 20, 0.1, length=20, layers=3, params=dem.Params(fluid_interval=2000))
    with pytest.raises(ValueError, match=r"parameter dt_fraction=0.02 .*unstable"):
        dem.sediment_bed(1.1, 0.05, 0.1, length=20, layers=3)
    with pytest.raises(ValueError, match=r"parameter length=2.0 .*three contact cells"):
        dem.Scene([0.5, 1.5], [1, 1], [1, 1], length=2.0)


@pytest.mark.parametrize("seed", range(9))
def test_contact_list_matches_brute_force(seed):
    """Cell-list pairs equal the O(N^2) search, in the same key order (i < j, by i then j).

    Periodic in x (pairs across the seam), glued-glued pairs left out, a few grains far
    above the bed (the cells do not span the height), random sizes and per-grain skins:
    uniform, spread, or the stepper's case of most grains at the floor and a few fast ones
    with wide shares (searched one by one, some of them with equal shares), on domains
    from three cells up.
    """
    from sedxr.dem.kernels.contacts import build_pairs

    rng = np.random.default_rng(seed)
    n = int(rng.integers(50, 400))
    if seed % 3 == 0:
        h = np.full(n, rng.uniform(0.02, 0.5))
    elif seed % 3 == 1:
        h = rng.uniform(0.02, 0.5, n)
    else:
        h = np.full(n, 0.125)
        fast = rng.choice(n, n // 10, replace=False)
        h[fast] = rng.choice([0.3, 0.7, 2.0], fast.size)
    d = rng.uniform(0.8, 1.2, n)
    L = max(float(rng.uniform(5.0, 40.0)), 3.0 * (d.max() + 2 * h.max()) + 0.1)
    x = rng.uniform(0, L, n)
    z = rng.uniform(0.6, 12, n)
    z[: n // 20] = rng.uniform(50.0, 1e4, n // 20)
    mobile = (rng.uniform(size=n) > 0.3).astype(np.int8)
    cap = 40 * n
    out = [np.zeros(cap, np.int32), np.zeros(cap, np.int32)]
    m = build_pairs(x, z, d, h, mobile, L, *out)
    got = list(zip(out[0][:m].tolist(), out[1][:m].tolist()))
    want = []
    for i in range(n):
        for j in range(i + 1, n):
            dx = (x[j] - x[i] + L / 2) % L - L / 2
            close = dx * dx + (z[j] - z[i]) ** 2 < (0.5 * (d[i] + d[j]) + h[i] + h[j]) ** 2
            if close and (mobile[i] or mobile[j]):
                want.append((i, j))
    assert got == want
    assert build_pairs(x, z, d, h, mobile, L, out[0][: m - 1], out[1][: m - 1]) == -1  # overflow reported
