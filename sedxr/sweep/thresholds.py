"""Rebound thresholds of the cessation series in sweep archives, one row per series or condition.

A ``dem.cessation`` sweep (:func:`sedxr.dem.cessation` at every grid point) writes one series
of Θ stages per run.  :func:`cessation_thresholds` extrapolates each finished series' load to
M = 0 (:func:`sedxr.analysis.threshold_from_load`, the paper's Section 4.1; ceased and collapsed
stages left out) and sets it beside the model's Θ_t^r (eqs (7a)-(7f)); :func:`threshold_conditions`
combines the seeds of each condition into a mean and a spread, the campaign table of
``benchmarks/campaign_report.py`` and ``sedxr archive --thresholds``; :func:`series_summary`
and :func:`write_series_summaries` write a finished series as the small per-stage file of
``datasets/simulated_thresholds`` (:func:`sedxr.datasets.load_simulated`).
"""

from __future__ import annotations

import json
import math
import time
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from ..analysis import ceased_stages, load, model_comparison, steady_drift, threshold_from_load
from ..conventions import PAPER_REFERENCE
from ..io import write_netcdf
from ..meta import SedxrWarning, __version__
from ..threshold import rebound_threshold
from .config import spec_key
from .errors import ArchiveError
from .manifest import Status, require_manifest

__all__ = ["cessation_thresholds", "threshold_conditions", "series_summary", "write_series_summaries"]

CONDITION_KEYS = ("s", "Ga", "length")
"""Grid keys that make a condition; every other key of a point (``seed``) tells its series apart."""


def setup_wall_time(entry, ds: xr.Dataset) -> float:
    """Wall time [s] of building and spinning up the bed of one finished cessation run.

    The manifest's wall time is that of the run's last attempt; a series resumed from its
    stage checkpoints in a later session ran its earlier stages (and its bed) before it.  So
    the setup is the last attempt's time beyond its stages where that covers the spin-up, else
    the spin-up's own time (``spinup_wall_time``, kept through the checkpoints).
    """
    wall = entry.get("wall_time")
    stages = float(np.nansum(ds.stage_wall_time.values))
    spin = float(ds.attrs.get("spinup_wall_time", np.nan))
    rest = np.nan if wall is None else float(wall) - stages
    return rest if not np.isfinite(spin) or rest >= spin else spin


GRAIN_VOLUME = math.pi / 6.0
"""Volume of a grain of the mean diameter, in d^3: a load M [rho_p d] on a length L [d] of the
quasi-2-D slab (one d wide) is M L / GRAIN_VOLUME such grains."""


def grains_in_transport(ds: xr.Dataset, fit: xr.Dataset, length: float) -> float:
    """Grain volumes in transport, M L / (pi d^3 / 6), at the lowest stage of the threshold fit.

    The grains that carry the extrapolation nearest the threshold: where they are a few, the
    series can die by a fluctuation above the rebound threshold (a finite-size effect; s = 1.1,
    Ga = 100 on 400 d, README "Simulated thresholds").  NaN where the fit gave no threshold.
    """
    m = load(ds).sortby("Theta").where(fit["used"]).dropna("Theta")
    ok = m.size and np.isfinite(float(fit["theta_rt"]))
    return float(m.values[0]) * float(length) / GRAIN_VOLUME if ok else np.nan


def _is_finished_series(entry) -> bool:
    return entry["status"] == Status.DONE and entry["spec"].get("task") == "dem.cessation"


def _finished_series(archive: Path, m_err: str = "M_sem"):
    """(run key, manifest entry, stage averages, threshold fit) of every finished cessation run."""
    for key, entry in require_manifest(archive)["runs"].items():
        if _is_finished_series(entry):
            with xr.open_dataset(archive / entry["file"]) as d:
                ds = d.load()
            yield key, entry, ds, threshold_from_load(ds, m_err=m_err, on_error="nan", levels=None)


