"""Refit of the model parameters μ_b^o, α, β, γ and Z_Δ to simulated stage averages.

Pähtz & Durán (2018), Section 3.2: the five parameters were "obtained from adjusting
equations (7a)-(7e) to the cohesionless transport simulations" (Figures 4, 5, S2, S3).
Each relation is fitted to the data the paper shows it against:

* μ_b^o: the bed friction coefficient μ_b = μ(z_r) of every stage (Figure S2: "relatively
  constant"; the model uses "μ_b^o = 0.63, close to the simulation mean"); least squares for
  a constant, i.e. the mean.
* α, eq. (7b): ``V_z = α sqrt([μ_b^-2 V_x]_{Θ≈Θ_t^r} V_x)`` (Figure 4b, simulated μ_b),
  every stage; the reference stage of a series is its smallest fitted Θ.
* β, eq. (7c): ``Z - s V_z^2 = β μ_b^-1 Θ`` (Figure 4c, simulated μ_b and V_z), every stage.
* Z_Δ, eq. (7d): ``U_x = sqrt(Θ_t^r) f[Re_d (Z + Z_Δ), Re_d]``, ``Re_d = Ga sqrt(Θ_t^r)``
  (Figure 5a), stages near the threshold, with the simulated Θ_t^r.
* γ, eq. (7e): ``V_x = (2 sqrt(Θ_t^r)/κ) sqrt(1 - exp[-γ^2 κ^2 (U_x/sqrt(Θ_t^r))^2/4])``
  (Figure 5b), stages near the threshold, with the simulated Θ_t^r.

Eq. (7a) has no free parameter once μ_b is known (it is tested, not fitted: Figure 4a).

By default (``residuals="figure"``) each relation's residual is taken in the coordinates of the
paper's figure of it: V_z itself (Figure 4b), V_x/sqrt(Θ_t^r) (Figure 5b), U_x relative to the
model (Figure 5a plots their ratio), and Z relative to itself, since Z spans decades across s
and Ga (0.2 d in viscous bedload, 13 d in aeolian saltation), so that its figure needs log axes.
With plain absolute residuals the largest Z set β, where in saltation Z - s V_z^2 is the small
difference of two large numbers (Θ/μ_b ~ 0.01 there): on the campaign's 195 stages absolute
least squares gave β = 0.59 ± 0.91, figure residuals 0.965 ± 0.036 (docs/dem_model.md).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from scipy import optimize

from ..conventions import PAPER_REFERENCE
from ..meta import __version__
from ..threshold import kernels
from ..threshold.model import ModelParameters, rebound_threshold
from ._common import require
from .layer import eq7b_scale

__all__ = ["REFIT_PARAMETERS", "refit_parameters", "own_parameter_thresholds"]

REFIT_PARAMETERS = ("mu_b0", "alpha", "beta", "gamma", "Z_Delta")
"""The fitted parameters, in the order of the result's ``param`` dimension."""

_RELATION = {
    "mu_b0": "mu_b = mu_b^o (Figure S2): least-squares constant (the mean) over every stage",
    "alpha": "eq. (7b) V_z = alpha sqrt([mu_b^-2 V_x]_ref V_x), line through 0, every stage (Figure 4b)",
    "beta": "eq. (7c) Z - s V_z^2 = beta Theta/mu_b, line through 0, every stage (Figure 4c)",
    "gamma": "eq. (7e) V_x(U_x; gamma) with the simulated Theta_t^r, near-threshold stages (Figure 5b)",
    "Z_Delta": "eq. (7d) U_x(Z; Z_Delta) with the simulated Theta_t^r, near-threshold stages (Figure 5a)",
}
_BOUNDS = {"gamma": (1e-6, 1.0 - 1e-9), "Z_Delta": (-5.0, 20.0)}
RESIDUALS = ("figure", "relative", "absolute")


def _flat(da: xr.DataArray, mask: xr.DataArray) -> np.ndarray:
    return np.asarray(da.broadcast_like(mask).where(mask).values, dtype=float).ravel()[np.asarray(mask.values).ravel()]


