"""The Reynolds-averaged fluid column and its coupling to the grains (numba; no xarray).

Grid: cells ``k = 0..nc-1`` with faces ``zf[k], zf[k+1]``; the first ``nu_`` cells have
the uniform width ``dz`` (bed and transport layer), the rest grow geometrically.  The
velocity ``u[k]`` lives at cell centres, the mixing length ``l`` and the shear stress at
faces.  The bottom face ``zf[0] = 0`` is the no-slip wall; the top face carries the
imposed stress Theta (docs/dem_model.md "Fluid column").
"""

from __future__ import annotations

import math

import numpy as np

from ..._numba import njit

__all__ = [
    "cell_of", "interp_u", "slice_fraction", "slice_fractions", "spread", "collect", "deposit", "deposit2",
    "gather", "volume_fraction", "spread_volume",
    "march_mixing_length", "implicit_update", "steady_profile", "camenen_drag",
]


@njit
def cell_of(zz, zf, nu_, dz):
    """Index of the cell containing height ``zz`` (clipped to the grid)."""
    nc = zf.shape[0] - 1
    if zz <= 0.0:
        return 0
    if zz < nu_ * dz:
        k = int(zz / dz)
        return k if k < nu_ else nu_ - 1
    k = np.searchsorted(zf, zz, side="right") - 1
    return k if k < nc else nc - 1


@njit
def interp_u(zz, zc, u, nu_, dz):
    """Fluid velocity at height ``zz`` by linear interpolation between cell centres.

    Below the first centre the profile is interpolated to the no-slip value 0 at the
    wall; above the last centre it is constant (docs/dem_model.md "Particle forces").
    """
    nc = zc.shape[0]
    if zz <= zc[0]:
        return u[0] * zz / zc[0] if zz > 0.0 else 0.0
    if zz >= zc[nc - 1]:
        return u[nc - 1]
    if zz < zc[nu_ - 1]:
        k = int(zz / dz - 0.5)
    else:
        k = np.searchsorted(zc, zz, side="right") - 1
    if k > nc - 2:
        k = nc - 2
    w = (zz - zc[k]) / (zc[k + 1] - zc[k])
    return u[k] + w * (u[k + 1] - u[k])


@njit(inline="always")
def _segment(s, r):
    """``r^2 s - s^3/3``: the volume of a sphere of radius r below height s from its centre,
    up to the factor pi and a constant (``|s| <= r``)."""
    return r * r * s - s * s * s / 3.0


@njit
def slice_fraction(zp, r, a, b):
    """Fraction of the volume of a sphere (centre ``zp``, radius ``r``) between z = a and b.

    Exact spherical-segment volume: ``int pi (r^2 - s^2) ds`` over the overlap, divided by
    ``4/3 pi r^3`` (docs/dem_model.md "Coupling").
    """
    lo = max(a - zp, -r)
    hi = min(b - zp, r)
    if hi <= lo:
        return 0.0
    return 0.75 * (_segment(hi, r) - _segment(lo, r)) / (r * r * r)


@njit
def slice_fractions(z, d, zf, nu_, dz):
    """The volume fraction ``f_ik`` of every grain in each cell it overlaps, for the walks below.

    Returns ``(k0, nk, frac)``: grain i overlaps cells ``k0[i] .. k0[i] + nk[i] - 1`` and
    ``frac[i, j] = f_{i, k0[i] + j}``, :func:`slice_fraction`'s segment volume (to round-off;
    the part of a grain below the wall counts in the first cell, above the grid in the last).
    The segment volume is evaluated once per face, with the faces clipped to the grain, in
    loops without branches (measured 1.7x faster than a walk that tests each face).  A fluid
    update deposits the drag and its slopes and gathers the correction with the same
    fractions (``fluid_step``), so they are computed once per update (measured on an idle
    core, 7,079 grains, dz = d/20: an update 1.9 ms before, 0.9-1.05 ms after).
    """
    n = z.shape[0]
    nc = zf.shape[0] - 1
    wmin = zf[nc] - zf[0]
    for k in range(nc):
        wmin = min(wmin, zf[k + 1] - zf[k])
    dmax = 0.0
    for i in range(n):
        dmax = max(dmax, d[i])
    # a grain meets at most dmax/wmin + 2 cells (+1 where cell_of rounds), and frac holds its
    # faces first, one more than its cells
    m = min(int(dmax / wmin) + 4, nc + 1)
    k0 = np.empty(n, np.int64)
    nk = np.zeros(n, np.int64)
    frac = np.empty((n, m))
    for i in range(n):
        zp = z[i]
        r = 0.5 * d[i]
        k = cell_of(zp - r, zf, nu_, dz)
        cells = min(cell_of(zp + r, zf, nu_, dz) - k + 1, m - 1)
        k0[i] = k
        nk[i] = cells
        row = frac[i]
        for j in range(cells + 1):  # the segment volume below each face, the face clipped to the grain
            s = min(max(zf[k + j] - zp, -r), r)
            row[j] = _segment(s, r)
        if k == 0:  # the part below the wall counts in the first cell
            row[0] = -r * r * r * (2.0 / 3.0)
        if k + cells == nc:  # and above the grid in the last
            row[cells] = r * r * r * (2.0 / 3.0)
        c = 0.75 / (r * r * r)
        for j in range(cells):
            row[j] = c * (row[j + 1] - row[j])
    return k0, nk, frac