def cessation_thresholds(*archives, m_err: str = "M_sem", drag: str = "sphere") -> xr.Dataset:
    """Θ_t^r of every finished ``dem.cessation`` run in the archives, beside the model's.

    Parameters
    ----------
    *archives : str or Path
        Sweep archive folders (:func:`sedxr.sweep.run`).  Runs of other tasks, and runs that
        are not finished, are skipped.
    m_err : str
        The stage error of the fit's weights (:func:`sedxr.analysis.threshold_from_load`).
    drag : {"sphere", ...}
        The model's drag law (:func:`sedxr.rebound_threshold`); the engine's grains are spheres.

    Returns
    -------
    xarray.Dataset
        Dimension ``series`` (one per run), sorted by archive, s, Ga, length and seed, with the
        coordinates ``archive``, ``file``, ``options`` (a short hash of the run's options: runs
        of two configs of one archive, e.g. two restitutions, differ in it), ``s``, ``Ga``,
        ``length``, ``seed`` and the variables
        ``theta_rt``, ``theta_rt_std`` (the fit's standard error; NaN where no threshold could
        be fitted), ``n_used``, ``n_stages``, ``grains`` (grain volumes in transport at the
        lowest fitted stage, :func:`grains_in_transport`), ``wall_time`` [s: the stages' and the setup's,
        :func:`setup_wall_time`, over every session a resumed series ran in],
        ``stages_cpu_time`` [s: the stages' CPU time, one core's work; NaN unless every stage
        recorded it, as series from before 2026-12-21 did not], ``theta_rt_model`` and ``ratio``
        (simulated / model).

    Raises
    ------
    sedxr.sweep.ArchiveError
        If no archive is given, one has no manifest, or none holds a finished cessation run.

    Examples
    --------
    >>> from sedxr import sweep
    >>> table = sweep.cessation_thresholds("examples/campaign_bedload")   # doctest: +SKIP
    >>> table.ratio.sel(series=(table.s == 2.65) & (table.Ga == 20)).values  # doctest: +SKIP
    array([0.96, 0.94])
    """
    if not archives:
        raise ArchiveError("cessation_thresholds needs at least one archive folder")
    rows = []
    for archive in map(Path, archives):
        for _, entry, ds, fit in _finished_series(archive, m_err):
            point = entry["spec"]["point"]
            wall = setup_wall_time(entry, ds) + float(np.nansum(ds.stage_wall_time.values))
            cpu = float(ds.stage_cpu_time.sum(skipna=False)) if "stage_cpu_time" in ds else np.nan
            rows.append({"archive": archive.name, "file": entry["file"], "options": spec_key(entry["spec"]["options"]),
                         **{k: point.get(k, np.nan) for k in CONDITION_KEYS}, "seed": int(point.get("seed", 0)),
                         "theta_rt": float(fit.theta_rt), "theta_rt_std": float(fit.theta_rt_std),
                         "n_used": int(fit.n_used), "n_stages": ds.sizes["Theta"],
                         "grains": grains_in_transport(ds, fit, point.get("length", ds.attrs.get("length", np.nan))),
                         "wall_time": wall, "stages_cpu_time": cpu})
    if not rows:
        raise ArchiveError(f"no finished dem.cessation run in {', '.join(map(str, archives))}")
    rows.sort(key=lambda r: (r["archive"], r["s"], r["Ga"], r["length"], r["seed"]))
    model = [float(rebound_threshold(r["s"], r["Ga"], drag=drag).theta_rt) for r in rows]
    col = lambda k: ("series", [r[k] for r in rows])  # noqa: E731
    out = xr.Dataset(
        {k: col(k) for k in ("theta_rt", "theta_rt_std", "n_used", "n_stages", "grains", "wall_time",
                             "stages_cpu_time")},
        coords={k: col(k) for k in ("archive", "file", "options", *CONDITION_KEYS, "seed")},
    )
    out["theta_rt_model"] = ("series", model)
    out["ratio"] = out.theta_rt / out.theta_rt_model
    units = {"theta_rt": "1", "theta_rt_std": "1", "theta_rt_model": "1", "ratio": "1", "wall_time": "s",
             "stages_cpu_time": "s", "length": "d"}
    for k, u in units.items():
        out[k].attrs["units"] = u
    out.theta_rt.attrs["long_name"] = "simulated rebound threshold, load extrapolated to M = 0"
    out.grains.attrs = {"units": "1", "long_name": "grain volumes in transport at the lowest fitted stage, "
                                                   "M L / (pi d^3 / 6)"}
    out.theta_rt_model.attrs["long_name"] = f"rebound threshold of the analytical model ({drag} drag)"
    out.attrs = {"title": "sedxr cessation thresholds of sweep archives",
                 "method": f"sedxr.analysis.threshold_from_load(ds, m_err={m_err!r}) per run; "
                           f"sedxr.rebound_threshold(s, Ga, drag={drag!r})",
                 "archives": ", ".join(str(a) for a in archives)}
    return out


