"""Regime diagnostics of Pähtz & Durán (2018): bedload or saltation (eq. 18), intermittency (Section 4.3)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..conventions import attrs
from .model import Values

__all__ = ["SALTATION_S", "transport_regime", "is_saltation", "intermittency_regime", "entrainment_ratio"]

SALTATION_S = 0.9
"""S >= 0.9: saltation (insignificant intergranular contacts); S < 0.9: bedload (Section 3.4.1)."""


def is_saltation(S: Values, threshold: float = SALTATION_S) -> Values:
    """True where the transport at threshold is saltation, S = sV_z²/Z >= ``threshold`` (eq. 18).

    Parameters
    ----------
    S : float, array or DataArray, [1]
        Relative contribution of particle hops to the transport-layer thickness, eq. (18)
        (``S`` of :func:`sedxr.rebound_threshold`).
    threshold : float, [1]
        Smallest S of saltation, in (0, 1) (default :data:`SALTATION_S` = 0.9, Section 3.4.1).

    Returns
    -------
    bool, array of bool or DataArray of bool
        ``S >= threshold`` (False for NaN S); a DataArray is named ``is_saltation``.

    Examples
    --------
    >>> is_saltation(0.95), is_saltation(np.array([0.5, 0.95])).tolist()
    (True, [False, True])
    """
    if not 0.0 < threshold < 1.0:
        raise ValueError(f"threshold = {threshold!r} is outside the valid range (0, 1)")
    out = S >= threshold
    if isinstance(out, xr.DataArray):
        out = out.rename("is_saltation")
        out.attrs = {"long_name": f"saltation at threshold (S >= {threshold})", "units": "1"}
    return out


def transport_regime(S: Values, threshold: float = SALTATION_S) -> Values:
    """'saltation' where S >= threshold, else 'bedload' (NaN S gives '').

    Parameters
    ----------
    S : float, array or DataArray, [1]
        Relative contribution of particle hops to the transport-layer thickness, eq. (18).
    threshold : float, [1]
        Smallest S of saltation, in (0, 1) (default :data:`SALTATION_S` = 0.9).

    Returns
    -------
    str, array of str or DataArray of str
        A str for a scalar ``S``; a DataArray (named ``regime``, with the coordinates of
        ``S``) for a DataArray.

    Examples
    --------
    >>> transport_regime(0.95), transport_regime(np.array([0.5, np.nan])).tolist()
    ('saltation', ['bedload', ''])
    """
    salt = np.asarray(is_saltation(S, threshold))
    labels = np.where(salt, "saltation", "bedload")
    labels = np.where(np.isnan(np.asarray(S, dtype=float)), "", labels)
    if isinstance(S, xr.DataArray):
        return xr.DataArray(labels, dims=S.dims, coords=S.coords, name="regime", attrs=attrs("regime"))
    return labels if labels.ndim else str(labels)


def entrainment_ratio(s: Values, *, air_like_above_s: float = 10.0, air: float = 1.5, water: float = 2.0) -> Values:
    """Θ_t^e/Θ_t^r: 1.5 in air-like (s > ``air_like_above_s``) and 2 in water-like conditions.

    Section 4.3 quotes Θ_t^e ≈ 1.5 Θ_t^r for Earth's atmosphere (Carneiro et al. 2015;
    Martin & Kok 2018) and ≈ 2 Θ_t^r in water (González et al. 2017).  The split at
    s = 10 follows the paper's bedload-saltation transition; it is a parameter.

    Parameters
    ----------
    s : float, array or DataArray, [1]
        Density ratio ρ_p/ρ_f (NaN gives the water-like value).
    air_like_above_s : float, [1]
        Density ratio above which conditions count as air-like (default 10).
    air : float, [1]
        Θ_t^e/Θ_t^r in air-like conditions (default 1.5).
    water : float, [1]
        Θ_t^e/Θ_t^r in water-like conditions, ``s <= air_like_above_s`` (default 2).

    Returns
    -------
    ndarray or DataArray, [1]
        The ratio, of the shape of ``s`` (a 0-d array for a scalar ``s``).

    Examples
    --------
    >>> entrainment_ratio(np.array([2.65, 2000.0])).tolist()
    [2.0, 1.5]
    """
    return xr.where(s > air_like_above_s, air, water) if isinstance(s, xr.DataArray) else np.where(  # type: ignore[no-untyped-call]  # xarray.where is not annotated
        np.asarray(s) > air_like_above_s, air, water)


def intermittency_regime(Theta: Values, theta_rt: Values, *, s: Values = None, ratio: Values = None) -> Values:
    """Intermittency regime of Section 4.3 for Shields number ``Theta``.

    1 (I, intermittent individual transport): Θ < Θ_t^r;
    2 (II, intermittent bulk transport): Θ_t^r <= Θ < Θ_t^e;
    3 (III, continuous bulk transport): Θ >= Θ_t^e, with Θ_t^e = ratio Θ_t^r.

    Parameters
    ----------
    Theta, theta_rt : float, array or DataArray, [1]
    s : optional, [1]
        Density ratio used for the default ``ratio`` (:func:`entrainment_ratio`).
    ratio : float or array, optional
        Θ_t^e/Θ_t^r (> 1); required if ``s`` is not given.
    """
    if ratio is None:
        if s is None:
            raise ValueError("intermittency_regime needs s (for the default Θ_t^e/Θ_t^r) or ratio")
        ratio = entrainment_ratio(s)
    if np.any(np.asarray(ratio) <= 1.0):
        raise ValueError(f"ratio = {ratio!r}: Θ_t^e/Θ_t^r must be > 1")
    regime = 1 + (Theta >= theta_rt) * 1 + (Theta >= ratio * theta_rt) * 1
    if isinstance(regime, xr.DataArray):
        regime = regime.rename("intermittency")
        regime.attrs = attrs("intermittency")
    return regime
