"""Contact search and contact forces (numba; no xarray).

Quasi-2D: centres in the x-z plane, periodic in x with length ``L``, spin about y.
Sign conventions: the unit normal ``n`` of pair (i, j) points from i to j, the tangent
is ``t = (-n_z, n_x)``.  The surface velocity of a grain at offset ``r`` is
``v + omega y^ x r = (v_x + omega r_z, v_z - omega r_x)`` and a force ``F`` at ``r``
gives the torque ``r_z F_x - r_x F_z`` about y.
"""

from __future__ import annotations

import math

import numpy as np

from ..._numba import njit

__all__ = ["build_pairs", "carry_history", "pair_forces", "pair_force_on", "wall_forces",
           "H_XI", "H_FN", "H_FT", "H_FN0", "H_FT0", "N_H"]

# rows of the per-pair history ``hist``: tangential spring, the force of the last evaluation
# (frozen for pairs of sleeping grains), and the force when the pair's last grain fell asleep
H_XI, H_FN, H_FT, H_FN0, H_FT0 = range(5)
N_H = 5


@njit
def min_image(dx, L):
    """Minimum-image separation in a periodic direction of length ``L``."""
    if dx > 0.5 * L:
        return dx - L
    if dx < -0.5 * L:
        return dx + L
    return dx


@njit(inline="always")
def _list_if_close(i, j, x, z, d, h, L, out_pi, out_pj, m):
    """Append pair (i, j) as (min, max) when its gap is below ``h_i + h_j``: the new count, -1 when full."""
    dx = min_image(x[j] - x[i], L)
    dzz = z[j] - z[i]
    rc = 0.5 * (d[i] + d[j]) + h[i] + h[j]
    if dx * dx + dzz * dzz >= rc * rc:
        return m
    if m >= out_pi.shape[0]:
        return -1
    out_pi[m] = min(i, j)
    out_pj[m] = max(i, j)
    return m + 1


# grains whose skin share exceeds this many times the smallest are searched one by one
# (see build_pairs): the cells stay sized for the many slow grains
WIDE = 2.0


