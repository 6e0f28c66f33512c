"""``ds.sed`` / ``da.sed``: thin forwarding to :mod:`sedxr.analysis` (registered on import).

Every method calls the free function of the same name with the wrapped object first; the
functions are the documented source of truth (equations, units and dims), and each method
carries its function's signature (less the first parameter) and docstring, so that Jupyter's
``ds.sed.Z?`` and the API reference show them.  The accessors keep no state.

>>> import sedxr.accessor  # doctest: +SKIP
>>> steady = ds.sed.time_average(steady="M")                  # doctest: +SKIP
>>> steady.sed.mu_b(), steady.sed.Z(), steady.sed.Vx()        # doctest: +SKIP
>>> sweep.sed.threshold_from_load(dim="Theta", n_points=4)    # doctest: +SKIP
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import xarray as xr

from . import analysis as _a

__all__ = ["SedDatasetAccessor", "SedDataArrayAccessor"]


def _forward(func: Callable[..., Any]) -> Callable[..., Any]:
    """A method calling ``func(self._obj, ...)`` with ``func``'s signature and docstring."""

    def method(self: _SedBase, *args: Any, **kwargs: Any) -> Any:
        return func(self._obj, *args, **kwargs)

    sig = inspect.signature(func)
    this = inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)
    method.__signature__ = sig.replace(parameters=[this, *list(sig.parameters.values())[1:]])  # type: ignore[attr-defined]
    method.__name__ = method.__qualname__ = func.__name__
    method.__module__ = func.__module__  # its examples run (as doctests) where the function lives
    method.__doc__ = (f"Method form of :func:`sedxr.analysis.{func.__name__}` (the object is its first "
                      f"argument).\n\n{inspect.getdoc(func) or ''}")
    return method


class _SedBase:
    """Shared base: holds the wrapped Dataset or DataArray and the methods valid for both."""

    def __init__(self, obj: xr.Dataset | xr.DataArray) -> None:
        self._obj = obj

    time_average = _forward(_a.time_average)
    steady_state_start = _forward(_a.steady_state_start)
    steady_drift = _forward(_a.steady_drift)
    threshold_from_load = _forward(_a.threshold_from_load)


_DATASET_METHODS = (
    "bed_surface", "production_rate", "layer_average", "M_r", "Q_r", "transport_rate", "flux_weighted_velocity",
    "load", "friction_profile", "mu_b", "mu_bar", "zbar", "Z", "Zc", "S", "Vx", "Vz", "Ux", "updown_averages",
    "alpha_ratio", "transport_layer", "velocity_distribution", "mass_balance", "momentum_balance", "to_physical",
    "model_comparison", "particle_stress", "dense_bed_top", "ceased_stages", "collapsed_stages")
_DATAARRAY_METHODS = ("layer_integral", "value_at")


@xr.register_dataset_accessor("sed")
class SedDatasetAccessor(_SedBase):
    """``ds.sed``: transport-layer analysis of engine output (Pähtz & Durán 2018)."""


@xr.register_dataarray_accessor("sed")
class SedDataArrayAccessor(_SedBase):
    """``da.sed``: the analysis functions that take one profile or series."""


for _cls, _names in ((SedDatasetAccessor, _DATASET_METHODS), (SedDataArrayAccessor, _DATAARRAY_METHODS)):
    for _name in _names:
        setattr(_cls, _name, _forward(getattr(_a, _name)))
