"""The time step: velocity Verlet with contacts, gravity, drag and the fluid column (numba).

``advance`` runs many steps without returning to Python.  What is computed follows the
scene's switches (``flags``): no contact search without contacts, no drag without a fluid,
no particle loop without particles.  With ``F_SLEEP`` only the awake grains cost a step
(docs/dem.md "Sleeping grains").

The state is grouped in named tuples of arrays (numba compiles them like structs):
:class:`Grains` (per grain), :class:`Pairs` (the neighbour list and its per-pair history),
:class:`Wall` (per-grain wall contact), :class:`Column` (the fluid grid and its solver
workspace) and :class:`Control` (packed parameters, switches, counters and reports).

Layout of the packed arrays of :class:`Control` (indices below):
``prm`` float64 scalars, ``flg`` int64 switches, ``ist`` int64 counters (mutable),
``err`` float64 error report (mutable), ``bud`` float64 momentum budget (mutable).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from ..._numba import njit
from .contacts import (
    H_FN,
    H_FN0,
    H_FT,
    H_FT0,
    build_pairs,
    carry_history,
    min_image,
    pair_force_on,
    pair_forces,
    wall_forces,
)
from .fluid import (
    camenen_drag,
    collect,
    implicit_update,
    interp_u,
    march_mixing_length,
    slice_fractions,
    spread,
    spread_volume,
)

# prm
P_DT, P_KN, P_GN, P_KT, P_GT, P_MU, P_SKIN, P_L, P_ZWALL, P_RHOF, P_NU, P_THETA, \
    P_KAPPA, P_RC, P_MAXOV, P_GRAV, P_CA, P_DZ, P_PHIM, P_DSLEEP, P_WAKEF, P_ABSH, P_ABSC = range(23)
N_PRM = 23
# flg
F_CONTACTS, F_GRAVITY, F_DRAG, F_FLUID, F_WALL, F_SPRING, F_NC, F_WEIGHT, F_NU, F_SLEEP, F_NQUIET, \
    F_ELASTIC, F_IMPLICIT = range(13)
N_FLG = 13
# ist
S_STEP, S_NPAIRS, S_REBUILD, S_INIT, S_NBUILDS, S_NFLUID, S_SUBSTEP, S_NAWAKE, S_NALIST, S_AWAKE_STEPS, \
    S_PAIR_STEPS, S_NWAKES = range(12)
N_IST = 12
# err: code, step, particle, partner, value
E_CODE, E_STEP, E_PART, E_OTHER, E_VALUE = range(5)
N_ERR = 5
# bud: impulses per unit bed length (x momentum), summed over fluid updates
B_TOP, B_WALL, B_DRAG_FLUID, B_DRAG_GRAINS = range(4)
N_BUD = 4
# a grain's share of the Verlet skin lasts it about this many steps at its speed of the last
# list build (between skin/2 and SKIN_CAP skin; see rebuild_pairs)
SKIN_STEPS = 50
SKIN_CAP = 8.0

OK, ERR_OVERFLOW, ERR_OVERLAP, ERR_NONFINITE, ERR_SPEED = 0, 1, 2, 3, 4

Grains = namedtuple("Grains", [
    "x", "z", "vx", "vz", "om", "ax", "az", "al", "d", "minv", "iinv", "mobile", "xref", "zref",
    "fdx", "fdz", "fdacc", "fx", "fz", "tq",
    "hskin",  # the grain's share of the Verlet skin at the last list build (see rebuild_pairs)
    # sleeping: awake (1 awake, 0 asleep or glued, 2 waking this step), consecutive quiet
    # steps, where the quiet time began (position, turned angle since), the substep of the
    # fluid interval it fell asleep in, its drag then, and a scratch list of grains to wake
    # (ist[S_NAWAKE] counts the awake grains; loops run over all grains and skip the others:
    # an index list would cost more, the direct loop is vectorised)
    "awake", "quiet", "qx", "qz", "qang", "since", "fd0x", "fd0z", "wake"])
Pairs = namedtuple("Pairs", [
    "pi", "pj", "hist",            # the list (i < j, sorted by key) and its history rows H_*
    "alist", "inact",              # active pairs (alist[:ist[S_NALIST]]) and membership flags
    "start", "adj",                # pairs of grain i: adj[start[i]:start[i+1]]
    "npi", "npj", "nhist"])        # scratch of the rebuild
Wall = namedtuple("Wall", ["xi", "fn", "ft"])
Column = namedtuple("Column", ["zc", "zf", "u", "lf", "fgrid", "phig", "sa", "sb", "sc", "sr", "zerog",
                               "gdiag", "uold"])  # the last two: workspace of the implicit drag coupling
Control = namedtuple("Control", ["prm", "flg", "ist", "err", "bud"])


@njit
def drag_force(uf, wx, wz, dp, rhof, nu):
    """Drag on a grain with velocity ``(wx, wz)`` in fluid moving at ``uf`` (its ``u_x(z_p)``).

    ``F = (pi/8) rho_f d_p^2 C_d |w| w`` with ``w = (u_x(z_p) - v_x, -v_z)``
    (docs/dem_model.md "Particle forces").  Scalars only: a kernel that passes arrays to
    a per-grain call pays for them on every grain (measured 2.6x slower drag loop).
    Returns ``(F_x, F_z)``.
    """
    rx = uf - wx
    rz = -wz
    w = math.sqrt(rx * rx + rz * rz)
    c = 0.125 * math.pi * rhof * dp * dp * camenen_drag(w, nu, dp)
    return c * rx, c * rz


@njit
def drag_slope(wx, wz, dp, rhof, nu):
    """``dF_x/dw_x >= 0`` of :func:`drag_force` at the relative velocity ``(wx, wz)`` (fluid
    minus grain): with ``F = c (a + b)^2 w_x``, ``a = sqrt(24 nu/d_p)``, ``b = sqrt(|w|/2)``,
    ``c = (pi/8) rho_f d_p^2``, it is ``c (a + b) (a + b + b w_x^2/|w|^2)``."""
    ww = math.sqrt(wx * wx + wz * wz)
    c = 0.125 * math.pi * rhof * dp * dp
    a = math.sqrt(24.0 * nu / dp)
    b = math.sqrt(0.5 * ww)
    return c * (a + b) * (a + b + (b * wx * wx / (ww * ww) if ww > 0.0 else 0.0))


@njit
def compute_forces(g, pr, wl, col, ctl, hp, advance_history):
    """Total force and torque on every awake grain at the current positions and velocities.

    Contacts (pairs and wall, :mod:`.contacts`), buoyant weight ``-m g~ z^`` (in code
    units ``-m``), drag (:func:`drag_force`) with ``u_x`` interpolated from the fluid
    column (zero in still fluid), and in the absorbing bottom zone ``z < P_ABSH`` the
    damping ``-m c (1 - z/P_ABSH)^2 v``, ``c = P_ABSC`` (docs/dem.md "Absorbing bed").
    Grains that do not move (glued, asleep) keep the drag of the last fluid update (their
    velocity is zero and the column changes only then).
    Velocity-dependent forces use the predicted velocity ``v + hp a`` (see
    :func:`.contacts.pair_forces`).  Sleeping grains whose contact force changed are put in
    ``g.wake`` (see :func:`wake_grains`).

    Returns
    -------
    (float, int, int, int)
        Worst overlap (fraction of the smaller diameter), the grains involved, and the
        number of grains to wake.
    """
    # the arrays as locals: the hot loops then vectorise (measured 3x faster than g.x[i] etc.)
    z_, vx_, vz_, ax_, az_, d_ = g.z, g.vx, g.vz, g.ax, g.az, g.d
    fdx_, fdz_, fx_, fz_, tq_, awake_ = g.fdx, g.fdz, g.fx, g.fz, g.tq, g.awake
    prm, flg, ist = ctl.prm, ctl.flg, ctl.ist
    for i in range(g.x.shape[0]):
        if awake_[i] != 1:
            continue
        fx_[i] = 0.0
        fz_[i] = 0.0
        tq_[i] = 0.0
    dt = prm[P_DT]
    spring = flg[F_SPRING] == 1
    elastic = flg[F_ELASTIC] == 1
    worst = 0.0
    wi = -1
    wj = -1
    nwake = 0
    if flg[F_CONTACTS] == 1:
        args = (g, pr, ist[S_NALIST], hp, prm[P_L], prm[P_KN], prm[P_GN], prm[P_KT], prm[P_GT], prm[P_MU],
                spring, elastic, dt, advance_history)
        if flg[F_SLEEP] == 1:
            ov, k, npa, nwake = pair_forces(*args, prm[P_WAKEF])
        else:  # compiled without the sleeping branches
            ov, k, npa, nwake = pair_forces(*args, None)
        ist[S_NALIST] = npa
        if k >= 0:
            worst = ov
            wi = pr.pi[k]
            wj = pr.pj[k]
    if flg[F_WALL] == 1:
        ov, k = wall_forces(g, wl, hp, prm[P_ZWALL], prm[P_KN], prm[P_GN], prm[P_KT], prm[P_GT], prm[P_MU],
                            spring, elastic, dt, advance_history)
        if k >= 0 and ov > worst:
            worst = ov
            wi = k
            wj = -1
    if flg[F_DRAG] == 1:
        rhof, nu, fluid, nu_, dz = prm[P_RHOF], prm[P_NU], flg[F_FLUID] == 1, flg[F_NU], prm[P_DZ]
        zc, u = col.zc, col.u
        for i in range(g.x.shape[0]):
            if awake_[i] != 1:
                continue
            uf = interp_u(z_[i], zc, u, nu_, dz) if fluid else 0.0
            fdx, fdz = drag_force(uf, vx_[i] + hp * ax_[i], vz_[i] + hp * az_[i], d_[i], rhof, nu)
            fdx_[i] = fdx
            fdz_[i] = fdz
            fx_[i] += fdx
            fz_[i] += fdz
    if flg[F_GRAVITY] == 1:
        for i in range(g.x.shape[0]):
            if awake_[i] != 1:
                continue
            fz_[i] -= prm[P_GRAV] * math.pi * d_[i] ** 3 / 6.0
    habs = prm[P_ABSH]
    if habs > 0.0:
        cabs = prm[P_ABSC]
        for i in range(g.x.shape[0]):
            if awake_[i] != 1 or z_[i] >= habs:
                continue
            r = 1.0 - z_[i] / habs
            c = cabs * r * r * math.pi * d_[i] ** 3 / 6.0
            fx_[i] -= c * (vx_[i] + hp * ax_[i])
            fz_[i] -= c * (vz_[i] + hp * az_[i])
    return worst, wi, wj, nwake


@njit
def frozen_drag(g, col, ctl):
    """Drag of the grains that do not move (glued and asleep) with the current column."""
    prm, flg = ctl.prm, ctl.flg
    if flg[F_DRAG] == 0:
        return
    rhof, nu, fluid, nu_, dz = prm[P_RHOF], prm[P_NU], flg[F_FLUID] == 1, flg[F_NU], prm[P_DZ]
    z_, d_, fdx_, fdz_, awake_, zc, u = g.z, g.d, g.fdx, g.fdz, g.awake, col.zc, col.u
    for i in range(g.x.shape[0]):
        if awake_[i] != 1:
            uf = interp_u(z_[i], zc, u, nu_, dz) if fluid else 0.0
            fdx, fdz = drag_force(uf, 0.0, 0.0, d_[i], rhof, nu)
            fdx_[i] = fdx
            fdz_[i] = fdz


@njit
def wake_grains(g, pr, wl, ctl, nwake):
    """Wake the grains ``g.wake[:nwake]`` in the current step.

    Their force is assembled from every pair they belong to (the active ones were computed
    in this step, the others hold the frozen force), the wall, the drag of the last fluid
    update (exact: the grain was at rest) and gravity, so they respond to the impact in the
    step in which it happens.  Their pairs join the active list.
    """
    prm, ist = ctl.prm, ctl.ist
    L = prm[P_L]
    sub = ist[S_SUBSTEP]
    for b in range(nwake):
        i = g.wake[b]
        fx = 0.0
        fz = 0.0
        tq = 0.0
        for a in range(pr.start[i], pr.start[i + 1]):
            k = pr.adj[a]
            f1, f2, f3 = pair_force_on(g, pr, k, i, L)
            fx += f1
            fz += f2
            tq += f3
        g.fx[i] = fx + wl.ft[i] + g.fdx[i]
        g.fz[i] = fz + wl.fn[i] + g.fdz[i] - prm[P_GRAV] * math.pi * g.d[i] ** 3 / 6.0
        g.tq[i] = tq - 0.5 * g.d[i] * wl.ft[i]
        _set_awake(g, ctl, i)
        # the drag it had while asleep, for the substeps of this fluid interval before now
        g.fdacc[i] += g.fdx[i] * (sub - g.since[i])
        for a in range(pr.start[i], pr.start[i + 1]):
            k = pr.adj[a]
            if pr.inact[k] == 0:
                pr.inact[k] = 1
                pr.alist[ist[S_NALIST]] = k
                ist[S_NALIST] += 1


@njit
def fall_asleep(g, pr, ctl):
    """Put the awake grains that were quiet for ``F_NQUIET`` steps to sleep.

    Quiet: since the quiet time began the grain has moved, and its surface has turned, by
    less than ``P_DSLEEP``.  A criterion on displacement, not speed, because a bed under
    impacts rings (speeds of 1e-2 sqrt(g~ d) 10 d deep at e = 0.9) without flowing: the
    vibration amplitude is ~1e-4 d.  A sleeping grain has zero velocity and acceleration
    and does not move; its pairs remember their force (``H_FN0, H_FT0``) for the wake test.
    """
    prm, flg, ist = ctl.prm, ctl.flg, ctl.ist
    ds2 = prm[P_DSLEEP] ** 2
    L = prm[P_L]
    dt = prm[P_DT]
    nq = flg[F_NQUIET]
    # the arrays as locals (see compute_forces)
    x_, z_, om_, d_, qx_, qz_, qang_, quiet_, awake_ = g.x, g.z, g.om, g.d, g.qx, g.qz, g.qang, g.quiet, g.awake
    for i in range(g.x.shape[0]):
        if awake_[i] != 1:
            continue
        r = 0.5 * d_[i]
        qang_[i] += om_[i] * dt
        ddx = min_image(x_[i] - qx_[i], L)
        ddz = z_[i] - qz_[i]
        if ddx * ddx + ddz * ddz < ds2 and (qang_[i] * r) ** 2 < ds2:
            quiet_[i] += 1
        else:
            quiet_[i] = 0
            qx_[i] = x_[i]
            qz_[i] = z_[i]
            qang_[i] = 0.0
        if quiet_[i] < nq:
            continue
        awake_[i] = 0
        quiet_[i] = 0
        g.vx[i] = 0.0
        g.vz[i] = 0.0
        g.om[i] = 0.0
        g.ax[i] = 0.0
        g.az[i] = 0.0
        g.al[i] = 0.0
        g.since[i] = ist[S_SUBSTEP]
        g.fd0x[i] = g.fdx[i]
        g.fd0z[i] = g.fdz[i]
        for b in range(pr.start[i], pr.start[i + 1]):
            k = pr.adj[b]
            pr.hist[H_FN0, k] = pr.hist[H_FN, k]
            pr.hist[H_FT0, k] = pr.hist[H_FT, k]
        ist[S_NAWAKE] -= 1


@njit
def _set_awake(g, ctl, i):
    """Grain i joins the awake list with a fresh quiet time."""
    g.awake[i] = 1
    g.quiet[i] = 0
    g.qx[i] = g.x[i]
    g.qz[i] = g.z[i]
    g.qang[i] = 0.0
    ctl.ist[S_NAWAKE] += 1
    ctl.ist[S_NWAKES] += 1


@njit
def wake_on_drag(g, ctl):
    """After a fluid update: wake the sleeping grains whose drag changed by more than
    ``P_WAKEF`` times their buoyant weight since they fell asleep."""
    lim = ctl.prm[P_WAKEF]
    mobile_, awake_, fdx_, fdz_, fd0x_, fd0z_, d_ = g.mobile, g.awake, g.fdx, g.fdz, g.fd0x, g.fd0z, g.d
    for i in range(g.x.shape[0]):
        if mobile_[i] == 1 and awake_[i] == 0:
            change = abs(fdx_[i] - fd0x_[i]) + abs(fdz_[i] - fd0z_[i])
            if change > lim * math.pi / 6.0 * d_[i] ** 3:
                _set_awake(g, ctl, i)


@njit
def rebuild_pairs(g, pr, ctl):
    """Rebuild the neighbour list, its per-grain index and the active list; False on overflow.

    Each grain gets its own share ``h_i`` of the skin: a pair is listed when its gap is below
    ``h_i + h_j``, and the list is rebuilt once any grain may have moved ``h_i`` (see
    :func:`advance`), which keeps every unlisted pair apart.  ``h_i = |v_i| SKIN_STEPS dt``
    within ``[skin/2, SKIN_CAP skin]`` (and within what keeps three cells across the
    domain): slow grains keep the plain half skin, a saltating grain gets a wider one, so
    that it no longer forces a rebuild of the whole list every few steps (measured, s = 2000,
    Ga = 10 on 400 d: every 3 steps with the uniform skin, every 5 with the cap at 2 skin,
    every 23 at 8 skin; on 1181 d, 6 rows with the absorbing zone, t_c/15: every 21 steps
    with ``SKIN_STEPS = 25``, every 35 with 50 at a 0.1 % longer list, 39 with 100, the
    trajectory bitwise the same).  The wide shares cost little: :func:`.contacts.build_pairs`
    sizes its cells by the narrow ones and searches around each wide grain.
    """
    ist = ctl.ist
    prm = ctl.prm
    n = g.x.shape[0]
    skin, dt, L = prm[P_SKIN], prm[P_DT], prm[P_L]
    dmax = 0.0
    for i in range(n):
        dmax = max(dmax, g.d[i])
    # any pair's reach dmax + 2 max(h) stays under L/3 (the Scene ensures L >= 3 (dmax +
    # skin)); a hair under, so that rounding cannot make it more
    hcap = min(SKIN_CAP * skin, 0.4995 * (L / 3.0 - dmax))
    vx_, vz_, hskin_ = g.vx, g.vz, g.hskin
    for i in range(n):
        h = math.sqrt(vx_[i] * vx_[i] + vz_[i] * vz_[i]) * (SKIN_STEPS * dt)
        hskin_[i] = min(max(h, 0.5 * skin), hcap)
    m = build_pairs(g.x, g.z, g.d, hskin_, g.mobile, L, pr.npi, pr.npj)
    if m < 0:
        return False
    carry_history(n, pr.pi, pr.pj, pr.hist, ist[S_NPAIRS], pr.npi, pr.npj, pr.nhist, m)
    for k in range(m):
        pr.pi[k] = pr.npi[k]
        pr.pj[k] = pr.npj[k]
    for r in range(pr.hist.shape[0]):
        for k in range(m):
            pr.hist[r, k] = pr.nhist[r, k]
    ist[S_NPAIRS] = m
    # pairs of each grain (CSR) and the active list (pairs with an awake grain), in key order
    for i in range(n + 1):
        pr.start[i] = 0
    for k in range(m):
        pr.start[pr.pi[k] + 1] += 1
        pr.start[pr.pj[k] + 1] += 1
    for i in range(n):
        pr.start[i + 1] += pr.start[i]
    fill = pr.start[:n].copy()
    na = 0
    for k in range(m):
        a = pr.pi[k]
        b = pr.pj[k]
        pr.adj[fill[a]] = k
        fill[a] += 1
        pr.adj[fill[b]] = k
        fill[b] += 1
        act = g.awake[a] == 1 or g.awake[b] == 1
        pr.inact[k] = 1 if act else 0
        if act:
            pr.alist[na] = k
            na += 1
    ist[S_NALIST] = na
    ist[S_REBUILD] = 0
    ist[S_NBUILDS] += 1
    for i in range(n):
        g.xref[i] = g.x[i]
        g.zref[i] = g.z[i]
    return True


@njit
def advance(nsteps, g, pr, wl, col, ctl):
    """Advance the scene by ``nsteps`` velocity-Verlet steps.

    Translational dynamics with the added-mass-corrected inertia
    ``m (1 + C_m/s) dv/dt = F_contact + F_drag - m g~ z^`` (docs/dem_model.md "Particle forces";
    ``minv = 1/(m (1 + C_m/s))``, zero for glued grains) and ``I domega/dt = torque`` with
    ``I = m d_p^2/10``.  Kick-drift-kick; the velocity-dependent forces (dashpots, drag)
    use the half-step velocity plus half a step of the old acceleration (a prediction of
    v(t + dt), second order like the conservative part).  The neighbour list is rebuilt at
    the end of a step when a grain may move by more than its share of the skin
    (:func:`rebuild_pairs`) before the next check.  Every ``N_c`` steps the fluid column
    takes one implicit step with the drag averaged over those steps.  Only awake grains are
    integrated; with ``F_SLEEP`` quiet grains fall asleep and wake on a change of their
    contact force or drag.

    Returns
    -------
    int
        ``OK`` or an error code; then ``err`` names the step, the grains and the value.
        After an error the state is mid-step and the caller discards it (the output keeps
        only completed sampling windows, so no NaN reaches it).
    """
    # the arrays as locals: the hot loops then vectorise (measured 3x faster than g.x[i] etc.)
    x_, z_, vx_, vz_, om_, ax_ = g.x, g.z, g.vx, g.vz, g.om, g.ax
    az_, al_, d_, minv_, iinv_, xref_ = g.az, g.al, g.d, g.minv, g.iinv, g.xref
    zref_, fdx_, fdacc_, fx_, fz_, tq_ = g.zref, g.fdx, g.fdacc, g.fx, g.fz, g.tq
    awake_, hskin_ = g.awake, g.hskin
    prm, flg, ist, err = ctl.prm, ctl.flg, ctl.ist, ctl.err
    dt = prm[P_DT]
    hdt = 0.5 * dt
    L = prm[P_L]
    contacts = flg[F_CONTACTS] == 1
    fluid = flg[F_FLUID] == 1
    sleep = flg[F_SLEEP] == 1
    nc_ = flg[F_NC]
    if ist[S_INIT] == 0:
        if contacts and ist[S_REBUILD] == 1 and not rebuild_pairs(g, pr, ctl):
            err[E_CODE] = ERR_OVERFLOW
            err[E_STEP] = ist[S_STEP]
            return ERR_OVERFLOW
        frozen_drag(g, col, ctl)
        compute_forces(g, pr, wl, col, ctl, 0.0, False)
        for i in range(g.x.shape[0]):
            if awake_[i] != 1:
                continue
            ax_[i] = fx_[i] * minv_[i]
            az_[i] = fz_[i] * minv_[i]
            al_[i] = tq_[i] * iinv_[i]
        ist[S_INIT] = 1
    for _ in range(nsteps):
        if contacts and ist[S_REBUILD] == 1 and not rebuild_pairs(g, pr, ctl):
            err[E_CODE] = ERR_OVERFLOW
            err[E_STEP] = ist[S_STEP]
            return ERR_OVERFLOW
        # kick + drift of the awake grains
        for i in range(g.x.shape[0]):
            if awake_[i] != 1:
                continue
            vx_[i] += hdt * ax_[i]
            vz_[i] += hdt * az_[i]
            om_[i] += hdt * al_[i]
            x_[i] += dt * vx_[i]
            z_[i] += dt * vz_[i]
            if x_[i] >= L:
                x_[i] -= L
            elif x_[i] < 0.0:
                x_[i] += L
        ist[S_AWAKE_STEPS] += ist[S_NAWAKE]
        ist[S_PAIR_STEPS] += ist[S_NALIST]
        worst, wi, wj, nwake = compute_forces(g, pr, wl, col, ctl, hdt, True)
        if nwake > 0:
            wake_grains(g, pr, wl, ctl, nwake)
        step = ist[S_STEP] + 1
        if worst > prm[P_MAXOV]:
            err[E_CODE] = ERR_OVERLAP
            err[E_STEP] = step
            err[E_PART] = wi
            err[E_OTHER] = wj
            err[E_VALUE] = worst
            return ERR_OVERLAP
        # second kick, non-finite check, displacement for the neighbour list
        for i in range(g.x.shape[0]):
            if awake_[i] != 1:
                continue
            ax_[i] = fx_[i] * minv_[i]
            az_[i] = fz_[i] * minv_[i]
            al_[i] = tq_[i] * iinv_[i]
            vx_[i] += hdt * ax_[i]
            vz_[i] += hdt * az_[i]
            om_[i] += hdt * al_[i]
            s = vx_[i] + vz_[i] + om_[i] + x_[i] + z_[i]
            if not math.isfinite(s):
                err[E_CODE] = ERR_NONFINITE
                err[E_STEP] = step
                err[E_PART] = i
                err[E_OTHER] = -1
                err[E_VALUE] = s
                return ERR_NONFINITE
            v2 = vx_[i] * vx_[i] + vz_[i] * vz_[i]
            if contacts and v2 * dt * dt > (prm[P_MAXOV] * d_[i]) ** 2:
                # a grain that moves more than max_overlap diameters per step can pass
                # through a neighbour unseen
                err[E_CODE] = ERR_SPEED
                err[E_STEP] = step
                err[E_PART] = i
                err[E_OTHER] = -1
                err[E_VALUE] = math.sqrt(v2)
                return ERR_SPEED
            if contacts and ist[S_REBUILD] == 0:
                # rebuild before the grain can have moved more than its skin share since the
                # last build (a sleeping grain does not move: its last awake check holds)
                ddx = min_image(x_[i] - xref_[i], L)
                ddz = z_[i] - zref_[i]
                r2 = ddx * ddx + ddz * ddz
                h = hskin_[i]
                if 4.0 * r2 > h * h or 16.0 * v2 * dt * dt > h * h:  # else surely within
                    if math.sqrt(r2) + 2.0 * math.sqrt(v2) * dt > h:
                        ist[S_REBUILD] = 1
        ist[S_STEP] = step
        if fluid:
            for i in range(g.x.shape[0]):
                if awake_[i] != 1:
                    continue
                fdacc_[i] += fdx_[i]
            ist[S_SUBSTEP] += 1
        if sleep:
            fall_asleep(g, pr, ctl)
        if fluid and ist[S_SUBSTEP] >= nc_:
            fluid_step(g, col, ctl, L * 1.0, ist[S_SUBSTEP])
            ist[S_SUBSTEP] = 0
            if sleep:
                wake_on_drag(g, ctl)
    return OK


@njit
def fluid_step(g, col, ctl, area, nsub):
    """One fluid update over ``nsub`` DEM steps with the drag averaged over them.

    ``F_x = sum_i <F_drag,i> f_ik/(L 1 dz_k)`` by exact sphere-slice overlap, then
    :func:`.fluid.implicit_update` with ``dt_f = nsub dt`` and the re-marched mixing
    length (docs/dem_model.md "Fluid column", "Coupling").  The grains that did not move
    (glued, asleep) contribute their constant drag for the substeps they were at rest;
    their drag is then updated to the new column.  Updates the momentum budget.

    With ``F_IMPLICIT`` the drag is linearised in the fluid velocity at the update,
    ``F_k(u) = <F>_k + G_k (u_k - u_k^old)`` with ``G_k`` the slice-deposited slopes
    ``dF_i/dw_x`` (:func:`drag_slope`) at the end of the interval, and taken at the new time,
    so the update is stable for any ``dt_f`` (docs/dem.md "Implicit drag coupling").  The
    grains receive the same correction, ``G_i dt_f`` times their slice-averaged ``u - u^old``,
    as a velocity kick, so fluid and grains exchange exactly opposite momenta (grains that do
    not move, glued or asleep, take it as they take their drag: through their contacts).
    """
    prm, flg, ist, bud = ctl.prm, ctl.flg, ctl.ist, ctl.bud
    dt = prm[P_DT]
    nu_ = flg[F_NU]
    dz = prm[P_DZ]
    nc = col.u.shape[0]
    fdacc_, fdx_, since_, awake_ = g.fdacc, g.fdx, g.since, g.awake
    for i in range(g.x.shape[0]):
        if awake_[i] != 1:
            fdacc_[i] += fdx_[i] * (nsub - since_[i])
            since_[i] = 0
    col.fgrid[:] = 0.0
    tot = 0.0
    for i in range(g.z.shape[0]):
        fdacc_[i] /= nsub
        tot += fdacc_[i]
    implicit = flg[F_IMPLICIT] == 1
    diag = col.zerog
    slope = np.empty(g.z.shape[0] if implicit else 0)
    fr = slice_fractions(g.z, g.d, col.zf, nu_, dz)  # for every deposit and gather of this update
    if implicit:
        rhof, nu, zc, u = prm[P_RHOF], prm[P_NU], col.zc, col.u
        # the slopes: awake grains at their velocity, the others at rest
        for i in range(g.z.shape[0]):
            vxi = g.vx[i] if awake_[i] == 1 else 0.0
            vzi = g.vz[i] if awake_[i] == 1 else 0.0
            slope[i] = drag_slope(interp_u(g.z[i], zc, u, nu_, dz) - vxi, -vzi, g.d[i], rhof, nu)
        diag = col.gdiag
        diag[:] = 0.0
    spread(fr, fdacc_, slope, area, col.zf, col.fgrid, diag)  # the slopes too if implicit
    fdacc_[:] = 0.0
    if flg[F_WEIGHT] == 1 or prm[P_PHIM] > 0.0:
        spread_volume(fr, g.d, area, col.zf, col.phig)
    if flg[F_WEIGHT] == 1:
        for k in range(nc):
            col.fgrid[k] /= max(1.0 - col.phig[k], 0.05)
    dtf = nsub * dt
    if implicit:
        for k in range(nc):
            col.uold[k] = col.u[k]
            col.fgrid[k] -= diag[k] * col.u[k]
    taub = implicit_update(col.u, col.lf, col.zc, col.zf, prm[P_NU], prm[P_THETA], prm[P_RHOF], dtf,
                           col.fgrid, diag, col.sa, col.sb, col.sc, col.sr)
    if implicit:
        for k in range(nc):
            col.fgrid[k] += diag[k] * col.u[k]  # the force the fluid received
            col.uold[k] = col.u[k] - col.uold[k]
        collect(fr, col.uold, slope, fdacc_)
        for i in range(g.z.shape[0]):
            tot += fdacc_[i]  # the grain's share of the correction force
            if awake_[i] == 1:
                g.vx[i] += fdacc_[i] * dtf * g.minv[i]
            fdacc_[i] = 0.0
    march_mixing_length(col.u, col.zf, prm[P_NU], prm[P_KAPPA], prm[P_RC], col.phig, prm[P_PHIM], col.lf)
    frozen_drag(g, col, ctl)
    fsum = 0.0
    for k in range(nc):
        fsum += col.fgrid[k] * (col.zf[k + 1] - col.zf[k])
    bud[B_TOP] += dtf * prm[P_THETA]
    bud[B_WALL] += dtf * taub
    bud[B_DRAG_FLUID] += dtf * fsum
    bud[B_DRAG_GRAINS] += dtf * tot / area
    ist[S_NFLUID] += 1


@njit
def relax_fluid(niter, dtf, tol, z, vx, vz, d, zc, zf, u, lf, fgrid, diag, sa, sb, sc, sr,
                nu_, dz, area, prm):
    """Relax the column to steady state with the grains held at their current velocities.

    Pseudo-time backward Euler with the drag linearised implicitly (Newton) per cell,
    ``F_k^(n+1) = F_k^n + G_k (u_k^(n+1) - u_k^n)`` with ``G_k`` the slice-deposited
    ``dF_i/dw_x >= 0`` of the grains (exact at convergence; a positive coefficient
    whatever the sign of the drag, so fast saltating grains and a grain's drag spread
    below its centre do not make the update explicit).  Local pseudo time steps (the
    steady state does not depend on them): ``dtf`` in the grain-free cells, where the
    slow part is the diffusion over the column height, at most 1 in cells with grains.
    Converged when the largest change of ``u`` in an iteration is below ``tol`` times
    its largest value.

    Returns
    -------
    int
        Iterations used (``niter`` if not converged or diverged to non-finite values).
    """
    n = z.shape[0]
    nc = u.shape[0]
    rhof = prm[P_RHOF]
    nu = prm[P_NU]
    fi = np.empty(n)
    gi = np.empty(n)
    uold = np.empty(nc)
    phi = np.zeros(nc)
    fr = slice_fractions(z, d, zf, nu_, dz)  # the grains hold still
    spread_volume(fr, d, area, zf, phi)
    # extra inertia rho_f (1/1 - 1/dtf) turns the step of the cells with grains into 1
    inertia = rhof * (1.0 - 1.0 / dtf) if dtf > 1.0 else 0.0
    for it in range(niter):
        for k in range(nc):
            fgrid[k] = 0.0
            uold[k] = u[k]
            diag[k] = 0.0
        for i in range(n):
            uf = interp_u(z[i], zc, u, nu_, dz)
            fi[i] = drag_force(uf, vx[i], vz[i], d[i], rhof, nu)[0]
            gi[i] = drag_slope(uf - vx[i], -vz[i], d[i], rhof, nu)
        spread(fr, fi, gi, area, zf, fgrid, diag)
        for k in range(nc):
            fgrid[k] -= diag[k] * u[k]
            if phi[k] > 0.0:
                diag[k] += inertia
                fgrid[k] -= inertia * u[k]
        implicit_update(u, lf, zc, zf, nu, prm[P_THETA], rhof, dtf, fgrid, diag, sa, sb, sc, sr)
        ch = 0.0
        umax = 0.0
        usum = 0.0
        for k in range(nc):
            ch = max(ch, abs(u[k] - uold[k]))
            umax = max(umax, abs(u[k]))
            usum += u[k]
        if not math.isfinite(usum):  # diverged: the caller keeps its last good state
            return niter
        march_mixing_length(u, zf, nu, prm[P_KAPPA], prm[P_RC], phi, prm[P_PHIM], lf)
        if ch <= tol * umax:
            return it + 1
    return niter