def threshold_conditions(series: xr.Dataset) -> xr.Dataset:
    """The seeds of each condition (archive, options, s, Ga, length) of :func:`cessation_thresholds` combined.

    Parameters
    ----------
    series : xarray.Dataset
        What :func:`cessation_thresholds` returned.

    Returns
    -------
    xarray.Dataset
        Dimension ``condition`` with the coordinates ``archive``, ``options``, ``s``, ``Ga``, ``length``
        and the variables ``n_seeds`` (series with a threshold), ``theta_rt`` (their mean),
        ``spread`` (sample standard deviation over the mean; NaN for one seed),
        ``fit_error`` (the seeds' own fit errors ``theta_rt_std/theta_rt``, their root mean
        square: the uncertainty one series reports; where ``spread`` is much larger, the
        seeds differ by more than their fits can tell and one series' interval does not
        cover the condition's threshold), ``theta_rt_model``, ``ratio``, ``grains`` (the
        fewest grain volumes in transport at a seed's lowest fitted stage; NaN where the table
        has none), ``wall_time`` and ``stages_cpu_time`` (summed over the seeds; the latter NaN
        unless every seed recorded it) and ``seeds`` (the thresholds of the seeds, in seed
        order, as text).

    Examples
    --------
    >>> import xarray as xr
    >>> one = xr.Dataset({"theta_rt": ("series", [0.072, 0.074]), "theta_rt_model": ("series", [0.076] * 2),
    ...                   "wall_time": ("series", [700.0, 900.0])},
    ...                  coords={"archive": ("series", ["a", "a"]), "options": ("series", ["x", "x"]),
    ...                          "s": ("series", [2.65] * 2),
    ...                          "Ga": ("series", [20.0] * 2), "length": ("series", [200.0] * 2),
    ...                          "seed": ("series", [0, 1])})
    >>> c = threshold_conditions(one)
    >>> float(c.theta_rt[0]), round(float(c.spread[0]), 4), int(c.n_seeds[0])
    (0.073, 0.0194, 2)
    """
    keys = ("archive", "options", *CONDITION_KEYS)
    missing = [k for k in (*keys, "seed", "theta_rt", "theta_rt_model", "wall_time") if k not in series.variables]
    if missing or "series" not in series.dims:
        raise ValueError(f"series must be what cessation_thresholds returned; missing {missing or ['series']}")
    idx: dict[tuple, list[int]] = {}
    for i in range(series.sizes["series"]):
        idx.setdefault(tuple(series[k].values[i].item() for k in keys), []).append(i)
    rows = []
    for cond, members in idx.items():
        sub = series.isel(series=members).sortby("seed")
        th = sub.theta_rt.values
        ok = np.isfinite(th)
        mean = float(th[ok].mean()) if ok.any() else np.nan
        rel = (sub.theta_rt_std.values[ok] / th[ok]) if "theta_rt_std" in sub.variables else np.array([])
        rows.append({**dict(zip(keys, cond)), "n_seeds": int(ok.sum()), "theta_rt": mean,
                     "spread": float(th[ok].std(ddof=1) / mean) if ok.sum() > 1 else np.nan,
                     "fit_error": float(np.sqrt(np.mean(rel ** 2))) if rel.size else np.nan,
                     "theta_rt_model": float(sub.theta_rt_model.values[0]),
                     "grains": float(sub.grains.min()) if "grains" in sub.variables else np.nan,
                     "wall_time": float(sub.wall_time.sum()),
                     "stages_cpu_time": (float(sub.stages_cpu_time.sum(skipna=False))
                                         if "stages_cpu_time" in sub.variables else np.nan),
                     "seeds": " ".join(f"{v:.4f}" for v in th)})
    col = lambda k: ("condition", [r[k] for r in rows])  # noqa: E731
    out = xr.Dataset({k: col(k) for k in ("n_seeds", "theta_rt", "spread", "fit_error", "theta_rt_model", "grains",
                                          "wall_time", "stages_cpu_time", "seeds")},
                     coords={k: col(k) for k in keys})
    out["ratio"] = out.theta_rt / out.theta_rt_model
    out.spread.attrs = {"units": "1", "long_name": "seed spread: sample standard deviation / mean"}
    out.fit_error.attrs = {"units": "1", "long_name": "root mean square over the seeds of their fit errors "
                                                      "theta_rt_std / theta_rt"}
    out.attrs = dict(series.attrs, title="sedxr cessation thresholds by condition (seeds combined)")
    return out


