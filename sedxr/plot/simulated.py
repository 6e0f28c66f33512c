"""The paper's simulation figures (2c, 3, 4, 5, 8, 9) from sedxr's own simulated series.

Data: :func:`sedxr.datasets.load_simulated` (the bundled cessation summaries of
:func:`sedxr.sweep.write_series_summaries`: stage averages
and decays, no profiles; most also the near-bed v_x histogram of every stage, for Figure 9).
Figure 2c takes the series of ``examples/figure2c_saltation.toml`` (group
``"figure2c_saltation"``: the engine at the conditions of Creyssels et al. 2009 and Ho et al.
2011) beside those measurements.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..conventions import PAPER_REFERENCE
from ..meta import __version__

__all__ = ["simulated_figure_data", "simulated_figure2c", "simulated_figure3", "simulated_figure8",
           "simulated_figure9"]


def simulated_figure_data(name: str = "simulated_thresholds", *, drag: str = "sphere") -> dict[str, xr.Dataset]:
    """Datasets of Figures 3, 4/5 and 8 from sedxr's simulated series.

    Parameters
    ----------
    name : str
        The simulated data set (:func:`sedxr.datasets.load_simulated`).
    drag : str
        Drag law of the model (``"sphere"``: the engine's grains are spheres).

    Returns
    -------
    dict of str to Dataset
        ``"figure3"``: the validation-diagram data (:func:`sedxr.plot.validation_diagram_data`)
        plus the simulated thresholds ``sim_theta_rt`` (``sim_theta_rt_std``) at ``sim_s``,
        ``sim_Ga`` over ``sim`` (none from the Figure 2c series, whose stages lie far above
        their threshold), and the sphere-drag model ``sim_model_line`` (sim, Ga) at each
        simulated s; ``"figure4_5"``: :func:`sedxr.analysis.model_comparison` of the stages
        that entered the threshold fits; ``"figure8"``: the load ``M`` (M = 0 at ceased
        stages), its errors, the fit and the decays ``M_t`` over ``stage_time``;
        ``"figure9"``: the near-bed distribution ``p_vx`` of v_x/sqrt(ĝ d) (``vx_hat``) of
        every stage at the paper's conditions (s, Ga) = (2000, 10) and (1.1, 20), one series each
        (:func:`sedxr.analysis.velocity_distribution`), on ``(series, Theta, vx_bin)``, with each
        series' Θ_t^r and the model's;
        ``"figure2c"``: the simulated ``Q_star`` = Q/(ρ_p d sqrt((s-1) g d)) of every stage of the
        Figure 2c series (``sim``, Θ) and the measured ``meas_Q_star`` with its error bounds
        (``meas``), absent when no such series is bundled.
    """
    from ..analysis import load, model_comparison, threshold_from_load
    from ..datasets import load_simulated
    from ..threshold import rebound_threshold
    from .diagrams import validation_diagram_data

    ds = load_simulated(name)
    fit = threshold_from_load(ds, levels=None, on_error="nan")
    if "series" in ds:  # the Figure 2c series are Q(Θ) far above threshold: no threshold from them
        q_only = ds["series"].astype(str).str.startswith(FIGURE2C_GROUP)
        fit = fit.where(~q_only)
        fit["used"] = fit["used"].fillna(False).astype(bool)
    used = fit["used"].reindex_like(ds["M"]).fillna(False).astype(bool)
    layer = ["Vx", "Vz", "Z", "Ux", "mu_b"]
    stages = ds.assign({k: ds[k].where(used) for k in layer})
    cmp = model_comparison(stages, drag=drag, theta_rt=fit["theta_rt"])
    cmp["used"] = used
    have = fit["theta_rt"].stack(sim=("s", "Ga")).dropna("sim")
    f3 = validation_diagram_data()
    ga_line = f3["Ga"]
    sim_s = np.array([float(v) for v in have["s"].values])
    sim_ga = np.array([float(v) for v in have["Ga"].values])
    std = fit["theta_rt_std"].stack(sim=("s", "Ga")).sel(sim=have["sim"])
    f3 = f3.assign(
        sim_theta_rt=("sim", have.values, {"units": "1", "long_name": "simulated rebound threshold (sedxr's engine)"}),
        sim_theta_rt_std=("sim", std.values, {"units": "1", "long_name": "standard error of the simulated threshold"}),
        sim_s=("sim", sim_s, {"units": "1", "long_name": "density ratio of the simulation"}),
        sim_Ga=("sim", sim_ga, {"units": "1", "long_name": "Galileo number of the simulation"}),
    )
    line = rebound_threshold(xr.DataArray(sim_s, dims="sim"), ga_line, drag=drag).theta_rt
    f3["sim_model_line"] = line.reset_coords(drop=True).transpose("sim", "Ga").assign_attrs(
        units="1", long_name=f"model Theta_t^r at the simulated s, drag {drag!r}")
    f3.attrs["simulated"] = ds.attrs["source"]
    m = load(ds)
    f8 = xr.Dataset({"M": m, "M_sem": ds["M_sem"], "used": used, "theta_rt": fit["theta_rt"],
                     "theta_rt_std": fit["theta_rt_std"], "dM_dTheta": fit["dM_dTheta"],
                     "intercept": fit["intercept"], "M_t": ds["M_t"], "stage_time": ds["stage_time"]})
    out = {"figure3": f3, "figure4_5": cmp, "figure8": f8, "figure9": _figure9_data(drag)}
    f2c = _figure2c_data()
    if f2c is not None:
        out["figure2c"] = f2c
    for key in ("figure4_5", "figure8", "figure9", "figure2c"):
        if key in out:
            out[key].attrs.update({"source": ds.attrs["source"], "references": PAPER_REFERENCE,
                                   "history": f"sedxr {__version__} plot.simulated_figure_data({name!r})"})
    return out


FIGURE2C_GROUP = "figure2c_saltation"
FIGURE2C_DATA = ("creyssels2009", "ho2011")


def _figure2c_data() -> xr.Dataset | None:
    """Simulated and measured aeolian Q*(Θ) at the conditions of Creyssels 2009 and Ho 2011."""
    from ..datasets import load_dataset, load_simulated

    every = load_simulated("simulated_thresholds_all")
    keep = np.nonzero(np.asarray(every["group"].values == FIGURE2C_GROUP))[0]
    if not keep.size:
        return None
    meas_sets = [load_dataset(name) for name in FIGURE2C_DATA]
    def nearest(s, ga):  # the series of the group closest to (s, Ga), in relative distance
        return int(keep[np.argmin([abs(float(every.s[i]) / s - 1) + abs(float(every.Ga[i]) / ga - 1) for i in keep])])

    order = [nearest(float(m.s[0]), float(m.Ga[0])) for m in meas_sets]  # sim j: measurement set j's conditions
    sim = every.isel(series=order)
    q_star = (sim["Q"] / np.sqrt(sim["s"])).assign_attrs(
        units="1", long_name="simulated transport rate Q/(rho_p d sqrt((s-1) g d))")
    out = xr.Dataset({"Q_star": q_star.rename(series="sim"), "theta_rt": sim["theta_rt"].rename(series="sim")})
    out = out.assign_coords(sim_s=("sim", sim["s"].values), sim_Ga=("sim", sim["Ga"].values))
    rows = []
    for name, m in zip(FIGURE2C_DATA, meas_sets, strict=True):
        rows.append(xr.Dataset({v: ("meas_point", m[v].values.astype(float))
                                for v in ("Theta", "Theta_lo", "Theta_hi", "Q_star", "Q_star_lo", "Q_star_hi",
                                          "s", "Ga")}).assign(dataset=("meas_point", [name] * m.sizes["sample"])))
    meas = xr.concat(rows, "meas_point")
    for v in meas.data_vars:
        out[f"meas_{v}"] = meas[v]
    out["meas_Q_star"].attrs = {"units": "1", "long_name": "measured Q_vol/(d sqrt((s-1) g d))"}
    return out


FIGURE9_CONDITIONS = ((2000.0, 10.0), (1.1, 20.0))
"""The paper's Figure 9: saltation in air (a) and turbulent bedload (b)."""


def _figure9_data(drag: str) -> xr.Dataset:
    """Near-bed v_x distributions at the paper's two Figure 9 conditions, from the series that
    kept their histograms (per condition the campaign's series, ``simulated_campaign``, else the
    largest domain, then the lowest seed)."""
    from ..analysis import velocity_distribution
    from ..datasets import load_simulated
    from ..threshold import rebound_threshold

    every = load_simulated("simulated_thresholds_all")
    if "vx_count" not in every:
        raise ValueError("no archived series holds the near-bed v_x histograms (vx_count) of Figure 9")
    have = (every["vx_count"].fillna(0.0).sum(("Theta", "vx_bin")) > 0).values
    campaign = set(load_simulated("simulated_campaign")["series"].values.ravel())
    pick = []
    for s, ga in FIGURE9_CONDITIONS:
        cands = [i for i in np.nonzero(have)[0] if float(every.s[i]) == s and float(every.Ga[i]) == ga]
        if cands:
            pick.append(max(cands, key=lambda i: (str(every.series[i].item()) in campaign, float(every.length[i]),
                                                  -float(every.seed[i]))))
    sel = every.isel(series=pick)
    vd = velocity_distribution(sel[["vx_count"]].assign_coords(s=sel["s"]))
    model = rebound_threshold(sel["s"], sel["Ga"], drag=drag).theta_rt
    out = vd.assign(theta_rt=sel["theta_rt"], theta_rt_model=model.reset_coords(drop=True).assign_attrs(
        units="1", long_name=f"model Theta_t^r, drag {drag!r}"))
    out.attrs["hist_band"] = "grain centres within 1 d of the initial bed top (sedxr.dem.run's default band)"
    return out


def simulated_figure3(f3: xr.Dataset, ax=None):
    """Figure 3 with the simulated thresholds as filled symbols on the model lines."""
    from .diagrams import validation_diagram

    ax = validation_diagram(f3, ax=ax)
    lines: dict = {}  # one model line and one legend entry per simulated s
    for i in range(f3.sizes["sim"]):
        s, ga = float(f3.sim_s[i]), float(f3.sim_Ga[i])
        first = s not in lines
        if first:
            (lines[s],) = ax.plot(f3["Ga"], f3.sim_model_line.isel(sim=i), ":", lw=1,
                                  label=f"model, spheres, s = {s:g}")
        ax.errorbar([ga], [float(f3.sim_theta_rt[i])], yerr=[float(f3.sim_theta_rt_std[i])], fmt="*", ms=11,
                    color=lines[s].get_color(), mec="k",
                    label=f"sedxr simulation, s = {s:g}" if first else "_nolegend_")
    # beside the axes: inside, the legend covers the simulated points at Ga = 10-100
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return ax


def simulated_figure8(f8: xr.Dataset, axes=None):
    """Figure 8: M(Θ) with its extrapolation (top) and the decays of M in each stage (bottom).

    Filled symbols entered the fit, open ones did not (a ceased stage, M = 0).  The decays are
    those of the stages with transport; after transport ceases the windows' loads jump to the
    mass of the creeping bed (≈ 3 ρ_p d), which is no load (:func:`sedxr.analysis.ceased_stages`).
    """
    import matplotlib.pyplot as plt

    from .transport import load_extrapolation

    cells = [(s, g) for s in f8["s"].values for g in f8["Ga"].values
             if np.isfinite(float(f8.theta_rt.sel(s=s, Ga=g)))]
    if axes is None:
        _, axes = plt.subplots(2, len(cells), figsize=(4.2 * len(cells), 6.4), squeeze=False)
    for j, (s, g) in enumerate(cells):
        one = f8.sel(s=s, Ga=g)
        keep = one["M"].notnull()
        load_extrapolation(one["M"].where(keep, drop=True),
                           one[["used", "theta_rt", "intercept", "dM_dTheta"]].sel(Theta=keep.Theta[keep]),
                           ax=axes[0, j])
        axes[0, j].set_title(f"s = {s:g}, Ga = {g:g}: Θ_t^r = {float(one.theta_rt):.4f}", fontsize=9)
        axes[0, j].set_xlim(0, None)
        cmap = plt.get_cmap("viridis")
        # stages where transport continued: a ceased bed's window loads are its creeping mass
        ths = one.Theta[keep & (one["M"] > 0)].values
        for i, th in enumerate(ths):
            axes[1, j].plot(one.stage_time, one.M_t.sel(Theta=th), lw=0.8, color=cmap(i / max(len(ths) - 1, 1)),
                            label=f"Θ = {th:.4g}")
        axes[1, j].set(xlabel="time in stage [√(d/g̃)]", ylabel="M/(ρ_p d)")
        axes[1, j].legend(fontsize=6, ncol=2)
    axes[0, 0].figure.tight_layout()
    return axes


def simulated_figure9(f9: xr.Dataset, axes=None):
    """Figure 9: the near-bed distribution of v_x/sqrt(ĝ d), one panel per series, one line per Θ.

    Lines are coloured from the lowest Θ (dark) to the highest; the title gives the series'
    simulated Θ_t^r and the model's.  The paper's bimodal shape near Θ_t^r (a peak of grains at
    rest or creeping, a small one of continuous rebounders, a gap between them) is what to look
    for.
    """
    import matplotlib.pyplot as plt

    from .transport import velocity_distribution

    n = f9.sizes["series"]
    if axes is None:
        _, axes = plt.subplots(1, n, figsize=(4.6 * n, 3.6), squeeze=False, layout="constrained")
    axes = np.ravel(axes)
    for j in range(n):
        one = f9.isel(series=j)
        one = one.sel(Theta=one["p_vx"].notnull().any("vx_bin"))
        velocity_distribution(one[["p_vx", "vx_hat"]], ax=axes[j], by="Theta")
        axes[j].set_title(f"{str(one.series.values)}: s = {float(one.s):g}, Ga = {float(one.Ga):g}\n"
                          f"Θ_t^r = {float(one.theta_rt):.4f} (model {float(one.theta_rt_model):.4f})", fontsize=8)
    return axes


def simulated_figure2c(f2c: xr.Dataset, ax=None):
    """Figure 2c: the engine's aeolian Q*(Θ) at the measurements' conditions, beside them.

    Filled symbols: each stage of the simulated series (one per condition); open symbols with
    error bars: the measurements of Creyssels et al. (2009) and Ho et al. (2011).
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(4.6, 3.8), layout="constrained")
    for j, name in enumerate(FIGURE2C_DATA):
        sel = f2c["meas_dataset"] == name
        th, q = f2c["meas_Theta"].where(sel, drop=True), f2c["meas_Q_star"].where(sel, drop=True)
        lo, hi = f2c["meas_Q_star_lo"].where(sel, drop=True), f2c["meas_Q_star_hi"].where(sel, drop=True)
        ax.errorbar(th, q, yerr=[q - lo, hi - q], fmt="os"[j], mfc="none", color=f"C{j}",
                    label=f"{name} (measured)")
        ax.plot(f2c["Theta"], f2c["Q_star"].isel(sim=j), "os"[j] + "-", color=f"C{j}",
                label=f"sedxr, s = {float(f2c.sim_s[j]):.0f}, Ga = {float(f2c.sim_Ga[j]):.1f}")
    ax.set(xlabel="Θ", ylabel="Q / (ρ_p d √((s-1) g d))", xlim=(0, None), ylim=(0, None))
    ax.legend(fontsize=7)
    return ax
