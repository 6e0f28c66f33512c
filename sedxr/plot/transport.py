"""Plots of simulated transport (Pähtz & Durán 2018, Figures 2, 4, 5, 8, 9) with matplotlib.

The data come from :mod:`sedxr.analysis` (:func:`~sedxr.analysis.model_comparison`,
:func:`~sedxr.analysis.threshold_from_load`, :func:`~sedxr.analysis.velocity_distribution`,
:func:`~sedxr.analysis.bed_surface`); every function returns the Axes it drew on and accepts
``ax=`` / ``axes=``.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

__all__ = ["figure4", "figure5", "load_extrapolation", "velocity_distribution", "profiles"]


def _axes(axes, n, size=(4.0, 3.4)):
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, n, figsize=(size[0] * n, size[1]), layout="constrained")
    return np.atleast_1d(axes)


def _groups(cmp: xr.Dataset, by: str = "Ga"):
    """(label, sub-dataset) pairs, one per value of ``by`` when it is a dimension and that value
    has a simulated stage (``Vx``): a grid's empty cells get no legend entry."""
    if by in cmp.dims:
        subs = [(f"{by} = {float(v):.4g}", cmp.sel({by: v})) for v in cmp[by].values]
        return [(k, g) for k, g in subs if "Vx" not in g or bool(g["Vx"].notnull().any())] or [(None, cmp)]
    return [(None, cmp)]


def _scatter(ax, x, y, label, color):
    x, y = xr.broadcast(x, y)
    ax.plot(np.ravel(x.values), np.ravel(y.values), "o", ms=5, color=color, label=label)


