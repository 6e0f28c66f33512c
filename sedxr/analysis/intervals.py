"""Asymmetric confidence intervals for a threshold extrapolated from a straight line.

The reference method (Pähtz & Durán 2018, eq. (1) and Section 3.1.2) takes the threshold
where a fitted line ``y = a + b x`` vanishes, ``x0 = -a/b``.  A ratio of two estimates is
not normal: the first-order ``x0 ± σ`` of :func:`~sedxr.analysis.extrapolate_to_zero` is
symmetric, reaches below 0 for Ho et al. (2011) and misstates the coverage when the slope
is poorly determined.  Here:

* **Fieller's interval** (Fieller 1954): the set of θ for which the line's value at θ,
  ``a + b θ``, is compatible with 0,

  .. math:: (a + b θ)^2 \\le q \\,[V_{aa} + 2 θ V_{ab} + θ^2 V_{bb}],

  a quadratic inequality in θ.  ``q = z²`` (normal quantile) when the covariance comes from
  the error bars, ``q = t²_{dof}`` when it is scaled by the scatter (chi2/dof).  Exact for
  a line with normal errors in y: the pivot (a + b θ_true)/sd is N(0, 1) (resp. Student t).
* **Profile likelihood**: the set of θ where the line constrained through (θ, 0),
  ``y = b (x - θ)``, has ``chi2(θ) - chi2_min <= q`` (times chi2_min/dof when scaled).  For
  errors in y only it coincides with Fieller's interval (the constraint is linear in (a, b)),
  which the tests use as a check of both; with errors in x it minimises the effective-variance
  ``chi2 = Σ (y - b (x - θ))² / (σ_y² + b² σ_x²)`` over b for each θ, which Fieller's
  interval with the effective-variance covariance only approximates.
* **Parametric bootstrap** (a check): resample the points about the fitted line with their
  standard uncertainties, refit, take percentiles of x0.  A resample whose slope is not
  positive has no threshold and counts as x0 = +inf.

A threshold is a positive Shields number, so every interval is intersected with
``[lower_limit, inf)`` (default 0).  Since the true value always lies in that range,
the intersection keeps the coverage of the interval; it only removes impossible values.
When the slope is not significantly positive at the level asked for, the set is unbounded
above and ``upper = inf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr
from scipy import optimize, stats

from .extrapolate import ExtrapolationError, extrapolate_to_zero, line_inputs, used_points

__all__ = ["X0Intervals", "fieller_bounds", "x0_intervals", "intervals_along", "DEFAULT_LEVELS", "line_fits"]

DEFAULT_LEVELS = (0.6827, 0.95)
"""Nominal confidence levels: one standard deviation of a normal (68.27 %) and 95 %."""


@dataclass(frozen=True)
class X0Intervals:
    """Confidence intervals of ``x0`` at several levels.

    Attributes
    ----------
    levels : ndarray
        Nominal confidence levels.
    lower, upper : ndarray
        Bounds (units of x) per level; ``upper = inf`` where the set is unbounded.
    boot_lower, boot_upper : ndarray
        Parametric-bootstrap percentile bounds (NaN when no bootstrap was run).
    method : str
        ``"fieller"`` or ``"profile likelihood"``.
    """

    levels: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    boot_lower: np.ndarray
    boot_upper: np.ndarray
    method: str


def _critical(levels, dof, absolute):
    """q: z² for absolute errors, t²_{dof} for a covariance scaled by chi2/dof."""
    p = 0.5 * (1.0 + np.asarray(levels, dtype=float))
    return stats.norm.ppf(p) ** 2 if absolute else stats.t.ppf(p, dof) ** 2


def fieller_bounds(a, b, vaa, vab, vbb, q, lower_limit=0.0):
    """Fieller's confidence set for ``x0 = -a/b``, intersected with ``[lower_limit, inf)``.

    Vectorised over broadcastable arrays (intercept, slope, covariance entries, critical
    value q).  Solves ``A θ² + 2 B θ + C <= 0`` with ``A = b² - q V_bb``,
    ``B = a b - q V_ab``, ``C = a² - q V_aa``: for A > 0 the interval between the roots;
    for A <= 0 (slope not significant) a set unbounded above, whose part in the allowed range
    starts at ``lower_limit`` or at the upper root.  Returns (lower, upper); NaN where the
    set does not meet the allowed range.
    """
    a, b, vaa, vab, vbb, q = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a, b, vaa, vab, vbb, q)))
    A = b * b - q * vbb
    B = a * b - q * vab
    C = a * a - q * vaa
    disc = B * B - A * C
    sq = np.sqrt(np.maximum(disc, 0.0))
    L = float(lower_limit) if lower_limit is not None else -np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        r_lo = np.where(A > 0, (-B - sq) / A, (-B + sq) / A)  # smaller root in both cases
        r_hi = np.where(A > 0, (-B + sq) / A, (-B - sq) / A)
    bounded = A > 0
    lower = np.where(bounded, np.maximum(r_lo, L),
                     np.where((disc < 0) | (r_lo >= L), L, np.maximum(r_hi, L)))
    upper = np.where(bounded, r_hi, np.inf)
    empty = bounded & (r_hi < L)
    lower = np.where(empty, np.nan, lower)
    upper = np.where(empty, np.nan, upper)
    return lower, upper


def line_fits(x, Y, w):
    """Weighted straight-line fits of many data sets at once: Y (..., n), weights w (n,) -> a, b."""
    sw = w.sum()
    xm = (w * x).sum() / sw
    sxx = (w * (x - xm) ** 2).sum()
    b = (Y * (w * (x - xm))).sum(-1) / sxx
    a = (Y * w).sum(-1) / sw - b * xm
    return a, b


class _Profile:
    """chi2 of the line through (θ, 0), minimised over the slope; errors in y and optionally x."""

    def __init__(self, x, y, sy2, sx2, b0):
        self.x, self.y, self.sy2, self.sx2, self.b0 = x, y, sy2, sx2, b0

    def chi2(self, theta):
        u = self.x - theta
        if self.sx2 is None:
            w = 1.0 / self.sy2
            return float((w * self.y**2).sum() - (w * self.y * u).sum() ** 2 / (w * u * u).sum())

        def at(b):
            return float(((self.y - b * u) ** 2 / (self.sy2 + b * b * self.sx2)).sum())

        res = optimize.minimize_scalar(at, bounds=(1e-6 * self.b0, 1e3 * self.b0), method="bounded",
                                       options={"xatol": 1e-12 * self.b0})
        return res.fun


def _profile_bounds(prof, x0, dof, qs, lower_limit):
    """Where chi2(θ) - chi2_min crosses q (times chi2_min/dof if ``dof``) on each side of the minimum."""
    width = max(abs(x0), np.ptp(prof.x)) * 1e-3
    res = optimize.minimize_scalar(prof.chi2, bracket=(x0 - width, x0 + width))
    t_min, c_min = res.x, res.fun
    scale = 1.0 if dof is None else c_min / dof
    L = -np.inf if lower_limit is None else float(lower_limit)
    xtol = 1e-13 * max(abs(t_min), width)
    lower, upper = [], []
    for q in qs:
        def excess(t, level=c_min + q * scale):
            return prof.chi2(t) - level

        bounds = []
        for sign in (1.0, -1.0):  # step outwards until the excess is positive; else unbounded
            inner, bound = t_min, sign * np.inf
            step = width
            if sign < 0 and t_min <= L:  # the minimum lies below the allowed range
                bounds.append(L)
                break
            for _ in range(80):
                t = t_min + sign * step
                if sign < 0 and t <= L:
                    t = L
                if excess(t) > 0:
                    bound = optimize.brentq(excess, min(inner, t), max(inner, t), xtol=xtol, rtol=1e-13)
                    break
                if t == L:
                    bound = L  # the allowed range ends inside the set
                    break
                inner, step = t, 2 * step
            bounds.append(bound)
        empty = bounds[0] < L
        upper.append(np.nan if empty else bounds[0])
        lower.append(np.nan if empty else max(L, bounds[1]))
    return np.array(lower), np.array(upper)


def _bootstrap(x, y, fit, y_err, x_err, absolute, n_boot, seed, levels, lower_limit):
    """Parametric-bootstrap percentile bounds of x0."""
    rng = np.random.default_rng(seed)
    scale = 1.0 if absolute else np.sqrt(fit.chi2 / fit.dof)
    yhat = fit.intercept + fit.slope * x
    if y_err is not None:
        sy = y_err * scale
    else:  # unweighted (scale: the scatter) or x errors only (sy = 0)
        sy = np.full_like(x, 0.0 if absolute else scale)
    Y = yhat + sy * rng.standard_normal((n_boot, x.size))
    if x_err is None:
        a, b = line_fits(x, Y, 1.0 / sy**2)
    else:
        X = x + x_err * scale * rng.standard_normal((n_boot, x.size))
        a, b = np.empty(n_boot), np.empty(n_boot)
        for k in range(n_boot):
            try:
                r = extrapolate_to_zero(X[k], Y[k], y_err=y_err, x_err=x_err, absolute_sigma=True)
                a[k], b[k] = r.intercept, r.slope
            except ExtrapolationError:
                a[k], b[k] = np.nan, 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        x0 = np.where(b > 0, -a / b, np.inf)
    lo = np.quantile(x0, 0.5 * (1 - np.asarray(levels)), method="inverted_cdf")
    hi = np.quantile(x0, 0.5 * (1 + np.asarray(levels)), method="inverted_cdf")
    L = -np.inf if lower_limit is None else lower_limit
    return np.maximum(lo, L), hi


def x0_intervals(x, y, *, y_err=None, x_err=None, x_min=None, x_max=None, absolute_sigma=None,
                 levels=DEFAULT_LEVELS, method="auto", bootstrap=0, seed=0, lower_limit=0.0) -> X0Intervals:
    """Confidence intervals for where a weighted line through (x, y) vanishes.

    Parameters
    ----------
    x, y, y_err, x_err, x_min, x_max, absolute_sigma
        As in :func:`~sedxr.analysis.extrapolate_to_zero` (same point selection and fit).
    levels : sequence of float in (0, 1)
        Nominal confidence levels (default 68.27 % and 95 %).
    method : {"auto", "fieller", "profile"}
        "auto": Fieller's closed form without x errors (exact), the profile likelihood with
        x errors.
    bootstrap : int
        Number of parametric-bootstrap resamples for the check (0: none).
    seed : int
        Seed of the bootstrap.
    lower_limit : float or None
        Physical lower limit of x0 (0: a threshold is positive); None: no limit.

    Raises
    ------
    ValueError, ExtrapolationError
        As :func:`~sedxr.analysis.extrapolate_to_zero`; bad levels, method or bootstrap.
    """
    levels = np.atleast_1d(np.asarray(levels, dtype=float))
    if levels.ndim != 1 or not np.all((levels > 0) & (levels < 1)):
        raise ValueError(f"levels = {levels.tolist()!r} must lie in the open interval (0, 1)")
    if method not in ("auto", "fieller", "profile"):
        raise ValueError(f"method = {method!r}; valid values are 'auto', 'fieller' and 'profile'")
    if not (isinstance(bootstrap, (int, np.integer)) and bootstrap >= 0):
        raise ValueError(f"bootstrap = {bootstrap!r} must be an integer >= 0 (number of resamples)")
    fit = extrapolate_to_zero(x, y, y_err=y_err, x_err=x_err, x_min=x_min, x_max=x_max,
                              absolute_sigma=absolute_sigma)
    absolute = fit.std_method == "error bars"
    nan = np.full(levels.shape, np.nan)
    if not absolute and fit.dof == 0:
        return X0Intervals(levels, nan, nan, nan, nan, "undefined: dof = 0 and no error bars")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ye = None if y_err is None else np.broadcast_to(np.asarray(y_err, dtype=float), x.shape)
    xe = None if x_err is None else np.broadcast_to(np.asarray(x_err, dtype=float), x.shape)
    keep = used_points(x, y, (ye, xe), x_min, x_max)
    x, y = x[keep], y[keep]
    ye = None if ye is None else ye[keep]
    xe = None if xe is None else xe[keep]
    qs = _critical(levels, fit.dof, absolute)
    if method == "auto":
        method = "fieller" if x_err is None else "profile"
    if method == "fieller":
        c = fit.cov
        lower, upper = fieller_bounds(fit.intercept, fit.slope, c[0, 0], c[0, 1], c[1, 1], qs, lower_limit)
        name = "fieller"
    else:
        sy2 = ye**2 if ye is not None else np.full_like(x, 0.0 if xe is not None else 1.0)
        prof = _Profile(x, y, sy2, None if xe is None else xe**2, fit.slope)
        lower, upper = _profile_bounds(prof, fit.x0, None if absolute else fit.dof, qs, lower_limit)
        name = "profile likelihood"
    boot_lo, boot_hi = nan, nan
    if bootstrap:
        boot_lo, boot_hi = _bootstrap(x, y, fit, ye, xe, absolute, bootstrap, seed, levels, lower_limit)
    return X0Intervals(levels, np.asarray(lower), np.asarray(upper), np.asarray(boot_lo), np.asarray(boot_hi), name)


def intervals_along(x: xr.DataArray, y: xr.DataArray, dim: str, *, y_err=None, x_err=None, x_min=None,
                    x_max=None, absolute_sigma=None, levels=DEFAULT_LEVELS, bootstrap=0, seed=0,
                    lower_limit=0.0, on_error="raise") -> xr.Dataset:
    """:func:`x0_intervals` along ``dim``, vectorised over the other dimensions (dask-parallelised).

    Every cell (one value of the other dimensions) is one line fit along ``dim``, with the
    point selection and the fit of :func:`~sedxr.analysis.extrapolate_along`.

    Parameters
    ----------
    x, y : DataArray, dims (dim, ...)
        Paired data, broadcast against each other by dimension name, as in
        :func:`~sedxr.analysis.extrapolate_along` (for sweeps ``x`` is typically the
        coordinate ``M["Theta"]``).  The bounds get the units of ``x`` (its ``units``
        attribute, "1" if none).
    dim : str
        Dimension along which each line is fitted (one chunk if dask-backed); it must be a
        dimension of ``x``, ``y`` and of the errors given.
    y_err, x_err : DataArray, optional
        Standard uncertainties (> 0) of y and x, broadcast like ``x`` and ``y``.  The method
        follows from them: Fieller's interval without ``x_err``, the profile likelihood
        with it (the ``"auto"`` method of :func:`x0_intervals`).
    x_min, x_max : float, optional
        Use only points with ``x_min <= x < x_max`` (as in
        :func:`~sedxr.analysis.extrapolate_to_zero`).
    absolute_sigma : bool, optional
        As in :func:`~sedxr.analysis.extrapolate_to_zero`: True, the covariance from the
        errors alone; False, scaled by chi2/dof.  Default: True when an error is given.
    levels : sequence of float in (0, 1)
        Nominal confidence levels, the new dimension ``level`` (default
        :data:`DEFAULT_LEVELS`, 68.27 % and 95 %).
    bootstrap : int
        Number of parametric-bootstrap resamples per cell for the check bounds (default 0:
        none, and the ``x0_boot_*`` variables are left out).
    seed : int
        Seed of the bootstrap; every cell uses the same seed.
    lower_limit : float or None
        Physical lower limit of x0 that every interval is intersected with (default 0: a
        threshold is positive); None: no limit.
    on_error : {"raise", "nan"}
        Where no threshold can be extrapolated (:class:`~sedxr.analysis.ExtrapolationError`):
        raise (default), or give NaN bounds for that cell.

    Returns
    -------
    xarray.Dataset
        ``x0_lower``, ``x0_upper`` (and, with ``bootstrap``, ``x0_boot_lower``,
        ``x0_boot_upper``) over the other dimensions and ``level``, in the units of ``x``;
        ``upper = inf`` where the set is unbounded above.  The method is in
        ``attrs["interval_method"]``.

    Raises
    ------
    ValueError, ExtrapolationError
        As :func:`x0_intervals` (with ``on_error="raise"``), and for a ``dim`` missing from
        an input or an unknown ``on_error``.

    Examples
    --------
    Two lines along ``Theta`` with error bars of 0.1 on y; the exact lines vanish at 0.01
    and 0.02:

    >>> th = xr.DataArray([0.03, 0.04, 0.05, 0.06], dims="Theta")
    >>> y = xr.concat([100 * (th - 0.01), 100 * (th - 0.02)], dim="series")
    >>> iv = intervals_along(th, y, "Theta", y_err=xr.full_like(y, 0.1))
    >>> iv.x0_lower.dims
    ('series', 'level')
    >>> iv.x0_lower.sel(level=0.95).round(4).values.tolist(), iv.x0_upper.sel(level=0.95).round(4).values.tolist()
    ([0.0065, 0.0174], [0.013, 0.0222])
    """
    inputs, split = line_inputs(x, y, dim, y_err, x_err, on_error)
    levels = np.atleast_1d(np.asarray(levels, dtype=float))

    def one(xv, yv, *errs):
        ye, xe = split(errs)
        try:
            r = x0_intervals(xv, yv, y_err=ye, x_err=xe, x_min=x_min, x_max=x_max, absolute_sigma=absolute_sigma,
                             levels=levels, bootstrap=bootstrap, seed=seed, lower_limit=lower_limit)
        except ExtrapolationError:
            if on_error == "raise":
                raise
            nan = np.full(levels.shape, np.nan)
            return nan, nan, nan, nan
        return r.lower, r.upper, r.boot_lower, r.boot_upper

    results = xr.apply_ufunc(
        one, *inputs,
        input_core_dims=[[dim]] * len(inputs),
        output_core_dims=[["level"]] * 4,
        vectorize=True,
        dask="parallelized",
        output_dtypes=[float] * 4,
        dask_gufunc_kwargs={"output_sizes": {"level": levels.size}},
    )
    xu = x.attrs.get("units", "1")
    names = ["x0_lower", "x0_upper", "x0_boot_lower", "x0_boot_upper"]
    out = xr.Dataset(dict(zip(names, results, strict=True))).assign_coords(
        level=("level", levels, {"units": "1", "long_name": "nominal confidence level"}))
    if not bootstrap:
        out = out.drop_vars(names[2:])
    method = "Fieller" if x_err is None else "profile likelihood"
    for name in map(str, out.data_vars):
        side = "lower" if name.endswith("lower") else "upper"
        how = "parametric bootstrap percentile" if "boot" in name else method
        out[name].attrs = {"units": xu, "long_name": f"{side} confidence bound of x0 ({how})"}
    out.attrs["interval_method"] = (
        f"{method} interval for the x-intercept of the weighted line"
        + (f", intersected with [{lower_limit}, inf)" if lower_limit is not None else "")
        + (f"; check: parametric bootstrap, {bootstrap} resamples, seed {seed}" if bootstrap else ""))
    return out


def add_threshold_intervals(out: xr.Dataset, x, y, dim, *, mask=None, **kwargs) -> xr.Dataset:
    """``out`` with ``theta_rt_lower``/``_upper`` (and bootstrap bounds) from :func:`intervals_along`.

    ``mask``: where False the bounds are NaN (cells without a threshold).
    """
    iv = intervals_along(x, y, dim, **kwargs)
    for name in map(str, iv.data_vars):
        da = iv[name] if mask is None else iv[name].where(mask)
        out[name.replace("x0", "theta_rt")] = da.assign_attrs(
            long_name=iv[name].attrs["long_name"].replace("x0", "the rebound threshold Shields number"), units="1")
    out.attrs["interval_method"] = iv.attrs["interval_method"]
    return out
