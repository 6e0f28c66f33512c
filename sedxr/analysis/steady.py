"""Time averaging of engine output over a window or over the detected steady state.

The paper computes its ensemble averages "through time averaging over the simulation
duration" of steady systems (Section 2.2, ergodic hypothesis), and the load M of a run
started from the steady state of a larger Θ first decays before it is steady (Section 4.1,
Figure 8 insets).  :func:`steady_state_start` detects the end of that transient on the M
(or Q) time series with the marginal standard error rule (MSER, White 1997), and
:func:`time_average` averages over what remains, forming the quantities that are not linear
in the sampled sums (kinetic stresses, vbar_x^q, M, the v_x histogram) from the averaged
sums, as the ensemble definitions require.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..meta import __version__
from ._common import require, single_chunk, stamp

__all__ = ["steady_state_start", "steady_drift", "collapsed_stages", "time_average"]

TIME = "time"


def _mser_truncation(y: np.ndarray, max_fraction: float, batch: int) -> tuple[int, bool]:
    """MSER-``batch`` truncation point (in samples of ``y``) and whether it is interior."""
    nb = y.size // batch
    yb = y[: nb * batch].reshape(nb, batch).mean(axis=1)
    dmax = int(np.floor(max_fraction * nb))
    dmax = min(dmax, nb - 2)
    if dmax < 0:
        return 0, False
    s1 = np.cumsum(yb[::-1])[::-1]
    s2 = np.cumsum((yb * yb)[::-1])[::-1]
    c = np.arange(nb, 0, -1, dtype=float)
    mser = (s2 - s1 * s1 / c) / (c * c)
    d = int(np.argmin(mser[: dmax + 1]))
    return d * batch, d < dmax


def _mser_start(y, t, max_fraction, batch):
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    ok = np.isfinite(y) & np.isfinite(t)
    y, t = y[ok], t[ok]
    if y.size < 2 * batch:
        return np.nan, False
    k, interior = _mser_truncation(y, max_fraction, batch)
    return t[k], interior


def steady_state_start(obj, var: str = "M", *, dim: str = TIME, max_fraction: float = 0.5,
                       batch: int = 1) -> xr.DataArray:
    """Start of the steady state of a time series, by the marginal standard error rule.

    Parameters
    ----------
    obj : Dataset or DataArray
        Engine output (its variable ``var``) or the series itself, dims (time, ...).
    var : str
        Time series to test when ``obj`` is a Dataset: ``"M"`` (default, the paper's
        transport load) or ``"Q"``.
    dim : str
        Time dimension.
    max_fraction : float
        Largest fraction of the series that may be discarded (default 0.5, the usual
        MSER restriction).
    batch : int
        Batch size m of MSER-m (windows are averaged in consecutive batches of ``batch``
        before the rule is applied; the engine's windows are already averages, so 1).

    Returns
    -------
    DataArray ``time_steady``, dims (...), [time units of ``dim``]
        Time coordinate of the first window of the steady part; coordinate
        ``steady_detected`` (bool) is False where the truncation reached ``max_fraction``
        (the transient may not be over: run longer).  NaN for series with fewer than
        ``2 batch`` finite values.

    Notes
    -----
    MSER (White 1997, Winter Simulation Conference; MSER-5: White, Cobb & Spratt 2000):
    for the batch means ``y_1..y_n`` choose the truncation ``d`` that minimises

    .. math:: \\mathrm{MSER}(d) = \\frac{1}{(n - d)^2} \\sum_{i=d+1}^{n} (y_i - \\bar y_{n,d})^2,

    the squared standard error of the mean of what is kept (up to a constant), over
    ``0 <= d <= max_fraction n``.  Removing the transient lowers the variance faster than it
    lowers the count.  Vectorised over all other dimensions (``apply_ufunc``, dask-parallel
    with ``dim`` as one chunk); NaN windows (runs of a combined sweep with other time grids)
    are skipped.

    Examples
    --------
    >>> t = xr.DataArray(np.arange(1.0, 11.0), dims="time")
    >>> y = xr.DataArray([5, 5, 5, 1, 1.1, 0.9, 1, 1.1, 0.9, 1.0], dims="time", coords={"time": t})
    >>> float(steady_state_start(y))
    4.0
    """
    if not (0.0 <= max_fraction < 1.0):
        raise ValueError(f"max_fraction={max_fraction!r} is outside the valid range [0, 1)")
    if not (isinstance(batch, (int, np.integer)) and batch >= 1):
        raise ValueError(f"batch={batch!r} must be an integer >= 1")
    if isinstance(obj, xr.Dataset):
        if var not in ("M", "Q") and var not in obj:
            raise ValueError(f"var={var!r} is not a variable of the dataset")
        y = require(obj, var, f"the steady-state detector on {var!r}")
    elif isinstance(obj, xr.DataArray):
        y = obj
    else:
        raise TypeError(f"obj must be a Dataset or DataArray, got {type(obj).__name__}")
    if dim not in y.dims:
        raise ValueError(f"dim={dim!r} is not a dimension of the series (dims {y.dims})")
    y = single_chunk(y, dim)
    t0, ok = xr.apply_ufunc(
        _mser_start, y, y[dim], kwargs={"max_fraction": float(max_fraction), "batch": int(batch)},
        input_core_dims=[[dim], [dim]], output_core_dims=[[], []], vectorize=True,
        dask="parallelized", output_dtypes=[float, bool])
    t0 = stamp(t0, "time_steady", units=y[dim].attrs.get("units", "1"),
               long_name=f"start of the steady state of {y.name or 'the series'} (MSER-{batch} truncation)",
               method=f"MSER-{batch}, at most {max_fraction:g} of the series discarded")
    return t0.assign_coords(steady_detected=ok)


def _drift(y, t, start, n_batches):
    """Relative linear drift of ``y`` over ``t >= start`` and its standard error (batch means)."""
    y = np.asarray(y, dtype=float)
    t = np.asarray(t, dtype=float)
    ok = np.isfinite(y) & np.isfinite(t) & (t >= start)
    y, t = y[ok], t[ok]
    if y.size < 2 * n_batches or not np.mean(y) > 0:
        return np.nan, np.nan
    yb = np.array([b.mean() for b in np.array_split(y, n_batches)])
    tb = np.array([b.mean() for b in np.array_split(t, n_batches)])
    tc = tb - tb.mean()
    slope = np.sum(tc * (yb - yb.mean())) / np.sum(tc * tc)
    resid = yb - yb.mean() - slope * tc
    se = np.sqrt(np.sum(resid * resid) / (n_batches - 2) / np.sum(tc * tc))
    scale = (t[-1] - t[0]) / np.mean(y)
    return slope * scale, se * scale


def steady_drift(obj, var: str = "M", *, start=None, dim: str = TIME, n_batches: int = 10) -> xr.Dataset:
    """How far a series still drifts over its averaged part: a check of the steady state.

    Parameters
    ----------
    obj : Dataset or DataArray
        Engine output (its variable ``var``) or the series itself, dims (time, ...).
    var : str
        Series to test when ``obj`` is a Dataset (default ``"M"``).
    start : float or DataArray, optional
        First time of the averaged part (default: :func:`steady_state_start` of the series).
    dim : str
        Time dimension.
    n_batches : int
        The series after ``start`` is cut into this many consecutive batches (at least 4);
        their means, nearly independent when a batch is longer than the correlation time,
        are fitted by a straight line.

    Returns
    -------
    Dataset with ``drift`` and ``drift_sem``, dims (...), [1]
        Change of the fitted line across the averaged part divided by the mean, and its
        standard error: a steady series has ``|drift| <~ 2 drift_sem``; a stage still
        decaying towards its equilibrium (slowly, near the threshold) has ``drift < 0``
        well beyond that, and its average overestimates the steady value.  NaN for fewer
        than ``2 n_batches`` values or a non-positive mean.

    Examples
    --------
    >>> t = xr.DataArray(np.arange(1.0, 101.0), dims="time")
    >>> y = xr.DataArray(2.0 - 0.01 * t.values, dims="time", coords={"time": t})
    >>> round(float(steady_drift(y, start=1.0).drift), 3)   # from 1.99 to 1.0: -0.99 of 1.495
    -0.662
    """
    if not (isinstance(n_batches, (int, np.integer)) and n_batches >= 4):
        raise ValueError(f"n_batches={n_batches!r} must be an integer >= 4")
    y = require(obj, var, f"the drift test on {var!r}") if isinstance(obj, xr.Dataset) else obj
    if not isinstance(y, xr.DataArray):
        raise TypeError(f"obj must be a Dataset or DataArray, got {type(obj).__name__}")
    if dim not in y.dims:
        raise ValueError(f"dim={dim!r} is not a dimension of the series (dims {y.dims})")
    if start is None:
        start = steady_state_start(y, dim=dim).drop_vars("steady_detected")
    y = single_chunk(y, dim)
    drift, sem = xr.apply_ufunc(
        _drift, y, y[dim], start, kwargs={"n_batches": int(n_batches)},
        input_core_dims=[[dim], [dim], []], output_core_dims=[[], []], vectorize=True,
        dask="parallelized", output_dtypes=[float, float])
    name = y.name or "the series"
    return xr.Dataset({
        "drift": stamp(drift, "drift", units="1",
                       long_name=f"relative change of {name} across the averaged part (linear fit to "
                                 f"{n_batches} batch means)"),
        "drift_sem": stamp(sem, "drift_sem", units="1", long_name="standard error of drift"),
    })


def collapsed_stages(ds: xr.Dataset, dim: str = "Theta", *, fraction: float = 0.3,
                     span: float = 10.0) -> xr.DataArray:
    """Stages of a cessation series whose load collapsed during their averaged part.

    Parameters
    ----------
    ds : Dataset
        Stages of :func:`sedxr.dem.cessation` (or an archive, or the bundled summaries) with
        the load of every sampling window ``M_t`` (dims ``dim`` and one time dimension),
        its time since the stage start ``stage_time`` and the start of the averaged part
        ``time_start``.
    dim : str
        The Shields-number dimension of the stages (default ``"Theta"``).
    fraction : float
        A stage has collapsed when the running mean of ``M_t`` over ``span`` falls below
        ``fraction`` times the mean of ``M_t`` over the averaged part (default 0.3), in (0, 1).
    span : float, [sqrt(d/g~)]
        Length of the running mean (default 10 time units: 5 windows of the default 2 t).

    Returns
    -------
    DataArray of bool, dims of ``time_start``
        True where the load collapsed; False where the stage has no load (ceased, not run).

    Notes
    -----
    Section 4.1 of the paper: below a second threshold Θ_t^e > Θ_t^r transport is metastable;
    it decays towards the equilibrium load M_e ∝ Θ - Θ_t^r of eq. (1), then stops after a
    random time (or, here, stops and restarts), so a stage's mean load lies below M_e, and
    fitting it biases Θ_t^r upwards.  The paper estimates Θ_t^e as the smallest Θ at which
    short-time averages of M always remain close to M_e; this is that test over one stage.
    Measured on the campaign series (2026-12-18, 10 t running means, 300 t stages): stages with
    continuous transport keep 0.41-0.91 of their mean, collapsing ones fall to 0.00-0.22
    (s = 2.65, Ga = 100: five of its seven stages from 0.14 down), hence 0.3.

    Examples
    --------
    >>> t = np.arange(2.0, 101.0, 2.0)
    >>> mt = np.vstack([np.full(t.size, 0.1), np.where((t > 40) & (t < 70), 0.0, 0.1)])
    >>> ds = xr.Dataset({"M_t": (("Theta", "stage_time"), mt), "time_start": ("Theta", [0.0, 0.0])},
    ...                 coords={"Theta": [0.2, 0.1], "stage_time": t})
    >>> collapsed_stages(ds).values.tolist()
    [False, True]
    """
    if not (0.0 < float(fraction) < 1.0):
        raise ValueError(f"fraction = {fraction!r} is outside the valid range (0, 1)")
    if not (np.isfinite(span) and span > 0.0):
        raise ValueError(f"span = {span!r} must be a positive time in sqrt(d/g~)")
    purpose = "collapsed stages (the load of every sampling window)"
    mt, start, t = (require(ds, n, purpose) for n in ("M_t", "time_start", "stage_time"))
    if dim not in mt.dims:
        raise ValueError(f"dim={dim!r} is not a dimension of M_t (dims {mt.dims})")
    extra = [d for d in t.dims if d in mt.dims and d not in start.dims]
    if len(extra) != 1:
        raise ValueError(f"M_t needs one time dimension besides those of time_start; found {extra}")
    tdim = str(extra[0])
    step = float(np.nanmedian(np.diff(np.asarray(t.transpose(..., tdim).values, dtype=float), axis=-1)))
    n = max(1, int(round(span / step)))
    part = single_chunk(mt.where(t >= start), tdim)
    running = part.rolling({tdim: n}, center=True, min_periods=n).mean()
    mean = part.mean(tdim)
    out = (mean > 0) & (running.min(tdim) < float(fraction) * mean)
    return out.rename("collapsed").assign_attrs(
        units="1", long_name="load collapsed during the averaged part of the stage",
        comment=f"running mean of M_t over {span:g} t below {float(fraction):g} x the stage's mean load")


def _batch_sem(q, qq, keep, n_batches):
    """Batch-means standard errors of mean Q and of M = mean(Q)^2/mean(Q vq)."""
    ok = keep.astype(bool) & np.isfinite(q) & np.isfinite(qq)
    q, qq = q[ok], qq[ok]
    if q.size < 2 * n_batches:
        return np.nan, np.nan
    qb = np.array([b.mean() for b in np.array_split(q, n_batches)])
    qqb = np.array([b.mean() for b in np.array_split(qq, n_batches)])
    with np.errstate(divide="ignore", invalid="ignore"):
        mb = np.where((qqb > 0) & (qb > 0), qb * qb / qqb, 0.0)
    r = np.sqrt(n_batches)
    return qb.std(ddof=1) / r, mb.std(ddof=1) / r


def time_average(obj, start=None, stop=None, *, steady=None, dim: str = TIME, errors: bool = False,
                 n_batches: int = 5, **steady_kwargs):
    """Average engine output over a time window or over its detected steady state.

    Parameters
    ----------
    obj : Dataset or DataArray
        Engine output with dim ``time`` (a sweep may have other dims and NaN windows).
    start, stop : float or DataArray, optional, [time units]
        Keep windows with ``start <= time <= stop`` (``time`` is the end of each window).
        A DataArray gives one start per run of a sweep.
    steady : bool or str, optional
        Detect ``start`` by :func:`steady_state_start` on this series (``True``: ``"M"``
        for a Dataset, the array itself for a DataArray); overrides ``start``.
    dim : str
        Time dimension.
    errors : bool
        Add ``Q_sem`` and ``M_sem``: batch-means standard errors of the averaged Q and M
        (``n_batches`` contiguous batches of the kept windows; meaningful when a batch is
        longer than the correlation time of the series).
    n_batches : int
        Number of batches for ``errors`` (default 5).
    **steady_kwargs
        Passed to :func:`steady_state_start` (``max_fraction``, ``batch``).

    Returns
    -------
    Dataset or DataArray without ``dim``
        Means of every variable with ``dim``; the other variables unchanged; plus
        ``n_windows`` (windows averaged) and ``time_start`` (first window used), data
        variables of a Dataset and coordinates of a DataArray.  Grain snapshots
        (dims ``time`` and ``particle``) are dropped.  For a Dataset,
        ``Pt_zx``, ``Pt_zz``, ``vq``, ``M`` and ``vx_pdf`` are formed from the averaged sums
        (see Notes).

    Notes
    -----
    The paper's averages are ensemble averages, computed as time averages (Section 2.2).  A
    quantity nonlinear in the sampled sums must be formed from their averages: the kinetic
    stress ``P^t_zi = rho <v_z v_i> - rho <v_z> rho <v_i> / rho`` (eq. (3b)) from the mean
    moments, ``vbar_x^q = mean(int rho v_x^2 dz)/mean(Q)`` and ``M = mean(Q)^2/mean(int rho
    v_x^2 dz)`` (``int rho v_x^2 dz = Q vbar_x^q`` per window) and the histogram density from the
    summed counts.  Windows have equal length in one engine run, so plain means are
    time averages.

    Examples
    --------
    >>> steady = time_average(ds, steady="M")     # doctest: +SKIP
    >>> steady = ds.sed.time_average(start=50.0)  # doctest: +SKIP
    """
    if steady is not None and steady is not False:
        if isinstance(obj, xr.Dataset):
            var = "M" if steady is True else steady
            start = steady_state_start(obj, var, dim=dim, **steady_kwargs)
        else:
            if steady is not True:
                raise ValueError("for a DataArray pass steady=True (it is its own series)")
            start = steady_state_start(obj, dim=dim, **steady_kwargs)
        start = start.reset_coords(drop=True)
    elif steady_kwargs:
        raise TypeError(f"unexpected arguments {sorted(steady_kwargs)} (only with steady=...)")
    if dim not in obj.dims:
        raise ValueError(f"dim={dim!r} is not a dimension of the input (dims {tuple(obj.dims)})")
    t = obj[dim]
    keep = xr.ones_like(t, dtype=bool)
    if start is not None:
        keep = keep & (t >= start)
    if stop is not None:
        keep = keep & (t <= stop)

    def mean(da):
        return da.where(keep).mean(dim, keep_attrs=True)

    used = _used_windows(obj, keep, dim)
    if isinstance(obj, xr.DataArray):
        out = mean(obj)
        n = used.sum(dim).assign_attrs(units="1", long_name="number of sampling windows averaged")
        return out.assign_coords(n_windows=n, time_start=_first_time(t, used, dim))
    out = {}
    for name, da in obj.data_vars.items():
        if dim in da.dims and "particle" in da.dims:
            continue  # grain snapshots: a time mean of positions means nothing
        out[name] = mean(da) if dim in da.dims else da
    res = xr.Dataset(out, attrs=dict(obj.attrs))
    res = res.assign_coords({k: v for k, v in obj.coords.items() if dim not in v.dims})
    _recompute_nonlinear(res, obj, mean, dim)
    if errors:
        if all(n in obj for n in ("Q", "vq")):
            q = single_chunk(obj["Q"], dim)
            qq = single_chunk(obj["Q"] * obj["vq"], dim)
            qsem, msem = xr.apply_ufunc(
                _batch_sem, q, qq, keep.broadcast_like(q), kwargs={"n_batches": int(n_batches)},
                input_core_dims=[[dim]] * 3, output_core_dims=[[], []], vectorize=True,
                dask="parallelized", output_dtypes=[float, float])
            res["Q_sem"] = stamp(qsem, "Q_sem", units="1",
                                 long_name=f"standard error of the time-averaged Q ({n_batches} batch means), "
                                           "code units")
            res["M_sem"] = stamp(msem, "M_sem", units="1",
                                 long_name=f"standard error of the time-averaged load M ({n_batches} batch "
                                           "means), in units of rho_p d")
        else:
            require(obj, "Q" if "Q" not in obj else "vq", "errors=True (standard errors of Q and M)")
    # data variables, not coordinates: lazy coordinates would be compared (computed) whenever
    # two results are combined
    res["n_windows"] = used.sum(dim).assign_attrs(units="1", long_name="number of sampling windows averaged")
    res["time_start"] = _first_time(t, used, dim)
    how = "detected steady state (MSER)" if steady not in (None, False) else "given window"
    res.attrs["time_average"] = f"mean over the {how} along {dim!r}; nonlinear quantities from averaged sums"
    hist = obj.attrs.get("history", "")
    res.attrs["history"] = (hist + "\n" if hist else "") + f"sedxr {__version__} analysis.time_average"
    return res


def _used_windows(obj, keep, dim):
    """Windows in the average: kept and holding data (a sweep has NaN windows where its runs'
    time grids differ); judged on M, Q or the first variable with ``dim``."""
    if isinstance(obj, xr.Dataset):
        names = [n for n in ("M", "Q") if n in obj and dim in obj[n].dims]
        names = names or [n for n, v in obj.data_vars.items() if dim in v.dims and "particle" not in v.dims]
        if not names:
            return keep
        da = obj[names[0]]
    else:
        da = obj
    has = da.notnull()
    other = [d for d in has.dims if d in ("z", "vx_bin")]
    if other:
        has = has.any(other)
    return keep & has


def _first_time(t, keep, dim):
    out = t.where(keep).min(dim)
    out.attrs = {"units": t.attrs.get("units", "1"), "long_name": "first window time averaged"}
    return out


def _recompute_nonlinear(res, obj, mean, dim):
    """Form kinetic stresses, vq, M and the pdf from averaged sums (in place on ``res``)."""
    def has(*names):
        return all(n in obj and dim in obj[n].dims for n in names)

    if has("rho", "rho_vx", "rho_vz", "rho_vxvz", "rho_vzvz"):
        rho = res["rho"]
        pos = rho > 0
        safe = rho.where(pos, 1.0)
        for comp, m2, m1 in (("zx", "rho_vxvz", "rho_vx"), ("zz", "rho_vzvz", "rho_vz")):
            name = f"Pt_{comp}"
            if name in res:
                val = xr.where(pos, res[m2] - res[m1] * res["rho_vz"] / safe, 0.0)
                res[name] = val.assign_attrs(obj[name].attrs)
    if has("Q", "vq"):
        q = res["Q"]
        qq = mean(obj["Q"] * obj["vq"])
        res["vq"] = (qq / q.where(q != 0)).fillna(0.0).assign_attrs(obj["vq"].attrs)
        if "M" in res:
            res["M"] = (q * q / qq.where((qq > 0) & (q > 0))).fillna(0.0).assign_attrs(obj["M"].attrs)  # as the engine
    if has("vx_count") and "vx_pdf" in res and "vx_bin" in obj.dims:
        cnt = res["vx_count"]
        dv = float(np.diff(obj["vx_bin"].values).mean())
        tot = cnt.sum("vx_bin")
        res["vx_pdf"] = (cnt / (tot.where(tot > 0) * dv)).fillna(0.0).assign_attrs(obj["vx_pdf"].attrs)
