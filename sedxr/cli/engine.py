"""Command line for the engine: ``sedxr simulate``, ``sedxr sweep``, ``sedxr archive``.

Registered on the ``sedxr`` parser by :func:`add_commands`::

    sedxr simulate examples/simulate_bedload.toml --out bed.nc
    sedxr sweep examples/sweep_small.toml            # resumable; rerun to finish
    sedxr archive examples/sweep_small               # counts, grid, failed runs
    sedxr archive examples/campaign_bedload --thresholds   # Θ_t^r of each cessation series
    sedxr archive examples/campaign_bedload examples/campaign_bedload_length --thresholds  # one table

The config formats are described in :mod:`sedxr.sweep` and in the commented examples under
``examples/``.  Invalid configs raise :class:`sedxr.sweep.ConfigError` (a ``ValueError``),
which :func:`sedxr.cli.main` prints as one line.
"""

from __future__ import annotations

import json
from pathlib import Path

from .types import output_file, positive_int

__all__ = ["add_commands"]


def _simulate(args) -> None:
    from .. import sweep

    cfg = sweep.validate_simulate_config(args.config)
    out = args.out or cfg["output"] or f"{Path(args.config).stem}.nc"
    ds = sweep.simulate(args.config, out, progress=not args.no_progress)
    sizes = ", ".join(f"{k}: {v}" for k, v in ds.sizes.items())
    print(f"wrote {out} ({sizes})")


def _sweep(args) -> None:
    from .. import sweep

    report = sweep.run(args.config, args.archive, address=args.address, n_workers=args.workers,
                       progress=not args.no_progress, extend=args.extend,
                       retry_failed=not args.skip_failed, verify=args.verify)
    print(report)
    if report.failed:
        print(f"{report.failed} run(s) failed; details: sedxr archive {report.archive}")
        raise SystemExit(1)


THRESHOLD_COLUMNS = [("s", "s", "{:g}"), ("Ga", "Ga", "{:g}"), ("length", "L", "{:g}"),
                     ("n_seeds", "seeds", "{:d}"), ("seeds", "Theta_t^r (each seed)", "{}"),
                     ("theta_rt", "mean", "{:.4f}"), ("spread", "spread", "{:.1%}"),
                     ("fit_error", "fit err", "{:.1%}"),
                     ("theta_rt_model", "model", "{:.4f}"), ("ratio", "ratio", "{:.2f}"),
                     ("grains", "grains", "{:.0f}"), ("wall_time", "wall [s]", "{:.0f}"),
                     ("stages_cpu_time", "stages cpu [s]", "{:.0f}")]


def _archive(args) -> None:
    from .. import sweep
    from .model import format_table

    if args.thresholds:
        table = sweep.threshold_conditions(sweep.cessation_thresholds(*args.path))
        # rows of several archives, or of configs of one archive that differ in more than the grid
        names = table.archive.values.tolist()
        archives, configs = set(names), set(zip(names, table.options.values.tolist()))
        print(format_table(table, [("archive", "archive", "{}")] * (len(archives) > 1)
                           + [("options", "options", "{}")] * (len(configs) > len(archives)) + THRESHOLD_COLUMNS))
        return
    if len(args.path) > 1:
        raise ValueError(f"{len(args.path)} archives given: several archives only with --thresholds")
    if args.json:
        print(json.dumps(sweep.counts(args.path[0])))
    else:
        print(sweep.describe(args.path[0]))


def add_commands(subparsers) -> None:
    """Register ``simulate``, ``sweep`` and ``archive`` on an argparse sub-parser set.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers()`` returned; each command sets ``func``.
    """
    p = subparsers.add_parser("simulate", help="one DEM-RANS run from a TOML config, written as NetCDF",
                              description="One engine run: [scene] (builder and its arguments, "
                                          "including s, Ga, Theta), [params], [run]; see "
                                          "examples/simulate_bedload.toml.")
    p.add_argument("config", help="TOML file")
    p.add_argument("--out", type=output_file,
                   help="NetCDF output (default: [simulate] output, else CONFIG's name with .nc in the current folder)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_simulate)

    s = subparsers.add_parser("sweep", help="a resumable grid of runs over (s, Ga, Theta) on dask",
                              description="Run a sweep config (see examples/sweep_small.toml) into a "
                                          "NetCDF archive; rerunning resumes and skips finished runs.")
    s.add_argument("config", help="TOML file")
    s.add_argument("--archive", help="archive folder (default: [sweep] archive of the config)")
    s.add_argument("--address", help="dask scheduler address (default: a LocalCluster on this machine)")
    s.add_argument("--workers", type=positive_int, help="LocalCluster worker processes (default: usable cores)")
    s.add_argument("--extend", action="store_true",
                   help="add this config's runs to an archive made with a different config")
    s.add_argument("--skip-failed", action="store_true", help="do not rerun runs that failed before")
    s.add_argument("--verify", choices=("checksum", "size"), default="checksum",
                   help="how finished files are checked on resume (default: checksum)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=_sweep)

    a = subparsers.add_parser("archive", help="what a sweep archive holds: counts, grid, failed runs")
    a.add_argument("path", nargs="+", help="archive folder (several with --thresholds: one table)")
    a.add_argument("--json", action="store_true", help="print only the counts, as JSON")
    a.add_argument("--thresholds", action="store_true",
                   help="the rebound threshold of each dem.cessation series, seeds combined, beside the model")
    a.set_defaults(func=_archive)
