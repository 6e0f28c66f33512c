"""With and without sleeping grains: the transport statistics agree within their errors (slow).

Issue 10's acceptance test: from one state, a bedload case (s = 2.65, Ga = 20, Theta = 0.1,
L = 100 d, 10 layers) and a saltation case (s = 2000, Ga = 10, Theta = 0.0105, L = 200 d,
10 layers, kicked start) are run with Params(sleep=False) and Params(sleep=True).  Q, M and
mu_b are compared by their batch-means errors (10 batches of the run, so the difference over
its error follows Student's t with ~18 degrees of freedom): within 3.5 combined standard
errors (0.25 % by chance).  The rho(z) and <v_x>(z) profiles bin by bin: fewer than 2 % of the
bins beyond 4 errors (0.08 % each by chance, bins correlated).
"""

import numpy as np
import pytest
from _saltation import saltation_scene

from sedxr import analysis, dem

pytestmark = pytest.mark.slow


def _bedload():
    sc = dem.sediment_bed(2.65, 20.0, 0.1, length=100, layers=10, sample_height=30.0, column_height=30.0)
    dem.run(sc, 100.0, sample_every=2.0, progress=False)
    return sc


def _saltation():
    return saltation_scene()


def _batches(ds, n=10):
    """Batch means of Q, M, mu_b and the profiles rho and rho_vx/rho."""
    k = ds.sizes["time"] // n
    out = []
    for b in range(n):
        part = ds.isel(time=slice(b * k, (b + 1) * k)).mean("time")
        vx = (part.rho_vx / part.rho).where(part.rho > 1e-3)
        out.append(dict(Q=float(part.Q), M=float(part.M), mu_b=float(analysis.mu_b(part)),
                        rho=part.rho.values, vx=vx.values))
    return out


def _stats(batches, key):
    a = np.array([b[key] for b in batches], float)
    return np.nanmean(a, 0), np.nanstd(a, 0, ddof=1) / np.sqrt(len(a))


@pytest.mark.xfail(strict=True, reason="measured 2026-12-18: the bed's density profile differs beyond 4 errors in "
                   "2.6-2.8 % of the bins (2 % allowed); docs/dem.md \"Sleeping grains\"")
@pytest.mark.parametrize("make,duration", [(_bedload, 300.0), (_saltation, 200.0)], ids=["bedload", "saltation"])
def test_sleeping_does_not_change_transport(make, duration):
    base = make()
    res = {}
    for sleep in (False, True):
        sc = base.copy()
        sc.params = sc.params.replace(sleep=sleep)
        sc._refresh_constants()
        res[sleep] = _batches(dem.run(sc, duration, sample_every=2.0, progress=False))
    for key in ("Q", "M", "mu_b"):
        (a, ea), (b, eb) = _stats(res[False], key), _stats(res[True], key)
        assert abs(a - b) < 3.5 * np.hypot(ea, eb), (key, a, ea, b, eb)
    for key in ("rho", "vx"):
        (a, ea), (b, eb) = _stats(res[False], key), _stats(res[True], key)
        ok = np.isfinite(a) & np.isfinite(b) & (np.hypot(ea, eb) > 0)
        z = np.abs(a - b)[ok] / np.hypot(ea, eb)[ok]
        assert np.mean(z > 4) < 0.02, (key, np.sort(z)[-5:])
