"""Transport-layer quantities of Pähtz & Durán (2018) from sampled DEM profiles.

The paper's Section 2.2 defines, from the coarse-grained profiles (eqs (2), (3)),

* the bed surface z_r: the height where the production rate P_zz d<v_x>/dz of the
  cross-correlation fluctuation energy is maximal (Section 2.2.3);
* the transport-layer average (eq. (6)) ``Abar = (1/M_r) int_{z_r}^inf rho <A> dz`` with the
  transport load ``M_r = int_{z_r}^inf rho dz`` and ``Q_r = int_{z_r}^inf rho <v_x> dz``;

and Section 3.2 the dimensionless layer properties ``U_x = ubar_x/sqrt((s-1) g d)``,
``V_x = vbar_x/sqrt((s-1) g d)``, ``V_z = sqrt(mean v_z^2)/sqrt((s-1) g d)``,
``Z = (zbar - z_r)/d``, ``mu_b = mu(z_r)`` with ``mu = -P_zx/P_zz``,
``Z_c = mean(P^c_zz/rho)/(g~ d)`` (eq. (11)) and ``S = (Z - Z_c)/Z`` (eq. (18)).

Inputs are engine Datasets (:func:`sedxr.dem.run`: dims ``z`` and optionally ``time``; a
combined sweep adds ``s``, ``Ga``, ``Theta``) in code units (velocity sqrt(g~ d), stress
rho_p g~ d, g~ = (1 - 1/s) g).  Every function is vectorised over all dimensions other
than ``z`` (plain xarray operations, or :func:`xarray.apply_ufunc` with
``dask="parallelized"``), so dask-backed input stays lazy.  Velocities come back in the
paper's unit sqrt((s - 1) g d) = sqrt(s) sqrt(g~ d).

Numerics on the profile grid
----------------------------
The engine's profiles are bin averages over ``[k dz, (k + 1) dz)``.  Integrals over whole
bins are therefore exact sums; only the bin cut by z_r needs a reconstruction, for which a
linear profile with the bin's average and the centred slope is used (exact for profiles
linear within a bin, error O(dz^3 A'') per integral).  Point values at z_r (mu_b) are linear
interpolations between bin centres.  z_r itself is refined below the grid step by the vertex
of the parabola through the discrete maximum and its two neighbours.
"""

from __future__ import annotations

import warnings
from collections.abc import Hashable

import numpy as np
import xarray as xr

from ..meta import SedxrWarning
from ._common import coord, edges, is_dask, require, single_chunk, stamp, velocity_factor

__all__ = [
    "bed_surface", "production_rate", "layer_integral", "value_at", "layer_average",
    "M_r", "Q_r", "transport_rate", "flux_weighted_velocity", "load", "ceased_stages", "friction_profile",
    "mu_b", "mu_bar", "zbar", "Z", "Zc", "S", "Vx", "Vz", "Ux", "updown_averages", "alpha_ratio",
    "transport_layer", "velocity_distribution", "cumulative_from_top", "at_reference", "particle_stress",
    "dense_bed_top", "grid_top_share", "GRID_TOP_SHARE_MAX",
]

Z_DIM = "z"
_KINETIC = ("Pt_zx", "Pt_zz")
_CONTACT = ("Pc_zx", "Pc_zz")


# --------------------------------------------------------------------------- grid helpers
def _bin_geometry(z: xr.DataArray):
    """Lower edge, upper edge and centre of every bin, as DataArrays on ``z``."""
    e = edges(z.values)
    lo = xr.DataArray(e[:-1], dims=Z_DIM, coords={Z_DIM: z.values})
    hi = xr.DataArray(e[1:], dims=Z_DIM, coords={Z_DIM: z.values})
    return lo, hi, 0.5 * (lo + hi)


def _zgrid(obj, purpose: str) -> xr.DataArray:
    if Z_DIM not in obj.dims:
        raise ValueError(f"{purpose} needs profiles on the dimension {Z_DIM!r}; got dims {tuple(obj.dims)}")
    return obj[Z_DIM]


def layer_integral(profile: xr.DataArray, z_r=None) -> xr.DataArray:
    """Integral of a bin-averaged profile from ``z_r`` to the top of the grid.

    Parameters
    ----------
    profile : DataArray, dims (z, ...)
        Bin averages on the engine's grid (any units; the result has those units times d).
    z_r : DataArray or float, optional, [d]
        Lower limit, broadcast against ``profile`` by dimension name (NaN gives NaN).
        None integrates over the whole grid.

    Returns
    -------
    DataArray, dims (...)
        ``int_{z_r}^top profile dz``.

    Notes
    -----
    Whole bins above z_r contribute ``A_k dz_k`` (exact for bin averages).  The bin cut by
    z_r contributes ``int_{z_r}^{e_{k+1}} [A_k + A'_k (z - c_k)] dz`` with the centred slope
    ``A'_k``, which reproduces the bin average and is exact for a profile linear within the
    bin.  This is the integral of paper eq. (6) and of ``M_r``, ``Q_r`` (Section 2.2.4).

    Examples
    --------
    >>> z = xr.DataArray(np.arange(0.025, 5, 0.05), dims="z")
    >>> rho = xr.DataArray(np.ones(100), dims="z", coords={"z": z})
    >>> round(float(layer_integral(rho, 2.0)), 12)
    3.0
    """
    z = _zgrid(profile, "layer_integral")
    profile = single_chunk(profile, Z_DIM)  # the centred slope needs neighbours
    lo, hi, c = _bin_geometry(z)
    if z_r is None:
        return (profile * (hi - lo)).sum(Z_DIM, skipna=False)
    zr = z_r if isinstance(z_r, xr.DataArray) else xr.DataArray(float(z_r))
    a = lo.where(lo > zr, zr)          # max(lo, z_r) (NaN z_r handled at the end)
    a = a.where(a < hi, hi)            # min(., hi)
    # a slope undefined next to a gap falls back to the bin average alone; bins below z_r
    # contribute exactly nothing (even where the profile is undefined there)
    slope = profile.differentiate(Z_DIM).fillna(0.0)
    term = profile * (hi - a) + slope * ((hi - c) ** 2 - (a - c) ** 2) / 2.0
    return term.where(hi > a, 0.0).sum(Z_DIM, skipna=False).where(zr.notnull())


def cumulative_from_top(profile: xr.DataArray) -> xr.DataArray:
    """Bin average of ``int_z^top profile dz'`` over each bin (midpoint rule for bin averages).

    ``sum_{j > k} A_j dz_j + A_k dz_k / 2``: exact when ``profile`` is constant within bins.
    """
    z = _zgrid(profile, "the cumulative integral")
    profile = single_chunk(profile, Z_DIM)
    lo, hi, _ = _bin_geometry(z)
    w = profile * (hi - lo)
    rev = w.isel({Z_DIM: slice(None, None, -1)}).cumsum(Z_DIM).isel({Z_DIM: slice(None, None, -1)})
    return rev - 0.5 * w


def value_at(profile: xr.DataArray, z0) -> xr.DataArray:
    """Linear interpolation of a profile between bin centres at the height ``z0``.

    Parameters
    ----------
    profile : DataArray, dims (z, ...)
    z0 : DataArray or float, [d]
        Broadcast by dimension name; NaN or outside the centres gives NaN.

    Returns
    -------
    DataArray, dims (...)

    Notes
    -----
    Hat-function weights ``w_k = max(0, 1 - |z_k - z0|/h)`` with the spacing ``h`` on the side
    of ``z0``: plain xarray arithmetic, so dask input stays lazy.

    Examples
    --------
    >>> p = xr.DataArray([1.0, 3.0, 4.0], dims="z", coords={"z": [0.5, 1.5, 2.5]})
    >>> float(value_at(p, 1.0)), float(value_at(p, 2.25)), float(value_at(p, 3.0))
    (2.0, 3.75, nan)
    """
    z = _zgrid(profile, "value_at")
    zc = xr.DataArray(z.values, dims=Z_DIM, coords={Z_DIM: z.values})
    dzl = zc.diff(Z_DIM, label="upper").reindex({Z_DIM: z.values})
    dzr = zc.diff(Z_DIM, label="lower").reindex({Z_DIM: z.values})
    dzl = dzl.fillna(float(dzr[0]))
    dzr = dzr.fillna(float(dzl[-1]))
    x0 = z0 if isinstance(z0, xr.DataArray) else xr.DataArray(float(z0))
    w = xr.where(x0 <= zc, 1.0 - (zc - x0) / dzl, 1.0 - (x0 - zc) / dzr).clip(0.0, 1.0)
    val = (profile.where(w > 0, 0.0) * w).sum(Z_DIM)
    inside = (x0 >= float(z[0])) & (x0 <= float(z[-1]))
    return val.where(inside)


