"""Measured thresholds against the rebound-threshold model.

For every bundled measurement table (:func:`sedxr.datasets.load_dataset`) this
module evaluates the analytical model of Pähtz & Durán (2018) at the
measurement's density ratio ``s`` and Galileo number ``Ga`` and forms the ratio
measured/predicted:

* threshold tables (Buffington & Montgomery 1997): the compiled Shields number
  of each row is the measured threshold.  The observation method is kept
  apart: ``'Reference'`` rows (extrapolation of transport rates, the paper's
  rebound-threshold comparison) and ``'Visual'`` rows (incipient motion of
  individual grains, a different and lower threshold, Section 4.3: a
  *contrast*, never a validation) are never pooled;
* transport-rate tables (Creyssels et al. 2009, Ho et al. 2011): the measured
  threshold is the linear extrapolation of Q(Θ) to Q = 0 with Θ < 0.06
  (:func:`sedxr.analysis.threshold_from_transport`, Section 3.1.2), with its
  uncertainty;
* Meyer-Peter & Müller (1948), not used in the paper: the same extrapolation,
  per series of runs with the same grain (d, ρ_p, sorting), with a cut-off
  chosen by sedxr (:data:`MPM_THETA_MAX`), as an independent check.

The cohesion number of each row, C = d^-1 σ^(3/5) E^(-1/5) [(ρ_p-ρ_f) g]^(-2/5),
comes from the row's grain and fluid properties through
:class:`sedxr.Environment` (quartz σ = 3 J m-2, E = 7e10 Pa, as in the paper);
it matters only when ``c_coh > 0``.

Three layers: :func:`compare_dataset` (one table, one row per measured
threshold), :func:`summarize` (count, median ratio and the spread of the log
ratio of one comparison) and :func:`comparison_table` (every bundled threshold
set, as an :class:`xarray.Dataset` with dimension ``set``), printed by
:func:`format_comparison_table` and the command ``sedxr compare``.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..conventions import PAPER_REFERENCE, attrs
from ..meta import __version__

__all__ = [
    "MPM_THETA_MAX",
    "AEOLIAN_THETA_MAX",
    "METHODS",
    "compare_dataset",
    "summarize",
    "comparison_table",
    "comparison_points",
    "format_comparison_table",
]

AEOLIAN_THETA_MAX = 0.06
"""Cut-off of the paper for Creyssels (2009) and Ho (2011): only Θ < 0.06 is extrapolated (Section 3.1.2)."""

MPM_THETA_MAX = 0.1
"""Cut-off chosen by sedxr (not the paper) for the Meyer-Peter & Müller (1948) series.

The paper's aeolian cut-off 0.06 marks the start of the Bagnold regime of
saltation; applied to these water runs it leaves at most 5 points per series,
most of them at the resolution floor of the bedload flux (Q* ≈ 3e-4 for the
28.7 mm gravel), and gives no positive slope or an undetermined one.  Θ < 0.1
keeps the points where Q*(Θ) is still close to linear (the series curve
upwards above it).  The extrapolated thresholds depend on this choice (by
roughly 10-15 % for the long series between cut-offs 0.08 and 0.15, and the
number of series that can be extrapolated changes): state it with any use of
these numbers and check it with ``compare_dataset(..., theta_max=...)``.
"""

MPM_MIN_POINTS = 3
"""Fewest runs below the cut-off for a series to be extrapolated (dof >= 1 for a residual-scatter uncertainty)."""

METHODS = {
    "Reference": "validation: reference method (transport rates extrapolated to zero or a small reference value)",
    "Visual": "contrast only, NOT a validation: visually observed incipient motion of individual grains, "
              "a different, lower threshold (Pahtz & Duran 2018, Section 4.3)",
}
"""Observation methods of the Buffington & Montgomery rows that are compared, with their role.