def _linear_through_origin(x, y, scale):
    """y = p x, residuals divided by ``scale``: estimate, standard error (residual-scaled), rms
    of the scaled residual."""
    xs, ys = x / scale, y / scale
    sxx = float(np.sum(xs * xs))
    p = float(np.sum(xs * ys)) / sxx
    r = ys - p * xs
    dof = max(x.size - 1, 1)
    return p, float(np.sqrt(np.sum(r * r) / dof / sxx)), float(np.sqrt(np.mean(r * r)))


def _constant(y):
    r = y - y.mean()
    dof = max(y.size - 1, 1)
    return float(y.mean()), float(np.sqrt(np.sum(r * r) / dof / y.size)), float(np.sqrt(np.mean(r * r)))


def _nonlinear(model, y, scale, p0, bounds):
    """One-parameter least squares of (model - y)/scale; SE from the Jacobian, scaled by the
    residual variance."""
    res = optimize.least_squares(lambda p: (model(p[0]) - y) / scale, [p0], bounds=([bounds[0]], [bounds[1]]),
                                 x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    if not res.success:
        raise RuntimeError(f"the least-squares fit did not converge: {res.message}")
    J = res.jac
    dof = max(y.size - 1, 1)
    s2 = float(np.sum(res.fun**2)) / dof
    jtj = float((J.T @ J)[0, 0])
    se = float(np.sqrt(s2 / jtj)) if jtj > 0 else np.inf
    return float(res.x[0]), se, float(np.sqrt(np.mean(res.fun**2)))


def refit_parameters(ds: xr.Dataset, *, theta_rt=None, stages=None, near_threshold=None, dim: str = "Theta",
                     theta=None, kappa: float = 0.4, residuals: str = "figure") -> xr.Dataset:
    """Least-squares fits of μ_b^o, α, β, γ and Z_Δ to simulated stage averages.

    Parameters
    ----------
    ds : Dataset
        Stage averages over ``dim`` (and any other dims, e.g. ``s``, ``Ga`` or ``series``) with
        the transport-layer quantities ``mu_b``, ``Vx``, ``Vz``, ``Ux``, ``Z`` (in the paper's
        units: velocities in sqrt((s-1) g d), Z in d; :func:`sedxr.analysis.transport_layer`,
        or :func:`sedxr.datasets.load_simulated`) and ``s``, ``Ga``.
    theta_rt : DataArray or float, optional
        Simulated Θ_t^r of each series, for eqs (7d), (7e); default the variable ``theta_rt``.
    stages : DataArray of bool, optional
        Stages that enter every fit (default: those with all five quantities finite and
        ``theta_rt`` finite; pass e.g. ``ds.used == 1``, the stages of the threshold fit).
    near_threshold : DataArray of bool, optional
        Stages near the threshold, for eqs (7d), (7e) (default: ``stages``).
    dim : str
        The stage dimension (default ``"Theta"``, whose coordinate is the stages' Shields
        number).
    theta : DataArray, optional
        Shields number of each stage, for a ``dim`` that indexes stages without being Θ (e.g.
        series of different Θ concatenated by stage number); default the coordinate ``dim``.
        Must be positive at every fitted stage.
    kappa : float
        von Kármán constant of eqs (7d), (7e) (0.4, as the paper; not fitted).
    residuals : {"figure", "relative", "absolute"}
        ``"figure"`` (default): each residual in the coordinates of the paper's figure of its
        relation (V_z; Z relative; U_x relative; V_x/sqrt(Θ_t^r)); ``"relative"``: every
        residual divided by its ordinate (V_z, Z, U_x, V_x); ``"absolute"``: plain least
        squares of the ordinate.

    Returns
    -------
    Dataset
        ``value``, ``std_error``, ``paper_value`` (the paper's, Section 3.2),
        ``n_points``, ``rms_residual`` (of the fitted relation, in the residuals' coordinates)
        over
        ``param`` = (mu_b0, alpha, beta, gamma, Z_Delta), and ``covariance`` over
        (``param``, ``param_2``), the format :mod:`sedxr.threshold.bands` takes.
        ``attrs["relation_<param>"]`` says what was fitted to which stages.

    Raises
    ------
    ValueError
        Missing variables, or fewer than 2 stages for a fit.

    Notes
    -----
    Each relation is a least-squares fit of its own ordinate (V_z, Z - sV_z^2, U_x, V_x; μ_b
    for μ_b^o, whose fit is the mean in every case), in the coordinates chosen by
    ``residuals``, with no other weights as the stage averages carry no errors of their own; the
    standard errors are scaled by the residual variance (the scatter about the relation, so
    model error is counted as noise).  The relations are fitted separately, as the paper's
    figures do, so the covariance is diagonal: correlations between parameters of different
    relations (they share the stages) are not estimated.  γ and Z_Δ are found by bounded
    one-parameter least squares (scipy ``least_squares``), their errors from the Jacobian.
    The saltation stages' μ_b (their bed surface is ill-defined: μ_b from 0.06 to 1.47) enter
    unless ``stages`` leaves them out.

    Examples
    --------
    >>> from sedxr.datasets import load_dataset
    >>> bed = load_dataset("simulated_thresholds").sel(s=[1.1, 2.65], Ga=[20.0])
    >>> fit = refit_parameters(bed, stages=bed.used == 1)
    >>> round(float(fit.value.sel(param="mu_b0")), 3), int(fit.n_points.sel(param="mu_b0"))
    (0.781, 8)
    """
    purpose = "the refit of the model parameters (Section 3.2)"
    if residuals not in RESIDUALS:
        raise ValueError(f"residuals={residuals!r} is invalid: valid values are {RESIDUALS}")
    mub, vx, vz, ux, z = (require(ds, n, purpose) for n in ("mu_b", "Vx", "Vz", "Ux", "Z"))
    s = require(ds, "s", purpose)
    ga = require(ds, "Ga", purpose)
    if dim not in mub.dims:
        raise ValueError(f"dim={dim!r} is not a dimension of mu_b (dims {mub.dims})")
    theta = ds[dim] if theta is None else theta
    if theta_rt is None:
        theta_rt = require(ds, "theta_rt", purpose + " (the simulated Theta_t^r of eqs (7d), (7e))")
    theta_rt = xr.DataArray(theta_rt) if not isinstance(theta_rt, xr.DataArray) else theta_rt
    finite = (mub.notnull() & vx.notnull() & vz.notnull() & ux.notnull() & z.notnull() & (mub > 0)
              & theta_rt.notnull() & (theta_rt > 0))
    stages = finite if stages is None else (finite & stages.astype(bool))
    near = stages if near_threshold is None else (stages & near_threshold.astype(bool))
    stages, near = stages.transpose(*mub.dims), near.transpose(*mub.dims)
    for name, mask in (("stages", stages), ("near_threshold", near)):
        if int(mask.sum()) < 2:
            raise ValueError(f"{name}: {int(mask.sum())} usable stages; a fit needs at least 2")
    bad = stages & ~(theta > 0)
    if bool(bad.any()):
        raise ValueError(f"theta: the Shields numbers of the fitted stages must be > 0; got "
                         f"{float(theta.where(bad).min())} on {dim!r} (pass theta= when {dim!r} indexes "
                         f"stages rather than being their Shields number)")

    def pts(da, mask=stages):
        return _flat(da, mask)

    # the reference stage of eq. (7b): the smallest fitted Theta of each series
    ref_theta = theta.where(stages).min(dim)
    ref = (vx / mub**2).where(stages & (theta == ref_theta)).max(dim)
    # the divisor of each relation's residuals: 1 (absolute), its ordinate (relative), or its
    # figure's scale (``figure``: relative for Z and U_x, sqrt(Theta_t^r) for V_x, 1 for V_z)
    figure = {"alpha": None, "beta": z, "Z_Delta": ux, "gamma": np.sqrt(theta_rt)}

    def scale(name, ordinate, mask=stages):
        if residuals == "absolute" or (residuals == "figure" and figure[name] is None):
            return 1.0
        by = ordinate if residuals == "relative" else figure[name]
        return np.abs(pts(by, mask))

    fits = {
        "mu_b0": _constant(pts(mub)),
        "alpha": _linear_through_origin(pts(eq7b_scale(ref, vx)), pts(vz), scale("alpha", vz)),
        "beta": _linear_through_origin(pts(theta / mub), pts(z - s * vz**2), scale("beta", z)),
    }
    sq = np.sqrt(pts(theta_rt, near))
    red = pts(ga, near) * sq
    zn, uxn, vxn = pts(z, near), pts(ux, near), pts(vx, near)
    wall = np.vectorize(kernels.law_of_the_wall, otypes=[float])
    ratio = np.vectorize(kernels.rebound_velocity_ratio, otypes=[float])
    fits["Z_Delta"] = _nonlinear(lambda zd: sq * wall(red * (zn + zd), red, kappa), uxn, scale("Z_Delta", ux, near),
                                 ModelParameters().Z_Delta, _BOUNDS["Z_Delta"])
    fits["gamma"] = _nonlinear(lambda g: sq * ratio(uxn / sq, g, kappa), vxn, scale("gamma", vx, near),
                               ModelParameters().gamma, _BOUNDS["gamma"])
    names = list(REFIT_PARAMETERS)
    value = np.array([fits[n][0] for n in names])
    std = np.array([fits[n][1] for n in names])
    counts = [int(stages.sum())] * 3 + [int(near.sum())] * 2  # in the order of REFIT_PARAMETERS
    paper = ModelParameters()
    out = xr.Dataset(
        {"value": ("param", value, {"units": "1", "long_name": "refitted parameter value"}),
         "std_error": ("param", std, {"units": "1", "long_name": "standard error of the refitted value "
                                                          "(residual-scaled least squares)"}),
         "paper_value": ("param", np.array([getattr(paper, n) for n in names]),
                         {"units": "1", "long_name": "value of Pahtz & Duran (2018), Section 3.2"}),
         "n_points": ("param", np.array(counts), {"units": "1", "long_name": "stages in the fit"}),
         "rms_residual": ("param", np.array([fits[n][2] for n in names]),
                          {"units": "1", "long_name": f"rms residual of the fitted relation ({residuals} residuals)"}),
         "covariance": (("param", "param_2"), np.diag(std**2),
                        {"units": "1", "long_name": "covariance of the refitted parameters (separate fits: diagonal)"}),
         },
        coords={"param": names, "param_2": names},
    )
    out["param"].attrs = {"long_name": "model parameter", "units": "1"}
    out["param_2"].attrs = {"long_name": "model parameter", "units": "1"}
    out.attrs = {f"relation_{n}": _RELATION[n] for n in names}
    out.attrs.update({
        "method": f"least squares of each relation separately, {residuals} residuals "
                  "(paper Section 3.2, Figures 4, 5, S2)",
        "kappa": float(kappa),
        "source": ds.attrs.get("title", "simulated stage averages") + f"; {int(stages.sum())} stages",
        "references": PAPER_REFERENCE,
        "history": f"sedxr {__version__} analysis.refit_parameters",
    })
    return out


def _model_threshold(s, Ga, drag, values) -> float:
    """The model's Θ_t^r with ``values`` (NaN where they lie outside the model's range)."""
    try:
        params = ModelParameters(**values)
    except ValueError:
        return float("nan")
    return float(rebound_threshold(s, Ga, drag=drag, params=params).theta_rt)


def own_parameter_thresholds(ds: xr.Dataset, *, theta_rt=None, stages=None, near_factor: float = 1.5,
                             drag: str = "sphere", dim: str = "Theta", theta=None) -> xr.Dataset:
    """The model solved with one series' own parameters: which difference makes its miss?

    The five parameters are refitted (:func:`refit_parameters`) to the stages of one
    cessation series alone, eqs (7d), (7e) on its stages below ``near_factor`` Θ_t^r (on all
    its fitted stages where fewer than two lie there).  The model is then solved at the
    series' (s, Ga) with the paper's parameters, with one own parameter at a time (the others
    the paper's) and with all five own.  If the all-own threshold matches the simulated one,
    the model's equations hold for the series and a miss with the paper's parameters is a
    difference of parameter values; a one-at-a-time threshold that matches names it.

    Parameters
    ----------
    ds : Dataset
        One series' stage averages over ``dim``: ``mu_b``, ``Vx``, ``Vz``, ``Ux``, ``Z``
        (:func:`sedxr.analysis.model_comparison` gives them) and scalar ``s``, ``Ga``.
    theta_rt : float, optional
        The series' simulated Θ_t^r (default the variable ``theta_rt``), > 0.
    stages : DataArray of bool, optional
        The stages that entered the threshold fit (e.g. ``threshold_from_load(ds).used``);
        default every stage with the five quantities finite.
    near_factor : float
        Stages below ``near_factor`` Θ_t^r are "near the threshold" for eqs (7d), (7e) (1.5).
    drag : {"sphere", "natural"}
        Drag law of the model (the engine's grains are spheres).
    dim, theta
        As :func:`refit_parameters`.

    Returns
    -------
    Dataset
        ``value`` (``param``): the own parameters; ``theta_rt``: the simulated threshold;
        ``theta_rt_paper``: the model with the paper's parameters; ``theta_rt_one``
        (``param``): with that one parameter the series' own; ``theta_rt_own``: with all five
        own.  A model threshold is NaN where an own value lies outside the model's range
        (e.g. a negative Z_Δ).  ``n_near``: stages used for (7d), (7e).

    Examples
    --------
    >>> from sedxr.analysis import model_comparison, threshold_from_load
    >>> from sedxr.datasets import load_simulated
    >>> c = load_simulated("simulated_campaign").sel(s=10.0, Ga=1.0).dropna("Theta", subset=["M"])
    >>> fit = threshold_from_load(c)
    >>> lay = model_comparison(c, theta_rt="model")[["mu_b", "Vx", "Vz", "Ux", "Z"]]
    >>> own = own_parameter_thresholds(lay.assign(s=10.0, Ga=1.0), theta_rt=float(fit.theta_rt),
    ...                                stages=fit.used.reindex_like(lay.Theta, fill_value=False))
    >>> print(f"{float(own.theta_rt / own.theta_rt_paper):.2f} {float(own.theta_rt / own.theta_rt_own):.2f}")
    1.06 0.91
    """
    purpose = "own_parameter_thresholds"
    s, ga = (float(require(ds, n, purpose)) for n in ("s", "Ga"))
    theta_rt = float(require(ds, "theta_rt", purpose) if theta_rt is None else theta_rt)
    if not (np.isfinite(theta_rt) and theta_rt > 0):
        raise ValueError(f"theta_rt={theta_rt!r} is invalid: valid range is (0, inf) (the simulated threshold)")
    if not (np.isfinite(near_factor) and near_factor > 1):
        raise ValueError(f"near_factor={near_factor!r} is invalid: valid range is (1, inf)")
    th = ds[dim] if theta is None else theta
    used = np.isfinite(sum(require(ds, n, purpose) for n in ("mu_b", "Vx", "Vz", "Ux", "Z")))
    used = used if stages is None else used & stages.astype(bool)
    near = used & (th < near_factor * theta_rt)
    fit = refit_parameters(ds, theta_rt=theta_rt, stages=used, near_threshold=near if int(near.sum()) >= 2 else used,
                           dim=dim, theta=theta)
    own = {p: float(fit.value.sel(param=p)) for p in REFIT_PARAMETERS}
    one = [_model_threshold(s, ga, drag, {p: own[p]}) for p in REFIT_PARAMETERS]
    out = xr.Dataset(
        {"value": fit.value,
         "theta_rt": ((), theta_rt, {"long_name": "simulated cessation threshold", "units": "1"}),
         "theta_rt_paper": ((), _model_threshold(s, ga, drag, {}),
                            {"long_name": "model threshold, the paper's parameters", "units": "1"}),
         "theta_rt_one": ("param", np.array(one),
                          {"long_name": "model threshold, this parameter the series' own", "units": "1"}),
         "theta_rt_own": ((), _model_threshold(s, ga, drag, own),
                          {"long_name": "model threshold, all five parameters the series' own", "units": "1"}),
         "n_near": ((), int(near.sum()), {"long_name": "near-threshold stages (below near_factor theta_rt)"}),
         },
        coords={"param": list(REFIT_PARAMETERS), "s": s, "Ga": ga},
    )
    out.attrs = {"method": "refit_parameters on one series, then the model (eqs (7a)-(7f)) solved with the "
                           "own parameters one at a time and all together",
                 "drag": drag, "near_factor": float(near_factor), "references": PAPER_REFERENCE,
                 "history": f"sedxr {__version__} analysis.own_parameter_thresholds"}
    return out