@njit
def spread(fr, w, w2, area, zf, out, out2):
    """``out[k] += sum_i w_i f_ik / (area dz_k)`` with the fractions ``fr`` of
    :func:`slice_fractions`; with a non-empty ``w2`` also ``out2[k] += sum_i w2_i f_ik / (area dz_k)``."""
    k0, nk, frac = fr
    two = w2.shape[0] > 0
    nc = zf.shape[0] - 1
    inv_vol = np.empty(nc)
    for k in range(nc):
        inv_vol[k] = 1.0 / (area * (zf[k + 1] - zf[k]))
    for i in range(k0.shape[0]):
        a = w[i]
        b = w2[i] if two else 0.0
        if a == 0.0 and b == 0.0:
            continue
        k = k0[i]
        for j in range(nk[i]):
            f = frac[i, j] * inv_vol[k + j]
            out[k + j] += a * f
            if two:
                out2[k + j] += b * f


@njit
def collect(fr, field, w, out):
    """``out_i = w_i sum_k f_ik field_k`` with the fractions ``fr`` of :func:`slice_fractions`
    (the transpose of :func:`spread`; ``out`` may be ``w``)."""
    k0, nk, frac = fr
    for i in range(k0.shape[0]):
        k = k0[i]
        acc = 0.0
        for j in range(nk[i]):
            acc += frac[i, j] * field[k + j]
        out[i] = w[i] * acc


@njit
def deposit(z, d, w, zf, nu_, dz, area, out):
    """Spread per-grain values ``w`` on the grid by exact sphere-slice overlap.

    ``out[k] += sum_i w_i f_ik / (area * (zf[k+1] - zf[k]))`` with ``f_ik`` the volume
    fraction of grain i in cell k; ``area = L * 1 d`` (quasi-2D slab), so ``out`` is a
    density per unit total volume.  The fractions of a grain sum to one when it lies
    above the wall, so deposits conserve ``sum_i w_i`` exactly (momentum bookkeeping).
    """
    spread(slice_fractions(z, d, zf, nu_, dz), w, np.empty(0), area, zf, out, out)


@njit
def deposit2(z, d, w, w2, zf, nu_, dz, area, out, out2):
    """:func:`deposit` of ``w`` into ``out`` and of ``w2`` into ``out2`` in one walk."""
    spread(slice_fractions(z, d, zf, nu_, dz), w, w2, area, zf, out, out2)


@njit
def gather(z, d, field, zf, nu_, dz, w, out):
    """The transpose of :func:`deposit`: ``out_i = w_i sum_k f_ik field_k``, the grain's
    volume-weighted average of a cell field times ``w_i`` (``out`` may be ``w``)."""
    collect(slice_fractions(z, d, zf, nu_, dz), field, w, out)


@njit
def volume_fraction(z, d, zf, nu_, dz, area, out):
    """Solid volume fraction phi per cell (quasi-2D slab of thickness 1 d)."""
    spread_volume(slice_fractions(z, d, zf, nu_, dz), d, area, zf, out)


@njit
def spread_volume(fr, d, area, zf, out):
    """:func:`volume_fraction` with the fractions ``fr`` of :func:`slice_fractions`."""
    out[:] = 0.0
    vol = np.empty(d.shape[0])
    for i in range(d.shape[0]):
        vol[i] = math.pi * d[i] ** 3 / 6.0
    spread(fr, vol, np.empty(0), area, zf, out, out)


@njit
def camenen_drag(w, nu, dp):
    """Drag coefficient times |w|, ``C_d |w|`` (Camenen 2007 for spheres, docs/dem_model.md).

    ``C_d = (sqrt(24/Re_p) + sqrt(0.5))^2`` with ``Re_p = |w| d_p/nu``; written as
    ``C_d |w| = (sqrt(24 nu/d_p) + sqrt(0.5 |w|))^2`` which is finite at ``w = 0``.
    """
    a = math.sqrt(24.0 * nu / dp) + math.sqrt(0.5 * w)
    return a * a


@njit
def _mix_rate(q, u, nu, kappa, R_c):
    """dq/dz for q = sqrt(l): (kappa/2) (1 - exp(-q c))/q, c = sqrt(|u|/(R_c nu))."""
    c = math.sqrt(abs(u) / (R_c * nu))
    x = q * c
    if not x >= 1e-8:  # small, or NaN from a diverged column (propagated, not raised)
        return 0.5 * kappa * c
    return -0.5 * kappa * math.expm1(-x) / q


