"""Threshold diagrams of Pähtz & Durán (2018) with matplotlib.

Each ``*_diagram`` function returns the matplotlib Axes it drew on (a pair for
Figure 7) and accepts ``ax=``; each ``*_data`` function returns the labelled
Dataset it plots (written as NetCDF by ``sedxr diagram``).

* Figure 3: :func:`validation_diagram` (model against the bundled measurements)
* Figure 6: :func:`general_threshold_diagram`
* Figure 7: :func:`minimum_threshold_diagram`
* :func:`planetary_threshold_diagram`: u*_t against d for the environment presets
* :func:`measured_vs_predicted`: the model–data comparison of :mod:`sedxr.compare`
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..conventions import PAPER_REFERENCE, attrs
from ..meta import __version__

__all__ = [
    "COHESIVE_C_COH",
    "general_threshold_diagram_data", "general_threshold_diagram",
    "validation_diagram_data", "validation_diagram",
    "minimum_threshold_diagram_data", "minimum_threshold_diagram",
    "planetary_threshold_data", "planetary_threshold_diagram",
    "measured_vs_predicted",
]

FIG6_S = (1.1, 2.65, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6)


def general_threshold_diagram_data(s=FIG6_S, n=400, sqrt_s_Ga=(1e-1, 1e6), **model_kwargs) -> xr.Dataset:
    """Data of Figure 6: Θ_t^r on a grid of (s, sqrt(s) Ga) for cohesionless natural grains.

    One curve per density ratio, solved by :func:`sedxr.rebound_threshold` on a log-spaced
    grid of sqrt(s) Ga (so that Ga differs from curve to curve).

    Parameters
    ----------
    s : sequence of float, [1]
        Density ratios of the curves, each in (1, 1e50] (default ``FIG6_S``, the paper's
        1.1 to 1e6).
    n : int
        Number of values of sqrt(s) Ga, log-spaced over ``sqrt_s_Ga`` (default 400).
    sqrt_s_Ga : (float, float), [1]
        Range of the Stokes-like number sqrt(s) Ga (default 0.1 to 1e6, as Figure 6);
        Ga = sqrt_s_Ga/sqrt(s) on every curve.
    **model_kwargs
        Passed to :func:`sedxr.rebound_threshold` (``drag``, ``c_coh``, ``C``, ``params``,
        ...); default: cohesionless natural grains.

    Returns
    -------
    xarray.Dataset
        The model Dataset of :func:`sedxr.rebound_threshold` with dims (s, sqrt_s_Ga) and
        Ga as a 2-D coordinate.
    """
    from ..threshold import rebound_threshold

    s = xr.DataArray(np.asarray(s, dtype=float), dims="s")
    s = s.assign_coords(s=s)
    lo, hi = sqrt_s_Ga
    x = xr.DataArray(np.geomspace(lo, hi, n), dims="sqrt_s_Ga")
    x = x.assign_coords(sqrt_s_Ga=x)
    x.attrs = {"units": "1", "long_name": "Stokes-like number sqrt(s) Ga"}
    ds = rebound_threshold(s, x / np.sqrt(s), **model_kwargs)
    ds["sqrt_s_Ga"].attrs = x.attrs
    return ds.transpose("s", "sqrt_s_Ga")


def general_threshold_diagram(ds: xr.Dataset | None = None, ax=None, cmap="viridis"):
    """Figure 6: Θ_t^r against sqrt(s) Ga for several s, line colour by S (eq. 18).

    Parameters
    ----------
    ds : xarray.Dataset, optional
        :func:`general_threshold_diagram_data` (computed with its defaults if not given):
        ``theta_rt`` and ``S`` on (s, sqrt_s_Ga).
    ax : matplotlib Axes, optional
        Axes to draw on; a new 7 x 5 inch figure if not given.
    cmap : str or matplotlib Colormap
        Colour map of S over [0, 1], with a colour bar (default ``"viridis"``).

    Returns
    -------
    matplotlib.axes.Axes
        The Axes drawn on.
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    ds = general_threshold_diagram_data() if ds is None else ds
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    norm = Normalize(0.0, 1.0)
    x = ds["sqrt_s_Ga"].values
    for s in ds["s"].values:
        y = ds["theta_rt"].sel(s=s).values
        S = ds["S"].sel(s=s).values
        pts = np.column_stack([np.log10(x), np.log10(y)])
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = LineCollection(10.0**segs, cmap=cmap, norm=norm, linewidths=2.5)  # type: ignore[arg-type]  # (n, 2, 2) segments
        lc.set_array(0.5 * (S[:-1] + S[1:]))
        ax.add_collection(lc)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(x.min(), x.max())
    ax.set_ylim(0.5 * float(ds["theta_rt"].min()), 2.0 * float(ds["theta_rt"].max()))
    _label_line_ends(ax, x[-1], {f"s = {s:g}": float(ds["theta_rt"].sel(s=s)[-1]) for s in ds["s"].values})
    ax.set_xlabel(r"$\sqrt{s}\,\mathrm{Ga}$")
    ax.set_ylabel(r"rebound threshold $\Theta_t^r$")
    ax.set_title("General threshold diagram (cohesionless, natural grains)", fontsize=10)
    cbar = ax.figure.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax)
    cbar.set_label(r"$S = sV_z^2/Z$ (S $\geq$ 0.9: saltation)")
    ax.grid(True, which="major", alpha=0.3)
    return ax