@njit
def build_pairs(x, z, d, h, mobile, L, out_pi, out_pj):
    """Verlet neighbour list from a cell list (periodic in x), sorted by key ``i*N + j``.

    Parameters
    ----------
    x, z, d : ndarray (N,), [d]
        Centres and diameters.
    h : ndarray (N,), [d]
        Each grain's share of the Verlet skin: pairs closer than ``(d_i + d_j)/2 + h_i + h_j``
        (a uniform skin ``s`` is ``h = s/2``).
    mobile : ndarray (N,), int8
        1 for free grains, 0 for glued ones (glued-glued pairs are never listed).
    L : float, [d]
        Periodic length.
    out_pi, out_pj : ndarray (capacity,), int32
        Receive the list, ``i < j``, sorted by key.

    Returns
    -------
    int
        Number of pairs, or ``-1`` if the capacity of ``out_*`` is too small.

    Notes
    -----
    Grains with ``h_i <= WIDE min(h)`` are narrow, the others (the few fast ones) wide.
    Cells are squares of side ``max(d) + 2 h_n``, ``h_n`` the largest narrow share; a
    particle's cell key is ``iz * nx + ix``.  Particles are sorted by key; the occupied cells
    (runs of equal keys) are visited in key order and each meets its half stencil (itself,
    right, the three cells above) for the narrow pairs.  Those neighbours' keys grow with
    the cell's, so each is found by a pointer that only moves forward (a binary search only
    across the periodic seam): O(N) after the sort, and memory does not grow with the
    height of the domain (saltating grains far above the bed cost nothing).  Each wide
    grain then searches the cells within ``(d_i + max(d))/2 + 2 h_i`` of it and lists its
    pairs with the narrow grains and with the wide grains of a smaller share (ties: of a
    larger index), which that radius covers; so a fast grain's wide share does not enlarge
    the cells of the whole bed.  The pairs are then ordered by a counting sort on ``i`` and
    an insertion sort of the few ``j`` of each ``i``.
    """
    n = x.shape[0]
    if n < 2:
        return 0
    dmax = 0.0
    hmin = h[0]
    zmin = z[0]
    for i in range(n):
        dmax = max(dmax, d[i])
        hmin = min(hmin, h[i])
        zmin = min(zmin, z[i])
    wide = np.empty(n, dtype=np.bool_)
    hn = 0.0
    for i in range(n):
        wide[i] = h[i] > WIDE * hmin
        if not wide[i]:
            hn = max(hn, h[i])
    cell = dmax + 2.0 * hn
    nx = int(L / cell)  # the Scene guarantees nx >= 3 (each stencil cell distinct)
    cw = L / nx
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        ix = int(x[i] / cw)
        if ix >= nx:
            ix = nx - 1
        elif ix < 0:
            ix = 0
        keys[i] = int((z[i] - zmin) / cell) * nx + ix
    order = np.argsort(keys, kind="mergesort")
    # occupied cells: ukey[c] holds grains order[ustart[c]:ustart[c + 1]]
    ukey = np.empty(n, dtype=np.int64)
    ustart = np.empty(n + 1, dtype=np.int64)
    nu = 0
    for a in range(n):
        k = keys[order[a]]
        if nu == 0 or k != ukey[nu - 1]:
            ukey[nu] = k
            ustart[nu] = a
            nu += 1
    ustart[nu] = n
    ptr = np.zeros(5, dtype=np.int64)  # forward pointers of the right and upper neighbours
    m = 0
    for c in range(nu):
        k = ukey[c]
        iz = k // nx
        ix = k - iz * nx
        for s in range(5):
            if s == 0:
                b = c
            else:
                if s == 1:
                    jx, jz = ix + 1, iz
                else:
                    jx, jz = ix + s - 3, iz + 1
                wrap = jx < 0 or jx >= nx
                if jx < 0:
                    jx += nx
                elif jx >= nx:
                    jx -= nx
                key = jz * nx + jx
                if wrap:  # across the seam the key jumps back: search
                    b = np.searchsorted(ukey[:nu], key)
                else:
                    while ptr[s] < nu and ukey[ptr[s]] < key:
                        ptr[s] += 1
                    b = ptr[s]
                if b >= nu or ukey[b] != key:
                    continue
            for a in range(ustart[c], ustart[c + 1]):
                i = order[a]
                if wide[i]:
                    continue
                lo = a + 1 if s == 0 else ustart[b]
                for e in range(lo, ustart[b + 1]):
                    j = order[e]
                    if wide[j] or (mobile[i] == 0 and mobile[j] == 0):
                        continue
                    m = _list_if_close(i, j, x, z, d, h, L, out_pi, out_pj, m)
                    if m < 0:
                        return -1
    seg = np.empty(4, dtype=np.int64)  # key ranges of one row of a wide grain's search
    for i in range(n):
        if not wide[i]:
            continue
        reach = 0.5 * (d[i] + dmax) + 2.0 * h[i]
        kx = int(reach / cw) + 1
        kz = int(reach / cell) + 1
        iz0 = keys[i] // nx
        ix0 = keys[i] - iz0 * nx
        for iz in range(max(iz0 - kz, 0), iz0 + kz + 1):
            row = iz * nx
            lo, hi = ix0 - kx, ix0 + kx
            ns = 1
            if hi - lo + 1 >= nx:  # the whole row, each cell once
                seg[0], seg[1] = row, row + nx - 1
            elif lo < 0:
                seg[0], seg[1], seg[2], seg[3] = row + lo + nx, row + nx - 1, row, row + hi
                ns = 2
            elif hi >= nx:
                seg[0], seg[1], seg[2], seg[3] = row + lo, row + nx - 1, row, row + hi - nx
                ns = 2
            else:
                seg[0], seg[1] = row + lo, row + hi
            for q in range(ns):
                c = np.searchsorted(ukey[:nu], seg[2 * q])
                while c < nu and ukey[c] <= seg[2 * q + 1]:
                    for e in range(ustart[c], ustart[c + 1]):
                        j = order[e]
                        if j == i or (mobile[i] == 0 and mobile[j] == 0):
                            continue
                        if wide[j] and (h[j] > h[i] or (h[j] == h[i] and j < i)):
                            continue  # listed from j's search
                        m = _list_if_close(i, j, x, z, d, h, L, out_pi, out_pj, m)
                        if m < 0:
                            return -1
                    c += 1
    # order by key: counting sort on i, then insertion sort of each i's partners
    ti = out_pi[:m].copy()
    tj = out_pj[:m].copy()
    start = np.zeros(n + 1, dtype=np.int64)
    for r in range(m):
        start[ti[r] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:n].copy()
    for r in range(m):
        i = ti[r]
        out_pi[fill[i]] = i
        out_pj[fill[i]] = tj[r]
        fill[i] += 1
    for i in range(n):  # (a pair is found once: nx >= 3 keeps the stencil's cells distinct)
        for r in range(start[i] + 1, start[i + 1]):
            j = out_pj[r]
            q = r
            while q > start[i] and out_pj[q - 1] > j:
                out_pj[q] = out_pj[q - 1]
                q -= 1
            out_pj[q] = j
    return m


