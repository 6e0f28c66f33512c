"""Shared helpers of the analysis layer: variable look-up with clear errors, unit factors,
the z grid (bin edges), attribute stamping and dask chunking.

Engine output is in the code units of :mod:`sedxr.dem` (length d, density rho_p,
acceleration g~ = (1 - 1/s) g, velocity sqrt(g~ d), stress rho_p g~ d); the analysis layer
returns the paper's dimensionless quantities (velocities in sqrt((s - 1) g d)).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..conventions import attrs

__all__ = ["MissingVariableError", "velocity_factor"]

ENGINE = "sedxr.dem.run"

_PROFILE = (f"a profile that {ENGINE} samples on the z grid of every run (grid top: the scene's "
            "sample_height; spacing: Params.dz)")
_SOURCES = {
    "rho": _PROFILE, "phi": _PROFILE,
    "rho_ax": _PROFILE + "; it holds the fluid and gravity (non-contact) accelerations",
    "rho_az": _PROFILE + "; it holds the fluid and gravity (non-contact) accelerations",
    "Pt_zx": _PROFILE, "Pt_zz": _PROFILE,
    "Pc_zx": (f"the contact stress profile of {ENGINE}; it is non-zero only for scenes with "
              "contacts switched on (Scene(..., contacts=True), the default of dem.sediment_bed)"),
    "Pc_zz": (f"the contact stress profile of {ENGINE}; it is non-zero only for scenes with "
              "contacts switched on (Scene(..., contacts=True), the default of dem.sediment_bed)"),
    "ux": (f"the fluid velocity profile of {ENGINE}; it is non-zero only with the fluid column "
           "switched on (dem.sediment_bed(..., fluid=True), the default)"),
    "Q": f"a time series of {ENGINE} (transport rate of all free grains)",
    "M": f"a time series of {ENGINE} (transport load Q/vbar_x^q)",
    "vq": f"a time series of {ENGINE} (flux-weighted velocity vbar_x^q)",
    "kinetic_energy": f"a time series of {ENGINE}",
    "vx_pdf": (f"the near-bed v_x histogram of {ENGINE} (options hist_edges=, and hist_band= "
               "for the heights counted)"),
    "vx_count": (f"the near-bed v_x histogram of {ENGINE} (options hist_edges=, and hist_band= "
                 "for the heights counted)"),
    "s": "a scalar coordinate of every run of sedxr.dem.run (a dimension of a combined sweep)",
    "Ga": "a scalar coordinate of every run of sedxr.dem.run (a dimension of a combined sweep)",
    "Theta": "a scalar coordinate of every run of sedxr.dem.run (a dimension of a combined sweep)",
    "z": "the height coordinate of the profiles of sedxr.dem.run",
}
for _m in ("vx", "vz", "vxvx", "vzvz", "vxvz"):
    for _suf in ("", "_up", "_down"):
        _SOURCES[f"rho_{_m}{_suf}"] = _PROFILE + (
            "; the _up/_down split counts ascending (v_z > 0) and descending grains" if _suf else "")
for _suf in ("_up", "_down"):
    _SOURCES[f"rho{_suf}"] = _PROFILE + "; the _up/_down split counts ascending (v_z > 0) and descending grains"


class MissingVariableError(ValueError):
    """A variable that an analysis function needs is not in the Dataset.

    The message names the variable, the function that needs it and the engine option
    that produces it.
    """


def require(ds, name: str, purpose: str) -> xr.DataArray:
    """``ds[name]``, or a :class:`MissingVariableError` naming ``name`` and its source."""
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"{purpose} needs an xarray.Dataset of engine output, got {type(ds).__name__}")
    if name in ds.variables:
        return ds[name]
    source = _SOURCES.get(name, "not an engine variable; compute it first or pass it explicitly")
    have = sorted(map(str, ds.data_vars))
    raise MissingVariableError(
        f"{purpose} needs the variable {name!r}, which this Dataset lacks. {name!r} is {source}. "
        f"Variables present: {have}")


def velocity_factor(ds) -> xr.DataArray:
    """Factor from code velocity sqrt(g~ d) to the paper's sqrt((s - 1) g d): 1/sqrt(s).

    Taken from the coordinate ``s`` (not from ``attrs["velocity_to_paper_units"]``, which a
    combined sweep cannot keep per run).  For a dry scene (s = inf) it is 1, as in the engine.

    Parameters
    ----------
    ds : Dataset
        Engine output (:func:`sedxr.dem.run`, or a combined sweep) with the density ratio
        ``s`` [1] as a coordinate or variable; a :class:`MissingVariableError` names it when
        it is absent.

    Returns
    -------
    DataArray, dims of ``s``, [1]
        Multiply a velocity in code units sqrt(g~ d) by it to get sqrt((s - 1) g d).

    Examples
    --------
    >>> ds = xr.Dataset(coords={"s": [4.0, np.inf]})
    >>> velocity_factor(ds).values.tolist()
    [0.5, 1.0]
    """
    s = require(ds, "s", "the conversion to the paper's velocity unit sqrt((s-1) g d)")
    s = s.reset_coords(drop=True) if s.name not in s.dims else s
    return xr.where(np.isfinite(s), 1.0 / np.sqrt(s), 1.0)


def coord(ds, name: str, purpose: str) -> xr.DataArray:
    """A coordinate (or variable) as a plain DataArray without its own scalar coordinates."""
    da = require(ds, name, purpose)
    return da.reset_coords(drop=True) if name not in da.dims else da


def edges(z: xr.DataArray | np.ndarray) -> np.ndarray:
    """Bin edges of the profile grid from its bin centres (midpoints; half a spacing at the ends).

    For the engine's uniform grid (bins ``[k dz, (k + 1) dz)`` with centres ``(k + 1/2) dz``)
    these are the exact bin edges.
    """
    zc = np.asarray(z, dtype=float)
    if zc.ndim != 1 or zc.size < 3:
        raise ValueError(f"the z coordinate must be 1-D with at least 3 points, got shape {zc.shape}")
    if not np.all(np.diff(zc) > 0):
        raise ValueError("the z coordinate must increase strictly")
    mid = 0.5 * (zc[1:] + zc[:-1])
    return np.concatenate([[zc[0] - (mid[0] - zc[0])], mid, [zc[-1] + (zc[-1] - mid[-1])]])


def single_chunk(obj, dim: str):
    """Rechunk a dask-backed object to one chunk along ``dim`` (core dimension of a ufunc)."""
    if obj.chunks and dim in obj.dims:
        return obj.chunk({dim: -1})
    return obj


def is_dask(obj) -> bool:
    return obj.chunks is not None if isinstance(obj, xr.DataArray) else bool(obj.chunks)


def stamp(da: xr.DataArray, name: str, *, long_name: str | None = None, units: str | None = None,
          **extra) -> xr.DataArray:
    """Rename ``da`` to ``name`` and set units and long_name (from the tables unless given)."""
    try:
        at = attrs(name)
    except KeyError:
        at = {}
    if long_name is not None:
        at["long_name"] = long_name
    if units is not None:
        at["units"] = units
    if "units" not in at or "long_name" not in at:
        raise ValueError(f"no units/long_name known for output {name!r}")
    at.update(extra)
    out = da.copy(deep=False).rename(name)  # a new Variable: never touch the input's attributes
    out.attrs = at
    return out