def _label_line_ends(ax, x_end, ends, fontsize=8):
    """Label line ends at ``x_end`` (log y axis) in the right margin, spread apart, with leader lines.

    Each label starts level with its line end; going down from the highest,
    a label closer than one label height (1.3 font sizes, in axes fraction
    from the axes' height in pixels) to the one above is moved down.
    """
    fig = ax.figure
    lo, hi = (np.log10(v) for v in ax.get_ylim())
    height_px = ax.get_position().height * fig.get_figheight() * fig.dpi
    h = 1.3 * fontsize / 72.0 * fig.dpi / height_px  # label height, axes fraction
    prev = np.inf
    for text, y in sorted(ends.items(), key=lambda kv: -kv[1]):
        frac = (np.log10(y) - lo) / (hi - lo)
        pos = min(frac, prev - h)
        ax.annotate(text, xy=(x_end, y), xycoords="data", xytext=(1.03, pos), textcoords="axes fraction",
                    ha="left", va="center", fontsize=fontsize,
                    arrowprops={"arrowstyle": "-", "lw": 0.6, "color": "0.4", "shrinkA": 1, "shrinkB": 1})
        prev = pos


# --------------------------------------------------------------------------- shared
COHESIVE_C_COH = 0.1
"""c_coh of the cohesive curves of Figure 3 and the planetary figure: sedxr's choice.

Pähtz & Durán (2018) draw cohesive curves (c_coh > 0, their Figure 3) but do
not give the value in their text.  With quartz (σ = 3 J m-2, E = 7e10 Pa) in
air, C ≈ 2.2e-4 m / d, so c_coh = 0.1 raises the bed friction μ_b of eq. (7f)
by 4 % at d = 200 µm, 12 % at 100 µm and 40 % at 50 µm: cohesion matters only
for d ≲ 100 µm, which is where the paper says it "significantly affects the
model predictions" (Section 3.2).  It is a parameter of every function here.
"""

_WATER_COLOR = "tab:blue"
_AIR_COLOR = "#8c510a"  # brown, as the paper's aeolian symbols


def _new_axes(ax, figsize=(7, 5)):
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def _aeolian_properties():
    """Grain and fluid of the bundled aeolian tables (means over Creyssels 2009 and Ho 2011)."""
    from ..datasets import load_dataset

    tables = [load_dataset(n) for n in ("creyssels2009", "ho2011")]
    props = {p: float(np.mean([float(t[p][0]) for t in tables])) for p in ("rho_p", "rho_f", "nu", "g")}
    props["s_values"] = tuple(float(t.s[0]) for t in tables)
    return props


