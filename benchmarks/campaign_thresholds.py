"""Simulated rebound thresholds of the paper's showcase conditions, and speed against error.

Pähtz & Durán (2018), Sections 3.1.2 and 4.1: step Θ down from a steady mobile bed, average the
load M of every stage over its steady part and extrapolate M(Θ) linearly to M = 0
(:func:`sedxr.dem.cessation`, :func:`sedxr.analysis.threshold_from_load`).  This script runs
named *series* (one cessation protocol each), every one in its own checkpoint folder, so an
interrupted campaign resumes stage by stage::

    python benchmarks/campaign_thresholds.py run  [--root /tmp/sedxr_campaign] [--workers 2] [NAME ...]
    python benchmarks/campaign_thresholds.py report  [--root ...]          # tables from the folders
    python benchmarks/campaign_thresholds.py archive [--root ...] [--out datasets/simulated_thresholds] [NAME ...]

``run`` executes the series (at most ``--workers`` processes); ``report`` prints the threshold
table, the speed-against-error table and the transport-layer diagnostics; ``archive`` writes the
small NetCDF summaries (no profiles) used by notebooks/04_simulated_thresholds.ipynb.

Each series is one call of the public :func:`sedxr.dem.cessation` (kicked start, spin-up
Shields number, checkpoint after every stage, wall time of every stage); the script adds the
named series, a process pool over them and the summaries.  The same protocol runs as a sweep
with the built-in ``dem.cessation`` task (``examples/campaign_*.toml``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

ROOT = Path("/tmp/sedxr_campaign")
ARCHIVE = Path(__file__).resolve().parents[1] / "datasets" / "simulated_thresholds"


@dataclass(frozen=True)
class Series:
    """One cessation protocol: the scene, the numerics and the Θ sequence."""

    name: str
    s: float
    Ga: float
    thetas: tuple
    length: float = 100.0
    layers: int = 10
    seed: int = 0
    dt_fraction: float = 1.0 / 50.0
    kn: float = 5000.0
    e: float = 0.9                         # normal restitution
    fluid_interval: int | None = None      # None: the largest stable value (<= 10)
    stage_duration: float = 300.0
    sample_every: float = 2.0
    spin_theta: float | None = None        # None: thetas[0]
    spinup: float = 300.0                  # a fresh bed erodes in a burst and is steady after ~250 t
    kick: float = 0.0                      # launch the surface grains at this speed (saltation)
    relax_fluid: bool = True               # fluid column relaxed to each stage's new Theta
    # fluid column height (also the top of the sampling grid) [d]; None: the engine's default,
    # 50 d above the sampling top.  The column's slow mode, time ~ H/(kappa u*), is what lags
    # behind a change of Theta or of the bed; 30 d keeps it short for bedload.
    column_height: float | None = 30.0
    stop_ratio: float = 0.02
    m_min_frac: float = 0.1                # fit only stages with M > m_min_frac * max(M)
    group: str = "showcase"                # "showcase", "speed" (s = 2.65 convergence study)
    varied: str = "baseline"               # which choice the speed study varies
    notes: str = ""

    @property
    def folder(self) -> Path:
        return ROOT / self.name


def _t(*v):
    return tuple(float(x) for x in v)


TH_265 = _t(0.16, 0.13, 0.11, 0.095, 0.083, 0.073, 0.064, 0.057, 0.051, 0.046, 0.041)
TH_11 = _t(0.18, 0.15, 0.125, 0.108, 0.095, 0.084, 0.075, 0.067, 0.06, 0.054, 0.048)
TH_2000 = _t(0.02, 0.016, 0.013, 0.0105, 0.0085, 0.007)
# on 1181 d transport is still steady at 0.007 (1.65 times the model's threshold): three stages more
TH_2000_LONG = TH_2000 + _t(0.0058, 0.0048, 0.004)

TH_SHORT = _t(0.13, 0.11, 0.095, 0.083, 0.073, 0.064, 0.057)   # speed study: the stages near threshold

BASE = Series("s2.65_Ga20_base", 2.65, 20.0, TH_265, spin_theta=0.2, varied="baseline",
              group="showcase")
SHORT = replace(BASE, thetas=TH_SHORT, group="speed")
SERIES = [
    # saltation (the longest); kn raised: at Theta = 0.02 and kn = 5000 an impact reached 0.52 d
    # overlap, at Theta = 0.03 and kn = 15000 0.51 d (grain speeds ~60 sqrt(g~ d))
    Series("s2000_Ga10", 2000.0, 10.0, TH_2000, length=100.0, layers=8, kn=30000.0,
           stage_duration=200.0, spin_theta=0.02, spinup=100.0, kick=6.0, m_min_frac=0.05, column_height=None,
           notes="kicked start (a static bed does not saltate at Theta = 0.03 within 120 t); kn = 30000"),
    # about one grain in flight at L = 100 d: a longer bed for saltation
    Series("s2000_Ga10_L400", 2000.0, 10.0, TH_2000, length=400.0, layers=8, kn=30000.0,
           stage_duration=200.0, spin_theta=0.02, spinup=100.0, kick=6.0, m_min_frac=0.05, column_height=None,
           notes="kicked start; kn = 30000; four times the bed of s2000_Ga10"),
    Series("s2000_Ga10_L400_seed1", 2000.0, 10.0, TH_2000, length=400.0, layers=8, kn=30000.0, seed=1,
           stage_duration=200.0, spin_theta=0.02, spinup=100.0, kick=6.0, m_min_frac=0.05, column_height=None,
           varied="seed", notes="kicked start; kn = 30000; s2000_Ga10_L400 with another seed"),
    # the paper's domain (Section 2: 1181 d, more than 10 bed layers), three seeds
    *(Series("s2000_Ga10_L1181" + (f"_seed{k}" if k else ""), 2000.0, 10.0, TH_2000_LONG, length=1181.0, layers=10,
             kn=30000.0, seed=k, stage_duration=200.0, spin_theta=0.02, spinup=100.0, kick=6.0, m_min_frac=0.05,
             column_height=None, group="paper_scale", varied="seed" if k else "baseline",
             notes="the paper's length and bed depth; kicked start; kn = 30000") for k in range(3)),
    BASE,
    Series("s1.1_Ga20", 1.1, 20.0, TH_11, length=50.0, spin_theta=0.22),
    # speed against error, s = 2.65, Ga = 20: one choice at a time, the 7 stages nearest threshold
    replace(SHORT, name="s2.65_L50", length=50.0, varied="length"),
    replace(SHORT, name="s2.65_T150", stage_duration=150.0, varied="stage_duration"),
    replace(SHORT, name="s2.65_dt30", dt_fraction=1.0 / 30.0, varied="dt_fraction"),
    replace(SHORT, name="s2.65_kn2000", kn=2000.0, varied="kn"),
    replace(SHORT, name="s2.65_lay6", layers=6, varied="layers"),
    replace(SHORT, name="s2.65_L200", length=200.0, varied="length"),
    # convergence in the domain length
    replace(SHORT, name="s2.65_L400", length=400.0, varied="length"),
    Series("s1.1_Ga20_L200", 1.1, 20.0, TH_11, length=200.0, spin_theta=0.22),
    Series("s1.1_Ga20_L400", 1.1, 20.0, TH_11, length=400.0, spin_theta=0.22),
    replace(SHORT, name="s2.65_L200_dt30", length=200.0, dt_fraction=1.0 / 30.0, varied="length+dt_fraction"),
    # the engine's default column (50 d above the sampling top, 76 d in all): its slow mode lags
    replace(SHORT, name="s2.65_L200_H76", length=200.0, column_height=None, varied="length+column_height"),
    # the paper's Section 2.2: bedload Q and Θ_t^r barely change between e = 0.9 and e = 0.01
    # (run with the restitution exact at every e: first-touch impulse, step <= 0.5/gamma_n)
    replace(SHORT, name="s2.65_L200_e0.9", length=200.0, varied="e", group="restitution"),
    replace(SHORT, name="s2.65_L200_e0.01", length=200.0, e=0.01, varied="e", group="restitution"),
    # defined but not run with the relaxed stage start (compute budget): a longer bed, longer
    # stages, a stiffer contact, another seed on a short bed
    replace(SHORT, name="s2.65_L800", length=800.0, varied="length"),
    replace(SHORT, name="s2.65_L200_T600", length=200.0, stage_duration=600.0, varied="length+stage_duration"),
    Series("s1.1_Ga20_L200_T900", 1.1, 20.0, TH_11, length=200.0, spin_theta=0.22, stage_duration=900.0,
           group="duration", varied="length+stage_duration"),
    replace(SHORT, name="s2.65_T600", stage_duration=600.0, varied="stage_duration"),
    replace(SHORT, name="s2.65_kn10000", kn=10000.0, varied="kn"),
    replace(SHORT, name="s2.65_L50_seed1", length=50.0, seed=1, varied="seed"),
]
BY_NAME = {x.name: x for x in SERIES}


# ------------------------------------------------------------------------------ running
def _params(sr: Series, theta_max: float):
    from sedxr import dem
    from sedxr.dem.scene import stable_fluid_interval

    p = dem.Params(dt_fraction=sr.dt_fraction, kn=sr.kn, e=sr.e)
    n = sr.fluid_interval or stable_fluid_interval(p, sr.s, sr.Ga, theta_max)
    return p.replace(fluid_interval=n)


def _wall(folder: Path) -> dict:
    f = folder / "wall.json"
    return json.loads(f.read_text()) if f.exists() else {"setup": None}


def run_series(sr: Series, root: Path = ROOT) -> str:
    """Run (or resume) one series in ``root/name`` with :func:`sedxr.dem.cessation`.

    The protocol checkpoints every finished stage in the folder (``scene.npz``, ``stages.nc``
    with every stage's wall time) and resumes after the last one; ``wall.json`` keeps the bed's
    size, the numerics and the wall time of building the bed.  A folder with ``bed0.npz``
    (a spun-up bed saved by earlier versions of this script) starts from it.
    """
    import xarray as xr

    from sedxr import dem

    folder = root / sr.name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "spec.json").write_text(json.dumps(asdict(sr)))
    thetas = np.asarray(sr.thetas, float)
    spin = sr.spin_theta if sr.spin_theta is not None else float(thetas[0])
    params = _params(sr, max(spin, float(thetas[0])))
    w = _wall(folder)
    start = dict(spinup=sr.spinup, spinup_theta=spin, kick=sr.kick)
    if (folder / "stages.nc").exists():  # resume: cessation loads its checkpoint
        scene = dem.Scene.load(folder / "scene.npz")
    elif (folder / "bed0.npz").exists():
        scene = dem.Scene.load(folder / "bed0.npz")
        start = dict(spinup=0.0, kick=0.0)
    else:
        t0 = time.perf_counter()
        heights = ({} if sr.column_height is None else
                   {"sample_height": sr.column_height, "column_height": sr.column_height})
        scene = dem.sediment_bed(sr.s, sr.Ga, spin, length=sr.length, layers=sr.layers, seed=sr.seed,
                                 params=params, **heights)
        w = {"setup": time.perf_counter() - t0, "n_grains": int(scene.n), "fluid_interval": int(params.fluid_interval),
             "dt": float(params.dt), "column_height": float(scene.column_height)}
        tmp = folder / "wall.json.tmp"
        tmp.write_text(json.dumps(w))
        os.replace(tmp, folder / "wall.json")
    out = dem.cessation(scene, thetas, stage_duration=sr.stage_duration, sample_every=sr.sample_every,
                        stop_ratio=sr.stop_ratio, relax_fluid=sr.relax_fluid, checkpoint=folder,
                        progress=False, **start)
    status = "finished" if out.sizes["Theta"] == thetas.size else f"ceased after {out.sizes['Theta']} stages"
    (folder / "done").write_text(status)
    with xr.open_dataset(folder / "stages.nc") as d:
        total = (w["setup"] or 0.0) + float(d.attrs.get("spinup_wall_time", np.nan)) + float(d.stage_wall_time.sum())
    return f"{sr.name}: {status}, wall {total:.0f} s"


# ------------------------------------------------------------------------------ analysis
def load_series(sr: Series, root: Path = ROOT):
    import xarray as xr

    f = root / sr.name / "stages.nc"
    if not f.exists():
        return None, None
    with xr.open_dataset(f) as d:
        ds = d.load()
    return ds, _wall(root / sr.name)


Q_FRAC = 0.02  # a stage with mean Q <= Q_FRAC * max(Q) has ceased (see fitted_load)


def fitted_load(ds, m_min_frac: float, q_frac: float = Q_FRAC):
    """The load the fit sees: M with ceased stages (mean Q <= q_frac max Q) removed, and the floor.

    Once the bed is static, ``M = Q^2 / int rho v_x^2 dz`` is not small: a coherent drift of
    the whole bed (Q ~ -1e-6 measured) gives M = mass of the free bed (3.2 rho_p d for 10 layers),
    so the floor ``m_min`` cannot exclude such stages; their mean Q (<= 0) does.
    """
    q_min = q_frac * float(ds.Q.max())
    m = ds.M.where(ds.Q > q_min)
    m_min = m_min_frac * float(m.max())
    return m, q_min, m_min


def fit(ds, sr: Series, m_min_frac: float | None = None, **kw):
    from sedxr.analysis import threshold_from_load

    frac = sr.m_min_frac if m_min_frac is None else m_min_frac
    m, q_min, m_min = fitted_load(ds, frac)
    res = threshold_from_load(m, m_min=m_min, m_err=ds.M_sem, on_error="nan", **kw)
    res.attrs["q_min"] = q_min
    return res, m_min


def layer_table(ds):
    """Transport-layer quantities and the model's relations at each steady stage."""
    from sedxr.analysis import model_comparison

    mc = model_comparison(ds, theta_rt="model", drag="sphere")
    return mc


def stage_summary(ds, res, *, m_min: float, q_min: float, setup: float, theta_rt_model: float):
    """The small per-stage Dataset of a cessation series (no profiles): loads, decays, drift,
    fit, transport-layer diagnostics, histograms and wall times.

    ``ds`` is the series' stage averages (:func:`sedxr.dem.cessation`), ``res`` its threshold fit
    (:func:`sedxr.analysis.threshold_from_load`); ``m_min``, ``q_min`` the fit's floors; ``setup``
    the wall time of building and spinning up the bed.  Shared by this script's series and by
    ``campaign_report.py --archive`` (sweep runs of the campaign).
    """
    import xarray as xr

    from sedxr.analysis import steady_drift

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
    out["used"] = ("Theta", res.used.sortby("Theta").reindex(Theta=ds.Theta.values).values.astype("int8"),
                   {"units": "1", "long_name": "stage used in the fit (1) or excluded (0)"})
    out["stage_wall_time"] = ("Theta", stage_wall, {"units": "s", "long_name": "wall time of the stage (one core)"})
    if "vx_count" in ds:  # the near-bed v_x histogram of each stage (Figure 9)
        out = out.assign_coords(vx_bin=("vx_bin", ds.vx_bin.values, dict(ds.vx_bin.attrs)))
        out["vx_count"] = (("Theta", "vx_bin"), ds.vx_count.values, dict(ds.vx_count.attrs))
    try:
        mc = layer_table(ds)
        for v, ln in (("mu_b", "bed friction coefficient mu_b"),
                      ("Vx", "transport-layer V_x, in sqrt((s-1) g d)"),
                      ("Vz", "transport-layer V_z, in sqrt((s-1) g d)"),
                      ("Ux", "transport-layer U_x, in sqrt((s-1) g d)"),
                      ("Z", "transport-layer thickness Z, in d"),
                      ("slip", "U_x - V_x, in sqrt((s-1) g d)"),
                      ("slip_model_mu", "U_x - V_x of eq. (7a) with the simulated mu_b"),
                      ("Vx_model", "V_x of eq. (7e) at the simulated U_x (model Theta_t^r)"),
                      ("Z_model", "Z of eq. (7c) with the simulated mu_b and V_z")):
            out[v] = ("Theta", mc[v].reindex(Theta=ds.Theta.values).values.astype(float),
                      {"units": "1", "long_name": ln})
    except Exception as exc:  # diagnostics are optional; the thresholds are not
        print(f"model_comparison failed: {exc!r}", file=sys.stderr)
    scal = {
        "theta_rt": (float(res.theta_rt), "simulated rebound threshold (linear extrapolation of M to 0)"),
        "theta_rt_std": (float(res.theta_rt_std), "standard error of theta_rt (weighted fit, M_sem)"),
        "theta_rt_std_scaled": (float(res.theta_rt_std) * max(1.0, math.sqrt(float(res.chi2) / max(int(res.dof), 1)))
                                if int(res.dof) > 0 else float("nan"),
                                "theta_rt_std inflated by sqrt(chi2/dof) when the points scatter more than M_sem"),
        "chi2": (float(res.chi2), "chi-square of the weighted fit"),
        "dof": (float(res.dof), "degrees of freedom of the fit"),
        "dM_dTheta": (float(res.dM_dTheta), "slope of the fitted line M(Theta), in rho_p d"),
        "intercept": (float(res.intercept), "fitted M at Theta = 0, in rho_p d"),
        "m_min": (m_min, "load floor of the fit (stages with M <= m_min excluded), in rho_p d"),
        "q_min": (q_min, "stages with mean Q <= q_min (ceased) excluded from the fit, rho_p d sqrt(g~ d)"),
        "theta_rt_model": (theta_rt_model, "analytical rebound threshold, drag='sphere'"),
        "wall_time": (setup + float(np.nansum(stage_wall)), "wall time of the series (one core)"),
        "wall_time_setup": (setup, "wall time of bed building and spin-up"),
    }
    for k, (val, ln) in scal.items():
        out[k] = ((), val, {"units": "s" if k.startswith("wall") else "1", "long_name": ln})
    return out


def summary(sr: Series, root: Path = ROOT):
    """Small Dataset: the series' steady loads, decays, fit, diagnostics and parameters."""
    import sedxr
    from sedxr.conventions import PAPER_REFERENCE

    ds, w = load_series(sr, root)
    if ds is None:
        return None
    res, m_min = fit(ds, sr)
    model = sedxr.rebound_threshold(sr.s, sr.Ga, drag="sphere")
    # the bed's building, and the spin-up (wall.json's setup held both before the protocol timed it)
    setup = (w["setup"] or 0.0) + float(np.nan_to_num(ds.attrs.get("spinup_wall_time", np.nan)))
    out = stage_summary(ds, res, m_min=m_min, q_min=float(res.attrs["q_min"]), setup=setup,
                        theta_rt_model=float(model.theta_rt))
    out.attrs = {
        "title": f"sedxr simulated threshold series {sr.name}: cessation protocol summary",
        "series": sr.name, "s": sr.s, "Ga": sr.Ga, "length": sr.length, "layers": sr.layers,
        "seed": sr.seed, "dt_fraction": sr.dt_fraction, "kn": sr.kn, "e": sr.e,
        "fluid_interval": int(w.get("fluid_interval", -1)), "dt": float(w.get("dt", np.nan)),
        "n_grains": int(w.get("n_grains", -1)),
        "stage_duration": sr.stage_duration, "sample_every": sr.sample_every,
        "spin_theta": float(sr.spin_theta or sr.thetas[0]), "spinup": sr.spinup, "kick": sr.kick,
        "relax_fluid": int(sr.relax_fluid),
        "column_height": float(w.get("column_height", np.nan)),
        "thetas_requested": list(sr.thetas), "stop_ratio": sr.stop_ratio, "m_min_frac": sr.m_min_frac,
        "group": sr.group, "varied": sr.varied, "notes": sr.notes,
        **({"hist_band": ds.attrs["hist_band"]} if "hist_band" in ds.attrs else {}),
        "fit": "threshold_from_load(M.where(Q > q_min), m_min=m_min, m_err=M_sem)",
        "units": "engine code units: length d, density rho_p, time sqrt(d/g~), g~ = (1 - 1/s) g; "
                 "M in rho_p d; Theta is the Shields number",
        "references": PAPER_REFERENCE,
        "history": f"sedxr {sedxr.__version__} benchmarks/campaign_thresholds.py "
                   f"(dem.cessation, analysis.threshold_from_load), {time.strftime('%Y-%m-%d')}",
    }
    return out


def truncated_average(ds, t_avg: float):
    """Post-hoc: the steady loads had each stage lasted only ``t_avg`` (from the stored decays)."""
    import xarray as xr

    from sedxr.analysis import time_average

    sel = ds[["Q_t", "M_t"]].sel(stage_time=slice(None, t_avg))
    q, m = sel.Q_t, sel.M_t
    fake = xr.Dataset({"Q": q, "vq": (q / m.where(m > 0)).fillna(0.0), "M": m}).rename(stage_time="time")
    avg = time_average(fake, steady="M", errors=True)
    return avg


def report(root: Path = ROOT):
    rows = []
    for sr in SERIES:
        sm = summary(sr, root)
        if sm is None:
            print(f"{sr.name:22s} (not run)")
            continue
        rows.append((sr, sm))
    print("\n== thresholds ==")
    print(f"{'series':22s} {'stages':>6s} {'th_rt':>8s} {'+-':>7s} {'+-sc':>7s} {'model':>7s} {'ratio':>6s} "
          f"{'slope':>6s} {'n_fit':>5s} {'wall[s]':>8s} {'grains':>6s}")
    for sr, sm in rows:
        print(f"{sr.name:22s} {sm.sizes['Theta']:6d} {float(sm.theta_rt):8.4f} {float(sm.theta_rt_std):7.4f} "
              f"{float(sm.theta_rt_std_scaled):7.4f} "
              f"{float(sm.theta_rt_model):7.4f} {float(sm.theta_rt / sm.theta_rt_model):6.2f} "
              f"{float(sm.dM_dTheta):6.2f} {int(sm.used.sum()):5d} {float(sm.wall_time):8.0f} "
              f"{sm.attrs['n_grains']:6d}")
    print("\n== stages (Theta, M, M_sem, time_start/T, M_drift, +-, mu_b, Vx, Vx_model, slip, slip_model_mu, "
          "Z, Z_model) ==")
    for sr, sm in rows:
        print(f"-- {sr.name}")
        for i in range(sm.sizes["Theta"]):
            g = lambda v: float(sm[v][i]) if v in sm else float("nan")  # noqa: E731, B023  (used at once)
            print(f"  {g('Theta'):7.4f} {g('M'):8.4f} {g('M_sem'):7.4f} {g('time_start') / sr.stage_duration:5.2f} "
                  f"{g('M_drift'):6.2f} {g('M_drift_sem'):5.2f} "
                  f"{g('mu_b'):5.2f} {g('Vx'):6.3f} {g('Vx_model'):6.3f} {g('slip'):6.3f} {g('slip_model_mu'):6.3f} "
                  f"{g('Z'):6.2f} {g('Z_model'):6.2f} {'*' if g('used') else ' '}")
    return rows


def posthoc(root: Path = ROOT, names=("s2.65_Ga20_base", "s1.1_Ga20", "s2000_Ga10")):
    """Free checks on stored runs: shorter averaging (truncated stages) and the fit's point selection."""
    from sedxr.analysis import threshold_from_load

    print("\n== post hoc: averaging time (stages truncated after T; the next stage still started "
          "from the full stage) and fit selection ==")
    for name in names:
        sr = BY_NAME[name]
        ds, _ = load_series(sr, root)
        if ds is None:
            continue
        res, _ = fit(ds, sr)
        print(f"-- {name}: full T={sr.stage_duration:g}: {float(res.theta_rt):.4f} +- {float(res.theta_rt_std):.4f}")
        for t_avg in (50.0, 100.0, 150.0, 200.0, 250.0):
            if t_avg >= sr.stage_duration:
                continue
            avg = truncated_average(ds, t_avg)
            m, _, m_min = fitted_load(avg, sr.m_min_frac)
            r = threshold_from_load(m, m_min=m_min, m_err=avg.M_sem, on_error="nan")
            print(f"   T_avg={t_avg:5.0f}: {float(r.theta_rt):.4f} +- {float(r.theta_rt_std):.4f}")
        for frac in (0.05, 0.2, 0.3):
            r, _ = fit(ds, sr, m_min_frac=frac)
            print(f"   m_min_frac={frac:4.2f}: {float(r.theta_rt):.4f} +- {float(r.theta_rt_std):.4f} "
                  f"(n={int(r.n_used)})")
        for npts in (4, 6):
            r, _ = fit(ds, sr, n_points=npts)
            print(f"   {npts} smallest Theta: {float(r.theta_rt):.4f} +- {float(r.theta_rt_std):.4f}")
        for tmax in TH_SHORT[:1]:
            if sr.s == 2.65:
                r, _ = fit(ds, sr, theta_max=tmax + 1e-9, theta_min=TH_SHORT[-1] - 1e-9)
                print(f"   same stages as the speed study ({TH_SHORT[-1]}..{tmax}): "
                      f"{float(r.theta_rt):.4f} +- {float(r.theta_rt_std):.4f}")


def archive(root: Path = ROOT, out: Path = ARCHIVE, series=SERIES):
    from sedxr.io import write_netcdf

    out.mkdir(parents=True, exist_ok=True)
    for sr in series:
        sm = summary(sr, root)
        if sm is None:
            continue
        write_netcdf(sm, out / f"{sr.name}.nc")
        print("wrote", out / f"{sr.name}.nc")


def main(argv=None):
    global ROOT
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("action", choices=["run", "report", "archive", "list"])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--root", default=str(ROOT))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ARCHIVE))
    a = ap.parse_intermixed_args(argv)
    ROOT = Path(a.root)
    chosen = [BY_NAME[n] for n in a.names] if a.names else SERIES
    if a.action == "list":
        for sr in chosen:
            print(sr.name, sr.varied, len(sr.thetas), "stages x", sr.stage_duration)
    elif a.action == "run":
        with ProcessPoolExecutor(max_workers=a.workers) as ex:
            futs = {ex.submit(run_series, sr, ROOT): sr.name for sr in chosen}
            for f in as_completed(futs):
                try:
                    print(f.result(), flush=True)
                except Exception as exc:
                    print(f"{futs[f]}: FAILED {exc!r}", flush=True)
    elif a.action == "report":
        report(ROOT)
        posthoc(ROOT)
    else:
        archive(ROOT, Path(a.out), chosen)


if __name__ == "__main__":
    main()
