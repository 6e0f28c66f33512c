"""The campaign's condition table and stage diagnostics from its sweep archives (issue 11).

    python benchmarks/campaign_report.py examples/campaign_bedload [examples/campaign_saltation ...]
    python benchmarks/campaign_report.py examples/campaign_bedload --stages     # + per-stage layer table
    python benchmarks/campaign_report.py examples/campaign_bedload --refit      # + the model's parameters refitted
    python benchmarks/campaign_report.py examples/campaign_bedload --attribution  # + each series' own parameters
    python benchmarks/campaign_report.py examples/campaign_bedload --friction     # + mu_b by Im and Θ/Θ_t^r
    python benchmarks/campaign_report.py examples/campaign_bedload --archive datasets/simulated_thresholds

Public API only, as a user would: every finished run of a ``dem.cessation`` sweep
(:func:`sedxr.sweep.run`) is one series, its threshold and the condition table (seeds combined)
those of :func:`sedxr.sweep.cessation_thresholds` and :func:`sedxr.sweep.threshold_conditions`
(``sedxr archive --thresholds`` prints the same table for one archive).  ``--refit`` fits μ_b^o, α, β, γ
and Z_Δ to the stages that entered the threshold fits (:func:`sedxr.analysis.refit_parameters`;
eqs (7d), (7e) on the stages below 1.5 Θ_t^r of their series) and compares the model with the
refitted and with the paper's parameters against the simulated thresholds.  ``--attribution``
refits them to each series alone and solves the model with one own parameter at a time and with
all five: which parameter's difference from the paper's makes a series' miss.  ``--friction``
groups μ_b of the fitted stages by the impact number Im = Ga sqrt(s + 0.5) and by Θ/Θ_t^r, the
axis of the paper's Figure S2a, on which it finds μ_b "relatively constant".  ``--archive OUT``
writes each finished series as a small summary (:func:`sedxr.sweep.write_series_summaries`: no
profiles) named ``<archive>_s<s>_Ga<Ga>_L<L>_seed<k>.nc`` into OUT, the format of
``datasets/simulated_thresholds`` (:func:`sedxr.datasets.load_simulated`).  Prints; asserts
nothing.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import xarray as xr

import sedxr
from sedxr.analysis import (
    REFIT_PARAMETERS,
    model_comparison,
    own_parameter_thresholds,
    refit_parameters,
    threshold_from_load,
)
from sedxr.cli.engine import THRESHOLD_COLUMNS
from sedxr.cli.model import format_table
from sedxr.sweep import cessation_thresholds, threshold_conditions, write_series_summaries
from sedxr.threshold import ModelParameters


def series_rows(archives: list[Path], stages: bool):
    """One row per series (:func:`sedxr.sweep.cessation_thresholds`), with its stages and fit
    when ``stages``."""
    table = cessation_thresholds(*archives)
    folders = {a.name: a for a in archives}
    rows = []
    for i in range(table.sizes["series"]):
        r = table.isel(series=i)
        row = {k: r[k].item() for k in ("archive", "s", "Ga", "length", "seed", "theta_rt", "wall_time")}
        row |= {"std": float(r.theta_rt_std), "model": float(r.theta_rt_model)}
        if stages:
            with xr.open_dataset(folders[row["archive"]] / r.file.item()) as d:
                ds = d.load()
            row["stages"] = (ds, threshold_from_load(ds, m_err="M_sem", on_error="nan", levels=None))
            row["layer"] = model_comparison(ds, theta_rt="model", drag="sphere")
        rows.append(row)
    return table, rows


def stage_table(rows):
    print("\nper stage: Θ, M, M_sem, used, mu_b, Z, Z (7c), V_x, V_x (7e), U_x - V_x, (7a)")
    for r in rows:
        ds, fit = r["stages"]
        mc = r["layer"]
        print(f"-- s = {r['s']:g}, Ga = {r['Ga']:g}, L = {r['length']:g}, seed {r['seed']}: "
              f"Θ_t^r = {r['theta_rt']:.4f} ± {r['std']:.4f}")
        for th in ds.Theta.values[::-1]:
            g = {v: float(mc[v].sel(Theta=th)) for v in ("mu_b", "Z", "Z_model", "Vx", "Vx_model", "slip",
                                                          "slip_model_mu")}
            print(f"   {th:7.4f} {float(ds.M.sel(Theta=th)):8.4f} {float(ds.M_sem.sel(Theta=th)):7.4f} "
                  f"{'*' if bool(fit.used.sel(Theta=th)) else ' '} {g['mu_b']:5.2f} {g['Z']:5.2f} {g['Z_model']:5.2f} "
                  f"{g['Vx']:6.3f} {g['Vx_model']:6.3f} {g['slip']:6.3f} {g['slip_model_mu']:6.3f}")


def series_layer(r):
    """One series' layer quantities (``model_comparison``) with its s, Ga, and the stages of its
    threshold fit."""
    ds, fit = r["stages"]
    lay = r["layer"][["mu_b", "Vx", "Vz", "Ux", "Z"]].reset_coords(drop=True).assign(s=r["s"], Ga=r["Ga"])
    return lay, fit.used.reindex_like(lay.Theta, fill_value=False).astype(bool).reset_coords(drop=True)


def model_threshold(r, **params):
    return float(sedxr.rebound_threshold(r["s"], r["Ga"], drag="sphere", params=ModelParameters(**params)).theta_rt)


def refit_table(rows, residuals="figure"):
    parts = []
    for k, r in enumerate(rows):
        lay, used = series_layer(r)
        lay = lay.assign(used=used, theta_rt=r["theta_rt"])
        # every series has its own Θ: stages are indexed within the series
        lay = lay.assign(Theta_value=lay.Theta).swap_dims(Theta="stage").drop_vars("Theta")
        parts.append(lay.assign_coords(stage=np.arange(lay.sizes["stage"])).expand_dims(series=[k]))
    ds = xr.concat(parts, "series", join="outer", coords="different", compat="equals")
    ok = ds.used.fillna(False).astype(bool) & np.isfinite(ds.theta_rt)
    near = ok & (ds.Theta_value < 1.5 * ds.theta_rt)
    fit = refit_parameters(ds, stages=ok, near_threshold=near, dim="stage", theta=ds.Theta_value,
                           residuals=residuals)
    values = {p: float(fit.value.sel(param=p)) for p in fit.param.values}
    print(f"\nrefit over {len(rows)} series ({int(ok.sum())} stages; eqs (7d), (7e): {int(near.sum())}; "
          f"{residuals} residuals)")
    print(f"{'param':>8} {'refit':>8} {'± SE':>8} {'paper':>7} {'n':>4} {'rms resid':>9}")
    for p in fit.param.values:
        f = fit.sel(param=p)
        print(f"{p:>8} {float(f.value):8.3f} {float(f.std_error):8.3f} {float(f.paper_value):7.3f} "
              f"{int(f.n_points):4d} {float(f.rms_residual):9.4f}")
    print(f"\n{'s':>7} {'Ga':>6} {'seed':>4} {'simulated':>9} {'paper params':>12} {'refitted':>9}")
    for r in rows:
        print(f"{r['s']:7g} {r['Ga']:6g} {r['seed']:4d} {r['theta_rt']:9.4f} {model_threshold(r):12.4f} "
              f"{model_threshold(r, **values):9.4f}")
    return fit


def attribution_table(rows):
    """Each series' own parameters and the model solved with them
    (:func:`sedxr.analysis.own_parameter_thresholds`): simulated/model with the paper's
    parameters, with one own parameter at a time and with all five own."""
    names = list(REFIT_PARAMETERS)
    print("\nper series: own parameters (refitted to its stages) and simulated/model with the paper's "
          "parameters, one own parameter at a time, and all five own")
    print(f"{'s':>7} {'Ga':>6} {'L':>5} {'seed':>4} {'n':>3} " + " ".join(f"{p:>7}" for p in names)
          + f" {'paper':>6} " + " ".join(f"{p:>7}" for p in names) + f" {'all':>6}")
    for r in rows:
        lay, used = series_layer(r)
        if not np.isfinite(r["theta_rt"]) or int(used.sum()) < 2:
            continue
        own = own_parameter_thresholds(lay, theta_rt=r["theta_rt"], stages=used)
        print(f"{r['s']:7g} {r['Ga']:6g} {r['length']:5g} {r['seed']:4d} {int(used.sum()):3d} "
              + " ".join(f"{float(v):7.3f}" for v in own.value.values)
              + f" {float(own.theta_rt / own.theta_rt_paper):6.2f} "
              + " ".join(f"{float(x):7.2f}" for x in own.theta_rt / own.theta_rt_one)
              + f" {float(own.theta_rt / own.theta_rt_own):6.2f}")


def friction_table(rows, im_edges=(0, 5, 50, 150, 250, np.inf), ratio_edges=(1, 1.3, 1.6, 2, 3, np.inf)):
    """μ_b of the stages that entered the threshold fits, grouped by Im = Ga sqrt(s + 0.5) and by
    Θ/Θ_t^r (the axis of the paper's Figure S2a): the number of stages, mean and standard
    deviation per group."""
    im, ratio, mu = [], [], []
    for r in rows:
        if not np.isfinite(r["theta_rt"]):
            continue
        lay, used = series_layer(r)
        m = lay.mu_b.where(used).values
        ok = np.isfinite(m)
        mu.append(m[ok])
        ratio.append(lay.Theta.values[ok] / r["theta_rt"])
        im.append(np.full(ok.sum(), r["Ga"] * np.sqrt(r["s"] + 0.5)))
    im, ratio, mu = (np.concatenate(v) for v in (im, ratio, mu))
    print(f"\nmu_b of the fitted stages ({mu.size}; paper: 0.63)")
    for name, x, edges in (("Im", im, im_edges), ("Θ/Θ_t^r", ratio, ratio_edges)):
        print(f"{name:>8} {'from':>6} {'to':>6} {'stages':>6} {'mean':>6} {'std':>6}")
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (x >= lo) & (x < hi)
            if sel.any():
                print(f"{'':>8} {lo:6g} {hi:6g} {int(sel.sum()):6d} {mu[sel].mean():6.3f} {mu[sel].std():6.3f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("archives", nargs="+", type=Path)
    ap.add_argument("--stages", action="store_true", help="also the per-stage transport-layer table")
    ap.add_argument("--refit", action="store_true", help="also refit the model's parameters to the stages")
    ap.add_argument("--attribution", action="store_true",
                    help="also each series' own parameters and the model solved with them")
    ap.add_argument("--friction", action="store_true", help="also mu_b grouped by Im and by Θ/Θ_t^r")
    ap.add_argument("--residuals", nargs="+", default=["figure"], choices=["figure", "relative", "absolute"],
                    help="residuals of the refit (sedxr.analysis.refit_parameters; several: one refit each)")
    ap.add_argument("--archive", type=Path, help="write the finished series as summaries into this folder")
    a = ap.parse_args(argv)
    if a.archive:
        for arc in a.archives:
            for path in write_series_summaries(arc, a.archive):
                print("wrote", path)
        return
    table, rows = series_rows(a.archives, a.stages or a.refit or a.attribution or a.friction)
    print(format_table(threshold_conditions(table), [("archive", "archive", "{}"), *THRESHOLD_COLUMNS]))
    if a.stages:
        stage_table(rows)
    if a.refit:
        for residuals in a.residuals:
            refit_table(rows, residuals)
    if a.attribution:
        attribution_table(rows)
    if a.friction:
        friction_table(rows)


if __name__ == "__main__":
    main()