# --------------------------------------------------------------------------- Figure 3
def validation_diagram_data(Ga=(0.1, 3e5), n=300, *, s_water=2.65, c_coh=COHESIVE_C_COH,
                            surface_energy=3.0, young_modulus=7e10) -> xr.Dataset:
    """Data of Figure 3: model curves Θ_t^r(Ga) for water and air, and the bundled measurements.

    Parameters
    ----------
    Ga : (float, float)
        Range of the Galileo number of the curves (log-spaced, ``n`` points).
    n : int
        Number of Galileo numbers per curve (default 300).
    s_water : float, [1]
        Density ratio of the water curves (quartz in water, 2.65 as in the paper).
    c_coh : float, [1]
        Adhesion parameter of the two cohesive air curves (:data:`COHESIVE_C_COH`).
    surface_energy, young_modulus : float, [J m-2], [Pa]
        σ and E of the cohesion number (quartz, the paper's values).

    Returns
    -------
    xarray.Dataset
        ``theta_rt``, ``S`` and ``C`` with dims (curve, Ga) for six curves
        (coordinates ``fluid``, ``drag``, ``c_coh``, ``s`` per curve): water
        and air, natural and spherical grains, cohesionless, and air with
        ``c_coh`` for both drag laws.  The air curves use the grain and fluid
        of the bundled aeolian tables (means of Creyssels 2009 and Ho 2011:
        ρ_p = 2485 kg m-3, ρ_f = 1.225 kg m-3, ν = 1.5e-5 m2 s-1 (assumed),
        g = 9.81 m s-2, so s ≈ 2029; the tables' own s are 2041 and 2016), and
        C(Ga) follows from d(Ga) of that grain.  Measurements: dimension
        ``water_point`` (the 70 'Reference' rows of Buffington & Montgomery
        1997: ``water_Theta``, ``water_Ga``, ``water_s``, ``water_setting``)
        and ``aeolian`` (extrapolated thresholds ``aeolian_theta``,
        ``aeolian_theta_std``, the 68.27 % interval ``aeolian_theta_lower``/``_upper``,
        ``aeolian_Ga``, ``aeolian_s``).
    """
    from ..analysis import threshold_from_transport
    from ..datasets import load_dataset
    from ..environment import Environment
    from ..threshold import rebound_threshold

    if not (np.isfinite(s_water) and s_water > 1):
        raise ValueError(f"s_water = {s_water!r} is outside the valid range (1, inf)")
    lo, hi = (float(v) for v in Ga)
    if not (0 < lo < hi and np.isfinite(hi)):
        raise ValueError(f"Ga = {Ga!r}: need 0 < Ga_min < Ga_max < inf")
    ga = xr.DataArray(np.geomspace(lo, hi, int(n)), dims="Ga")
    ga = ga.assign_coords(Ga=ga)
    air = _aeolian_properties()
    s_air = air["rho_p"] / air["rho_f"]
    # the air grain whose Galileo number is Ga: d = (Ga nu)^(2/3) / ((s-1) g)^(1/3)
    d_air = (ga * air["nu"]) ** (2.0 / 3.0) / ((s_air - 1.0) * air["g"]) ** (1.0 / 3.0)
    env = Environment(d=d_air, rho_p=air["rho_p"], rho_f=air["rho_f"], nu=air["nu"], g=air["g"],
                      surface_energy=surface_energy, young_modulus=young_modulus, name="aeolian tables")
    C_air = env.C.reset_coords(drop=True)
    cases = [("water", "natural", 0.0, s_water), ("water", "sphere", 0.0, s_water),
             ("air", "natural", 0.0, s_air), ("air", "sphere", 0.0, s_air),
             ("air", "natural", float(c_coh), s_air), ("air", "sphere", float(c_coh), s_air)]
    parts = []
    for fluid, drag, cc, s in cases:
        C = C_air if fluid == "air" else xr.zeros_like(ga)
        m = rebound_threshold(s, ga, drag=drag, c_coh=cc, C=C)
        parts.append(xr.Dataset({"theta_rt": m.theta_rt.reset_coords(drop=True),
                                 "S": m.S.reset_coords(drop=True), "C": C.reset_coords(drop=True)}))
    ds = xr.concat(parts, dim="curve")
    ds = ds.assign_coords(curve=np.arange(len(cases)), fluid=("curve", [c[0] for c in cases]),
                          drag=("curve", [c[1] for c in cases]), c_coh=("curve", [c[2] for c in cases]),
                          s=("curve", [c[3] for c in cases]))
    ds["curve"].attrs = {"long_name": "model curve index", "units": "1"}
    for name in ("theta_rt", "S", "C", "Ga", "c_coh", "s"):
        ds[name].attrs = attrs(name)
    ds["fluid"].attrs = {"long_name": "fluid of the curve", "units": "1"}
    ds["drag"].attrs = {"long_name": "drag law (natural: Cd_inf = 1, m = 1.5; sphere: 0.5, 2)", "units": "1"}
    ds["C"].attrs["comment"] = ("air: C of the aeolian tables' grain at each Ga; water: 0 (cohesionless curves "
                                "only, C is not used)")

    bm = load_dataset("buffington_montgomery1997")
    ref = bm.isel(sample=bm.method == "Reference")
    ds["water_Theta"] = ("water_point", ref.Theta.values, attrs("Theta") | {
        "long_name": "threshold Shields number, reference method (Buffington & Montgomery 1997)"})
    ds["water_Ga"] = ("water_point", ref.Ga.values, attrs("Ga") | {"comment": "nu = 1e-6 m2 s-1 assumed"})
    ds["water_s"] = ("water_point", ref.s.values, attrs("s") | {"comment": "rho_f = 1000 kg m-3 assumed"})
    ds["water_setting"] = ("water_point", ref.setting.values, {"long_name": "flume or field", "units": "1"})
    names = ["creyssels2009", "ho2011"]
    fits = [threshold_from_transport(load_dataset(n)) for n in names]
    ds = ds.assign_coords(aeolian=names)
    ds["aeolian"].attrs = {"long_name": "aeolian transport-rate table", "units": "1"}
    ds["aeolian_theta"] = ("aeolian", [float(f.theta_rt) for f in fits], attrs("theta_rt") | {
        "long_name": "threshold extrapolated from Q(Theta) with Theta < 0.06 (reference method)"})
    ds["aeolian_theta_std"] = ("aeolian", [float(f.theta_rt_std) for f in fits], {
        "units": "1", "long_name": "standard uncertainty of the extrapolated threshold (error bars)"})
    for side in ("lower", "upper"):  # drawn as the error bars: asymmetric, never below 0
        ds[f"aeolian_theta_{side}"] = ("aeolian", [float(f[f"theta_rt_{side}"].sel(level=0.6827)) for f in fits], {
            "units": "1", "long_name": f"{side} bound of the 68.27 % interval of the extrapolated threshold "
                                       "(Fieller, Theta >= 0; sedxr.analysis.intervals)"})
    ds["aeolian_Ga"] = ("aeolian", [float(f.Ga) for f in fits], attrs("Ga") | {
        "comment": "nu = 1.5e-5 m2 s-1 assumed"})
    ds["aeolian_s"] = ("aeolian", [float(f.s) for f in fits], attrs("s"))
    ds.attrs = {
        "title": "Figure 3 of Pahtz & Duran (2018): rebound threshold against Ga, model and measurements",
        "c_coh_cohesive_curves": float(c_coh),
        "c_coh_note": "the paper does not give its c_coh; sedxr's choice, see sedxr.plot.COHESIVE_C_COH",
        "air_properties": (f"means of the aeolian tables: rho_p = {air['rho_p']} kg m-3, rho_f = {air['rho_f']} "
                           f"kg m-3, nu = {air['nu']} m2 s-1 (assumed), g = {air['g']} m s-2; s of the tables "
                           f"{air['s_values']}"),
        "cohesion": f"quartz: surface_energy = {surface_energy} J m-2, young_modulus = {young_modulus} Pa",
        "references": PAPER_REFERENCE + " | " + " | ".join(
            load_dataset(n).attrs["references"].split(" | ")[0] for n in (*names, "buffington_montgomery1997")),
        "history": f"sedxr {__version__} validation_diagram_data",
    }
    return ds