@njit
def carry_history(n, pi, pj, hist, npairs_old, new_pi, new_pj, new_hist, m):
    """Carry the per-pair history rows of surviving pairs from the old sorted list to the new.

    Both lists are sorted by key ``i*N + j``; a pair new to the list starts from zero
    (it cannot touch yet: the list is rebuilt before a grain moves half the skin).
    """
    o = 0
    for w in range(m):
        key = new_pi[w] * n + new_pj[w]
        while o < npairs_old and pi[o] * n + pj[o] < key:
            o += 1
        found = o < npairs_old and pi[o] * n + pj[o] == key
        for r in range(hist.shape[0]):
            new_hist[r, w] = hist[r, o] if found else 0.0


@njit
def contact_law(meff, delta, vn, vt, xi, prm_kn, prm_gn, prm_kt, prm_gt, mu, spring, elastic, dt,
                advance_history):
    """Normal and tangential contact force of one contact (docs/dem_model.md "Contacts").

    Normal: linear spring-dashpot per unit effective mass, F_n = max(0, m_eff (k_n δ + γ_n δ')).
    Tangential, limited by Coulomb |F_t| <= μ_c F_n (``elastic``: μ_c m_eff k_n δ, the spring's
    part of F_n, ``Params.friction_limit``): a Cundall-Strack spring with history ``xi``
    (truncated so that it alone carries the Coulomb force when sliding) if ``spring``, else a
    regularised Coulomb law (viscous up to the limit).  Returns (F_n, F_t, new xi).
    """
    if delta < vn * dt:  # (delta > 0 here, so vn > 0)
        # First step in contact (touch within the last step, at t - delta/vn).  The force of
        # this step stands for the impulse over [t - dt/2, t + dt/2] and, since the previous
        # step saw no overlap, also for what it missed before t - dt/2: together the exact
        # impulse of the contact time h = dt/2 + delta/vn of that window.  The dashpot force
        # jumps at touch, so without this the error in e is O(gamma_n dt) (2.8 % at e = 0.5).
        h = 0.5 * dt + delta / vn
        fn = meff * vn * h * (0.5 * prm_kn * h + prm_gn) / dt
    else:
        fn = meff * (prm_kn * delta + prm_gn * vn)
    if fn < 0.0:
        fn = 0.0
    flim = mu * (meff * prm_kn * delta if elastic else fn)
    if spring:
        if advance_history:
            xi += vt * dt
        ft = -meff * (prm_kt * xi + prm_gt * vt)
        if abs(ft) > flim:
            ft = flim if ft > 0.0 else -flim
            xi = -(ft / meff) / prm_kt if prm_kt > 0.0 else 0.0
    else:
        ft = meff * prm_gt * abs(vt)
        if ft > flim:
            ft = flim
        ft = -ft if vt > 0.0 else ft
    return fn, ft, xi


