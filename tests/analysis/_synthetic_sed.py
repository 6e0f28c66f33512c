"""Seeded synthetic datasets with exactly the schema of sedxr.dem.run, built in code.

Profiles are bin averages over ``[k dz, (k + 1) dz)`` with centres ``(k + 1/2) dz`` (the
engine's grid).  Where a known answer needs it, the bin averages are exact (analytic
integrals over the bin); otherwise point values at the centres are used and the test says
so in its tolerance.

The reference case ("exponential bed"):

* rho = rho0 below z0, rho0 exp(-(z - z0)/lam) above (z0 on a bin edge);
* hydrostatic stress P_zz(z) = int_z^inf rho dz' (code units, g~ = 1), so that the steady
  vertical momentum balance dP_zz/dz = rho<a_z> holds with rho<a_z> = -rho;
* a constant vertical velocity variance sig2 = (1 - c) lam, so that P^t_zz = rho sig2 and
  P^c_zz = P_zz - P^t_zz = c lam rho in the exponential part;
* <v_x> = A_VX + B_VX (z - z0) above z0 (0 below), P_zx = -MU0 P_zz and rho<a_x> = MU0 rho
  (the horizontal balance holds too), u_x = U0 + U1 (z - z0) above z0.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

DZ = 0.05
NZ = 400          # grid top 20 d
RHO0 = 0.6
Z0 = 5.0          # bed top, a bin edge (k = 100)
LAM = 1.0         # decay length of the concentration
C_CONTACT = 0.3   # contact share of P_zz in the transport layer
S_RATIO = 2.65
A_VX, B_VX = 2.0, 0.5      # <v_x> = A + B (z - z0) above z0
MU0 = 0.63                 # P_zx = -MU0 P_zz
DVX, CVZ = 0.4, 0.7        # <v_x>_up/down = <v_x> -/+ DVX ; <v_z>_up/down = +/- CVZ
U0, U1 = 3.0, 0.8          # u_x = U0 + U1 (z - z0) above z0


def grid(nz=NZ, dz=DZ):
    e = np.arange(nz + 1) * dz
    return e, 0.5 * (e[1:] + e[:-1])


def _exp_bin_average(e, f_antideriv):
    """Exact bin averages of a piecewise function given its antiderivative F(z)."""
    return (f_antideriv(e[1:]) - f_antideriv(e[:-1])) / np.diff(e)


def exponential_profiles(nz=NZ, dz=DZ, lam=LAM, rho0=RHO0, z0=Z0):
    """Exact bin averages of rho, rho (z - z0)-linear velocity and the hydrostatic P_zz."""
    e, zc = grid(nz, dz)

    def R(z):  # antiderivative of rho
        return np.where(z <= z0, rho0 * z, rho0 * z0 + rho0 * lam * (1.0 - np.exp(-(z - z0) / lam)))

    def RV(z):  # antiderivative of rho (A + B (z - z0)) above z0, 0 below
        u = np.maximum(z - z0, 0.0)
        return rho0 * (-lam * np.exp(-u / lam) * (A_VX + B_VX * u + B_VX * lam) + lam * (A_VX + B_VX * lam))

    def P(z):  # hydrostatic stress at a point, int_z^inf rho
        return np.where(z <= z0, rho0 * lam + rho0 * (z0 - z), rho0 * lam * np.exp(-(z - z0) / lam))

    def PI(z):  # antiderivative of P
        u = np.maximum(z - z0, 0.0)
        below = rho0 * lam * np.minimum(z, z0) + rho0 * (z0 * np.minimum(z, z0) - 0.5 * np.minimum(z, z0) ** 2)
        above = rho0 * lam * lam * (1.0 - np.exp(-u / lam))
        return below + above

    rho = _exp_bin_average(e, R)
    rho_vx = _exp_bin_average(e, RV)
    pzz = _exp_bin_average(e, PI)
    return e, zc, rho, rho_vx, pzz, P


def balance_source(p, dz):
    """``rho <a>`` whose bin-average form of ``-int_z^top rho <a> dz'`` equals ``p`` at every centre.

    Inverts ``sedxr.analysis.cumulative_from_top`` on a uniform grid: ``p_k = -(sum_{j>k} a_j
    + a_k/2) dz``, solved from the top bin down.
    """
    p = np.asarray(p, dtype=float)
    a = np.empty_like(p)
    above = 0.0
    for k in range(p.size - 1, -1, -1):
        a[k] = -2.0 * (p[k] / dz + above)
        above += a[k]
    return a


def assemble(zc, *, rho, rho_vx, pzz, pzx=None, sig2=None, c_contact=C_CONTACT, rho_az=None,
             rho_ax=None, ux=None, dvx=DVX, cvz=CVZ, s=S_RATIO, Ga=20.0, Theta=0.1, nt=1,
             times=None, noise=0.0, seed=0, vx_mean_pdf=2.0):
    """A Dataset with every variable of sedxr.dem.runner._VARS (profiles, series, histogram).

    ``sig2`` is the vertical velocity variance (default (1 - c_contact) P_zz/rho so that
    P^t_zz = (1 - c) P_zz); ``nt`` windows, optionally with seeded multiplicative noise.
    """
    rng = np.random.default_rng(seed)
    nz = zc.size
    dz = float(zc[1] - zc[0])
    pos = rho > 0
    safe = np.where(pos, rho, 1.0)
    vx = np.where(pos, rho_vx / safe, 0.0)
    if sig2 is None:
        sig2 = np.where(pos, (1.0 - c_contact) * pzz / safe, 0.0)
    sig2 = np.broadcast_to(sig2, (nz,))
    if pzx is None:
        pzx = -MU0 * pzz
    # default accelerations: those for which the momentum balance (eq. (5)) gives exactly
    # these stresses, as in steady engine output
    if rho_az is None:
        rho_az = balance_source(pzz, dz)
    if rho_ax is None:
        rho_ax = balance_source(pzx, dz)
    if ux is None:
        ux = np.where(zc > Z0, U0 + U1 * (zc - Z0), U0 * zc / Z0)
    pt_zz = rho * sig2
    # ascending half and descending half of the grains at every height, with
    # <v_x>_up/down = <v_x> -/+ dvx and <v_z>_up/down = +/- cvz, so <v_z> = 0 and
    # rho<v_x v_z> = -rho dvx cvz (a kinetic shear stress, as in transport)
    prof = {
        "rho": rho, "rho_vx": rho_vx, "rho_vz": 0.0 * rho,
        "rho_vxvx": rho * (vx ** 2 + dvx ** 2 + 0.1), "rho_vzvz": rho * sig2,
        "rho_vxvz": -rho * dvx * cvz,
        "rho_ax": rho_ax, "rho_az": rho_az, "ux": ux, "phi": rho,
    }
    prof["Pt_zx"] = prof["rho_vxvz"]   # minus rho_vx rho_vz / rho = 0
    prof["Pt_zz"] = pt_zz
    prof["Pc_zx"] = pzx - prof["Pt_zx"]
    prof["Pc_zz"] = pzz - pt_zz
    up = {"rho": 0.5 * rho, "rho_vx": 0.5 * rho * (vx - dvx), "rho_vz": 0.5 * rho * cvz,
          "rho_vxvx": 0.5 * rho * ((vx - dvx) ** 2 + 0.1), "rho_vzvz": 0.5 * rho * sig2,
          "rho_vxvz": 0.5 * rho * (vx - dvx) * cvz}
    for k, v in up.items():
        prof[f"{k}_up"] = v
        prof[f"{k}_down"] = prof[k] - v
    times = np.arange(1, nt + 1, dtype=float) if times is None else np.asarray(times, float)
    data = {}
    for k, v in prof.items():
        arr = np.broadcast_to(np.asarray(v, float), (nt, nz)).copy()
        if noise:
            arr *= 1.0 + noise * rng.standard_normal(arr.shape)
        data[k] = (("time", "z"), arr)
    Q = (data["rho_vx"][1] * dz).sum(axis=1)
    qq = (data["rho_vxvx"][1] * dz).sum(axis=1)
    data["Q"] = (("time",), Q)
    data["vq"] = (("time",), qq / Q)
    data["M"] = (("time",), Q * Q / qq)
    data["kinetic_energy"] = (("time",), 0.5 * qq)
    edges = np.linspace(-1.0, 15.0, 161)
    vb = 0.5 * (edges[1:] + edges[:-1])
    cnt = np.round(1000.0 * np.exp(-0.5 * (vb - vx_mean_pdf) ** 2))
    cnt = np.broadcast_to(cnt, (nt, vb.size)).copy()
    data["vx_count"] = (("time", "vx_bin"), cnt)
    data["vx_pdf"] = (("time", "vx_bin"), cnt / (cnt.sum(axis=1, keepdims=True) * 0.1))
    ds = xr.Dataset(data, coords={"time": times, "z": zc, "vx_bin": vb, "s": s, "Ga": Ga, "Theta": Theta})
    for name in ds.variables:
        ds[name].attrs = {"units": "1", "long_name": f"synthetic {name}"}
    ds.attrs = {"velocity_to_paper_units": 1.0 / np.sqrt(s), "hist_band": np.array([4.0, 6.0]),
                "references": "synthetic"}
    return ds


def exponential_bed(**kw):
    """The reference dataset: exponential bed with exact bin averages (see module docstring)."""
    e, zc, rho, rho_vx, pzz, _ = exponential_profiles()
    return assemble(zc, rho=rho, rho_vx=rho_vx, pzz=pzz, **kw)


def sweep(thetas=(0.08, 0.1, 0.12, 0.15), gas=(10.0, 20.0), nt=6, noise=0.01):
    """A combined sweep over (Ga, Theta) built like runs joined by xr.combine_by_coords."""
    runs = []
    for i, ga in enumerate(gas):
        for j, th in enumerate(thetas):
            e, zc, rho, rho_vx, pzz, _ = exponential_profiles(lam=0.5 + 5 * th)
            runs.append(assemble(zc, rho=rho * (th / 0.1), rho_vx=rho_vx * (th / 0.1), pzz=pzz * (th / 0.1),
                                 Ga=ga, Theta=th, nt=nt, noise=noise, seed=10 * i + j))
    return xr.combine_by_coords([r.expand_dims(["Ga", "Theta"]) for r in runs], combine_attrs="override")
