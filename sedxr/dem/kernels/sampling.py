"""Accumulation of profiles and time series (numba; no xarray).

Profiles follow the paper's Section 2.2: the delta kernel of the ensemble average is
coarse grained over bins ``L x 1d x dz`` (a grain counts in the bin of its centre), the
contact stress is spread along each contact's branch vector over the bins it crosses
(paper eq. (3c)).  Only free grains are sampled; glued grains are part of the wall.
The accumulators are sums; :mod:`sedxr.dem.run` divides by the number of samples and
by the bin volume.
"""

from __future__ import annotations

import math

from ..._numba import njit
from .contacts import H_FN, H_FT, min_image
from .fluid import volume_fraction
from .stepper import F_CONTACTS, F_FLUID, F_NU, F_WALL, P_CA, P_DZ, P_GRAV, P_L, P_ZWALL, S_NPAIRS

# rows of the profile accumulator
(Q_MASS, Q_MVX, Q_MVZ, Q_MVXX, Q_MVZZ, Q_MVXZ,
 Q_UMASS, Q_UMVX, Q_UMVZ, Q_UMVXX, Q_UMVZZ, Q_UMVXZ,
 Q_MAX, Q_MAZ, Q_PCZX, Q_PCZZ, Q_PHI, Q_U) = range(18)
N_Q = 18
# time-series accumulator
T_MVX, T_MVXX, T_KE, T_N = range(4)
N_T = 4
# histogram settings: v_x range and bin width, height band
B_LO, B_HI, B_DV, B_ZLO, B_ZHI = range(5)
N_B = 5


@njit
def _spread_branch(acc, za, zb, fx, fz, dz, nb):
    """Add ``fx`` to row ``Q_PCZX`` and ``fz`` to ``Q_PCZZ`` times the fraction of the segment
    [za, zb] in each bin (both rows in one walk, one division per segment: the contact
    stresses were most of a sample's cost, measured 9 % of a saltation run's time before)."""
    lo = min(za, zb)
    hi = max(za, zb)
    length = hi - lo
    if length < 1e-12 * dz:
        k = int(lo / dz)
        if 0 <= k < nb:
            acc[Q_PCZX, k] += fx
            acc[Q_PCZZ, k] += fz
        return
    k0 = int(math.floor(lo / dz))
    k1 = int(math.floor(hi / dz))
    if k0 < 0:
        k0 = 0
    if k1 > nb - 1:
        k1 = nb - 1
    wx = fx / length
    wz = fz / length
    for k in range(k0, k1 + 1):
        a = max(lo, k * dz)
        b = min(hi, (k + 1) * dz)
        if b > a:
            acc[Q_PCZX, k] += wx * (b - a)
            acc[Q_PCZZ, k] += wz * (b - a)