@njit
def pair_forces(g, pr, npa, hp, L, prm_kn, prm_gn, prm_kt, prm_gt, mu, spring, elastic, dt, advance_history,
                wake_force):
    """Contact forces of the active pairs, added to the awake grains (``g.awake == 1``).

    Normal force per unit effective mass (docs/dem_model.md "Contacts"):
    ``F_n = max(0, m_eff (k_n delta + gamma_n ddelta/dt))`` with
    ``m_eff = 1/(minv_i + minv_j)`` built from the translational (added-mass) inertia,
    so that every pair, of any sizes and in any fluid, has the same restitution e and
    contact time t_c.  Tangential force with the Coulomb limit ``|F_t| <= mu F_n``
    (``elastic``: ``mu m_eff k_n delta``):
    ``spring``: ``F_t = -m_eff (k_t xi + gamma_t v_t)``, ``xi`` the Cundall-Strack
    spring (history, truncated at the limit); otherwise the regularised Coulomb law
    ``F_t = -min(m_eff gamma_t |v_t|, mu F_n) sign(v_t)``.
    Velocities enter as the prediction ``v + hp a`` (``hp = dt/2`` from the half-step
    velocity of velocity Verlet, i.e. an estimate of v(t + dt); 0 at the initial state):
    with the half-step velocity alone the dashpot lags and e is off by ~ gamma_n dt.

    Active pairs (``pr.alist[:npa]``) have at least one awake grain; the list is compacted
    in place (pairs whose grains all sleep drop out and keep their frozen force, exact
    because frozen grains neither move nor turn).  A sleeping grain of an active pair
    wakes (``awake = 2``, appended to ``g.wake``) when the pair's force differs from its
    value when the grain fell asleep (``H_FN0, H_FT0``) by more than ``wake_force`` times
    the grain's buoyant weight.  ``wake_force = None``: nothing sleeps, every listed pair is
    computed (the list is not read) and forces go to both grains (a glued grain ignores them);
    numba compiles this case without the sleeping branches (measured 22 % faster).

    Returns
    -------
    (float, int, int, int)
        The largest overlap relative to the smaller diameter and the pair index where it
        occurs (blow-up detection), the new number of active pairs, and the number of
        grains to wake (``g.wake[:n]``).
    """
    # the arrays as locals: the hot loops then vectorise (measured 3x faster than g.x[i] etc.)
    x_, z_, vx_, vz_, om_, ax_ = g.x, g.z, g.vx, g.vz, g.om, g.ax
    az_, al_, d_, minv_, mobile_, fx_ = g.az, g.al, g.d, g.minv, g.mobile, g.fx
    fz_, tq_, awake_ = g.fz, g.tq, g.awake
    worst = 0.0
    worst_k = -1
    w = 0
    nwake = 0
    pi_, pj_, alist_, inact_ = pr.pi, pr.pj, pr.alist, pr.inact
    hx = pr.hist[H_XI]
    hfn = pr.hist[H_FN]
    hft = pr.hist[H_FT]
    hfn0 = pr.hist[H_FN0]
    hft0 = pr.hist[H_FT0]
    # ``wake_force is None`` is decided at compile time: the branches below vanish without sleeping
    for a in range(npa):
        k = a if wake_force is None else alist_[a]  # without sleeping the list is 0, 1, ...
        i = pi_[k]
        j = pj_[k]
        ai = True
        aj = True
        if wake_force is not None:
            ai = awake_[i] == 1
            aj = awake_[j] == 1
            if not (ai or aj):
                inact_[k] = 0
                continue
            alist_[w] = k
        w += 1
        dx = min_image(x_[j] - x_[i], L)
        dzz = z_[j] - z_[i]
        ri = 0.5 * d_[i]
        rj = 0.5 * d_[j]
        rs = ri + rj
        r2 = dx * dx + dzz * dzz
        if r2 >= rs * rs:
            fn = 0.0
            ft = 0.0
            hx[k] = 0.0
        else:
            r = math.sqrt(r2)
            inv_r = 1.0 / r
            nx_ = dx * inv_r
            nz_ = dzz * inv_r
            delta = rs - r
            dmin = 2.0 * min(ri, rj)
            if delta > worst * dmin:  # divide only for a new worst
                worst = delta / dmin
                worst_k = k
            meff = 1.0 / (minv_[i] + minv_[j])
            dvx = vx_[i] - vx_[j] + hp * (ax_[i] - ax_[j])
            dvz = vz_[i] - vz_[j] + hp * (az_[i] - az_[j])
            vn = dvx * nx_ + dvz * nz_  # d(delta)/dt
            vt = -dvx * nz_ + dvz * nx_ - (om_[i] + hp * al_[i]) * ri - (om_[j] + hp * al_[j]) * rj
            fn, ft, hx[k] = contact_law(meff, delta, vn, vt, hx[k], prm_kn, prm_gn, prm_kt, prm_gt, mu,
                                        spring, elastic, dt, advance_history)
            # force on i: -F_n n + F_t t, t = (-n_z, n_x); on j the opposite
            fxi = -fn * nx_ - ft * nz_
            fzi = -fn * nz_ + ft * nx_
            if ai:
                fx_[i] += fxi
                fz_[i] += fzi
                tq_[i] -= ri * ft
            if aj:
                fx_[j] -= fxi
                fz_[j] -= fzi
                tq_[j] -= rj * ft
        hfn[k] = fn
        hft[k] = ft
        if wake_force is not None and not (ai and aj):
            q = j if ai else i  # the partner that is not awake
            if mobile_[q] == 1 and awake_[q] == 0:
                change = abs(fn - hfn0[k]) + abs(ft - hft0[k])
                if change > wake_force * (math.pi / 6.0) * d_[q] ** 3:
                    awake_[q] = 2
                    g.wake[nwake] = q
                    nwake += 1
    return worst, worst_k, w, nwake