@njit
def march_mixing_length(u, zf, nu, kappa, R_c, phi, phi_max, lf):
    """March the improved mixing length up from the wall (docs/dem_model.md "Fluid column").

    ``dl/dz = kappa h(phi) [1 - exp(-sqrt(u l/(R_c nu)))]`` is integrated for ``q = sqrt(l)``,
    ``dq/dz = (kappa/2) h (1 - exp(-q sqrt(u/(R_c nu))))/q``, which is regular at ``l = 0``:
    the trivial solution ``l = 0`` (a fixed point of the ``l`` form) is avoided without
    an arbitrary seed.  Midpoint rule with ``u`` and ``phi`` of the cell between two faces.

    ``h = 1`` for ``phi_max <= 0`` (the paper's closure).  Otherwise the solid hinders the
    growth of the eddies, ``h = max(0, 1 - phi/phi_max)`` (Li & Sawamoto 1995), so that
    turbulence cannot penetrate a dense bed (see :class:`sedxr.dem.Params`).
    """
    nc = u.shape[0]
    q = 0.0
    lf[0] = 0.0
    for k in range(nc):
        h = zf[k + 1] - zf[k]
        if phi_max > 0.0:
            h *= max(0.0, 1.0 - phi[k] / phi_max)
        qm = q + 0.5 * h * _mix_rate(q, u[k], nu, kappa, R_c)
        q = q + h * _mix_rate(qm, u[k], nu, kappa, R_c)
        lf[k + 1] = q * q


@njit
def implicit_update(u, lf, zc, zf, nu, theta, rhof, dtf, force, diag, a, b, c, r):
    """One backward-Euler step of ``rho_f du/dt = dtau/dz - F_x`` with lagged eddy viscosity.

    ``tau = rho_f (nu + l^2 |du/dz|) du/dz`` on faces, ``u = 0`` at the wall (face 0),
    ``tau = theta`` at the top face.  ``force[k]`` is F_x per unit volume (explicit) and
    ``diag[k] >= 0`` an optional implicit drag coefficient (``F = diag u`` at the new
    time, used for the steady relaxation with grains at rest).  Thomas algorithm.

    Returns
    -------
    float
        The wall shear stress ``tau_b`` at the new time (momentum bookkeeping).
    """
    nc = u.shape[0]
    for k in range(nc):
        hk = zf[k + 1] - zf[k]
        # face below: k (wall for k == 0)
        if k == 0:
            gl = nu  # at the wall l = 0
            gl = gl / (zc[0] - zf[0])
        else:
            hh = zc[k] - zc[k - 1]
            gl = (nu + lf[k] * lf[k] * abs(u[k] - u[k - 1]) / hh) / hh
        if k < nc - 1:
            hh = zc[k + 1] - zc[k]
            gu = (nu + lf[k + 1] * lf[k + 1] * abs(u[k + 1] - u[k]) / hh) / hh
        else:
            gu = 0.0
        a[k] = -gl if k > 0 else 0.0
        c[k] = -gu
        b[k] = hk / dtf + gl + gu + hk * diag[k] / rhof
        r[k] = hk / dtf * u[k] - hk * force[k] / rhof
        if k == nc - 1:
            r[k] += theta / rhof
    # forward sweep
    for k in range(1, nc):
        m = a[k] / b[k - 1]
        b[k] -= m * c[k - 1]
        r[k] -= m * r[k - 1]
    u[nc - 1] = r[nc - 1] / b[nc - 1]
    for k in range(nc - 2, -1, -1):
        u[k] = (r[k] - c[k] * u[k + 1]) / b[k]
    return rhof * nu * u[0] / (zc[0] - zf[0])


@njit
def steady_profile(zf, nu, kappa, R_c, ustar2, uf, lf):
    """Steady particle-free column: march u and l up from the wall with tau = rho_f u*^2.

    At each face ``(nu + l^2 |u'|) u' = u*^2`` gives ``u' = 2 u*^2/(nu + sqrt(nu^2 + 4 l^2 u*^2))``;
    ``l`` follows :func:`march_mixing_length`.  Midpoint rule; ``uf`` and ``lf`` on faces.
    Used as the reference of the time-stepped column and to start a run near steady state.
    """
    nf = zf.shape[0]
    uf[0] = 0.0
    lf[0] = 0.0
    q = 0.0
    uu = 0.0
    for k in range(nf - 1):
        h = zf[k + 1] - zf[k]
        l = q * q
        g1 = 2.0 * ustar2 / (nu + math.sqrt(nu * nu + 4.0 * l * l * ustar2))
        um = uu + 0.5 * h * g1
        qm = q + 0.5 * h * _mix_rate(q, um, nu, kappa, R_c)
        lm = qm * qm
        g2 = 2.0 * ustar2 / (nu + math.sqrt(nu * nu + 4.0 * lm * lm * ustar2))
        q = q + h * _mix_rate(qm, um, nu, kappa, R_c)
        uu = uu + h * g2
        uf[k + 1] = uu
        lf[k + 1] = q * q
