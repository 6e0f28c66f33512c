"""Command line for the analytical model: ``sedxr threshold``, ``sedxr compare``, ``sedxr diagram``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from . import uncertainty
from .types import drag_law, finite_float, output_file, output_folder

__all__ = ["add_commands", "format_table"]


def format_table(ds: xr.Dataset, columns) -> str:
    """Fixed-width text table of the given (name, header, format) columns over all points of ``ds``.

    Parameters
    ----------
    ds : xarray.Dataset
        Model output (:func:`sedxr.rebound_threshold` and the like) with the variable
        ``theta_rt``: one row per point of the dimensions of ``theta_rt`` (one row if it is
        a scalar).  Every column's name must be a variable or coordinate of ``ds``.
    columns : sequence of (str, str, str)
        ``(name, header, format)`` per column, left to right: the variable, the header text
        and a :meth:`str.format` pattern for one value (``"{:d}"`` needs integers), as in
        ``MODEL_COLUMNS`` and ``DIMENSIONAL_COLUMNS``.

    Returns
    -------
    str
        The header, a rule of dashes and one line per point; columns right-aligned and
        separated by two spaces.

    Examples
    --------
    >>> ds = xr.Dataset({"theta_rt": ("s", [0.0791, 0.0107])}, coords={"s": [2.65, 2000.0]})
    >>> print(format_table(ds, [("s", "s", "{:g}"), ("theta_rt", "Theta_t^r", "{:.3g}")]))
       s  Theta_t^r
    ----  ---------
    2.65     0.0791
    2000     0.0107
    """
    flat = ds.reset_coords()[[c[0] for c in columns if c[0] in ds.variables]]
    flat = flat.stack(point=list(ds["theta_rt"].dims)) if ds["theta_rt"].dims else flat.expand_dims("point")
    rows = [[h for _, h, _ in columns]]
    for i in range(flat.sizes["point"]):
        pt = flat.isel(point=i)
        rows.append([_cell(pt[name].item(), fmt) for name, _, fmt in columns])
    widths = [max(len(r[j]) for r in rows) for j in range(len(columns))]
    lines = ["  ".join(v.rjust(w) for v, w in zip(r, widths)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _cell(value, fmt: str) -> str:
    return "-" if isinstance(value, float) and np.isnan(value) else fmt.format(value)


MODEL_COLUMNS = [("s", "s", "{:.6g}"), ("Ga", "Ga", "{:.6g}"), ("theta_rt", "Theta_t^r", "{:.5g}"),
                 ("Re_d", "Re_d", "{:.4g}"), ("Ux", "U_x", "{:.4g}"), ("Vx", "V_x", "{:.4g}"),
                 ("Vz", "V_z", "{:.4g}"), ("Z", "Z", "{:.4g}"), ("S", "S", "{:.3f}"),
                 ("n_roots", "roots", "{:d}")]
DIMENSIONAL_COLUMNS = [("d", "d [um]", "{:.4g}"), ("u_star_t", "u*_t [m/s]", "{:.4g}"),
                       ("tau_t", "tau_t [Pa]", "{:.4g}")]


def _model_kwargs(args):
    return {"drag": args.drag, "c_coh": args.c_coh}


def _threshold(args):
    from ..environment import Environment
    from ..io import write_netcdf
    from ..threshold import rebound_threshold

    kwargs = _model_kwargs(args)
    dimensional = [f"--{k.replace('_', '-')}" for k in ("d", "preset", "rho_p", "rho_f", "nu", "g", "T", "d_gsd",
                                                         "rho_p_range") if getattr(args, k) is not None]
    if dimensional and (args.s is not None or args.Ga is not None):
        raise ValueError(f"give --s and --Ga, or the dimensional form ({', '.join(dimensional)}), not both: "
                         "s and Ga follow from the grain and the fluid")
    if uncertainty.is_uncertain(args):
        return uncertainty.threshold_interval(args, kwargs)
    if args.d is not None:
        fluid = {k: getattr(args, k) for k in ("rho_p", "rho_f", "nu", "g") if getattr(args, k) is not None}
        d = np.asarray(args.d, dtype=float)
        if args.preset:
            env = Environment.preset(args.preset, d=d, T=None if args.T is None else args.T[0], **fluid)
        else:
            missing = [k for k in ("rho_p", "rho_f", "nu") if k not in fluid]
            if missing:
                raise SystemExit("sedxr threshold: --d needs --preset or all of --rho-p --rho-f --nu "
                                 f"(missing {missing})")
            env = Environment(d=d, **fluid)
        ds = rebound_threshold(env, **kwargs)
        table = ds.assign(d=ds["d"] * 1e6)
        columns = DIMENSIONAL_COLUMNS + MODEL_COLUMNS
    else:
        if args.s is None or args.Ga is None:
            raise SystemExit("sedxr threshold: give --s and --Ga, or --d with --preset / fluid properties")
        s = xr.DataArray(np.asarray(args.s, dtype=float), dims="s")
        Ga = xr.DataArray(np.asarray(args.Ga, dtype=float), dims="Ga")
        ds = rebound_threshold(s.assign_coords(s=s), Ga.assign_coords(Ga=Ga), C=args.C, **kwargs)
        table = ds
        columns = MODEL_COLUMNS
    print(format_table(table, columns))
    if args.out:
        write_netcdf(ds, args.out)
        print(f"wrote {args.out}")


def _compare(args):
    from ..compare import comparison_table, format_comparison_table
    from ..io import write_netcdf

    table = comparison_table(**_model_kwargs(args), include_mpm=not args.no_mpm,
                             mpm_theta_max=args.mpm_theta_max)
    print("Measured thresholds against the rebound-threshold model (Pahtz & Duran 2018)")
    print(format_comparison_table(table))
    if args.out:
        write_netcdf(table, args.out)
        print(f"wrote {args.out}")


def _save(fig, path):
    from ..io import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=150, bbox_inches="tight")  # legends placed beside the axes


def _diagram(args):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .. import plot
    from ..compare import comparison_points, comparison_table
    from ..io import write_netcdf
    from ..threshold import preset_thresholds

    if not (np.isfinite(args.c_coh) and args.c_coh > 0):
        raise ValueError(f"--c-coh = {args.c_coh!r} is outside the valid range (0, inf) for the cohesive curves")
    table = preset_thresholds(d=np.asarray(args.d, dtype=float))  # checks --d before any figure is made
    out = Path(args.out)
    if args.simulated:
        _simulated_diagrams(out, args.simulated)
        return
    written = []
    figures = [
        ("figure3_threshold_vs_Ga", lambda: plot.validation_diagram_data(c_coh=args.c_coh),
         plot.validation_diagram),
        ("figure6_general_threshold_diagram", plot.general_threshold_diagram_data, plot.general_threshold_diagram),
        ("figure7_minimum_threshold", plot.minimum_threshold_diagram_data, plot.minimum_threshold_diagram),
        ("planetary_threshold_shear_velocity", lambda: plot.planetary_threshold_data(c_coh=args.c_coh),
         plot.planetary_threshold_diagram),
    ]
    for name, data, draw in figures:
        ds = data()
        write_netcdf(ds, out / f"{name}.nc")
        axes = draw(ds)
        fig = np.ravel(axes)[0].figure
        _save(fig, out / f"{name}.png")
        plt.close(fig)
        written += [f"{name}.nc", f"{name}.png"]
    points = comparison_points()
    write_netcdf(points, out / "comparison_measured_vs_predicted.nc")
    write_netcdf(comparison_table(), out / "comparison_table.nc")
    ax = plot.measured_vs_predicted(points)
    _save(ax.figure, out / "comparison_measured_vs_predicted.png")
    plt.close(ax.figure)
    written += ["comparison_measured_vs_predicted.nc", "comparison_measured_vs_predicted.png", "comparison_table.nc"]
    write_netcdf(table, out / "environment_thresholds.nc")
    written.append("environment_thresholds.nc")
    print("Rebound threshold of named environments (natural grains, cohesionless):")
    print(format_table(table.assign(d=table["d"] * 1e6),
                       [("environment", "environment", "{}")] + DIMENSIONAL_COLUMNS + MODEL_COLUMNS[:3]
                       + [("S", "S", "{:.3f}")]))
    for name in written:
        print(f"wrote {out / name}")


def _simulated_diagrams(out: Path, name: str) -> None:
    """``sedxr diagram --simulated [NAME]``: Figures 2c, 3, 4, 5, 8, 9 from a bundled simulated set."""
    import matplotlib.pyplot as plt

    from ..io import write_netcdf
    from ..plot import simulated, transport

    data = simulated.simulated_figure_data(name)
    draw = {"figure3_simulated": (data["figure3"], simulated.simulated_figure3),
            "figure4_simulated": (data["figure4_5"], transport.figure4),
            "figure5_simulated": (data["figure4_5"], transport.figure5),
            "figure8_simulated": (data["figure8"], simulated.simulated_figure8),
            "figure9_simulated": (data["figure9"], simulated.simulated_figure9)}
    if "figure2c" in data:
        draw["figure2c_simulated"] = (data["figure2c"], simulated.simulated_figure2c)
    for name, (ds, fn) in draw.items():
        write_netcdf(ds, out / f"{name}.nc")
        fig = np.ravel(fn(ds))[0].figure
        _save(fig, out / f"{name}.png")
        plt.close(fig)
        print(f"wrote {out / name}.nc, {out / name}.png")
    if "figure2c" not in data:
        print("not drawn: Figure 2c (no engine runs at the conditions of Creyssels 2009 / Ho 2011 are bundled)")


SIMULATED_GRIDS = ("simulated_thresholds", "simulated_campaign")


def add_commands(subparsers) -> None:
    """Register ``threshold``, ``compare`` and ``diagram`` on an argparse sub-parser set.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers()`` returned; each command sets ``func``.
    """
    t = subparsers.add_parser("threshold", help="rebound threshold for (s, Ga) or for a grain in a fluid")
    t.add_argument("--s", type=finite_float, nargs="+", help="density ratio(s) rho_p/rho_f (> 1)")
    t.add_argument("--Ga", type=finite_float, nargs="+", help="Galileo number(s) (> 0)")
    t.add_argument("--d", type=finite_float, nargs="+", help="grain diameter(s) [m] (dimensional form)")
    t.add_argument("--preset", help="environment preset: earth_air, earth_water, mars, venus, titan")
    t.add_argument("--rho-p", dest="rho_p", type=finite_float, help="particle density [kg m-3]")
    t.add_argument("--rho-f", dest="rho_f", type=finite_float, help="fluid density [kg m-3]")
    t.add_argument("--nu", type=finite_float, help="kinematic viscosity [m2 s-1]")
    t.add_argument("--g", type=finite_float, help="gravity [m s-2] (default 9.80665)")
    t.add_argument("--C", type=finite_float, default=0.0, help="cohesion number (non-dimensional form)")
    for p in (t,):
        p.add_argument("--drag", type=drag_law, default="natural", help="natural, sphere or 'Cd_inf,m'")
        p.add_argument("--c-coh", dest="c_coh", type=finite_float, default=0.0,
                       help="adhesion parameter c_coh of eq. (7f)")
    t.add_argument("--out", type=output_file, help="write the result as NetCDF")
    uncertainty.add_arguments(t)
    t.set_defaults(func=_threshold)

    c = subparsers.add_parser("compare", help="measured thresholds of the bundled data against the model")
    c.add_argument("--drag", type=drag_law, default="natural", help="natural, sphere or 'Cd_inf,m'")
    c.add_argument("--c-coh", dest="c_coh", type=finite_float, default=0.0,
                   help="adhesion parameter c_coh of eq. (7f) (default 0: cohesionless); C per measurement "
                        "from its grain with quartz surface energy 3 J m-2 and Young modulus 7e10 Pa")
    c.add_argument("--no-mpm", action="store_true",
                   help="leave out the Meyer-Peter & Mueller (1948) series (not used in the paper)")
    c.add_argument("--mpm-theta-max", type=finite_float, default=0.1,
                   help="extrapolation cut-off Theta < value for the Meyer-Peter & Mueller series (sedxr's choice, "
                        "default 0.1; the aeolian sets always use the paper's 0.06)")
    c.add_argument("--out", type=output_file, help="write the table as NetCDF")
    c.set_defaults(func=_compare)

    g = subparsers.add_parser("diagram", help="Figures 3, 6, 7 of the paper, a planetary figure, the model-data "
                                       "comparison and a table of named environments (PNG + NetCDF)")
    g.add_argument("--out", type=output_folder, default="out", help="output folder (default: out)")
    g.add_argument("--d", type=finite_float, nargs="+", default=[100e-6, 250e-6, 1e-3],
                   help="grain sizes [m] for the table")
    g.add_argument("--c-coh", dest="c_coh", type=finite_float, default=0.1,
                   help="c_coh of the cohesive curves of Figure 3 and the planetary figure (default 0.1, "
                        "sedxr's choice: the paper does not give its value)")
    g.add_argument("--simulated", nargs="?", const="simulated_thresholds", default=None, metavar="SET",
                   choices=SIMULATED_GRIDS,
                   help="instead: Figures 2c, 3, 4, 5, 8, 9 from sedxr's bundled simulated thresholds beside the "
                        "model; SET: simulated_thresholds (default: the showcase conditions) or simulated_campaign "
                        "(one series per condition of the campaign)")
    g.set_defaults(func=_diagram)