@njit
def pair_force_on(g, pr, k, i, L):
    """Force and torque on grain ``i`` of pair ``k`` from the pair's stored force."""
    fn = pr.hist[H_FN, k]
    ft = pr.hist[H_FT, k]
    if fn == 0.0 and ft == 0.0:
        return 0.0, 0.0, 0.0
    a = pr.pi[k]
    b = pr.pj[k]
    dx = min_image(g.x[b] - g.x[a], L)
    dzz = g.z[b] - g.z[a]
    r = math.sqrt(dx * dx + dzz * dzz)
    nx_ = dx / r
    nz_ = dzz / r
    sgn = 1.0 if i == a else -1.0
    return sgn * (-fn * nx_ - ft * nz_), sgn * (-fn * nz_ + ft * nx_), -0.5 * g.d[i] * ft


@njit
def wall_forces(g, w, hp, zwall, prm_kn, prm_gn, prm_kt, prm_gt, mu, spring, elastic, dt, advance_history):
    """Contact of the awake grains (``g.awake == 1``) with the flat bottom wall at ``z = zwall``.

    Same laws as :func:`pair_forces` with the wall as an immovable partner:
    ``m_eff = 1/minv_i``, normal ``n = (0, -1)`` from the grain to the wall, tangent
    ``t = (1, 0)``.  A sleeping grain keeps its frozen wall force.

    Returns
    -------
    (float, int)
        Largest overlap relative to the diameter and the grain where it occurs.
    """
    # the arrays as locals: the hot loops then vectorise (measured 3x faster than g.x[i] etc.)
    z_, vx_, vz_, om_, ax_, az_ = g.z, g.vx, g.vz, g.om, g.ax, g.az
    al_, d_, minv_, fx_, fz_, tq_ = g.al, g.d, g.minv, g.fx, g.fz, g.tq
    awake_ = g.awake
    worst = 0.0
    worst_i = -1
    for i in range(g.x.shape[0]):
        if awake_[i] != 1:
            continue
        ri = 0.5 * d_[i]
        delta = ri - (z_[i] - zwall)
        if delta <= 0.0:
            w.xi[i] = 0.0
            w.fn[i] = 0.0
            w.ft[i] = 0.0
            continue
        if delta / d_[i] > worst:
            worst = delta / d_[i]
            worst_i = i
        meff = 1.0 / minv_[i]
        vn = -(vz_[i] + hp * az_[i])
        # n = (0,-1) -> t = (1, 0); contact offset r = (0, -ri): surface speed vx + om*(-ri)
        vt = vx_[i] + hp * ax_[i] - (om_[i] + hp * al_[i]) * ri
        fn, ft, w.xi[i] = contact_law(meff, delta, vn, vt, w.xi[i], prm_kn, prm_gn, prm_kt, prm_gt, mu,
                                      spring, elastic, dt, advance_history)
        w.fn[i] = fn
        w.ft[i] = ft
        fx_[i] += ft
        fz_[i] += fn
        # torque r_z F_x - r_x F_z with r = (0, -ri)
        tq_[i] += -ri * ft
    return worst, worst_i