The 15 field rows labelled 'Competence' (threshold from the largest grain
moved) are neither and are left out of :func:`comparison_table`.
"""

# --------------------------------------------------------------------------- per dataset
def _load(ds_or_name):
    from ..datasets import load_dataset

    if isinstance(ds_or_name, str):
        return load_dataset(ds_or_name)
    if not isinstance(ds_or_name, xr.Dataset):
        raise TypeError(f"expected a dataset name or an xarray.Dataset, got {type(ds_or_name).__name__}")
    return ds_or_name


def _check_inputs(c_coh, surface_energy, young_modulus, theta_max):
    if not (np.isfinite(c_coh) and c_coh >= 0):
        raise ValueError(f"c_coh = {c_coh!r} is outside the valid range [0, inf)")
    for name, value in (("surface_energy", surface_energy), ("young_modulus", young_modulus)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r} is outside the valid range (0, inf)")
    if theta_max is not None and not (np.isfinite(theta_max) and theta_max > 0):
        raise ValueError(f"theta_max = {theta_max!r} is outside the valid range (0, inf) (or None: no cut-off)")


def _cohesion_number(d, rho_p, rho_f, nu, g, surface_energy, young_modulus):
    """C of each point through :class:`sedxr.Environment` (DataArrays along ``point``)."""
    from ..environment import Environment

    env = Environment(d=d, rho_p=rho_p, rho_f=rho_f, nu=nu, g=g,
                      surface_energy=surface_energy, young_modulus=young_modulus)
    return env.C


def _properties_constant(ds, names, dim="sample"):
    return all(bool((ds[n] == ds[n].isel({dim: 0})).all()) for n in names)


def _extrapolated_points(ds, theta_max, groups, screen):
    """Measured thresholds of a transport-rate table: one per group of samples with the same grain.

    ``screen``: skip (and report) groups with too few points below the cut-off or no positive
    slope instead of raising (the Meyer-Peter & Müller series).
    """
    from ..analysis import ExtrapolationError, threshold_from_transport

    props = ["d", "rho_p", "rho_f", "nu", "g"]
    weight = all(f"Q_star_{b}" in ds for b in ("lo", "hi"))
    rows, skipped = [], []
    for label, index in groups:
        sub = ds.isel(sample=index)
        if not _properties_constant(sub, props):
            raise ValueError(f"group {label!r} mixes grain or fluid properties; it cannot be one threshold")
        theta = sub.Theta.values
        n_window = int(np.count_nonzero(theta < theta_max)) if theta_max is not None else theta.size
        if screen and n_window < MPM_MIN_POINTS:
            skipped.append(f"{label}: {n_window} run(s) with Theta < {theta_max}")
            continue
        try:
            fit = threshold_from_transport(sub, q="Q_star", theta_max=theta_max, weight_by_errors=weight)
        except ExtrapolationError as err:
            if not screen:
                raise
            skipped.append(f"{label}: {err}")
            continue
        first = sub.isel(sample=0)
        rows.append({
            "label": label,
            "theta_measured": float(fit.theta_rt),
            "theta_measured_std": float(fit.theta_rt_std),
            "n_used": int(fit.n_used),
            "samples": " ".join(str(int(v)) for v in sub["sample"].values),
            **{p: float(first[p]) for p in props},
            "fit_attrs": fit.attrs,
        })
    return rows, skipped


def _mpm_groups(ds):
    """Series of Meyer-Peter & Müller runs: identical (d, rho_p, sorting), in order of first appearance."""
    keys = list(zip(ds.d.values, ds.rho_p.values, ds.sorting.values))
    seen = {}
    for i, k in enumerate(keys):
        seen.setdefault(k, []).append(i)
    return [(f"d = {k[0] * 1e3:.4g} mm, rho_p = {k[1]:.0f} kg m-3, sorting {k[2]:.3g}", idx)
            for k, idx in seen.items()]


def compare_dataset(ds, *, drag="natural", c_coh=0.0, method="Reference", theta_max="default",
                    params=None, surface_energy=3.0, young_modulus=7e10) -> xr.Dataset:
    """Measured thresholds of one bundled table against the rebound-threshold model.

    Parameters
    ----------
    ds : str or xarray.Dataset
        A name of :func:`sedxr.datasets.list_datasets` or a Dataset loaded
        with :func:`sedxr.datasets.load_dataset`.
    drag : {"natural", "sphere"} or (Cd_inf, m)
        Drag law of the model (:func:`sedxr.rebound_threshold`).
    c_coh : float, [1]
        Adhesion parameter of eq. (7f), >= 0; 0 (default) is cohesionless.
    method : str or None
        Threshold tables only: observation method of the rows compared,
        ``"Reference"`` (default; the rebound-threshold comparison), ``"Visual"``
        (incipient motion, a contrast) or ``"Competence"``; None keeps every
        row (then :func:`summarize` refuses to pool them).
    theta_max : float, None or "default"
        Transport-rate tables only: extrapolation cut-off, Θ < theta_max.
        ``"default"``: 0.06 for the aeolian tables (the paper) and
        :data:`MPM_THETA_MAX` for Meyer-Peter & Müller (sedxr's choice).
    params : ModelParameters, optional
        Model parameters (the paper's by default).
    surface_energy, young_modulus : float, [J m-2], [Pa]
        σ and E of the cohesion number; quartz (the paper): 3 and 7e10.

    Returns
    -------
    xarray.Dataset, dims (point,)
        One point per measured threshold: ``theta_measured``,
        ``theta_measured_std`` (NaN for compiled values), ``theta_predicted``,
        ``ratio``, ``ratio_std``, ``log10_ratio``, the model's ``S`` and
        ``n_roots``, ``s``, ``Ga``, ``C``, ``d``, ``rho_p``, and ``method``,
        ``setting``, ``sample`` (index in the loaded table) for threshold
        tables or ``group``, ``n_used``, ``samples`` for extrapolated ones.
        ``attrs`` give the dataset, what "measured" means, the role
        (validation, contrast or independent check), the model settings and
        the references.

    Raises
    ------
    ValueError
        Unknown dataset or method, c_coh < 0, a non-positive cut-off, or no
        threshold that can be extrapolated.

    Notes
    -----
    ratio = Θ_t,meas / Θ_t^r(s, Ga, μ_b), with μ_b = μ_b^o [1 + 1.5 (c_coh C)^(5/3)]
    (eq. 7f) and Θ_t^r from eqs (7a)-(7f).  ``ratio_std`` carries only the
    measurement uncertainty (the model is deterministic).

    Examples
    --------
    >>> c = compare_dataset("creyssels2009").isel(point=0)
    >>> round(float(c.theta_measured), 4), round(float(c.theta_predicted), 4), round(float(c.ratio), 2)
    (0.0045, 0.0035, 1.29)
    """
    from ..threshold import rebound_threshold

    data = _load(ds)
    name = data.attrs.get("dataset_name", "custom")
    kind = data.attrs.get("kind")
    if kind not in ("threshold", "transport"):
        raise ValueError(f"dataset {name!r} has kind={kind!r}; valid kinds are 'threshold' and 'transport'")
    _check_inputs(c_coh, surface_energy, young_modulus, None if theta_max == "default" else theta_max)
    props = ["d", "rho_p", "rho_f", "nu", "g"]

    if kind == "threshold":
        role = "validation"
        if "method" in data:
            valid = sorted(set(data.method.values.tolist()))
            if method is not None:
                if method not in valid:
                    raise ValueError(f"method = {method!r} is not in dataset {name!r}; valid methods: {valid}")
                data = data.isel(sample=data.method == method)
                role = METHODS.get(method, f"{method}: not a rebound-threshold comparison")
            else:
                role = "mixed methods: summarise each method separately"
        point = xr.Dataset({
            "theta_measured": ("point", data.Theta.values.astype(float)),
            "theta_measured_std": ("point", np.full(data.sizes["sample"], np.nan)),
            "sample": ("point", data["sample"].values),
            **{p: ("point", data[p].values.astype(float)) for p in props},
        })
        for extra in ("method", "setting"):
            if extra in data:
                point[extra] = ("point", data[extra].values)
        measured_def = "threshold Shields number as compiled (Buffington & Montgomery 1997)"
        extra_attrs = {}
    else:
        if name in ("creyssels2009", "ho2011") or "Q_star_lo" in data:
            cut = AEOLIAN_THETA_MAX if theta_max == "default" else theta_max
            groups = [("all samples", np.arange(data.sizes["sample"]))]  # one grain: one threshold
            screen = False
            role = "validation: reference method (transport rates extrapolated to zero, the paper's Section 3.1.2)"
        else:
            cut = MPM_THETA_MAX if theta_max == "default" else theta_max
            if "sorting" not in data:
                raise ValueError(f"dataset {name!r}: transport data without error bars need the grain series "
                                 "(variable 'sorting') to group runs")
            groups = _mpm_groups(data)
            screen = True
            role = ("independent check, NOT used in the paper: own extrapolation per series of runs, "
                    f"cut-off Theta < {cut} chosen by sedxr")
        rows, skipped = _extrapolated_points(data, cut, groups, screen=screen)
        if not rows:
            raise ValueError(f"no threshold could be extrapolated from {name!r} with theta_max = {cut}: "
                             + "; ".join(skipped))
        point = xr.Dataset(
            {k: ("point", np.array([r[k] for r in rows])) for k in
             ["theta_measured", "theta_measured_std", "n_used", *props, "samples"]})
        point["group"] = ("point", np.array([r["label"] for r in rows]))
        fit_attrs = rows[0]["fit_attrs"]
        measured_def = (f"linear extrapolation of Q_star(Theta) to Q_star = 0 using Theta < {cut} "
                        f"({fit_attrs['weighting']}; uncertainty: {fit_attrs['std_method']})")
        extra_attrs = {"theta_max": "none" if cut is None else float(cut),
                       "skipped_groups": "; ".join(skipped) if skipped else "none"}

    point = point.assign_coords(point=np.arange(point.sizes["point"]))
    point["s"] = point.rho_p / point.rho_f
    point["Ga"] = np.sqrt((point.s - 1.0) * point.g * point.d**3) / point.nu
    point["C"] = _cohesion_number(**{p: point[p] for p in props}, surface_energy=surface_energy,
                                  young_modulus=young_modulus)
    model = rebound_threshold(point.s, point.Ga, drag=drag, c_coh=c_coh, C=point.C, params=params)
    point["theta_predicted"] = model.theta_rt.reset_coords(drop=True)
    point["S"] = model.S.reset_coords(drop=True)
    point["n_roots"] = model.n_roots.reset_coords(drop=True)
    point["ratio"] = point.theta_measured / point.theta_predicted
    point["ratio_std"] = point.theta_measured_std / point.theta_predicted
    with np.errstate(invalid="ignore", divide="ignore"):
        point["log10_ratio"] = np.log10(point.ratio)

    for var in point.variables:
        if var in ("theta_measured", "theta_measured_std", "theta_predicted", "ratio", "ratio_std",
                   "log10_ratio", "n_used", "s", "Ga", "C", "d", "rho_p", "rho_f", "nu", "g", "S", "n_roots"):
            point[var].attrs = attrs(var)
    point["point"].attrs = {"long_name": "index of the measured threshold in this comparison", "units": "1"}
    if "sample" in point:
        point["sample"].attrs = {"long_name": "sample index in the loaded table", "units": "1"}
    if "group" in point:
        point["group"].attrs = {"long_name": "runs extrapolated together (same grain and fluid)", "units": "1"}
        point["samples"].attrs = {"long_name": "sample indices of the runs in the group", "units": "1"}
    for var in ("s", "Ga", "C"):
        point[var].attrs["comment"] = "from the loaded table's (stated or assumed) properties, see the dataset attrs"
    from ..threshold.model import drag_coefficients

    Cd, m = drag_coefficients(drag)
    point.attrs = {
        "title": f"measured thresholds of {name} against the rebound-threshold model",
        "dataset_name": name,
        "method": "extrapolated" if kind != "threshold" else ("all" if method is None else method),
        "role": role,
        "measured": measured_def,
        "predicted": "rebound threshold Theta_t^r of eqs (7a)-(7f) at each point's s and Ga",
        "drag_law": drag if isinstance(drag, str) else "custom",
        "Cd_inf": Cd,
        "drag_exponent_m": m,
        "c_coh": float(c_coh),
        "cohesion_number": (f"C per point from its d, rho_p, rho_f, g with surface_energy = {surface_energy} J m-2 "
                            f"and young_modulus = {young_modulus} Pa (sedxr.Environment)"),
        "assumptions": data.attrs.get("assumptions", "none"),
        **extra_attrs,
        "references": " | ".join(r for r in (data.attrs.get("references"), PAPER_REFERENCE) if r),
        "history": f"sedxr {__version__} compare_dataset",
    }
    return point


# --------------------------------------------------------------------------- statistics
def summarize(comparison: xr.Dataset) -> xr.Dataset:
    """Count, median ratio and the spread of log10(measured/predicted) of one comparison.

    Parameters
    ----------
    comparison : xarray.Dataset, dims (point,)
        Output of :func:`compare_dataset` (one observation method).

    Returns
    -------
    xarray.Dataset
        Scalars ``count`` (finite ratios), ``median_ratio``,
        ``log10_ratio_mean``, ``log10_ratio_std`` (ddof = 1; NaN for one
        value), ``ratio_p16``, ``ratio_p84`` (numpy percentiles, linear
        interpolation), and for a single point also ``ratio_std`` (from the
        measurement uncertainty).

    Raises
    ------
    ValueError
        If the comparison mixes observation methods (reference and visual
        thresholds are different quantities and must not be pooled) or has
        no finite ratio.
    """
    if "method" in comparison and comparison.sizes.get("point", 0):
        methods = sorted(set(comparison.method.values.tolist()))
        if len(methods) > 1:
            raise ValueError(f"the comparison mixes observation methods {methods}: summarise each method "
                             "separately (compare_dataset(..., method=...)); visual thresholds are incipient "
                             "motion, not the rebound threshold")
    ratio = comparison.ratio.values
    ok = np.isfinite(ratio) & (ratio > 0)
    r = ratio[ok]
    if r.size == 0:
        raise ValueError(f"no finite positive ratio in the comparison of {comparison.attrs.get('dataset_name')}")
    lg = np.log10(r)
    out = xr.Dataset({
        "count": r.size,
        "median_ratio": float(np.median(r)),
        "log10_ratio_mean": float(lg.mean()),
        "log10_ratio_std": float(lg.std(ddof=1)) if r.size > 1 else np.nan,
        "ratio_p16": float(np.percentile(r, 16)),
        "ratio_p84": float(np.percentile(r, 84)),
        "ratio_std": float(comparison.ratio_std.values[ok][0]) if r.size == 1 else np.nan,
    })
    for var in out.data_vars:
        out[var].attrs = attrs(str(var))
    out.attrs = {k: comparison.attrs[k] for k in ("dataset_name", "method", "role") if k in comparison.attrs}
    out.attrs["n_invalid"] = int((~ok).sum())
    return out


def _all_comparisons(*, drag, c_coh, params, include_mpm, mpm_theta_max, surface_energy, young_modulus):
    """{set label: (dataset name, method or None, compare_dataset output)} of every bundled threshold set."""
    specs = [("creyssels2009", None, {}), ("ho2011", None, {}),
             ("buffington_montgomery1997", "Reference", {}), ("buffington_montgomery1997", "Visual", {})]
    if include_mpm:
        specs.append(("meyer_peter_muller1948", None, {"theta_max": mpm_theta_max}))
    out = {}
    for name, method, extra in specs:
        comp = compare_dataset(name, drag=drag, c_coh=c_coh, params=params, method=method or "Reference",
                               surface_energy=surface_energy, young_modulus=young_modulus, **extra)
        out[f"{name}:{method}" if method else name] = (name, method, comp)
    return out


_POINT_VARS = ["theta_measured", "theta_measured_std", "theta_predicted", "ratio", "ratio_std", "log10_ratio",
               "s", "Ga", "C", "d", "rho_p", "S"]


def comparison_points(*, drag="natural", c_coh=0.0, params=None, include_mpm=True,
                      mpm_theta_max=MPM_THETA_MAX, surface_energy=3.0, young_modulus=7e10) -> xr.Dataset:
    """Every compared point of :func:`comparison_table`, in one Dataset along ``point``.

    Parameters
    ----------
    drag, c_coh, params, include_mpm, mpm_theta_max, surface_energy, young_modulus
        As in :func:`comparison_table`.

    Returns
    -------
    xarray.Dataset, dims (point,)
        ``theta_measured``, ``theta_measured_std``, ``theta_predicted``,
        ``ratio``, ``ratio_std``, ``log10_ratio``, ``s``, ``Ga``, ``C``, ``d``,
        ``rho_p``, ``S`` and the strings ``set`` (as in :func:`comparison_table`)
        and ``role``; what is measured in each set is in ``attrs``.
        The visual rows are included (``set`` ends in ``:Visual``) for
        contrast: never pool them with the others.
    """
    comparisons = _all_comparisons(drag=drag, c_coh=c_coh, params=params, include_mpm=include_mpm,
                                   mpm_theta_max=mpm_theta_max, surface_energy=surface_energy,
                                   young_modulus=young_modulus)
    parts = []
    for label, (_, _, comp) in comparisons.items():
        part = comp[_POINT_VARS].drop_vars("point")
        n = part.sizes["point"]
        part["set"] = ("point", np.full(n, label, dtype=object).astype(str))
        part["role"] = ("point", np.full(n, comp.attrs["role"], dtype=object).astype(str))
        parts.append(part)
    out = xr.concat(parts, dim="point", combine_attrs="drop")
    out = out.assign_coords(point=np.arange(out.sizes["point"]))
    for var in _POINT_VARS:
        out[var].attrs = parts[0][var].attrs
    out["point"].attrs = {"long_name": "index of the compared threshold", "units": "1"}
    out["set"].attrs = {"long_name": "measurement set (dataset[:observation method])", "units": "1"}
    out["role"].attrs = {"long_name": "what the set tests: validation, contrast or independent check", "units": "1"}
    first = next(iter(comparisons.values()))[2].attrs
    out.attrs = {
        "title": "Measured thresholds and rebound-threshold predictions, every bundled set",
        **{k: first[k] for k in ("drag_law", "Cd_inf", "drag_exponent_m", "c_coh", "cohesion_number")},
        "measured_definitions": " | ".join(f"{lab}: {c[2].attrs['measured']}" for lab, c in comparisons.items()),
        "references": " | ".join(dict.fromkeys(r for c in comparisons.values()
                                               for r in c[2].attrs["references"].split(" | "))),
        "history": f"sedxr {__version__} comparison_points",
    }
    return out


def comparison_table(*, drag="natural", c_coh=0.0, params=None, include_mpm=True,
                     mpm_theta_max=MPM_THETA_MAX, surface_energy=3.0, young_modulus=7e10) -> xr.Dataset:
    """Summary of the model–data comparison for every bundled threshold set.

    Rows (dimension ``set``): ``creyssels2009``, ``ho2011`` (extrapolated,
    Θ < 0.06), ``buffington_montgomery1997:Reference`` (validation),
    ``buffington_montgomery1997:Visual`` (contrast only: incipient motion,
    Section 4.3) and, if ``include_mpm``, ``meyer_peter_muller1948`` (own
    extrapolation per series, not in the paper).  The 15 'Competence' field
    rows are left out (neither the reference nor the visual method).

    Parameters
    ----------
    drag, c_coh, params, surface_energy, young_modulus
        As in :func:`compare_dataset`.
    include_mpm : bool
        Include the Meyer-Peter & Müller series.
    mpm_theta_max : float
        Their extrapolation cut-off (:data:`MPM_THETA_MAX`).

    Returns
    -------
    xarray.Dataset, dims (set,)
        The variables of :func:`summarize` and ``dataset``, ``method``,
        ``role`` (strings), ``theta_measured_median``,
        ``theta_predicted_median`` and, for single-point sets,
        ``theta_measured`` / ``theta_measured_std`` (NaN otherwise); units and
        long_name on every variable.

    Examples
    --------
    >>> t = comparison_table(include_mpm=False)
    >>> t.set.values.tolist()[:2], int(t.sel(set="buffington_montgomery1997:Reference")["count"])
    (['creyssels2009', 'ho2011'], 70)
    """
    rows, labels, parts = [], [], []
    comparisons = _all_comparisons(drag=drag, c_coh=c_coh, params=params, include_mpm=include_mpm,
                                   mpm_theta_max=mpm_theta_max, surface_energy=surface_energy,
                                   young_modulus=young_modulus)
    for label, (name, method, comp) in comparisons.items():
        summ = summarize(comp)
        single = comp.sizes["point"] == 1
        summ["theta_measured"] = float(comp.theta_measured[0]) if single else np.nan
        summ["theta_measured_std"] = float(comp.theta_measured_std[0]) if single else np.nan
        summ["theta_measured_median"] = float(comp.theta_measured.median())
        summ["theta_predicted_median"] = float(comp.theta_predicted.median())
        summ["dataset"] = name
        summ["method"] = method if method else ("extrapolated" if comp.attrs["measured"].startswith("linear") else "")
        summ["role"] = comp.attrs["role"]
        parts.append(summ)
        labels.append(label)
        rows.append(comp.attrs)
    table = xr.concat(parts, dim="set", combine_attrs="override")  # variable attrs from the first
    table = table.assign_coords(set=labels)
    table["set"].attrs = {"long_name": "measurement set (dataset[:observation method])", "units": "1"}
    for var in ("theta_measured", "theta_measured_std"):
        table[var].attrs = attrs(var) | {"comment": "single-point (extrapolated) sets only; NaN otherwise"}
    table["theta_measured_median"].attrs = {"units": "1", "long_name": "median measured threshold Shields number"}
    table["theta_predicted_median"].attrs = {"units": "1",
                                             "long_name": "median predicted rebound threshold Shields number"}
    table["dataset"].attrs = {"units": "1", "long_name": "bundled dataset name (sedxr.datasets)"}
    table["method"].attrs = {"units": "1", "long_name": "observation method, or 'extrapolated' for transport data"}
    table["role"].attrs = {"units": "1", "long_name": "what the set tests: validation, contrast or independent check"}
    table["n_invalid"] = ("set", [p.attrs["n_invalid"] for p in parts])
    table["n_invalid"].attrs = {"units": "1", "long_name": "points without a finite ratio (left out)"}
    from ..threshold.model import drag_coefficients

    Cd, m = drag_coefficients(drag)
    table.attrs = {
        "title": "Measured thresholds against the rebound-threshold model of Pahtz & Duran (2018)",
        "drag_law": drag if isinstance(drag, str) else "custom",
        "Cd_inf": Cd,
        "drag_exponent_m": m,
        "c_coh": float(c_coh),
        "statistics": "ratio = measured/predicted; log10_ratio_std with ddof = 1; percentiles by numpy (linear)",
        "left_out": "buffington_montgomery1997 'Competence' field rows (15): neither the reference nor the visual "
                    "method; the unbundled data sets of the paper (sedxr.datasets.list_unbundled())",
        "measured_definitions": " | ".join(f"{lab}: {a['measured']}" for lab, a in zip(labels, rows)),
        "assumptions": " | ".join(f"{lab}: {a['assumptions']}" for lab, a in zip(labels, rows)),
        "references": " | ".join(dict.fromkeys(r for a in rows for r in a["references"].split(" | "))),
        "history": f"sedxr {__version__} comparison_table",
    }
    return table


def format_comparison_table(table: xr.Dataset) -> str:
    """Fixed-width text of :func:`comparison_table`, with the role of each set below it.

    Parameters
    ----------
    table : xarray.Dataset, dims (set,)
        The output of :func:`comparison_table` (its variables ``count``, ``median_ratio``,
        ``log10_ratio_std``, ``ratio_p16``, ``ratio_p84``, ``theta_measured_median``,
        ``theta_measured_std``, ``theta_predicted_median``, ``role`` and the attributes
        ``drag_law``, ``Cd_inf``, ``drag_exponent_m``, ``c_coh``, ``left_out``).

    Returns
    -------
    str
        One line per set (non-finite values as ``-``), then the model, the definition of the
        ratio statistics, the role of every set and the rows left out.
    """
    cols = [("set", "set", "{}"), ("count", "n", "{:d}"), ("median_ratio", "median", "{:.3f}"),
            ("log10_ratio_std", "std log10", "{:.3f}"), ("ratio_p16", "p16", "{:.3f}"),
            ("ratio_p84", "p84", "{:.3f}"), ("theta_measured_median", "Theta_meas(median)", "{:.4g}"),
            ("theta_measured_std", "+-", "{:.2g}"), ("theta_predicted_median", "Theta_t^r(median)", "{:.4g}")]
    rows = [[h for _, h, _ in cols]]
    for i in range(table.sizes["set"]):
        row = table.isel(set=i)
        cells = []
        for name, _, fmt in cols:
            v = row[name].item()
            if isinstance(v, float) and not np.isfinite(v):
                cells.append("-")
            else:
                cells.append(fmt.format(int(v) if fmt == "{:d}" else v))
        rows.append(cells)
    widths = [max(len(r[j]) for r in rows) for j in range(len(cols))]
    lines = ["  ".join(v.ljust(w) if j == 0 else v.rjust(w) for j, (v, w) in enumerate(zip(r, widths)))
             for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    lines.append("")
    lines.append(f"model: drag {table.attrs['drag_law']} (Cd_inf = {table.attrs['Cd_inf']}, "
                 f"m = {table.attrs['drag_exponent_m']}), c_coh = {table.attrs['c_coh']}; "
                 "ratio = measured/predicted; median, p16, p84 of the ratio; std of log10(ratio) with ddof = 1")
    for i in range(table.sizes["set"]):
        lines.append(f"  {table.set.values[i]}: {table.role.values[i]}")
    lines.append(f"left out: {table.attrs['left_out']}")
    return "\n".join(lines)
