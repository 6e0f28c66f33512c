"""The rebound threshold of the named environment presets (:data:`sedxr.environment.PRESETS`)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import xarray as xr

from ..environment import PRESETS, Environment
from .model import Values, rebound_threshold

__all__ = ["preset_thresholds"]


def preset_thresholds(d: Values = (100e-6, 250e-6, 1e-3), presets: Iterable[str] | None = None,
                      **model_kwargs: Any) -> xr.Dataset:
    """Rebound thresholds of named presets for grain sizes ``d`` [m]: dims (environment, d).

    Parameters
    ----------
    d : float or array_like, [m]
        Grain diameters (default 100 µm, 250 µm and 1 mm), the dimension ``d``.
    presets : iterable of str, optional
        Names of :data:`sedxr.environment.PRESETS`, the dimension ``environment`` in this
        order (default: all of them).
    **model_kwargs
        Passed to :func:`sedxr.rebound_threshold` (``drag``, ``c_coh``, ``params``,
        ``xtol``, ...); s, Ga and the cohesion number C come from each
        preset's :class:`~sedxr.Environment` (C with quartz σ and E).

    Returns
    -------
    xarray.Dataset
        The model Dataset with ``u_star_t`` [m s-1] and ``tau_t`` [Pa] on (environment, d);
        ``rho_p``, ``rho_f``, ``nu``, ``g`` and ``s`` per environment; the sources of each
        preset's values in ``attrs["environment_sources"]``.

    Examples
    --------
    >>> ds = preset_thresholds(d=[200e-6], presets=["earth_air", "mars"])
    >>> ds.u_star_t.round(3).values.tolist()
    [[0.121], [0.261]]
    """
    names = list(PRESETS) if presets is None else list(presets)
    parts = [rebound_threshold(Environment.preset(n, d=np.asarray(d, dtype=float)), **model_kwargs)
             for n in names]
    per_env = ("rho_p", "rho_f", "nu", "g")
    parts = [p.drop_vars(per_env).assign({k: p[k] for k in per_env}) for p in parts]
    ds = xr.concat(parts, dim=xr.DataArray(names, dims="environment", name="environment"),
                   coords="different", compat="equals", combine_attrs="drop_conflicts")
    ds["environment"].attrs = {"long_name": "environment preset", "units": "1"}
    for name, var in ds.variables.items():  # a medium's standard name (air_density) only where all share it
        if any(p[name].attrs.get("standard_name") != var.attrs.get("standard_name") for p in parts if name in p):
            var.attrs.pop("standard_name", None)
    ds.attrs["environment_sources"] = " | ".join(
        f"{n}: " + "; ".join(f"{k}: {v}" for k, v in PRESETS[n].sources.items()) for n in names)
    return ds