# --------------------------------------------------------------------------- stresses
STRESS_METHODS = ("auto", "balance", "direct")


def particle_stress(ds: xr.Dataset, comp: str, *, stress: str = "auto") -> xr.DataArray:
    """Particle stress ``P_zi`` on ``z``, sampled directly or from the momentum balance.

    Parameters
    ----------
    ds : Dataset
        Engine output: ``Pt_zi`` and ``Pc_zi`` for ``"direct"``, ``rho_ai`` for ``"balance"``.
    comp : {"zx", "zz"}
        The component.
    stress : {"auto", "balance", "direct"}
        ``"direct"``: ``P^t_zi + P^c_zi`` as sampled (paper eqs. (3a)-(3c)).
        ``"balance"``: ``-int_z^top rho <a_i> dz'``, the steady momentum balance (eq. (5))
        integrated from the top of the grid, where the stress vanishes.  The paper computes
        the direct stresses and states that the two are equivalent.  ``"auto"`` (default):
        ``"balance"`` where ``rho_ax``/``rho_az`` are present, else ``"direct"``.

    Returns
    -------
    DataArray, dims (z, ...), [rho_p g~ d]

    Notes
    -----
    Why the balance by default: both estimators agree in bedload (s = 2.65, Ga = 20, Θ = 0.1,
    100 d, 200 t: mu at z_r 0.773 direct, 0.774 balance; within 1.5 % over z_r +- 1 d).  In
    saltation near threshold (s = 2000, Ga = 10, 1181 d, about ten grains in flight) the
    direct stresses come from a few rare collisions and fast grains: mu(z_r) ranged
    0.15-1.64 over the 16 stages of two seeds and jumped by 0.6 within 0.5 d, while the
    balance, an integral of the smooth drag and weight profiles, gave 0.42-0.67 and varies
    by < 0.1 per 0.5 d.  The balance assumes steady state; in a decaying stage it misses the
    rate of change of the layer's momentum (2-3 % of the drag in the 1181 d stages).

    Examples
    --------
    >>> z = np.array([0.5, 1.5, 2.5])
    >>> ds = xr.Dataset({"rho_az": ("z", [-1.0, -1.0, -1.0])}, coords={"z": z})
    >>> particle_stress(ds, "zz").values.tolist()       # weight of the grains above
    [2.5, 1.5, 0.5]
    """
    if comp not in ("zx", "zz"):
        raise ValueError(f"comp={comp!r} is invalid: valid values are 'zx', 'zz'")
    out = _total_stress(ds, comp, f"the particle stress P_{comp} (stress={stress!r})", stress)
    return stamp(out, f"P_{comp}", units="1", long_name=f"particle stress P_{comp}, in units of rho_p g~ d")


def _total_stress(ds, comp: str, purpose: str, stress: str = "auto") -> xr.DataArray:
    """``P_zi`` by the method ``stress`` (see :func:`particle_stress`)."""
    if stress not in STRESS_METHODS:
        raise ValueError(f"stress={stress!r} is invalid: valid values are {', '.join(map(repr, STRESS_METHODS))}")
    acc = f"rho_a{comp[1]}"
    if stress == "balance" or (stress == "auto" and acc in ds.variables):
        return -cumulative_from_top(require(ds, acc, purpose))
    return require(ds, f"Pt_{comp}", purpose) + require(ds, f"Pc_{comp}", purpose)


def _mean_vx(ds, purpose):
    rho = require(ds, "rho", purpose)
    mvx = require(ds, "rho_vx", purpose)
    return mvx / rho.where(rho > 0)


def _box(da: xr.DataArray, width: float | None) -> xr.DataArray:
    """Running mean over ``width`` (in d) along z, centred; None or a width below 2 bins: unchanged."""
    if width is None:
        return da
    if not width > 0:
        raise ValueError(f"smooth={width!r} must be a positive width in units of d (or None)")
    dz = float(np.diff(da[Z_DIM].values).mean())
    n = int(round(width / dz))
    if n < 2:
        return da
    n += 1 - n % 2  # odd, so that the window is centred on each bin
    return da.rolling({Z_DIM: n}, center=True, min_periods=1).mean()


def production_rate(ds: xr.Dataset, *, smooth: float | None = None,
                    rho_min: float = 1e-3, stress: str = "auto") -> xr.DataArray:
    """Production rate ``P_zz d<v_x>/dz`` whose maximum defines the bed surface.

    Parameters
    ----------
    ds : Dataset
        Engine output with ``Pt_zz``, ``Pc_zz``, ``rho``, ``rho_vx`` on ``z``.
    smooth : float, optional, [d]
        Width of a centred running mean applied to ``rho``, ``rho_vx`` and ``P_zz`` before
        ``<v_x> = rho<v_x>/rho`` is formed (mass-weighted smoothing).  None (default): the
        profiles as sampled.  Small or short runs of a layered bed leave bins without grain
        centres between the layers, where ``<v_x>`` is undefined; a width of about one grain
        diameter bridges them.
    rho_min : float, optional, [rho_p]
        ``<v_x>`` is taken as undefined where the (smoothed) density is below ``rho_min``
        (default 1e-3, a solid volume fraction of 0.1 %): a bin that a grain centre visited
        only a few times in the whole average has a random ``<v_x>``, and its difference
        quotient times the large ``P_zz`` deep in the bed (next to the glued layer) could
        otherwise win the maximum.  Bed surfaces have rho ~ 0.1-0.5.
    stress : {"auto", "balance", "direct"}
        How ``P_zz`` is obtained (:func:`particle_stress`).

    Returns
    -------
    DataArray, dims (z, ...), [rho_p g~^(3/2) d^(1/2)]
        NaN where ``rho < rho_min`` (``<v_x>`` undefined there).

    Notes
    -----
    Paper Section 2.2.3: z_r is where the production rate of the cross-correlation
    fluctuation energy density ``-rho <(v_x - <v_x>) v_z>``, ``P_zz d<v_x>/dz``, is maximal.
    ``d<v_x>/dz`` is the second-order centred difference (one-sided at the ends).
    """
    purpose = "the production rate P_zz d<v_x>/dz (bed surface, paper Section 2.2.3)"
    pzz = _box(single_chunk(_total_stress(ds, "zz", purpose, stress), Z_DIM), smooth)
    rho = _box(single_chunk(require(ds, "rho", purpose), Z_DIM), smooth)
    mvx = _box(single_chunk(require(ds, "rho_vx", purpose), Z_DIM), smooth)
    if not (np.isfinite(rho_min) and rho_min >= 0.0):
        raise ValueError(f"rho_min = {rho_min!r} must be in [0, inf) (a density in units of rho_p)")
    vx = single_chunk(mvx / rho.where(rho > rho_min), Z_DIM)
    out = pzz * vx.differentiate(Z_DIM)
    return stamp(out, "production_rate", units="1",
                 long_name="production rate P_zz d<v_x>/dz, in units of rho_p g~^(3/2) d^(1/2)")


