"""Closed-form limits of the rebound-threshold model, Pähtz & Durán (2018) Sections 3.4.2-3.4.5.

Each function takes scalars, arrays or DataArrays and the same
:class:`~sedxr.threshold.model.ModelParameters` as the full model, so the limits
can be compared with :func:`~sedxr.rebound_threshold` in their regimes.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .model import Drag, ModelParameters, Values, drag_coefficients

__all__ = [
    "viscous_saltation_threshold",
    "viscous_saltation_thickness",
    "minimum_threshold",
    "rough_saltation_threshold",
    "rough_saltation_thickness",
    "reynolds_zbar_smooth",
]


def _p(params: ModelParameters | None, mu_b: Values) -> tuple[ModelParameters, Values]:
    params = ModelParameters() if params is None else params
    return params, (params.mu_b0 if mu_b is None else mu_b)


def viscous_saltation_threshold(s: Values, Ga: Values, *, mu_b: Values = None,
                                params: ModelParameters | None = None) -> Values:
    """Viscous saltation, eq. (19): Θ_t^r ≈ 18 μ_b (1-γ)/(α² γ²) (sqrt(s) Ga)^-2.

    Parameters
    ----------
    s : float, array or DataArray, [1]
        Density ratio ρ_p/ρ_f (> 1).
    Ga : float, array or DataArray, [1]
        Galileo number sqrt((s-1) g d³)/ν (> 0).
    mu_b : float, array or DataArray, optional, [1]
        Bed friction coefficient μ_b; default ``params.mu_b0`` (0.63, cohesionless), or
        :func:`~sedxr.threshold.bed_friction` with cohesion (eq. (7f)).
    params : ModelParameters, optional
        Model parameters (default ``ModelParameters()``, the paper's); α and γ are used
        (and μ_b^o unless ``mu_b`` is given).

    Returns
    -------
    float, array or DataArray, [1]
        The threshold Shields number of the limit, broadcast over the inputs.

    Examples
    --------
    >>> round(float(viscous_saltation_threshold(2000.0, 0.1)), 4)
    5.8885
    """
    p, mu_b = _p(params, mu_b)
    return 18.0 * mu_b * (1.0 - p.gamma) / (p.alpha**2 * p.gamma**2) / (np.sqrt(s) * Ga) ** 2


def viscous_saltation_thickness(s: Values, Ga: Values, *, params: ModelParameters | None = None) -> Values:
    """Transport-layer thickness in viscous saltation, eq. (20): Z ≈ α²γ²/(324 (1-γ)²) (sqrt(s) Ga)².

    Parameters
    ----------
    s : float, array or DataArray, [1]
        Density ratio ρ_p/ρ_f (> 1).
    Ga : float, array or DataArray, [1]
        Galileo number sqrt((s-1) g d³)/ν (> 0).
    params : ModelParameters, optional
        Model parameters (default ``ModelParameters()``, the paper's); α and γ are used.

    Returns
    -------
    float, array or DataArray, [1]
        Z = (zbar - z_r)/d of the limit, broadcast over the inputs.

    Examples
    --------
    >>> round(float(viscous_saltation_thickness(2000.0, 0.1)), 5)
    0.0283
    """
    p, _ = _p(params, None)
    return p.alpha**2 * p.gamma**2 / (324.0 * (1.0 - p.gamma) ** 2) * (np.sqrt(s) * Ga) ** 2


def minimum_threshold(s: Values, *, mu_b: Values = None, params: ModelParameters | None = None) -> Values:
    """Estimate of min over Ga of Θ_t^r (smooth turbulent saltation), eq. (21).

    Θ_t^r ≳ sqrt(μ_b³ κ² / (72 α²)) / sqrt(s).

    Parameters
    ----------
    s : float, array or DataArray, [1]
        Density ratio ρ_p/ρ_f (> 1).
    mu_b : float, array or DataArray, optional, [1]
        Bed friction coefficient μ_b; default ``params.mu_b0`` (0.63, cohesionless), or
        :func:`~sedxr.threshold.bed_friction` with cohesion (eq. (7f)).
    params : ModelParameters, optional
        Model parameters (default ``ModelParameters()``, the paper's); α and κ are used
        (and μ_b^o unless ``mu_b`` is given).

    Returns
    -------
    float, array or DataArray, [1]
        The estimate of the minimum Shields number, broadcast over the inputs.

    Examples
    --------
    >>> round(float(minimum_threshold(2000.0)), 6)
    0.002928
    """
    p, mu_b = _p(params, mu_b)
    return np.sqrt(mu_b**3 * p.kappa**2 / (72.0 * p.alpha**2)) / np.sqrt(s)


def _solve_y_plus_2lny(c: Values) -> Values:
    """Solve y + 2 ln y = c for y > 0 (the left side increases strictly; Newton from y = max(c, 1)).

    A DataArray ``c`` stays one (numpy's ufuncs keep its labels); anything else becomes float64.
    """
    if not isinstance(c, xr.DataArray):
        c = np.asarray(c, dtype=np.float64)
    y = np.maximum(c, 1.0)
    for _ in range(100):
        step = (y + 2.0 * np.log(y) - c) / (1.0 + 2.0 / y)
        y = np.maximum(y - step, 0.5 * y)
        if np.all(np.abs(step) <= 1e-15 * y):
            break
    return y


def rough_saltation_threshold(s: Values, *, mu_b: Values = None, drag: Drag = "natural",
                              params: ModelParameters | None = None) -> Values:
    """Aerodynamically rough turbulent saltation, eq. (22), solved exactly.

    Θ = 4 κ² μ_b / (3 C_d∞ [ln(120 κ^-2 α² μ_b^-2 s Θ)]²).  With y the logarithm,
    y + 2 ln y = ln(120 α² s K / (κ² μ_b²)), K = 4 κ² μ_b/(3 C_d∞), and Θ = K/y².

    Parameters
    ----------
    s : float, array or DataArray, [1]
        Density ratio ρ_p/ρ_f (> 1).
    mu_b : float, array or DataArray, optional, [1]
        Bed friction coefficient μ_b; default ``params.mu_b0`` (0.63, cohesionless), or
        :func:`~sedxr.threshold.bed_friction` with cohesion (eq. (7f)).
    drag : {"natural", "sphere"} or (Cd_inf, m)
        Camenen drag law (default natural grains); only C_d∞ enters (natural 1, sphere 0.5).
    params : ModelParameters, optional
        Model parameters (default ``ModelParameters()``, the paper's); α and κ are used
        (and μ_b^o unless ``mu_b`` is given).

    Returns
    -------
    float, array or DataArray, [1]
        The threshold Shields number of the limit, broadcast over the inputs: a DataArray if
        ``s`` or ``mu_b`` is one, else a numpy float or ndarray.

    Examples
    --------
    >>> round(float(rough_saltation_threshold(2000.0)), 6)
    0.003619
    """
    p, mu_b = _p(params, mu_b)
    Cd, _ = drag_coefficients(drag)
    K = 4.0 * p.kappa**2 * mu_b / (3.0 * Cd)
    y = _solve_y_plus_2lny(np.log(120.0 * p.alpha**2 * s * K / (p.kappa**2 * mu_b**2)))
    return K / y**2


def rough_saltation_thickness(s: Values, *, mu_b: Values = None, drag: Drag = "natural",
                              params: ModelParameters | None = None) -> Values:
    """Transport-layer thickness in rough turbulent saltation, eq. (23), solved exactly.

    Z = 16 α² s/(3 C_d∞ μ_b [ln(30 Z)]²); with y = ln(30 Z): y + 2 ln y = ln(30 L),
    L = 16 α² s/(3 C_d∞ μ_b), and Z = L/y².

    Parameters
    ----------
    s : float, array or DataArray, [1]
        Density ratio ρ_p/ρ_f (> 1).
    mu_b : float, array or DataArray, optional, [1]
        Bed friction coefficient μ_b; default ``params.mu_b0`` (0.63, cohesionless), or
        :func:`~sedxr.threshold.bed_friction` with cohesion (eq. (7f)).
    drag : {"natural", "sphere"} or (Cd_inf, m)
        Camenen drag law (default natural grains); only C_d∞ enters (natural 1, sphere 0.5).
    params : ModelParameters, optional
        Model parameters (default ``ModelParameters()``, the paper's); α is used
        (and μ_b^o unless ``mu_b`` is given).

    Returns
    -------
    float, array or DataArray, [1]
        Z = (zbar - z_r)/d of the limit, broadcast over the inputs: a DataArray if ``s`` or
        ``mu_b`` is one, else a numpy float or ndarray.

    Examples
    --------
    >>> round(float(rough_saltation_thickness(2000.0)), 3)
    14.772
    """
    p, mu_b = _p(params, mu_b)
    Cd, _ = drag_coefficients(drag)
    L = 16.0 * p.alpha**2 * s / (3.0 * Cd * mu_b)
    y = _solve_y_plus_2lny(np.log(30.0 * L))
    return L / y**2


def reynolds_zbar_smooth(s: Values, Ga: Values, *, theta: Values = None, mu_b: Values = None,
                         params: ModelParameters | None = None) -> Values:
    """Transport-layer Reynolds number in smooth turbulent saltation, eq. (24).

    Re_zbar ≈ 4 α² s Θ^(3/2) Ga / (μ_b² κ²); with Θ from eq. (21) (default) it is
    ∝ μ_b^(1/4) s^(1/4) Ga, the number that locates the minimum of Θ_t^r over Ga.

    Parameters
    ----------
    s : float, array or DataArray, [1]
        Density ratio ρ_p/ρ_f (> 1).
    Ga : float, array or DataArray, [1]
        Galileo number sqrt((s-1) g d³)/ν (> 0).
    theta : float, array or DataArray, optional, [1]
        Shields number Θ; default the estimate of eq. (21), :func:`minimum_threshold`.
    mu_b : float, array or DataArray, optional, [1]
        Bed friction coefficient μ_b; default ``params.mu_b0`` (0.63, cohesionless), or
        :func:`~sedxr.threshold.bed_friction` with cohesion (eq. (7f)).
    params : ModelParameters, optional
        Model parameters (default ``ModelParameters()``, the paper's); α and κ are used
        (and μ_b^o unless ``mu_b`` is given).

    Returns
    -------
    float, array or DataArray, [1]
        Re_zbar, broadcast over the inputs.

    Examples
    --------
    >>> round(float(reynolds_zbar_smooth(2000.0, 10.0)), 4)
    6.4678
    """
    p, mu_b = _p(params, mu_b)
    theta = minimum_threshold(s, mu_b=mu_b, params=p) if theta is None else theta
    return 4.0 * p.alpha**2 * s * theta**1.5 * Ga / (mu_b**2 * p.kappa**2)
