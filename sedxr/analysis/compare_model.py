"""Simulated transport-layer properties beside the analytical model (paper Figures 4 and 5).

Pähtz & Durán (2018) validate their model equations against their simulations:

* Figure 4a: ``U_x - V_x`` against ``Im Θ/Θ_t^r`` (Im = Ga sqrt(s + 1/2)) with eq. (7a) at
  ``mu_b = mu_b^o``;
* Figure 4b: ``V_z`` against ``sqrt([mu_b^-2 V_x]_{Θ≈Θ_t^r} V_x)``, slope α (eq. (7b));
* Figure 4c: ``Z`` against ``β mu_b^-1 Θ + s V_z^2`` (eq. (7c)), simulated mu_b and V_z;
* Figure 5a: ``U_x / [sqrt(Θ_t^r) f(Re_zbar, Re_d)]`` against ``Θ/Θ_t^r`` (eq. (7d));
* Figure 5b: ``V_x/sqrt(Θ_t^r)`` against ``U_x/sqrt(Θ_t^r)`` with eq. (7e);
* Figure 5c: the model's Θ_t^r against the simulated one.

:func:`model_comparison` returns all of these as one Dataset; the plots are in
:mod:`sedxr.plot.transport`.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..conventions import PAPER_REFERENCE, attrs
from ..meta import __version__
from ..threshold import kernels
from ..threshold.model import ModelParameters, drag_coefficients, rebound_threshold
from ._common import coord, stamp
from .cessation import threshold_from_load
from .layer import at_reference, ceased_stages, eq7b_scale, transport_layer

__all__ = ["model_comparison"]


def _ufunc(f, *args):
    return xr.apply_ufunc(f, *args, vectorize=True, dask="parallelized", output_dtypes=[float])


def model_comparison(ds: xr.Dataset, *, theta_rt=None, drag="sphere", params: ModelParameters | None = None,
                     dim: str = "Theta", reference=None, z_r=None, **fit_kwargs) -> xr.Dataset:
    """Simulated V_x, V_z, Z, U_x - V_x, mu_b beside eqs (7a)-(7e) at the simulated Θ.

    Parameters
    ----------
    ds : Dataset
        Time-averaged engine output: one run, or a sweep over ``dim`` (and ``s``, ``Ga``); or
        stage averages that already hold the layer quantities ``Vx``, ``Vz``, ``Z``, ``Ux``,
        ``mu_b`` and no profiles (e.g. :func:`sedxr.datasets.load_simulated`), used as they are.
    theta_rt : None, "simulated", "model", float or DataArray, optional
        Θ_t^r used in eqs (7d), (7e) and the abscissae Θ/Θ_t^r: ``"simulated"``
        (:func:`sedxr.analysis.threshold_from_load` on ``ds``, as in the paper),
        ``"model"`` (:func:`sedxr.rebound_threshold`), or given values.  Default:
        simulated when ``ds`` has the dimension ``dim``, else the model.
    drag : str or (float, float)
        Camenen drag law of eqs (7a) and the model threshold; ``"sphere"`` (C_d∞ = 0.5,
        m = 2) as for the paper's simulated spheres (Figures 4, 5).
    params : ModelParameters, optional
        μ_b^o, α, β, γ, Z_Δ, κ (defaults of the paper).
    dim : str
        Shields-number dimension.
    reference : float, optional
        Θ of the run taken as Θ ≈ Θ_t^r in eq. (7b).  Default: the smallest Θ at which
        transport has not ceased (:func:`sedxr.analysis.ceased_stages`, where ``ds`` has the
        stages' ``Q``): a ceased stage's V_x is the creep of a static bed, and eq. (7b) then
        came out 100-300x below the simulated V_z.
    z_r : optional
        Bed surface (default :func:`sedxr.analysis.bed_surface`).
    **fit_kwargs
        Passed to :func:`sedxr.analysis.threshold_from_load` (``n_points``, ``theta_max``, ...).

    Returns
    -------
    Dataset
        Simulated: ``Vx``, ``Vz``, ``Z``, ``Ux``, ``slip`` (= U_x - V_x), ``mu_b``, ``Zc``, ``S``.
        Model at the simulated state: ``slip_model`` (7a, mu_b^o), ``slip_model_mu``
        (7a, simulated mu_b), ``Vz_model`` (7b), ``Z_model`` (7c), ``Ux_model`` (7d),
        ``Vx_model`` (7e).  Abscissae: ``Im_theta`` (Fig. 4a), ``Vz_scale`` (4b),
        ``Theta_ratio`` (5a), ``Ux_scaled``, ``Vx_scaled`` (5b); thresholds ``theta_rt``
        (used) and ``theta_rt_model`` (Fig. 5c).

    Notes
    -----
    Eqs (7a) ``U_x - V_x = [sqrt((1/4)(24/(C_d∞ Ga))^(2/m) + (4 mu_b/(3 C_d∞))^(1/m))
    - (1/2)(24/(C_d∞ Ga))^(1/m)]^m``; (7b) ``V_z = α mu_b^-1 sqrt(V_x|_{Θ_t^r} V_x)``;
    (7c) ``Z = β mu_b^-1 Θ + s V_z^2``; (7d) ``U_x = sqrt(Θ_t^r) f(Re_d (Z + Z_Δ), Re_d)``;
    (7e) ``V_x = (2 sqrt(Θ_t^r)/κ) sqrt(1 - exp(-γ^2 κ^2 (U_x/sqrt(Θ_t^r))^2/4))``.  The
    scalar model functions are those of :mod:`sedxr.threshold.kernels`.
    """
    params = params if params is not None else ModelParameters()
    cd, m = drag_coefficients(drag)
    purpose = "the model comparison (Figures 4, 5)"
    layer_vars = ("Vx", "Vz", "Z", "Ux", "mu_b")
    if "rho" not in ds.variables and all(n in ds.variables for n in layer_vars):
        if z_r is not None:
            raise ValueError("z_r applies to profiles; this Dataset holds layer averages (Vx, Vz, Z, Ux, mu_b)")
        lay = ds[[n for n in (*layer_vars, "Zc", "S") if n in ds.variables]]
    else:
        lay = transport_layer(ds, z_r=z_r)
    s = coord(ds, "s", purpose)
    ga = coord(ds, "Ga", purpose)
    theta = coord(ds, "Theta", purpose)
    vx, vz, z, ux, mub = lay["Vx"], lay["Vz"], lay["Z"], lay["Ux"], lay["mu_b"]

    th_model = rebound_threshold(s, ga, drag=drag, params=params)["theta_rt"]
    if theta_rt is None:
        theta_rt = "simulated" if dim in ds.dims else "model"
    if fit_kwargs and not (isinstance(theta_rt, str) and theta_rt == "simulated"):
        raise ValueError(f"fit arguments {sorted(fit_kwargs)} apply only to theta_rt='simulated' "
                         f"(this call uses theta_rt={theta_rt!r})")
    if isinstance(theta_rt, str):
        if theta_rt == "simulated":
            fit = threshold_from_load(ds, dim, **fit_kwargs)
            th, how = fit["theta_rt"], f"simulated ({fit.attrs['method']}; {fit.attrs['point_selection']})"
        elif theta_rt == "model":
            th, how = th_model, f"analytical model, drag {drag!r}"
        else:
            raise ValueError(f"theta_rt={theta_rt!r}; valid: None, 'simulated', 'model', a number or a DataArray")
    else:
        th = theta_rt if isinstance(theta_rt, xr.DataArray) else xr.DataArray(float(theta_rt))
        how = "given"
    th = th.reset_coords(drop=True) if isinstance(th, xr.DataArray) else th
    sq = np.sqrt(th)

    def v(name, da, long_name):
        return stamp(da, name, units="1", long_name=long_name)

    U = "in units of sqrt((s-1) g d)"
    out = {
        "Vx": vx, "Vz": vz, "Z": z, "Ux": ux, "mu_b": mub, **{k: lay[k] for k in ("Zc", "S") if k in lay},
        "slip": v("slip", ux - vx, f"simulated fluid-particle velocity difference U_x - V_x, {U}"),
        "slip_model": v("slip_model", _ufunc(kernels.camenen_slip_velocity, ga, params.mu_b0, cd, m),
                        f"U_x - V_x of eq. (7a) with mu_b = mu_b^o = {params.mu_b0}, {U}"),
        "slip_model_mu": v("slip_model_mu", _ufunc(kernels.camenen_slip_velocity, ga, mub, cd, m),
                           f"U_x - V_x of eq. (7a) with the simulated mu_b, {U}"),
    }
    ref_q = vx / mub**2
    if reference is None and "Q" in ds.variables and dim in ds["Q"].dims:
        ref_q = ref_q.where(~ceased_stages(ds, dim))
    vz_scale = eq7b_scale(at_reference(ref_q, dim, reference), vx)
    out["Vz_scale"] = v("Vz_scale", vz_scale, "sqrt([mu_b^-2 V_x]_(Theta ~ Theta_t^r) V_x), abscissa of Fig. 4b")
    out["Vz_model"] = v("Vz_model", params.alpha * vz_scale, f"V_z of eq. (7b), alpha = {params.alpha}, {U}")
    out["Z_model"] = v("Z_model", params.beta * theta / mub + s * vz**2,
                       f"Z of eq. (7c) with the simulated mu_b and V_z, beta = {params.beta}, in units of d")
    re_d = ga * sq
    f = _ufunc(kernels.law_of_the_wall, re_d * (z + params.Z_Delta), re_d, params.kappa)
    out["Ux_model"] = v("Ux_model", sq * f, f"U_x of eq. (7d) with the simulated Z, {U}")
    g = _ufunc(kernels.rebound_velocity_ratio, ux / sq, params.gamma, params.kappa)
    out["Vx_model"] = v("Vx_model", sq * g, f"V_x of eq. (7e) at the simulated U_x, {U}")
    out["Im_theta"] = v("Im_theta", ga * np.sqrt(s + 0.5) * theta / th,
                        "impact number Im = Ga sqrt(s + 0.5) times Theta/Theta_t^r, abscissa of Fig. 4a")
    out["Theta_ratio"] = v("Theta_ratio", theta / th, "Theta/Theta_t^r, abscissa of Fig. 5a")
    out["Ux_scaled"] = v("Ux_scaled", ux / sq, "U_x/sqrt(Theta_t^r), abscissa of Fig. 5b")
    out["Vx_scaled"] = v("Vx_scaled", vx / sq, "V_x/sqrt(Theta_t^r), ordinate of Fig. 5b")
    out["theta_rt"] = th.assign_attrs(attrs("theta_rt") | {"comment": how})
    out["theta_rt_model"] = th_model.reset_coords(drop=True).assign_attrs(
        attrs("theta_rt") | {"comment": f"analytical model (eqs 7a-7f), drag {drag!r}"})
    res = xr.Dataset(out)
    res.attrs = {
        "title": "simulated transport-layer properties beside the analytical model (Figures 4, 5)",
        "drag_law": drag if isinstance(drag, str) else f"({cd}, {m})",
        "theta_rt_source": how,
        "references": PAPER_REFERENCE,
        "history": f"sedxr {__version__} analysis.model_comparison",
    }
    for k, val in params.__dict__.items():
        res.attrs[f"param_{k}"] = val
    return res