def validation_diagram(ds: xr.Dataset | None = None, ax=None):
    """Figure 3: Θ_t^r against Ga, model curves and measurements in water and air.

    Solid lines: natural grains (C_d∞ = 1, m = 1.5); dashed: spheres (0.5, 2);
    dotted / dash-dotted: natural / spherical grains in air with cohesion,
    ``c_coh`` from the data (default :data:`COHESIVE_C_COH` = 0.1, sedxr's
    choice: the paper's value is not in its text), labelled in the legend.
    Open symbols: Buffington & Montgomery (1997) reference-method rows in
    water (flume circles, field diamonds; the curve is for s = 2.65, the rows
    have s = 1.28 ... 3.09) and the thresholds extrapolated from Creyssels et
    al. (2009) and Ho et al. (2011) with 1σ error bars (an error bar that runs
    to the lower edge includes Θ <= 0: Ho et al. have only 2 points below
    Θ = 0.06).  Visual (incipient-motion) rows are not shown: they measure a
    different threshold (Section 4.3; see :func:`measured_vs_predicted`).

    Parameters
    ----------
    ds : xarray.Dataset, optional
        :func:`validation_diagram_data` (computed if not given).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    ds = validation_diagram_data() if ds is None else ds
    ax = _new_axes(ax, figsize=(8, 7))
    styles = {("natural", False): "-", ("sphere", False): "--", ("natural", True): ":", ("sphere", True): "-."}
    x = ds["Ga"].values
    for i in range(ds.sizes["curve"]):
        c = ds.isel(curve=i)
        fluid, drag, cc, s = str(c.fluid.values), str(c.drag.values), float(c.c_coh), float(c.s)
        shape = "natural grains" if drag == "natural" else "spheres"
        label = f"{fluid} (s = {s:.4g}), {shape}" + (f", cohesive $c_{{coh}}$ = {cc:g}" if cc > 0 else "")
        ax.plot(x, c.theta_rt.values, styles[(drag, cc > 0)], lw=1.8 if cc == 0 else 2.2,
                color=_WATER_COLOR if fluid == "water" else _AIR_COLOR, label=label)
    setting = ds["water_setting"].values
    for where, marker in (("flume", "o"), ("field", "D")):
        sel = setting == where
        ax.plot(ds["water_Ga"].values[sel], ds["water_Theta"].values[sel], marker, ms=5, mfc="none",
                mec=_WATER_COLOR, mew=1.0, ls="none",
                label=f"water, reference method, {where} (B&M 1997, n = {int(sel.sum())})")
    for name, marker, label in (("creyssels2009", "s", "Creyssels et al. 2009"), ("ho2011", "^", "Ho et al. 2011")):
        p = ds.sel(aeolian=name)
        th, lo, hi = float(p.aeolian_theta), float(p.aeolian_theta_lower), float(p.aeolian_theta_upper)
        ax.errorbar(float(p.aeolian_Ga), th, yerr=[[min(th - lo, th * (1 - 1e-9))], [hi - th]], fmt=marker, ms=7,
                    mfc="none", mec=_AIR_COLOR, ecolor=_AIR_COLOR, mew=1.3, capsize=3,
                    label=f"air, extrapolated $\\Theta<0.06$ ({label})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(x.min(), x.max())
    ymin = 0.3 * min(float(ds.theta_rt.min()), float(ds.aeolian_theta.min()))
    ax.set_ylim(ymin, 3.0)
    ax.set_xlabel(r"Galileo number $\mathrm{Ga} = \sqrt{(s-1)gd^3}/\nu$")
    ax.set_ylabel(r"threshold Shields number $\Theta_t^r$")
    ax.set_title("Rebound threshold: model (lines) and measurements (open symbols)", fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    # below the axes: inside, any corner hides curves or measurements
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, handlelength=3.2,
              frameon=False)
    return ax


# --------------------------------------------------------------------------- Figure 7
FIG7_S = (2.65, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6)


def minimum_threshold_diagram_data(s=FIG7_S, Ga=(1e-1, 1e6), n=400, s_min=(1.1, 1e6), n_min=60,
                                   **model_kwargs) -> xr.Dataset:
    """Data of Figure 7: Θ_t^r, Re_zbar and s^(1/4) Ga on a (s, Ga) grid, and min over Ga against s.

    Parameters
    ----------
    s : sequence of float, [1]
        Density ratios of the curves.
    Ga : (float, float)
        Range of the Galileo number (log-spaced, ``n`` points) for curves and minima.
    n : int
        Number of Galileo numbers (default 400).
    s_min : (float, float)
        Range of s of the inset (log-spaced, ``n_min`` values).
    n_min : int
        Number of density ratios of the inset (default 60).
    **model_kwargs
        Passed to :func:`sedxr.rebound_threshold` (default: cohesionless natural grains).

    Returns
    -------
    xarray.Dataset
        dims (s, Ga): ``theta_rt``, ``Re_zbar``, ``s025_Ga``; dim (s_min,):
        ``theta_min`` (min over the Ga grid), ``Ga_at_min``, ``interior``
        (the minimum is not at an end of the Ga range) and ``theta_min_eq21``,
        the estimate sqrt(μ_b³κ²/(72α²))/sqrt(s) of eq. (21).

    Notes
    -----
    The minimum is taken over the grid: its relative error in Θ is of order
    (Δ ln Ga)² times the curvature, below 1e-3 for the default 400 points per
    13.8 e-folds.  Eq. (21) is a lower-bound estimate derived for aerodynamically
    smooth turbulent saltation; it is not meant for bedload (s ≲ 10).
    """
    from ..threshold import minimum_threshold, rebound_threshold

    def axis(values, name, attrs_):
        da = xr.DataArray(np.asarray(values, dtype=float), dims=name)
        da = da.assign_coords({name: da})
        da[name].attrs = attrs_
        return da

    sa = axis(s, "s", attrs("s"))
    ga_lo, ga_hi = Ga
    ga = axis(np.geomspace(ga_lo, ga_hi, int(n)), "Ga", attrs("Ga"))
    m = rebound_threshold(sa, ga, **model_kwargs).transpose("s", "Ga")
    ds = xr.Dataset({"theta_rt": m.theta_rt, "Re_zbar": m.Re_zbar, "S": m.S})
    ds["s025_Ga"] = (sa**0.25 * ga).transpose("s", "Ga")
    ds["s025_Ga"].attrs = {"units": "1", "long_name": "s^(1/4) Ga, locates the minimum of the threshold (eq. 24)"}
    s_lo, s_hi = s_min
    sm = axis(np.geomspace(s_lo, s_hi, int(n_min)), "s_min",
              {"units": "1", "long_name": "particle-fluid density ratio of the inset"})
    mm = rebound_threshold(sm, ga, **model_kwargs).transpose("s_min", "Ga")
    i = mm.theta_rt.fillna(np.inf).argmin("Ga")
    ds["theta_min"] = mm.theta_rt.isel(Ga=i).reset_coords(drop=True)
    ds["theta_min"].attrs = {"units": "1", "long_name": "minimum over Ga of the rebound threshold"}
    ds["Ga_at_min"] = mm.Ga.isel(Ga=i).reset_coords(drop=True)
    ds["Ga_at_min"].attrs = {"units": "1", "long_name": "Galileo number at the minimum"}
    ds["interior"] = ((i > 0) & (i < ga.size - 1)).astype(np.int8)
    ds["interior"].attrs = {"units": "1", "long_name": "1 where the minimum is inside the Ga range, 0 at its ends"}
    mu_b = mm.mu_b.isel(Ga=0).reset_coords(drop=True)
    ds["theta_min_eq21"] = minimum_threshold(sm, mu_b=mu_b, params=model_kwargs.get("params"))
    ds["theta_min_eq21"].attrs = {"units": "1",
                                  "long_name": "eq. (21) estimate sqrt(mu_b^3 kappa^2/(72 alpha^2))/sqrt(s)"}
    ds.attrs = {k: v for k, v in m.attrs.items() if k not in ("history",)}
    ds.attrs.update({"title": "Figure 7 of Pahtz & Duran (2018): minimum of the rebound threshold",
                     "history": f"sedxr {__version__} minimum_threshold_diagram_data"})
    return ds


def minimum_threshold_diagram(ds: xr.Dataset | None = None, ax=None, cmap="plasma"):
    """Figure 7: Θ_t^r against (a) Re_zbar and (b) s^(1/4) Ga, with the inset min_Ga Θ_t^r against s.

    Panel (b) marks s^(1/4) Ga = 200, which the paper gives as a good predictor
    of the location of the minimum (Section 3.4.5); the inset in (a) compares
    the computed minimum (symbols) with the estimate of eq. (21) (line).

    Parameters
    ----------
    ds : xarray.Dataset, optional
        :func:`minimum_threshold_diagram_data` (computed if not given).
    ax : pair of matplotlib Axes, optional
        Panels (a) and (b); a new 1x2 figure if not given.
    cmap : str or matplotlib Colormap
        Colour map of the curves, one colour per s from its lower 85 % (default
        ``"plasma"``).

    Returns
    -------
    numpy.ndarray of two Axes
        Panels (a) and (b); the inset is ``axes[0].child_axes[0]``.
    """
    import matplotlib.pyplot as plt

    ds = minimum_threshold_diagram_data() if ds is None else ds
    if ax is None:
        _, ax = plt.subplots(1, 2, figsize=(11, 4.8), layout="constrained", sharey=True)
    axes = np.asarray(ax).ravel()
    if axes.size != 2:
        raise ValueError(f"ax must be a pair of Axes (panels a and b), got {axes.size}")
    colors = plt.get_cmap(cmap)(np.linspace(0.0, 0.85, ds.sizes["s"]))
    for k, s in enumerate(ds["s"].values):
        row = ds.sel(s=s)
        axes[0].plot(row.Re_zbar.values, row.theta_rt.values, color=colors[k], lw=1.8)
        axes[1].plot(row.s025_Ga.values, row.theta_rt.values, color=colors[k], lw=1.8, label=f"s = {s:g}")
    axes[1].axvline(200.0, color="0.3", ls="--", lw=1.0, label=r"$s^{1/4}\mathrm{Ga} = 200$")
    for a in axes:
        a.set_xscale("log")
        a.set_yscale("log")
        a.grid(True, which="major", alpha=0.3)
    # the empty band below the curves holds the inset of panel (a)
    axes[0].set_ylim(0.03 * float(ds.theta_rt.min()), 3.0 * float(ds.theta_rt.max()))
    axes[0].set_xlim(1e-1, float(ds.Re_zbar.max()))
    axes[1].set_xlim(float(ds.s025_Ga.min()), float(ds.s025_Ga.max()))
    axes[0].set_xlabel(r"transport-layer Reynolds number $\mathrm{Re}_{\bar z} = \mathrm{Re}_d(Z+Z_\Delta)$")
    axes[1].set_xlabel(r"$s^{1/4}\,\mathrm{Ga}$")
    axes[0].set_ylabel(r"rebound threshold $\Theta_t^r$")
    axes[0].set_title("(a)", loc="left", fontsize=10)
    axes[1].set_title("(b)", loc="left", fontsize=10)
    axes[1].legend(fontsize=8, loc="upper right", ncol=2)
    inset = axes[0].inset_axes([0.53, 0.08, 0.44, 0.28])
    inside = ds.interior.values.astype(bool)
    inset.plot(ds.s_min.values[inside], ds.theta_min.values[inside], "o", ms=2.5, mfc="none", color="k",
               label="model")
    inset.plot(ds.s_min.values, ds.theta_min_eq21.values, "-", color="tab:red", lw=1.2,
               label="eq. (21)")
    inset.set_xscale("log")
    inset.set_yscale("log")
    inset.set_title(r"$\min_{\mathrm{Ga}}\,\Theta_t^r$ against $s$", fontsize=8, pad=2)
    inset.set_xlabel("$s$", fontsize=8, labelpad=0)
    inset.tick_params(labelsize=7)
    inset.legend(fontsize=6.5, loc="upper right", frameon=False)
    return axes


# --------------------------------------------------------------------------- planets
PLANETARY_PRESETS = ("earth_air", "earth_water", "mars", "venus", "titan")


def planetary_threshold_data(d=(1e-5, 1e-2), n=120, presets=PLANETARY_PRESETS, c_coh=COHESIVE_C_COH,
                             drag="natural") -> xr.Dataset:
    """Threshold shear velocity u*_t against grain size for environment presets, with and without cohesion.

    Parameters
    ----------
    d : (float, float), [m]
        Range of grain diameters (log-spaced, ``n`` values).
    n : int
        Number of grain diameters (default 120).
    presets : sequence of str
        Names of :data:`sedxr.environment.PRESETS`.
    c_coh : float, [1]
        Adhesion parameter of the cohesive case (:data:`COHESIVE_C_COH`); C from
        each preset's grain with quartz σ and E (the paper's values).
    drag : str or (Cd_inf, m)
        Drag law.

    Returns
    -------
    xarray.Dataset
        :func:`sedxr.threshold.preset_thresholds` with an extra leading
        dimension ``c_coh`` (0 and ``c_coh``): ``u_star_t`` [m s-1],
        ``theta_rt``, ``tau_t`` [Pa], ... with dims (c_coh, environment, d).
    """
    from ..threshold import preset_thresholds

    lo, hi = (float(v) for v in d)
    if not (0 < lo < hi and np.isfinite(hi)):
        raise ValueError(f"d = {d!r}: need 0 < d_min < d_max < inf [m]")
    if not (np.isfinite(c_coh) and c_coh > 0):
        raise ValueError(f"c_coh = {c_coh!r} is outside the valid range (0, inf) for the cohesive case")
    grid = np.geomspace(lo, hi, int(n))
    parts = [preset_thresholds(d=grid, presets=presets, drag=drag, c_coh=cc) for cc in (0.0, float(c_coh))]
    parts = [p.drop_vars("c_coh", errors="ignore") for p in parts]
    # the model outputs (every data variable over d) get the dimension c_coh; fluid, s, Ga, C are shared
    varying = [v for v in parts[0].data_vars if "d" in parts[0][v].dims]
    ds = parts[0].drop_vars(varying).assign({v: xr.concat([p[v] for p in parts], dim="c_coh") for v in varying})
    ds = ds.assign_coords(c_coh=("c_coh", [0.0, float(c_coh)], attrs("c_coh")))
    ds.attrs.update({"title": "Rebound threshold shear velocity of planetary environments",
                     "c_coh_note": "cohesive case: sedxr's choice of c_coh (sedxr.plot.COHESIVE_C_COH); "
                                   "quartz surface energy and Young modulus for every preset",
                     "history": f"sedxr {__version__} planetary_threshold_data"})
    return ds


def planetary_threshold_diagram(ds: xr.Dataset | None = None, ax=None):
    """Threshold shear velocity u*_t [m s-1] against grain diameter d [µm] for the environment presets.

    Solid lines: cohesionless; dashed: cohesive (``c_coh`` of the data, default
    :data:`COHESIVE_C_COH`, with quartz σ = 3 J m-2 and E = 7e10 Pa for every
    body: the grains of Mars, Venus and Titan need not be quartz).

    Parameters
    ----------
    ds : xarray.Dataset, optional
        :func:`planetary_threshold_data` (computed if not given).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    from matplotlib.lines import Line2D

    ds = planetary_threshold_data() if ds is None else ds
    ax = _new_axes(ax, figsize=(9, 5.2))
    names = {"earth_air": "Earth, air", "earth_water": "Earth, water", "mars": "Mars", "venus": "Venus",
             "titan": "Titan"}
    colors = ["#8c510a", "tab:blue", "tab:red", "tab:orange", "tab:green", "tab:purple", "tab:gray"]
    d_um = ds["d"].values * 1e6
    handles = []
    cc = ds["c_coh"].values
    for k, env in enumerate(ds["environment"].values):
        color = colors[k % len(colors)]
        for j, c in enumerate(cc):
            ax.plot(d_um, ds["u_star_t"].sel(environment=env).isel(c_coh=j).values, "-" if c == 0 else "--",
                    color=color, lw=1.8)
        s = float(ds["rho_p"].sel(environment=env) / ds["rho_f"].sel(environment=env))
        s_text = f"{s:.0f}" if s >= 100 else f"{s:.3g}"
        handles.append(Line2D([], [], color=color, lw=2, label=f"{names.get(str(env), str(env))} (s = {s_text})"))
    style = [Line2D([], [], color="k", ls="-", lw=1.5, label="cohesionless"),
             Line2D([], [], color="k", ls="--", lw=1.5, label=f"cohesive, $c_{{coh}}$ = {cc.max():g}")]
    # outside the axes: inside, every corner hides a curve
    leg = ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                    title="environment (preset)", title_fontsize=8, frameon=False)
    ax.add_artist(leg)
    ax.legend(handles=style, fontsize=8, loc="lower left", bbox_to_anchor=(1.02, 0.0), frameon=False,
              title="model", title_fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(d_um.min(), d_um.max())
    ax.set_xlabel(r"grain diameter $d$ [µm]")
    ax.set_ylabel(r"threshold shear velocity $u_{*t}^r$ [m s$^{-1}$]")
    ax.set_title("Rebound threshold of nonsuspended transport (natural grains)", fontsize=10)
    ax.grid(True, which="major", alpha=0.3)
    return ax


# --------------------------------------------------------------------------- comparison
_SET_LABELS = {
    "buffington_montgomery1997:Reference": "water, reference method (B&M 1997)",
    "buffington_montgomery1997:Visual": "water, visual incipient motion (B&M 1997): contrast, not validation",
    "meyer_peter_muller1948": "water, Meyer-Peter & Müller 1948 series (own extrapolation)",
    "creyssels2009": "air, Creyssels et al. 2009 (extrapolated)",
    "ho2011": "air, Ho et al. 2011 (extrapolated)",
}


def measured_vs_predicted(points: xr.Dataset | None = None, ax=None, **compare_kwargs):
    """Measured against predicted threshold for the bundled sets (log-log, 1:1 line and factor-2 band).

    Reference-method and extrapolated thresholds (validation) are open
    symbols, with 1σ error bars where the measurement has one (an interval
    that includes Θ <= 0 runs to the lower edge); the visual incipient-motion
    rows of Buffington & Montgomery are grey crosses labelled as a contrast:
    they measure a different, lower threshold (Section 4.3), not a validation.

    Parameters
    ----------
    points : xarray.Dataset, optional
        :func:`sedxr.compare.comparison_points` (computed with
        ``compare_kwargs``, e.g. ``drag``, ``c_coh``, if not given).
    ax : matplotlib Axes, optional
    **compare_kwargs
        Keyword arguments of :func:`sedxr.compare.comparison_points` (``drag``,
        ``c_coh``, ``params``, ``include_mpm``, ``mpm_theta_max``, ``surface_energy``,
        ``young_modulus``), used only when ``points`` is not given.

    Returns
    -------
    matplotlib.axes.Axes
    """
    from ..compare import comparison_points

    points = comparison_points(**compare_kwargs) if points is None else points
    labels = list(dict.fromkeys(points["set"].values.tolist()))  # in order of appearance
    first = "buffington_montgomery1997:Reference"
    labels.sort(key=lambda lab: (lab != first, lab.endswith(":Visual")))
    comparisons = {}
    for lab in labels:
        c = points.isel(point=points["set"] == lab)
        c.attrs = {"method": "Visual" if lab.endswith(":Visual") else ""}
        comparisons[_SET_LABELS.get(lab, lab)] = c
    markers = {"buffington_montgomery1997:Reference": "o", "meyer_peter_muller1948": "v", "creyssels2009": "s",
               "ho2011": "^"}
    marks = [markers.get(lab, "D") for lab in labels]
    ax = _new_axes(ax, figsize=(6.5, 6.5))
    lo, hi = np.inf, 0.0
    order = []
    for k, (label, c) in enumerate(comparisons.items()):
        pred, meas, err = c.theta_predicted.values, c.theta_measured.values, c.theta_measured_std.values
        visual = c.attrs.get("method") == "Visual"
        air = float(np.median(c.s)) > 100
        color = "0.55" if visual else (_AIR_COLOR if air else (_WATER_COLOR if k == 0 else "navy"))
        kw = {"ls": "none", "ms": 4 if visual else 6, "color": color, "label": label, "zorder": 1 if visual else 3}
        if visual:
            ax.plot(pred, meas, "x", mew=0.8, **kw)
        elif np.isfinite(err).any():
            low = np.minimum(err, meas * (1 - 1e-9))  # an interval reaching Theta <= 0 runs to the lower edge
            ax.errorbar(pred, meas, yerr=[np.nan_to_num(low), np.nan_to_num(err)], fmt=marks[k],
                        mfc="none", capsize=3, mew=1.2, **kw)
        else:
            ax.plot(pred, meas, marks[k], mfc="none", mew=1.0, **kw)
        order.append(label)
        lo, hi = min(lo, np.nanmin(pred), np.nanmin(meas)), max(hi, np.nanmax(pred), np.nanmax(meas))
    lim = (lo / 2.5, hi * 2.5)
    xx = np.geomspace(*lim, 10)
    ax.plot(xx, xx, "k-", lw=1, label="measured = predicted")
    ax.fill_between(xx, xx / 2, xx * 2, color="0.85", alpha=0.5, lw=0, label="within a factor of 2", zorder=0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(*lim)
    ax.set_ylim(*lim)
    ax.set_aspect("equal")
    ax.set_xlabel(r"predicted rebound threshold $\Theta_t^r$ (model)")
    ax.set_ylabel(r"measured threshold $\Theta_{t}$")
    ax.grid(True, which="major", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    rank = {lab: i for i, lab in enumerate(order + ["measured = predicted", "within a factor of 2"])}
    pairs = sorted(zip(handles, labels), key=lambda hl: rank.get(hl[1], len(rank)))
    # lower right: no data there (measured thresholds below 0.01 are aeolian, at small predictions)
    ax.legend(*zip(*pairs), fontsize=7, loc="lower right", framealpha=0.95)
    return ax