def _one_to_one_log(ax, x, y):
    """Log axes with the 1:1 line over the positive values of ``x`` and ``y``."""
    vals = np.concatenate([np.ravel(x.values), np.ravel(y.values)])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if vals.size:
        lim = np.array([vals.min() / 1.5, vals.max() * 1.5])
        ax.plot(lim, lim, "k-", lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")


def _colors(n):
    import matplotlib.pyplot as plt

    return plt.get_cmap("viridis")(np.linspace(0.1, 0.9, max(n, 1)))


def figure4(cmp: xr.Dataset, axes=None):
    """Figure 4: validation of eqs (7a)-(7c) with simulated transport-layer properties.

    Parameters
    ----------
    cmp : Dataset
        Output of :func:`sedxr.analysis.model_comparison`.
    axes : sequence of 3 Axes, optional

    Returns
    -------
    ndarray of Axes
        (a) ``U_x - V_x`` against ``Im Θ/Θ_t^r`` with eq. (7a) at mu_b^o per Ga; (b) ``V_z``
        against ``sqrt([mu_b^-2 V_x]_{Θ≈Θ_t^r} V_x)`` with slope α; (c) ``Z`` against
        ``β mu_b^-1 Θ + s V_z^2`` with the 1:1 line, on log axes.
    """
    ax = _axes(axes, 3)
    groups = _groups(cmp)
    cols = _colors(len(groups))
    alpha = float(cmp.attrs.get("param_alpha", 0.18))
    for (label, g), c in zip(groups, cols, strict=True):
        _scatter(ax[0], g["Im_theta"], g["slip"], label, c)
        ax[0].axhline(float(np.nanmean(g["slip_model"].values)), color=c, lw=1.2)
        _scatter(ax[1], g["Vz_scale"], g["Vz"], label, c)
        _scatter(ax[2], g["Z_model"], g["Z"], label, c)
    lim = np.nanmax([np.nanmax(cmp["Vz_scale"].values), np.nanmax(cmp["Vz"].values)]) * 1.1
    ax[1].plot([0.0, lim], [0.0, alpha * lim], "k-", lw=1)
    _one_to_one_log(ax[2], cmp["Z_model"], cmp["Z"])  # Z spans bedload (~0.3) to saltation (~15)
    ax[0].set_xscale("log")
    ax[0].set_xlabel(r"$\mathrm{Im}\,\Theta/\Theta_t^r$")
    ax[0].set_ylabel(r"$U_x - V_x$")
    ax[1].set_xlabel(r"$\sqrt{[\mu_b^{-2}V_x]_{\Theta\approx\Theta_t^r}V_x}$")
    ax[1].set_ylabel(r"$V_z$")
    ax[2].set_xlabel(r"$\beta\mu_b^{-1}\Theta + sV_z^2$")
    ax[2].set_ylabel(r"$Z$")
    for a, t in zip(ax, "abc", strict=True):
        a.set_title(f"({t})", loc="left", fontsize=10)
    if groups[0][0] is not None:
        ax[0].legend(fontsize=7)
    return ax


def figure5(cmp: xr.Dataset, axes=None):
    """Figure 5: validation of eqs (7d), (7e) and the simulated against the model threshold.

    Parameters
    ----------
    cmp : Dataset
        Output of :func:`sedxr.analysis.model_comparison`.
    axes : sequence of 3 Axes, optional

    Returns
    -------
    ndarray of Axes
        (a) ``U_x/[sqrt(Θ_t^r) f(Re_zbar, Re_d)]`` against ``Θ/Θ_t^r`` (1 for the model);
        (b) ``V_x/sqrt(Θ_t^r)`` against ``U_x/sqrt(Θ_t^r)`` with eq. (7e); (c) the model's
        Θ_t^r against the simulated one, with the 1:1 line.
    """
    ax = _axes(axes, 3)
    groups = _groups(cmp)
    cols = _colors(len(groups))
    gamma = float(cmp.attrs.get("param_gamma", 0.79))
    kappa = float(cmp.attrs.get("param_kappa", 0.4))
    for (label, g), c in zip(groups, cols, strict=True):
        _scatter(ax[0], g["Theta_ratio"], g["Ux"] / g["Ux_model"], label, c)  # Ux_model = sqrt(Θ_t) f
        _scatter(ax[1], g["Ux_scaled"], g["Vx_scaled"], label, c)
        _scatter(ax[2], g["theta_rt"], g["theta_rt_model"], label, c)
    ax[0].axhline(1.0, color="k", lw=1)
    w = np.linspace(0.0, max(1.0, 1.1 * float(np.nanmax(cmp["Ux_scaled"].values))), 200)
    ax[1].plot(w, (2 / kappa) * np.sqrt(1 - np.exp(-0.25 * gamma**2 * kappa**2 * w**2)), "k-", lw=1)
    _one_to_one_log(ax[2], cmp["theta_rt"], cmp["theta_rt_model"])
    ax[0].set_xlabel(r"$\Theta/\Theta_t^r$")
    ax[0].set_ylabel(r"$U_x/[\sqrt{\Theta_t^r}f(\mathrm{Re}_{\bar z},\mathrm{Re}_d)]$")
    ax[1].set_xlabel(r"$U_x/\sqrt{\Theta_t^r}$")
    ax[1].set_ylabel(r"$V_x/\sqrt{\Theta_t^r}$")
    ax[2].set_xlabel(r"simulated $\Theta_t^r$")
    ax[2].set_ylabel(r"predicted $\Theta_t^r$")
    for a, t in zip(ax, "abc", strict=True):
        a.set_title(f"({t})", loc="left", fontsize=10)
    if groups[0][0] is not None:
        ax[1].legend(fontsize=7)
    return ax


def load_extrapolation(load: xr.DataArray, fit: xr.Dataset, ax=None, dim: str = "Theta"):
    """Figure 8: the load M(Θ) and its linear extrapolation to M = 0.

    Parameters
    ----------
    load : DataArray, dims (Theta, ...)
        Time-averaged load (:func:`sedxr.analysis.load`).
    fit : Dataset
        :func:`sedxr.analysis.threshold_from_load` of ``load``; filled symbols are the points
        used in the fit, open symbols the others.
    ax : Axes, optional
    dim : str

    Returns
    -------
    Axes
    """
    ax = _axes(ax, 1)[0]
    others = [d for d in load.dims if d != dim]
    cells = [{}] if not others else [dict(zip(others, idx, strict=True)) for idx in
                                     np.ndindex(*[load.sizes[d] for d in others])]
    cols = _colors(len(cells))
    for sel, c in zip(cells, cols, strict=True):
        m = load.isel(sel).sortby(dim)
        f = fit.isel(sel)
        used = f["used"].sortby(dim).values
        th = m[dim].values
        label = ", ".join(f"{d} = {float(load[d][i]):g}" for d, i in sel.items()) or None
        ax.plot(th[used], m.values[used], "o", color=c, label=label)
        ax.plot(th[~used], m.values[~used], "o", mfc="none", color=c)
        t0 = float(f["theta_rt"])
        if np.isfinite(t0):
            xs = np.array([t0, th.max()])
            ax.plot(xs, float(f["intercept"]) + float(f["dM_dTheta"]) * xs, "-", color=c, lw=1)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel(r"$\Theta$")
    ax.set_ylabel(r"$M/(\rho_p d)$")
    if others:
        ax.legend(fontsize=7)
    return ax


def velocity_distribution(vd: xr.Dataset, ax=None, by: str = "Theta"):
    """Figure 9: near-bed distribution of v_x/sqrt(ĝ d), one line per value of ``by``.

    Parameters
    ----------
    vd : Dataset
        :func:`sedxr.analysis.velocity_distribution` output.
    ax : Axes, optional
    by : str
        Dimension drawn as separate lines (others must be selected beforehand).

    Returns
    -------
    Axes
    """
    ax = _axes(ax, 1)[0]
    groups = _groups(vd, by)
    cols = _colors(len(groups))
    for (label, g), c in zip(groups, cols, strict=True):
        ax.plot(g["vx_hat"].values, g["p_vx"].values, "-", color=c, label=label)
    seen = np.ravel(xr.broadcast(vd["vx_hat"], vd["p_vx"])[0].where(vd["p_vx"] > 0).values)
    if np.isfinite(seen).any():  # the histogram's range, not its empty tail bins
        ax.set_xlim(np.nanmin(seen) - 0.5, np.nanmax(seen) + 0.5)
    ax.set_yscale("log")
    ax.set_xlabel(r"$v_x/\sqrt{\hat g d}$")
    ax.set_ylabel("probability density")
    if groups[0][0] is not None:
        ax.legend(fontsize=7)
    return ax


def profiles(ds: xr.Dataset, z_r=None, axes=None):
    """Figure 2: volume fraction rho/rho_p and <v_x> against height above the bed surface.

    Parameters
    ----------
    ds : Dataset
        One time-averaged run (engine output).
    z_r : float or DataArray, optional
        Bed surface (default :func:`sedxr.analysis.bed_surface`).
    axes : sequence of 2 Axes, optional

    Returns
    -------
    ndarray of Axes
    """
    from ..analysis import bed_surface, velocity_factor

    zr = float(bed_surface(ds) if z_r is None else z_r)
    ax = _axes(axes, 2, size=(3.2, 4.0))
    h = ds["z"].values - zr
    rho = ds["rho"].values
    vx = (ds["rho_vx"] / ds["rho"].where(ds["rho"] > 0) * velocity_factor(ds)).values
    ax[0].semilogx(np.where(rho > 0, rho, np.nan), h, "-")
    ax[1].plot(vx, h, "-")
    for a in ax:
        a.axhline(0.0, color="k", lw=0.8, ls=":")
        a.set_ylabel(r"$(z - z_r)/d$")
    ax[0].set_xlabel(r"$\rho/\rho_p$")
    ax[1].set_xlabel(r"$\langle v_x\rangle/\sqrt{(s-1)gd}$")
    return ax