def _refined_argmax(f, z, lo, hi, refine):
    """Height of the maximum of ``f`` along the last axis, refined by a 3-point parabola."""
    f = np.asarray(f, dtype=float)
    z = np.asarray(z, dtype=float)
    inside = (z >= np.asarray(lo, dtype=float)[..., None]) & (z <= np.asarray(hi, dtype=float)[..., None])
    g = np.where(inside & np.isfinite(f), f, -np.inf)
    j = np.argmax(g, axis=-1)
    gj = np.take_along_axis(g, j[..., None], axis=-1)[..., 0]
    zr = z[j]
    if refine:
        n = z.size
        jm = np.clip(j - 1, 0, n - 1)
        jp = np.clip(j + 1, 0, n - 1)
        ym = np.take_along_axis(g, jm[..., None], axis=-1)[..., 0]
        yp = np.take_along_axis(g, jp[..., None], axis=-1)[..., 0]
        ok = (j > 0) & (j < n - 1) & np.isfinite(ym) & np.isfinite(yp)
        h0 = np.where(ok, z[jm] - zr, -1.0)
        h2 = np.where(ok, z[jp] - zr, 1.0)
        y1 = np.where(ok, gj, 0.0)
        d0 = (np.where(ok, ym, 0.0) - y1) / h0
        d2 = (np.where(ok, yp, 0.0) - y1) / h2
        a = (d2 - d0) / (h2 - h0)
        b = d2 - a * h2
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(ok & (a < 0), -b / (2.0 * a), 0.0)
        zr = zr + t
    return np.where(np.isfinite(gj), zr, np.nan)


def dense_bed_top(ds: xr.Dataset, *, fraction: float = 0.5, smooth: float = 1.0) -> xr.DataArray:
    """Top of the dense bed: the highest height where the density is ``fraction`` of its maximum.

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` on ``z``.
    fraction : float, optional
        In (0, 1] (default 0.5).
    smooth : float, optional, [d]
        Running-mean width applied to ``rho`` first (default 1 d: the grain layers of an
        ordered bed would otherwise leave near-empty bins between them).

    Returns
    -------
    DataArray ``z_dense``, dims (...), [d]

    Examples
    --------
    >>> z = np.arange(0.025, 10, 0.05)
    >>> ds = xr.Dataset({"rho": ("z", np.where(z < 6.0, 0.57, 0.01))}, coords={"z": z})
    >>> round(float(dense_bed_top(ds, smooth=0.1)), 3)
    5.975
    """
    if not (0.0 < fraction <= 1.0):
        raise ValueError(f"fraction = {fraction!r} is outside the valid range (0, 1]")
    rho = _box(single_chunk(require(ds, "rho", "the top of the dense bed"), Z_DIM), smooth)
    zc = rho[Z_DIM]
    return stamp(zc.where(rho >= fraction * rho.max(Z_DIM)).max(Z_DIM), "z_dense", units="1",
                 long_name=f"top of the dense bed (density >= {fraction:g} x its maximum), in units of d")


def bed_surface(ds: xr.Dataset, *, refine: bool = True, z_min: float | str | None = "auto",
                z_max: float | None = None, smooth: float | None = 0.5,
                rho_min: float = 1e-3, stress: str = "auto") -> xr.DataArray:
    """Bed surface elevation z_r: the height of maximal ``P_zz d<v_x>/dz``.

    Parameters
    ----------
    ds : Dataset
        Engine output (time-averaged or per window) with ``Pt_zz``, ``Pc_zz``, ``rho``,
        ``rho_vx`` on ``z``.
    refine : bool, optional
        Refine the discrete maximum by the vertex of the parabola through it and its two
        neighbours, so that z_r is not quantised to the sampling step (default True).
    z_min, z_max : float, optional, [d]
        Search only heights in ``[z_min, z_max]``.  ``z_min="auto"`` (default): from 1 d
        below the top of the dense bed (:func:`dense_bed_top`) up.  Without a floor a stage
        whose transport has ceased can put z_r deep in the bed, where the large P_zz times
        the gradient of the creep wins: z_r = 1.94 d (above the glued row, mu_b = 0.001) for
        a surface at 11.3 d (s = 2000, Ga = 10, 1181 d, Θ = 0.0058, seed 1).  None: no floor.
    smooth : float or None, optional, [d]
        Running-mean width for :func:`production_rate` (default 0.5 d, 10 bins of the
        engine's grid): it bridges the nearly empty bins between the grain layers of a
        weakly mobile bed, where a single grain visit gives ``<v_x>`` a spike that would
        otherwise win the maximum, and shifts a smooth peak by far less than a bin.  On the
        saltation runs (s = 2000, about one grain in flight) 0.25 d left the noise of
        ``<v_x>`` in the dilute layer competing with the surface peak (z_r = 11.5-12.4 d for
        a surface at 8.8 d); 0.5 d gives 8.75-9.44 d.  None: the profiles as sampled.
    rho_min : float, optional, [rho_p]
        Density below which ``<v_x>`` is undefined (:func:`production_rate`).
    stress : {"auto", "balance", "direct"}
        How ``P_zz`` is obtained (:func:`particle_stress`).

    Returns
    -------
    DataArray ``z_r``, dims (...), [d]
        NaN where the production rate is nowhere finite.

    Notes
    -----
    Paper Section 2.2.3 (Pähtz & Durán 2017): z_r is the effective location of the
    energetic particle-bed rebounds.  The parabola vertex lies within half a grid step of
    the discrete maximum; for a smooth peak its error is O(dz^2) relative to the peak width.
    On the engine's s = 2.65, Ga = 20 runs near threshold (L = 100 d) widths from 0.1 d to
    0.5 d give z_r within 0.08 d and mu_b within 0.01 of each other.

    Examples
    --------
    >>> steady = time_average(ds, steady="M")      # doctest: +SKIP
    >>> bed_surface(steady, smooth=1.0)            # doctest: +SKIP
    """
    f = single_chunk(production_rate(ds, smooth=smooth, rho_min=rho_min, stress=stress), Z_DIM)
    z = f[Z_DIM]
    if isinstance(z_min, str):
        if z_min != "auto":
            raise ValueError(f"z_min={z_min!r} is invalid: valid values are 'auto', None or a height in d")
        lo = dense_bed_top(ds) - 1.0
    else:
        lo = xr.DataArray(-np.inf if z_min is None else float(z_min))
    hi = xr.DataArray(np.inf if z_max is None else float(z_max))
    out = xr.apply_ufunc(
        _refined_argmax, f, z, lo, hi, kwargs={"refine": bool(refine)},
        input_core_dims=[[Z_DIM], [Z_DIM], [], []], output_core_dims=[[]],
        dask="parallelized", output_dtypes=[float])
    return stamp(out, "z_r", method="argmax of P_zz d<v_x>/dz" + (
        ", above 1 d below the top of the dense bed" if z_min == "auto" else "") + (
        ", refined by a 3-point parabola" if refine else ", grid resolution") + (
        f"; profiles smoothed over {smooth} d" if smooth else ""))


def _zr(ds, z_r):
    return bed_surface(ds) if z_r is None else z_r