LAYER_VARIABLES = (("mu_b", "bed friction coefficient mu_b"),
                   ("Vx", "transport-layer V_x, in sqrt((s-1) g d)"),
                   ("Vz", "transport-layer V_z, in sqrt((s-1) g d)"),
                   ("Ux", "transport-layer U_x, in sqrt((s-1) g d)"),
                   ("Z", "transport-layer thickness Z, in d"),
                   ("slip", "U_x - V_x, in sqrt((s-1) g d)"),
                   ("slip_model_mu", "U_x - V_x of eq. (7a) with the simulated mu_b"),
                   ("Vx_model", "V_x of eq. (7e) at the simulated U_x (model Theta_t^r)"),
                   ("Z_model", "Z of eq. (7c) with the simulated mu_b and V_z"))


def series_summary(ds: xr.Dataset, fit: xr.Dataset, *, m_min: float, q_min: float, setup: float,
                   theta_rt_model: float) -> xr.Dataset:
    """The small per-stage Dataset of a cessation series (no profiles).

    Loads and their errors, the decay of every stage (``M_t``, ``Q_t``), the drift of the
    averaged part (:func:`sedxr.analysis.steady_drift`), which stages the fit used, the
    transport-layer quantities beside eqs (7a), (7c), (7e) (:func:`sedxr.analysis.model_comparison`),
    the near-bed v_x histograms (Figure 9), wall times and the fit itself: the format of
    ``datasets/simulated_thresholds``.

    Parameters
    ----------
    ds : xarray.Dataset
        The series' stage averages (:func:`sedxr.dem.cessation`).
    fit : xarray.Dataset
        Its threshold fit (:func:`sedxr.analysis.threshold_from_load`).
    m_min, q_min : float
        The fit's load floor [rho_p d] and the Q below which a stage counts as ceased
        [rho_p d sqrt(g~ d)], recorded with the fit.
    setup : float
        Wall time of building and spinning up the bed [s].
    theta_rt_model : float
        The model's threshold at the series' (s, Ga).

    Returns
    -------
    xarray.Dataset
        On ``Theta`` (and ``stage_time``, ``vx_bin``), with scalar ``theta_rt``,
        ``theta_rt_std``, ``theta_rt_std_scaled``, ``chi2``, ``dof``, ``dM_dTheta``,
        ``intercept``, ``m_min``, ``q_min``, ``theta_rt_model``, ``wall_time``, ``wall_time_setup``,
        and ``stage_cpu_time``, ``stages_cpu_time`` where the stages recorded it.
        The layer quantities are left out, with a warning, where they cannot be computed.

    Examples
    --------
    >>> from sedxr import analysis, dem
    >>> ds = dem.cessation(scene, thetas=[0.15, 0.12, 0.1])                # doctest: +SKIP
    >>> fit = analysis.threshold_from_load(ds, m_err="M_sem")             # doctest: +SKIP
    >>> sm = series_summary(ds, fit, m_min=0.0, q_min=0.0, setup=0.0,
    ...                     theta_rt_model=0.076)                         # doctest: +SKIP
    """
    stage_wall = ds.stage_wall_time.values.astype(float)
    out = xr.Dataset(coords={"Theta": ds.Theta.values, "stage_time": ds.stage_time.values})
    out["Theta"].attrs = {"units": "1", "long_name": "Shields number of the stage"}
    out["stage_time"].attrs = dict(ds.stage_time.attrs)
    for v in ("M", "M_sem", "Q", "time_start", "n_windows"):
        out[v] = ("Theta", ds[v].values.astype(float), dict(ds[v].attrs))
    out["M"].attrs.update(units="1", long_name="steady transport load M = Q/vbar_x^q, in units of rho_p d")
    out["Q"].attrs.update(units="1", long_name="steady transport rate, in units of rho_p d sqrt(g~ d)")
    out["n_windows"].attrs.update(units="1", long_name="number of sampling windows averaged")
    out["M_t"] = (("Theta", "stage_time"), ds.M_t.values,
                  {"units": "1", "long_name": "load M of each sampling window (decay), in units of rho_p d"})
    out["Q_t"] = (("Theta", "stage_time"), ds.Q_t.values,
                  {"units": "1", "long_name": "transport rate of each sampling window, rho_p d sqrt(g~ d)"})
    drift = steady_drift(ds.M_t, start=ds.time_start - 1e-9, dim="stage_time")
    out["M_drift"] = ("Theta", drift.drift.values, dict(drift.drift.attrs))
    out["M_drift_sem"] = ("Theta", drift.drift_sem.values, dict(drift.drift_sem.attrs))
    out["used"] = ("Theta", fit.used.sortby("Theta").reindex(Theta=ds.Theta.values).values.astype("int8"),
                   {"units": "1", "long_name": "stage used in the fit (1) or excluded (0)"})
    out["stage_wall_time"] = ("Theta", stage_wall, {"units": "s", "long_name": "wall time of the stage (one core)"})
    if "stage_cpu_time" in ds:  # series run before 2026-12-21 recorded the wall time only
        out["stage_cpu_time"] = ("Theta", ds.stage_cpu_time.values.astype(float),
                                 {"units": "s", "long_name": "CPU time of the stage (one core; NaN: not recorded)"})
    if "vx_count" in ds:  # the near-bed v_x histogram of each stage (Figure 9)
        out = out.assign_coords(vx_bin=("vx_bin", ds.vx_bin.values, dict(ds.vx_bin.attrs)))
        out["vx_count"] = (("Theta", "vx_bin"), ds.vx_count.values, dict(ds.vx_count.attrs))
    try:
        mc = model_comparison(ds, theta_rt="model", drag="sphere")
    except ValueError as exc:  # the layer diagnostics are optional; the thresholds are not
        warnings.warn(f"series_summary: no transport-layer quantities ({exc})", SedxrWarning, stacklevel=2)
    else:
        for v, ln in LAYER_VARIABLES:
            out[v] = ("Theta", mc[v].reindex(Theta=ds.Theta.values).values.astype(float),
                      {"units": "1", "long_name": ln})
    dof = int(fit.dof)
    scal = {
        "theta_rt": (float(fit.theta_rt), "simulated rebound threshold (linear extrapolation of M to 0)"),
        "theta_rt_std": (float(fit.theta_rt_std), "standard error of theta_rt (weighted fit, M_sem)"),
        "theta_rt_std_scaled": (float(fit.theta_rt_std) * max(1.0, math.sqrt(float(fit.chi2) / max(dof, 1)))
                                if dof > 0 else float("nan"),
                                "theta_rt_std inflated by sqrt(chi2/dof) when the points scatter more than M_sem"),
        "chi2": (float(fit.chi2), "chi-square of the weighted fit"),
        "dof": (float(dof), "degrees of freedom of the fit"),
        "dM_dTheta": (float(fit.dM_dTheta), "slope of the fitted line M(Theta), in rho_p d"),
        "intercept": (float(fit.intercept), "fitted M at Theta = 0, in rho_p d"),
        "m_min": (m_min, "load floor of the fit (stages with M <= m_min excluded), in rho_p d"),
        "q_min": (q_min, "stages with mean Q <= q_min (ceased) excluded from the fit, rho_p d sqrt(g~ d)"),
        "theta_rt_model": (theta_rt_model, "analytical rebound threshold, drag='sphere'"),
        "wall_time": (setup + float(np.nansum(stage_wall)), "wall time of the series (one core)"),
        "wall_time_setup": (setup, "wall time of bed building and spin-up"),
    }
    if "stage_cpu_time" in out:
        scal["stages_cpu_time"] = (float(out.stage_cpu_time.sum(skipna=False)),
                                   "CPU time of the stages (one core; NaN unless every stage recorded it)")
    for k, (val, ln) in scal.items():
        out[k] = ((), val, {"units": "s" if k.endswith("_time") or k.startswith("wall") else "1", "long_name": ln})
    return out