@njit
def sample(g, pr, wl, col, ctl, phig, band, acc, ts, hist):
    """Add one snapshot to the profile, time-series and histogram accumulators.

    Per bin k (height ``[k dz, (k+1) dz)``): mass, mass-weighted v_x, v_z, v_x^2, v_z^2,
    v_x v_z, the same for ascending grains (v_z > 0), mass times the non-contact
    acceleration ``a = (F_drag + F_gravity)/m - (c_a - 1) dv/dt`` (the added-mass force is
    a fluid force, so that ``dP_zi/dz = rho <a_i>`` holds, paper eq. (5)), and
    ``F^mn_i (z^m - z^n)`` spread over the branch vector for P^c_zx, P^c_zz (eq. (3c)).
    Also the fluid velocity and volume fraction on the same bins, the sums for Q, M and
    the kinetic energy, and the v_x histogram of grains with centres in
    ``[band[B_ZLO], band[B_ZHI])`` (bins from ``band[B_LO]`` to ``band[B_HI]``, width
    ``band[B_DV]``).  The state is the stepper's named tuples (:mod:`.stepper`); ``phig``
    is a work array on the fluid grid.
    """
    prm, flg, ist = ctl.prm, ctl.flg, ctl.ist
    x, z, vx, vz, om, ax, az, d, mobile, fdx, fdz = g.x, g.z, g.vx, g.vz, g.om, g.ax, g.az, g.d, g.mobile, \
        g.fdx, g.fdz
    grav, ca, L, zwall, dz = prm[P_GRAV], prm[P_CA], prm[P_L], prm[P_ZWALL], prm[P_DZ]
    contacts, wall, fluid, nu_ = flg[F_CONTACTS] == 1, flg[F_WALL] == 1, flg[F_FLUID] == 1, flg[F_NU]
    npairs = ist[S_NPAIRS] if contacts else 0
    hist_lo, hist_dv, hist_zlo, hist_zhi = band[B_LO], band[B_DV], band[B_ZLO], band[B_ZHI]
    pi, pj, pfn, pft = pr.pi, pr.pj, pr.hist[H_FN], pr.hist[H_FT]
    wfn, wft = wl.fn, wl.ft
    zf, u = col.zf, col.u
    n = x.shape[0]
    nb = acc.shape[1]
    nh = hist.shape[0]
    for i in range(n):
        if mobile[i] == 0:
            continue
        m = math.pi * d[i] ** 3 / 6.0
        v1 = vx[i]
        v2 = vz[i]
        ts[T_MVX] += m * v1
        ts[T_MVXX] += m * v1 * v1
        ts[T_KE] += 0.5 * m * (v1 * v1 + v2 * v2) + 0.5 * (0.1 * m * d[i] * d[i]) * om[i] * om[i]
        if hist_zlo <= z[i] < hist_zhi and nh > 0:
            h = int(math.floor((v1 - hist_lo) / hist_dv))
            if 0 <= h < nh:
                hist[h] += 1.0
        k = int(math.floor(z[i] / dz))
        if k < 0 or k >= nb:
            continue
        acc[Q_MASS, k] += m
        acc[Q_MVX, k] += m * v1
        acc[Q_MVZ, k] += m * v2
        acc[Q_MVXX, k] += m * v1 * v1
        acc[Q_MVZZ, k] += m * v2 * v2
        acc[Q_MVXZ, k] += m * v1 * v2
        if v2 > 0.0:
            acc[Q_UMASS, k] += m
            acc[Q_UMVX, k] += m * v1
            acc[Q_UMVZ, k] += m * v2
            acc[Q_UMVXX, k] += m * v1 * v1
            acc[Q_UMVZZ, k] += m * v2 * v2
            acc[Q_UMVXZ, k] += m * v1 * v2
        acc[Q_MAX, k] += fdx[i] - (ca - 1.0) * m * ax[i]
        acc[Q_MAZ, k] += fdz[i] - grav * m - (ca - 1.0) * m * az[i]
    ts[T_N] += 1.0
    if contacts:
        for c in range(npairs):
            fn = pfn[c]
            ft = pft[c]
            if fn == 0.0 and ft == 0.0:
                continue
            i = pi[c]
            j = pj[c]
            dx = min_image(x[j] - x[i], L)
            dzz = z[j] - z[i]
            r = math.sqrt(dx * dx + dzz * dzz)
            nx_ = dx / r
            nz_ = dzz / r
            # force on i by j and the branch z_i - z_j (paper eq. (3c), pair counted once)
            fxi = -fn * nx_ - ft * nz_
            fzi = -fn * nz_ + ft * nx_
            bz = z[i] - z[j]
            _spread_branch(acc, z[i], z[j], fxi * bz, fzi * bz, dz, nb)
    if wall:
        for i in range(n):
            if wfn[i] == 0.0 and wft[i] == 0.0:
                continue
            bz = z[i] - zwall
            _spread_branch(acc, z[i], zwall, wft[i] * bz, wfn[i] * bz, dz, nb)
    volume_fraction(z, d, zf, nu_, dz, L, phig)
    for k in range(nb):
        acc[Q_PHI, k] += phig[k]
        if fluid:
            acc[Q_U, k] += u[k]