# --------------------------------------------------------------------------- layer averages
def M_r(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """Transport load above the bed surface, ``M_r = int_{z_r}^inf rho dz`` (paper Section 2.2.4).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` (and what :func:`bed_surface` needs unless ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface; computed by :func:`bed_surface` when None.

    Returns
    -------
    DataArray ``M_r``, dims (...), [rho_p d]

    Examples
    --------
    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> round(float(M_r(xr.Dataset({"rho": one}), z_r=2.0)), 12)
    3.0
    """
    rho = require(ds, "rho", "M_r (paper Section 2.2.4)")
    return stamp(layer_integral(rho, _zr(ds, z_r)), "M_r")


_PER_MASS_NAMES = set(_KINETIC + _CONTACT)
_ZC_LONG = ("contact contribution to the transport-layer thickness, mean(P^c_zz/rho)/(g~ d) "
            "(eq. 11, simulated)")


def _is_mass_weighted(name) -> bool:
    return isinstance(name, str) and (name.startswith("rho_") or name in _PER_MASS_NAMES)


def layer_average(ds: xr.Dataset, field, *, z_r=None, mass_weighted: bool | None = None) -> xr.DataArray:
    """Transport-layer average of any profile, paper eq. (6).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` on ``z``.
    field : str or DataArray, dims (z, ...)
        A variable name of ``ds`` or a profile.  Mass-weighted profiles ``rho <A>`` (the
        engine's ``rho_*`` moments, and the stresses ``Pt_*``/``Pc_*``, which are
        ``rho <P/rho>``) are integrated as they are; plain fields ``A(z)`` (``ux``, ``phi``,
        a height) are multiplied by ``rho`` first.
    z_r : DataArray or float, optional, [d]
        Bed surface (default :func:`bed_surface`).
    mass_weighted : bool, optional
        Whether ``field`` is already ``rho <A>``.  Default: inferred from the name
        (``rho_*``, ``Pt_*``, ``Pc_*``: yes; anything else, including unnamed arrays: no).

    Returns
    -------
    DataArray, dims (...)
        ``Abar`` in the units of ``<A>`` (code units for engine variables).

    Notes
    -----
    .. math:: \\overline{A} = \\frac{1}{M_r}\\int_{z_r}^\\infty \\rho\\langle A\\rangle\\,dz,
              \\qquad M_r = \\int_{z_r}^\\infty \\rho\\,dz \\qquad \\text{(eq. 6)}

    The integrals are those of :func:`layer_integral`.

    Examples
    --------
    >>> vx = layer_average(ds, "rho_vx")     # doctest: +SKIP
    """
    purpose = "the transport-layer average (paper eq. 6)"
    rho = require(ds, "rho", purpose)
    name: Hashable  # a variable name, or a DataArray's name (None for an unnamed one)
    if isinstance(field, str):
        name = field
        prof = require(ds, field, purpose)
    elif isinstance(field, xr.DataArray):
        name = field.name
        prof = field
    else:
        raise TypeError(f"field must be a variable name or a DataArray, got {type(field).__name__}")
    if mass_weighted is None:
        mass_weighted = _is_mass_weighted(name)
    zr = _zr(ds, z_r)
    weighted = prof if mass_weighted else rho * prof
    out = layer_integral(weighted, zr) / layer_integral(rho, zr)
    label = name if name is not None else "profile"
    src = prof.attrs.get("long_name", label)
    return stamp(out, f"{label}_layer_average" if name is not None else "layer_average",
                 units=prof.attrs.get("units", "1"),
                 long_name=f"transport-layer average (eq. 6) of {'' if mass_weighted else 'rho times '}"
                           f"{label} ({src}), divided by M_r")


def Q_r(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """Transport rate above the bed surface, ``Q_r = int_{z_r}^inf rho <v_x> dz`` (Section 2.2.4).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho_vx`` on ``z`` and the coordinate ``s`` (and what
        :func:`bed_surface` needs unless ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).

    Returns
    -------
    DataArray ``Q_r_star``, dims (...), [rho_p d sqrt((s-1) g d)]

    Examples
    --------
    Uniform profiles ``rho = 1``, ``rho <v_x> = 2`` (code units) up to z = 5 d, at s = 4:

    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> ds = xr.Dataset({"rho_vx": 2 * one}, coords={"s": 4.0})
    >>> round(float(Q_r(ds, z_r=2.0)), 12)
    3.0
    """
    mvx = require(ds, "rho_vx", "Q_r (paper Section 2.2.4)")
    return stamp(layer_integral(mvx, _zr(ds, z_r)) * velocity_factor(ds), "Q_r_star")


def _series_or_profiles(ds, source):
    if source not in ("auto", "series", "profiles"):
        raise ValueError(f"source={source!r}; valid values are 'auto', 'series' and 'profiles'")
    if source == "auto":
        return "series" if all(n in ds.variables for n in ("Q", "vq")) else "profiles"
    return source


def transport_rate(ds: xr.Dataset, *, source: str = "auto") -> xr.DataArray:
    """Total transport rate ``Q = int_{-inf}^inf rho <v_x> dz`` in the paper's units.

    Parameters
    ----------
    ds : Dataset
        Engine output.
    source : {"auto", "series", "profiles"}
        ``"series"``: the engine's time series ``Q`` (all free grains, also those above the
        sampling grid); ``"profiles"``: the integral of ``rho_vx`` over the grid; ``"auto"``
        (default): the series when present.

    Returns
    -------
    DataArray ``Q_star``, dims (...), [1]
        ``Q / (rho_p d sqrt((s-1) g d))`` (the paper's Figure 1 b, c).
    """
    src = _series_or_profiles(ds, source)
    purpose = "the transport rate Q (paper Section 2.2.4)"
    q = require(ds, "Q", purpose) if src == "series" else layer_integral(require(ds, "rho_vx", purpose))
    return stamp(q * velocity_factor(ds), "Q_star", source=src)


def _qq(ds, src, purpose):
    """``int rho <v_x^2> dz`` in code units."""
    if src == "series":
        return require(ds, "Q", purpose) * require(ds, "vq", purpose)
    return layer_integral(require(ds, "rho_vxvx", purpose))


def flux_weighted_velocity(ds: xr.Dataset, *, source: str = "auto") -> xr.DataArray:
    """Flux-weighted velocity ``vbar_x^q = int rho <v_x^2> dz / Q`` (paper Section 3.1.2).

    Parameters
    ----------
    ds : Dataset
    source : {"auto", "series", "profiles"}
        As in :func:`transport_rate` (series: the engine's ``vq``).

    Returns
    -------
    DataArray ``vq_star``, dims (...), [sqrt((s-1) g d)]
    """
    src = _series_or_profiles(ds, source)
    purpose = "the flux-weighted velocity vbar_x^q (paper Section 3.1.2)"
    if src == "series":
        v = require(ds, "vq", purpose)
    else:
        v = _qq(ds, src, purpose) / layer_integral(require(ds, "rho_vx", purpose))
    return stamp(v * velocity_factor(ds), "vq_star", source=src)


def ceased_stages(ds: xr.Dataset, dim: str = "Theta", *, stop_ratio=None) -> xr.DataArray:
    """Stages of a cessation series at which transport has ceased (the protocol's own criterion).

    Parameters
    ----------
    ds : Dataset
        Time-averaged stages (:func:`sedxr.dem.cessation`, or an archive of them opened with
        :func:`sedxr.sweep.open_archive`) with the mean transport rate ``Q`` over ``dim``.
    dim : str
        The Shields-number dimension of the stages (default ``"Theta"``).
    stop_ratio : float, optional
        Transport has ceased at a stage whose ``Q`` is at most ``stop_ratio`` times the ``Q``
        of the first stage (the largest Θ with a value), and at every stage when the first
        stage's ``Q`` is below ``stop_ratio`` times the spin-up's (attribute ``spinup_Q`` of
        :func:`sedxr.dem.cessation`, where present).  Default: the series' attribute
        ``stop_ratio`` (written by :func:`sedxr.dem.cessation`, which stops a series at the
        first such stage), else 0 (only stages without downstream transport, ``Q <= 0``).

    Returns
    -------
    DataArray of bool, dims of ``Q``
        True at ceased stages; False where ``Q`` is NaN (a stage a series did not run).

    Notes
    -----
    A static bed's mean ``Q`` is not zero in the engine: the packing relaxes elastically
    after each lowering of Θ and creeps, coherently over its depth, at ``|Q| ~ 1e-6``
    (measured: ``Q = 2.7e-6``, s = 1.1, Ga = 20, Θ = 0.108).  The load ``M = Q^2/int rho
    <v_x^2> dz`` is independent of the velocity scale, so such a bed has ``M`` of the order of
    its whole mass (2.8 rho_p d there) instead of the paper's M ~ 0 below threshold
    (Section 4.1; regime I of Figure 10, "transport load M ~ 0").  No definition of the load
    as a ratio of velocity moments can tell creep from transport; a velocity scale is
    needed, and the protocol's stop criterion is that scale: the first stage's transport.

    Examples
    --------
    >>> ds = xr.Dataset({"Q": ("Theta", [0.1, 0.03, 2.7e-6])}, coords={"Theta": [0.2, 0.13, 0.09]},
    ...                 attrs={"stop_ratio": 0.02})
    >>> ceased_stages(ds).values.tolist()
    [False, False, True]
    """
    purpose = "ceased stages (mean transport rate Q of every stage)"
    q = require(ds, "Q", purpose)
    if dim not in q.dims:
        raise ValueError(f"dim={dim!r} is not a dimension of Q (dims {q.dims}): ceased stages need a "
                         "cessation series")
    if stop_ratio is None:
        stop_ratio = float(ds.attrs.get("stop_ratio", 0.0))
    if not (0.0 <= float(stop_ratio) < 1.0):
        raise ValueError(f"stop_ratio = {stop_ratio!r} is outside the valid range [0, 1)")
    theta = q[dim]
    first = theta.where(q.notnull()).max(dim)
    q_first = q.where(theta == first).max(dim)
    out = q.notnull() & (q <= float(stop_ratio) * q_first.where(q_first > 0, 0.0))
    # a series dead from its first stage on: every stage, against the spin-up's Q (as the protocol)
    dead = q_first < float(stop_ratio) * float(ds.attrs.get("spinup_Q", np.nan))
    out = out | (q.notnull() & dead)
    return out.rename("ceased").assign_attrs(
        units="1", long_name="transport ceased at the stage",
        comment=f"Q <= {float(stop_ratio):g} x the Q of the first stage, or every stage if the first one's Q is "
                f"below {float(stop_ratio):g} x the spin-up's (spinup_Q; dem.cessation's stop criterion)")


def load(ds: xr.Dataset, *, source: str = "auto", ceased="auto", dim: str = "Theta") -> xr.DataArray:
    """Transport load ``M = Q / vbar_x^q = Q^2 / int rho <v_x^2> dz`` (paper Section 3.1.2).

    Parameters
    ----------
    ds : Dataset
    source : {"auto", "series", "profiles"}
        ``"series"``: the engine's ``M`` (or ``Q``, ``vq``); ``"profiles"``: from the
        integrals of ``rho_vx`` and ``rho_vxvx``; ``"auto"``: the series when present.
    ceased : {"auto"} or float or None
        For a cessation series (``Q`` over ``dim``): ``M = 0`` at the stages where transport
        has ceased, :func:`ceased_stages` with this ``stop_ratio`` (``"auto"``: the series'
        own ``stop_ratio`` attribute; applied only when ``ds`` has ``dim`` and ``Q``).
        None: the ratio of moments everywhere.
    dim : str
        The stage dimension for ``ceased`` (default ``"Theta"``).

    Returns
    -------
    DataArray ``M``, dims (...), [rho_p d]
        The quantity the paper extrapolates to M = 0 for Θ_t^r (its Figure 8).

    Notes
    -----
    M does not depend on the velocity unit.  The paper prefers it to M_r because M(Θ) is
    smoother (Section 3.1.2).  Being scale-free it gives a static bed that creeps or relaxes
    elastically as a whole the mass of the bed, not the paper's M ~ 0 below threshold
    (Section 4.1, Figure 10 regime I); ``ceased`` sets those stages to 0 (see
    :func:`ceased_stages`).

    Examples
    --------
    >>> ds = xr.Dataset({"M": ("Theta", [0.2, 0.06, 2.8]), "Q": ("Theta", [0.1, 0.03, 2.7e-6])},
    ...                 coords={"Theta": [0.2, 0.13, 0.09]}, attrs={"stop_ratio": 0.02})
    >>> load(ds).values.tolist(), load(ds, ceased=None).values.tolist()
    ([0.2, 0.06, 0.0], [0.2, 0.06, 2.8])
    """
    if source in ("auto", "series") and "M" in ds.variables:
        m = stamp(ds["M"], "M", long_name="transport load Q/vbar_x^q, in units of rho_p d", units="1",
                  source="series")
    else:
        src = _series_or_profiles(ds, source)
        purpose = "the transport load M = Q/vbar_x^q (paper Section 3.1.2)"
        if src == "series":
            q = require(ds, "Q", purpose)
        else:
            q = layer_integral(require(ds, "rho_vx", purpose))
        qq = _qq(ds, src, purpose)
        m = stamp((q * q / qq.where(qq > 0)).fillna(0.0), "M",
                  long_name="transport load Q/vbar_x^q, in units of rho_p d", units="1", source=src)
    if ceased is None or dim not in m.dims or "Q" not in ds.variables or dim not in ds["Q"].dims:
        return m
    gone = ceased_stages(ds, dim, stop_ratio=None if ceased == "auto" else ceased)
    out = xr.where(gone, 0.0, m).assign_attrs(m.attrs).rename("M")
    out.attrs["ceased"] = gone.attrs["comment"] + ": M = 0 there"
    return out


# --------------------------------------------------------------------------- dimensionless properties
def friction_profile(ds: xr.Dataset, *, stress: str = "auto") -> xr.DataArray:
    """Friction coefficient profile ``mu(z) = -P_zx/P_zz`` (paper Section 3.2.1).

    Parameters
    ----------
    ds : Dataset
        Engine output with the kinetic and contact stresses ``Pt_zx``, ``Pt_zz``,
        ``Pc_zx``, ``Pc_zz`` on ``z`` (or the accelerations ``rho_ax``, ``rho_az``).
    stress : {"auto", "balance", "direct"}
        How the stresses are obtained (:func:`particle_stress`; default ``"auto"``: from the
        momentum balance where ``rho_ax``/``rho_az`` are present).

    Returns
    -------
    DataArray ``mu``, dims (z, ...), [1]
        NaN where ``P_zz = 0``.

    Examples
    --------
    >>> ds = xr.Dataset({"Pt_zx": ("z", [-0.25, -0.5, 0.0]), "Pc_zx": ("z", [-0.25, 0.0, 0.0]),
    ...                  "Pt_zz": ("z", [0.5, 0.5, 0.0]), "Pc_zz": ("z", [0.5, 0.0, 0.0])},
    ...                 coords={"z": [0.5, 1.5, 2.5]})
    >>> friction_profile(ds).values.tolist()
    [0.5, 1.0, nan]
    """
    purpose = "the friction coefficient mu = -P_zx/P_zz"
    pzx = _total_stress(ds, "zx", purpose, stress)
    pzz = _total_stress(ds, "zz", purpose, stress)
    return stamp(-pzx / pzz.where(pzz != 0), "mu")


def mu_b(ds: xr.Dataset, *, z_r=None, stress: str = "auto") -> xr.DataArray:
    """Bed friction coefficient ``mu_b = mu(z_r) = -P_zx(z_r)/P_zz(z_r)`` (eq. (7a) context, Fig. S2).

    Parameters
    ----------
    ds : Dataset
        Engine output with the kinetic and contact stresses (or the accelerations).
    z_r : DataArray or float, optional, [d]
        Bed surface (default :func:`bed_surface`).
    stress : {"auto", "balance", "direct"}
        How the stresses are obtained (:func:`particle_stress`; default ``"auto"``: from the
        momentum balance where ``rho_ax``/``rho_az`` are present).

    Returns
    -------
    DataArray ``mu_b``, dims (...), [1]

    Notes
    -----
    Both stresses are interpolated linearly to z_r and then divided (interpolating the ratio
    would weight a noisy ratio).  The paper finds mu_b near 0.63 (mu_b^o of eq. (7f)).

    Examples
    --------
    >>> ds = xr.Dataset({"Pt_zx": ("z", [-0.3, -0.1, 0.0]), "Pc_zx": ("z", [-0.3, 0.0, 0.0]),
    ...                  "Pt_zz": ("z", [0.2, 0.2, 0.0]), "Pc_zz": ("z", [0.8, 0.0, 0.0])},
    ...                 coords={"z": [0.5, 1.5, 2.5]})
    >>> round(float(mu_b(ds, z_r=1.0)), 12)    # -(-0.35)/0.6, both stresses at z = 1 d
    0.583333333333
    """
    purpose = "the bed friction coefficient mu_b = -P_zx/P_zz at z_r"
    zr = _zr(ds, z_r)
    pzx = value_at(_total_stress(ds, "zx", purpose, stress), zr)
    pzz = value_at(_total_stress(ds, "zz", purpose, stress), zr)
    return stamp(-pzx / pzz, "mu_b")


def mu_bar(ds: xr.Dataset, *, z_r=None, stress: str = "auto") -> xr.DataArray:
    """Transport-layer average of ``mu = -P_zx/P_zz``, the mu-bar of paper eq. (9) and Fig. S3a.

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` and the stresses ``Pt_zx``, ``Pt_zz``, ``Pc_zx``,
        ``Pc_zz`` on ``z`` (and what :func:`bed_surface` needs unless ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).
    stress : {"auto", "balance", "direct"}
        How the stresses are obtained (:func:`particle_stress`; default ``"auto"``: from the
        momentum balance where ``rho_ax``/``rho_az`` are present).

    Returns
    -------
    DataArray ``mu_bar``, dims (...), [1]
        Bins with ``P_zz = 0`` (no grains) contribute nothing.

    Notes
    -----
    The average of eq. (6) with ``A = mu``: ``(1/M_r) int_{z_r}^inf rho mu dz``.

    Examples
    --------
    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> ds = xr.Dataset({"rho": one, "Pt_zx": -0.25 * one, "Pc_zx": -0.25 * one,
    ...                  "Pt_zz": 0.5 * one, "Pc_zz": 0.5 * one})
    >>> round(float(mu_bar(ds, z_r=2.0)), 12)
    0.5
    """
    mu = friction_profile(ds, stress=stress).fillna(0.0)
    return stamp(layer_average(ds, mu, z_r=z_r, mass_weighted=False), "mu_bar")


def zbar(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """Transport-layer average height ``zbar = (1/M_r) int_{z_r}^inf rho z dz`` (eq. (6) with A = z).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` on ``z`` (and what :func:`bed_surface` needs unless
        ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).

    Returns
    -------
    DataArray ``zbar``, dims (...), [d]
        Computed as ``z_r + Z`` (see :func:`Z`).

    Examples
    --------
    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> round(float(zbar(xr.Dataset({"rho": one}), z_r=2.0)), 12)
    3.5
    """
    zr = _zr(ds, z_r)
    return stamp(zr + Z(ds, z_r=zr), "zbar")


def Z(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """Characteristic transport-layer thickness ``Z = (zbar - z_r)/d`` (paper Section 3.2).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` on ``z`` (and what :func:`bed_surface` needs unless
        ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).

    Returns
    -------
    DataArray ``Z``, dims (...), [1]

    Notes
    -----
    Computed as ``int_{z_r}^inf rho (z - z_r) dz / M_r``, which avoids the cancellation of
    ``zbar - z_r`` for thin bedload layers.  Eq. (11) shows Z equals ``mean(P_zz/rho)/(g~ d)``
    in steady state (see ``Z_P`` of :func:`transport_layer`).

    Examples
    --------
    A uniform density from z_r = 2 d to the top of the grid at 5 d: Z = (5 - 2)/2.

    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> round(float(Z(xr.Dataset({"rho": one}), z_r=2.0)), 12)
    1.5
    """
    rho = require(ds, "rho", "the transport-layer thickness Z")
    zr = _zr(ds, z_r)
    zc = xr.DataArray(rho[Z_DIM].values, dims=Z_DIM, coords={Z_DIM: rho[Z_DIM].values})
    out = layer_integral(rho * (zc - zr), zr) / layer_integral(rho, zr)
    return stamp(out, "Z")


def _per_mass_integral(ds, names, zr, purpose):
    total = None
    for n in names:
        p = require(ds, n, purpose)
        total = p if total is None else total + p
    return layer_integral(total, zr) / layer_integral(require(ds, "rho", purpose), zr)


def Zc(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """Contact contribution to Z, ``Z_c = mean(P^c_zz/rho)/(g~ d)`` (paper eq. (11)).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` and ``Pc_zz`` on ``z`` (and what :func:`bed_surface`
        needs unless ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).

    Returns
    -------
    DataArray ``Zc``, dims (...), [1]
        In code units ``P^c_zz/rho`` is in g~ d, so ``Z_c = int_{z_r} P^c_zz dz / M_r``.

    Examples
    --------
    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> round(float(Zc(xr.Dataset({"rho": one, "Pc_zz": 0.6 * one}), z_r=2.0)), 12)
    0.6
    """
    zr = _zr(ds, z_r)
    return stamp(_per_mass_integral(ds, ["Pc_zz"], zr, "Z_c (paper eq. 11)"), "Zc", long_name=_ZC_LONG)


def S(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """Relative contribution of particle hops to Z, ``S = (Z - Z_c)/Z`` (paper eq. (18)).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` and ``Pc_zz`` on ``z`` (and what :func:`bed_surface`
        needs unless ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).

    Returns
    -------
    DataArray ``S``, dims (...), [1]
        S near 1: saltation; small S: bedload (the model's regime criterion S >= 0.9).

    Examples
    --------
    With Z = 1.5 and Z_c = 0.6 (the profiles of the examples of :func:`Z` and :func:`Zc`):

    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> round(float(S(xr.Dataset({"rho": one, "Pc_zz": 0.6 * one}), z_r=2.0)), 12)
    0.6
    """
    zr = _zr(ds, z_r)
    z = Z(ds, z_r=zr)
    return stamp((z - Zc(ds, z_r=zr)) / z, "S")


def Vx(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """``V_x = vbar_x / sqrt((s-1) g d)``: transport-layer average of ``<v_x>`` (Section 3.2).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` and ``rho_vx`` on ``z`` and the coordinate ``s`` (and
        what :func:`bed_surface` needs unless ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).

    Returns
    -------
    DataArray ``Vx``, dims (...), [sqrt((s-1) g d)]

    Examples
    --------
    ``<v_x> = 2 sqrt(g~ d)`` everywhere at s = 4, that is 2/sqrt(4) in sqrt((s-1) g d):

    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> ds = xr.Dataset({"rho": one, "rho_vx": 2 * one}, coords={"s": 4.0})
    >>> round(float(Vx(ds, z_r=2.0)), 12)
    1.0
    """
    return stamp(layer_average(ds, "rho_vx", z_r=z_r) * velocity_factor(ds), "Vx")


def Vz(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """``V_z = sqrt(mean v_z^2) / sqrt((s-1) g d)`` (Section 3.2).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` and ``rho_vzvz`` (``rho <v_z^2>``) on ``z`` and the
        coordinate ``s`` (and what :func:`bed_surface` needs unless ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).

    Returns
    -------
    DataArray ``Vz``, dims (...), [sqrt((s-1) g d)]
        The square root of the layer average (eq. (6)) of ``<v_z^2>``.

    Examples
    --------
    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> ds = xr.Dataset({"rho": one, "rho_vzvz": 4 * one}, coords={"s": 4.0})
    >>> round(float(Vz(ds, z_r=2.0)), 12)
    1.0
    """
    vz_rms: xr.DataArray = np.sqrt(layer_average(ds, "rho_vzvz", z_r=z_r))  # type: ignore[assignment]  # a ufunc keeps the DataArray
    return stamp(vz_rms * velocity_factor(ds), "Vz")


def Ux(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """``U_x = ubar_x / sqrt((s-1) g d)``: the fluid velocity averaged over the transport layer.

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho`` and the fluid velocity ``ux`` on ``z`` and the coordinate
        ``s`` (and what :func:`bed_surface` needs unless ``z_r`` is given).
    z_r : DataArray or float, optional, [d]
        Bed surface, broadcast against the profiles by dimension name; computed by
        :func:`bed_surface` when None (default).

    Returns
    -------
    DataArray ``Ux``, dims (...), [sqrt((s-1) g d)]

    Notes
    -----
    ``ubar_x = (1/M_r) int_{z_r}^inf rho u_x dz`` (eq. (6) with A = u_x, the fluid velocity at
    the grains' heights), as used in eqs (7a), (7d), (7e).

    Examples
    --------
    >>> z = np.arange(0.025, 5, 0.05)
    >>> one = xr.DataArray(np.ones(z.size), dims="z", coords={"z": z})
    >>> ds = xr.Dataset({"rho": one, "ux": 3 * one}, coords={"s": 4.0})
    >>> round(float(Ux(ds, z_r=2.0)), 12)
    1.5
    """
    ux = require(ds, "ux", "the transport-layer fluid velocity U_x")
    return stamp(layer_average(ds, ux, z_r=z_r, mass_weighted=False) * velocity_factor(ds), "Ux")


def _conditional_average(ds, comp, side, zr, purpose):
    """``overline{<v_comp>_side}`` in code units: eq. (6) applied to ``<v>_side = rho_v_side/rho_side``."""
    rs = require(ds, f"rho_{side}", purpose)
    mv = require(ds, f"rho_{comp}_{side}", purpose)
    cond = (mv / rs.where(rs > 0)).fillna(0.0)
    return layer_average(ds, cond, z_r=zr, mass_weighted=False)


def updown_averages(ds: xr.Dataset, *, z_r=None) -> xr.Dataset:
    """Transport-layer averages of the ascending and descending grains' mean velocities.

    Parameters
    ----------
    ds : Dataset
        Engine output with ``rho``, ``rho_up``, ``rho_down``, ``rho_vx_up``, ``rho_vx_down``,
        ``rho_vz_up``, ``rho_vz_down`` (and ``rho_vx``).
    z_r : optional
        Bed surface (default :func:`bed_surface`).

    Returns
    -------
    Dataset, [sqrt((s-1) g d)] except ``alpha`` [1]
        ``vx_up``, ``vx_down``, ``vz_up``, ``vz_down``: ``overline{<v_i>_up/down}`` of eq. (9);
        ``dvz`` = ``(vz_up - vz_down)/2``; ``alpha`` = ``(vx_down - vx_up)/(2 V_x)``, the
        definition of α in eq. (9).

    Notes
    -----
    ``<v>_up = <v H(v_z)>/<H(v_z)>`` (eq. (9)); its layer average weights it with the total
    ``rho`` as eq. (6) prescribes.  Bins without ascending (descending) grains contribute
    nothing to the ascending (descending) average.
    """
    purpose = "the ascending/descending averages of eq. (9)"
    zr = _zr(ds, z_r)
    f = velocity_factor(ds)
    out = {}
    for comp in ("vx", "vz"):
        for side in ("up", "down"):
            v = _conditional_average(ds, comp, side, zr, purpose) * f
            who = "ascending (v_z > 0)" if side == "up" else "descending (v_z <= 0)"
            out[f"{comp}_{side}"] = stamp(
                v, f"{comp}_{side}", units="1",
                long_name=f"transport-layer average of the mean {comp[1]}-velocity of {who} grains, "
                          "in units of sqrt((s-1) g d)")
    vx = Vx(ds, z_r=zr)
    out["dvz"] = stamp((out["vz_up"] - out["vz_down"]) / 2.0, "dvz", units="1",
                       long_name="half the difference of the ascending and descending layer-averaged "
                                 "v_z, in units of sqrt((s-1) g d) (ordinate of Fig. S3a)")
    out["alpha"] = stamp((out["vx_down"] - out["vx_up"]) / (2.0 * vx), "alpha")
    return xr.Dataset(out)


def at_reference(q: xr.DataArray, dim: str, reference):
    """``q`` at the point nearest to threshold along ``dim``: its smallest ``dim`` with finite data."""
    if dim not in q.dims:
        return q
    if reference is not None:
        return q.sel({dim: reference}, method="nearest").drop_vars(dim)
    qs = q.sortby(dim)
    valid = qs.notnull()
    first = valid & (valid.cumsum(dim) == 1)
    return qs.where(first).sum(dim, min_count=1)


def eq7b_scale(ref_q: xr.DataArray, vx: xr.DataArray) -> xr.DataArray:
    """Eq. (7b)'s V_z over α, ``sqrt(ref_q V_x)`` (the abscissa of the paper's Figure 4b).

    Parameters
    ----------
    ref_q : DataArray
        ``V_x/μ_b²`` of the reference stage (Θ ≈ Θ_t^r).
    vx : DataArray
        V_x of each stage.

    Returns
    -------
    DataArray
        NaN where ``ref_q V_x < 0`` (a static or creeping bed's V_x <= 0: no rebounds), so
        that such a stage is undefined rather than a RuntimeWarning.
    """
    return xr.apply_ufunc(np.sqrt, (ref_q * vx).where(lambda p: p >= 0), dask="allowed")


def alpha_ratio(ds: xr.Dataset, *, dim: str = "Theta", reference=None, z_r=None) -> xr.Dataset:
    """The ratios that define α (paper eqs (9), (10) and Figure S3).

    Parameters
    ----------
    ds : Dataset
        One run, or a sweep with the dimension ``dim``.
    dim : str
        Shields-number dimension of a sweep.
    reference : float, optional
        Θ of the run taken as "Θ ≈ Θ_t^r" in Figure S3 (nearest value).  Default: the
        smallest Θ with finite data.  A single run is its own reference.
    z_r : optional
        Bed surface (default :func:`bed_surface`).

    Returns
    -------
    Dataset, [1]
        ``alpha``: ``(mean <v_x>_down - mean <v_x>_up)/(2 V_x)`` (definition in eq. (9));
        ``alpha_S3a``: ``dvz / sqrt([mu_bar^-2 V_x]_ref V_x)`` (Fig. S3a: slope α);
        ``alpha_S3b``: ``V_z / sqrt([mu_b^-2 V_x]_ref V_x)`` (Fig. S3b and eq. (7b));
        with the abscissae ``x_S3a``, ``x_S3b`` and the ordinates ``dvz``, ``Vz``.
        The paper's fit gives α = 0.18 for all three.
    """
    zr = _zr(ds, z_r)
    ud = updown_averages(ds, z_r=zr)
    vx = Vx(ds, z_r=zr)
    vz = Vz(ds, z_r=zr)
    mb = mu_b(ds, z_r=zr)
    mbar = mu_bar(ds, z_r=zr)
    xa = np.sqrt(at_reference(vx / mbar**2, dim, reference) * vx)
    xb = np.sqrt(at_reference(vx / mb**2, dim, reference) * vx)
    out = xr.Dataset({
        "alpha": ud["alpha"],
        "dvz": ud["dvz"],
        "Vz": vz,
        "x_S3a": stamp(xa, "x_S3a", units="1", long_name="sqrt([mu_bar^-2 V_x]_(Theta ~ Theta_t) V_x), "
                                                         "abscissa of Fig. S3a"),
        "x_S3b": stamp(xb, "x_S3b", units="1", long_name="sqrt([mu_b^-2 V_x]_(Theta ~ Theta_t) V_x), "
                                                         "abscissa of Fig. S3b"),
    })
    out["alpha_S3a"] = stamp(ud["dvz"] / xa, "alpha_S3a", units="1",
                             long_name="alpha estimated as dvz / x_S3a (Fig. S3a)")
    out["alpha_S3b"] = stamp(vz / xb, "alpha_S3b", units="1",
                             long_name="alpha estimated as V_z / x_S3b (Fig. S3b, eq. 7b)")
    return out


GRID_TOP_SHARE_MAX = 0.02
"""Largest share of eq. (11)'s layer integral that the top of the sampling grid may carry
(:func:`grid_top_share`) before :func:`transport_layer` warns that the grid cuts the layer."""


def grid_top_share(ds: xr.Dataset, *, z_r=None) -> xr.DataArray:
    """How much of the transport layer the sampling grid cuts off at its top.

    Integrated by parts, eq. (11)'s layer integral of the particle pressure P_zz (the
    kinetic part ρ<v_z^2> of the grains above the grid is not sampled) carries a boundary term
    ``(H - z_r) P_zz(H)`` at the grid's top H, which a grid that holds the whole layer has at
    zero.  This returns it relative to the integral,
    ``(H - z_r) P_zz(H) / int_{z_r}^H P_zz dz``: a lower bound of the relative error of Z
    and s V_z^2 (the grains above H are missing from both).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``Pt_zz``, ``Pc_zz`` (and what :func:`bed_surface` needs unless
        ``z_r`` is given).
    z_r : optional
        Bed surface (default :func:`bed_surface`).

    Returns
    -------
    DataArray ``grid_top_share``, dims (...), [1]
        ``attrs["grid_top"]``: the grid's top H [d].  0 where nothing reaches the top bin.  On
        the campaign: 0 in bedload and at s <= 100 (grids 20-60 d above the bed); 0.09-0.42 on
        the stages of s = 2000, Ga = 10 with a grid 60 d above the bed, where eq. (11) fails by
        23-87 %.

    Examples
    --------
    >>> z = xr.DataArray(np.arange(0.025, 10, 0.05), dims="z")
    >>> p = xr.DataArray(np.exp(-z.values), dims="z", coords={"z": z})
    >>> ds = xr.Dataset({"Pt_zz": p, "Pc_zz": 0 * p})
    >>> float(grid_top_share(ds, z_r=0.0)) < 1e-3, float(grid_top_share(ds.sel(z=slice(0, 3)), z_r=0.0)) > 0.1
    (True, True)
    """
    purpose = "the sampling grid's share of the layer integral (eq. 11)"
    zr = _zr(ds, z_r)
    p = require(ds, "Pt_zz", purpose) + require(ds, "Pc_zz", purpose)
    z = _zgrid(p, purpose)
    top = float(edges(z)[-1])
    share = (top - zr) * p.isel({Z_DIM: -1}, drop=True) / layer_integral(p, zr)
    out = stamp(share.where(share > 0, 0.0), "grid_top_share", units="1",
                long_name="boundary term of eq. (11) at the sampling grid's top, relative to its layer "
                          "integral (0: the grid holds the whole layer)")
    out.attrs["grid_top"] = top
    return out


def transport_layer(ds: xr.Dataset, *, z_r=None, source: str = "auto") -> xr.Dataset:
    """All transport-layer quantities of one run or sweep, sharing one bed surface.

    Parameters
    ----------
    ds : Dataset
        Engine output (usually time-averaged, see :func:`sedxr.analysis.time_average`).
    z_r : optional
        Bed surface (default :func:`bed_surface`).
    source : str
        For ``Q_star``, ``vq_star``, ``M`` (see :func:`transport_rate`).

    Returns
    -------
    Dataset
        ``z_r``, ``M_r``, ``Q_r_star``, ``Q_star``, ``vq_star``, ``M``, ``zbar``, ``Z``, ``Zc``,
        ``Zt`` (= s V_z^2), ``Z_P`` (= mean(P_zz/rho)/(g~ d), eq. (11)), ``S``, ``Vx``, ``Vz``,
        ``Ux``, ``mu_b``, ``mu_bar``, ``grid_top_share`` (:func:`grid_top_share`); the
        coordinates of ``ds`` other than ``z``, ``time``.

    Warns
    -----
    SedxrWarning
        Where ``grid_top_share`` exceeds ``GRID_TOP_SHARE_MAX`` (0.02): the sampling grid cuts
        the layer (raise ``sediment_bed(..., sample_height=)``), so Z, V_z and V_x miss the
        highest grains.  Not for dask-backed data, which stay lazy (check
        ``grid_top_share`` after computing).

    Notes
    -----
    Eq. (11): in steady state ``Z = Z_c + s V_z^2`` with ``Z_c`` and ``s V_z^2`` the contact
    and transport parts of ``mean(P_zz/rho)/(g~ d)``; the difference ``Z - Z_P`` is a check of
    the vertical momentum balance integrated over the layer.
    """
    zr = _zr(ds, z_r)
    zr = stamp(zr, "z_r") if isinstance(zr, xr.DataArray) else stamp(xr.DataArray(float(zr)), "z_r")
    z = Z(ds, z_r=zr)
    zc = Zc(ds, z_r=zr)
    out = {
        "z_r": zr, "M_r": M_r(ds, z_r=zr), "Q_r_star": Q_r(ds, z_r=zr),
        "Q_star": transport_rate(ds, source=source), "vq_star": flux_weighted_velocity(ds, source=source),
        "M": load(ds, source=source),
        "zbar": stamp(zr + z, "zbar"), "Z": z, "Zc": zc,  # Zc stamped by Zc()
        "Zt": stamp(_per_mass_integral(ds, ["Pt_zz"], zr, "s V_z^2 (eq. 11)"), "Zt"),
        "Z_P": stamp(_per_mass_integral(ds, ["Pt_zz", "Pc_zz"], zr, "Z from eq. (11)"), "Z_P"),
        "S": stamp((z - zc) / z, "S"),
        "Vx": Vx(ds, z_r=zr), "Vz": Vz(ds, z_r=zr), "Ux": Ux(ds, z_r=zr),
        "mu_b": mu_b(ds, z_r=zr), "mu_bar": mu_bar(ds, z_r=zr),
        "grid_top_share": grid_top_share(ds, z_r=zr),
    }
    cut = out["grid_top_share"]
    if not is_dask(cut) and bool((cut > GRID_TOP_SHARE_MAX).any()):  # lazy data stay lazy: no check
        warnings.warn(f"the sampling grid (top at z = {cut.attrs['grid_top']:.4g} d) cuts the transport layer: "
                      f"its top carries up to {float(cut.max()):.3g} of eq. (11)'s layer integral (grid_top_share > "
                      f"{GRID_TOP_SHARE_MAX}), so Z, V_z and V_x miss the highest grains; raise sample_height "
                      "(sediment_bed(..., sample_height=, column_height=))", SedxrWarning, stacklevel=2)
    res = xr.Dataset(out)
    res.attrs = {k: v for k, v in ds.attrs.items() if k in ("references", "title")}
    res.attrs["comment"] = ("transport-layer quantities of Pähtz & Durán (2018) Section 2.2 and 3.2; "
                            "velocities in sqrt((s-1) g d), lengths in d")
    return res


# --------------------------------------------------------------------------- Figure 9
def velocity_distribution(ds: xr.Dataset, *, added_mass: float = 0.5) -> xr.Dataset:
    """Near-bed distribution of v_x in the paper's unit sqrt(ĝ d) (Figure 9).

    Parameters
    ----------
    ds : Dataset
        Engine output with ``vx_count`` on (``time``, ``vx_bin``) (or time-averaged).  The
        counts are summed over ``time`` if present: average first over the window you want.
    added_mass : float, optional
        Added-mass coefficient c of ``ĝ = (s - 1) g/(s + c)`` (the paper: 0.5).

    Returns
    -------
    Dataset
        ``p_vx`` [1/sqrt(ĝ d)] on ``vx_bin`` with the coordinate ``vx_hat`` = v_x/sqrt(ĝ d)
        (it depends on s, so it is 2-D in sweeps over s), and ``n_samples``.

    Notes
    -----
    In code units v/sqrt(ĝ d) = v sqrt(g~/ĝ) = v sqrt((s + c)/s).  The engine counts grains
    whose centres lie in ``attrs["hist_band"]`` (by default within 1 d of the initial bed
    top), which stands for the paper's ``z ≈ z_r``.
    """
    cnt = require(ds, "vx_count", "the near-bed velocity distribution (Figure 9)")
    if "time" in cnt.dims:
        cnt = cnt.sum("time")
    vb = coord(ds, "vx_bin", "the near-bed velocity distribution (Figure 9)")
    s = coord(ds, "s", "the near-bed velocity distribution (Figure 9)")
    scale = xr.where(np.isfinite(s), np.sqrt((s + added_mass) / s), 1.0)
    dv = float(np.diff(vb.values).mean())
    n = cnt.sum("vx_bin")
    pdf = cnt / (n.where(n > 0) * dv * scale)
    out = xr.Dataset({
        "p_vx": stamp(pdf, "p_vx", units="1",
                      long_name="probability density of the near-bed horizontal grain velocity, in units of "
                                "1/sqrt(ghat d), ghat = (s-1) g/(s+0.5)"),
        "n_samples": stamp(n, "n_samples", units="1", long_name="number of near-bed grain samples"),
    })
    out = out.assign_coords(vx_hat=stamp(vb * scale, "vx_hat", units="1",
                                         long_name="horizontal grain velocity v_x/sqrt(ghat d)"))
    if "hist_band" in ds.attrs:
        out.attrs["hist_band"] = ds.attrs["hist_band"]
    return out