def write_series_summaries(archive, out) -> list[Path]:
    """Write every finished ``dem.cessation`` run of ``archive`` as a :func:`series_summary` file.

    Each file is ``<archive>_s<s>_Ga<Ga>_L<length>_seed<seed>.nc`` in ``out`` (written
    atomically; ``_<run key>`` appended where two finished runs of the archive share the point, so a
    file written before the second one finished keeps its shorter name beside the two), with
    the series' numerics and provenance in its attributes: the format of
    ``datasets/simulated_thresholds`` (:func:`sedxr.datasets.load_simulated`).  The fit is
    :func:`sedxr.analysis.threshold_from_load` with ``m_err="M_sem"`` (ceased and collapsed
    stages left out).

    Parameters
    ----------
    archive : str or Path
        A sweep archive (:func:`sedxr.sweep.run`).
    out : str or Path
        The folder to write into (created if missing).

    Returns
    -------
    list of Path
        The files written, in the manifest's order.

    Examples
    --------
    >>> from sedxr import sweep
    >>> sweep.write_series_summaries("examples/campaign_bedload", "summaries")   # doctest: +SKIP
    [PosixPath('summaries/campaign_bedload_s2.65_Ga0.5_L200_seed0.nc'), ...]
    """
    archive, out = Path(archive), Path(out)
    out.mkdir(parents=True, exist_ok=True)

    def stem(point):
        return f"{archive.name}_s{point['s']:g}_Ga{point['Ga']:g}_L{point['length']:g}_seed{point['seed']}"
    # two finished runs of one archive at the same point (e.g. two restitutions): the key tells them apart
    names = [stem(e["spec"]["point"]) for e in require_manifest(archive)["runs"].values() if _is_finished_series(e)]
    written = []
    for key, entry, ds, fit in _finished_series(archive):
        point, path = entry["spec"]["point"], archive / entry["file"]
        q_first = float(ds.Q.sel(Theta=ds.Theta.max()))
        spec = json.loads(ds.attrs["sedxr_sweep_spec"])
        opts, prm = spec["options"], spec["options"]["params"]
        name = stem(point)
        name = f"{name}_{key}" if names.count(name) > 1 else name
        model = float(rebound_threshold(point["s"], point["Ga"], drag="sphere").theta_rt)
        sm = series_summary(ds, fit, m_min=0.0, q_min=float(ds.attrs["stop_ratio"]) * q_first,
                            setup=setup_wall_time(entry, ds), theta_rt_model=model)
        start = ds.attrs["relax_fluid"]
        sm.attrs = {
            "title": f"sedxr simulated threshold series {name}: cessation protocol summary",
            "series": name, "s": point["s"], "Ga": point["Ga"], "length": point["length"],
            "layers": opts["scene"].get("layers", 10), "seed": point["seed"], "dt_fraction": prm["dt_fraction"],
            "kn": prm["kn"], "e": prm["e"], "dt": float(ds.attrs["dt"]), "n_grains": int(ds.attrs["n_grains"]),
            "stage_duration": float(ds.attrs["stage_duration"]), "sample_every": float(ds.attrs["sample_every"]),
            "spin_theta": float(ds.attrs["spinup_theta"]), "spinup": float(ds.attrs["spinup"]),
            "kick": float(ds.attrs["kick"]),
            "relax_fluid": start if start == "scale" else int(start),
            "column_height": float(opts["scene"].get("column_height", np.nan)),
            "thetas_requested": list(opts["cessation"]["thetas"]),
            "theta_relative_to": ds.attrs.get("theta_relative_to", "absolute"),
            "stop_ratio": float(ds.attrs["stop_ratio"]), "m_min_frac": 0.0,
            "group": archive.name, "varied": "seed" if point["seed"] else "baseline",
            "notes": f"sweep run {path.name} of {archive.name} "
                     f"({int(ceased_stages(ds).sum())} ceased stage(s) left out of the fit)",
            "hist_band": ds.attrs["hist_band"],
            "fit": "threshold_from_load(ds, m_err='M_sem') (ceased stages, Q <= stop_ratio x the first stage's, "
                   "and collapsed stages, analysis.collapsed_stages, left out)",
            "units": "engine code units: length d, density rho_p, time sqrt(d/g~), g~ = (1 - 1/s) g; "
                     "M in rho_p d; Theta is the Shields number",
            "references": PAPER_REFERENCE,
            "history": f"sedxr {__version__} sedxr sweep (dem.cessation), summarised by "
                       f"sedxr.sweep.write_series_summaries, {time.strftime('%Y-%m-%d')}",
        }
        extra = {k: v for k, v in prm.items() if k in ("friction_limit", "absorb_height", "absorb_rate")}
        sm.attrs.update(extra)
        write_netcdf(sm, out / f"{name}.nc")
        written.append(out / f"{name}.nc")
    return written
