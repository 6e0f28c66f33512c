"""Bundled measurement tables: ``list_datasets()`` and ``load_dataset(name)``.

The tables are byte-for-byte copies of public third-party digitisations and
compilations (top-level folder ``datasets/`` of the source tree, installed as
the package-data folder ``sedxr._datasets``).  Their provenance, columns and
every assumed physical property are in ``datasets/manifest.toml``; the loader
takes all values it needs from there, so nothing is hidden in code.  Loading
never touches the network.

Every loaded table is an :class:`xarray.Dataset` with dimension ``sample``
(one measurement per sample) and, per sample, the grain and fluid properties
``d, rho_p, rho_f, nu, g`` (stated, implied or assumed, see the attribute
``assumptions``) and the control parameters of Pähtz & Durán (2018)

.. math::

    s = \\rho_p/\\rho_f, \\qquad \\mathrm{Ga} = \\sqrt{(s-1) g d^3}/\\nu .
"""

from __future__ import annotations

import hashlib
import importlib.resources
import io
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from .conventions import PAPER_REFERENCE, attrs
from .meta import __version__

__all__ = ["list_datasets", "list_unbundled", "load_dataset", "load_simulated", "dataset_path"]

_MANIFEST = "manifest.toml"

# --------------------------------------------------------------------------- locating the files
def _candidate_roots() -> list[Path]:
    """Folders that may hold the tables: installed package data, then the source tree."""
    roots = []
    try:
        # sedxr._datasets has no __init__.py (a data-only namespace package): files() gives a
        # MultiplexedPath whose children are plain paths.
        manifest = importlib.resources.files("sedxr._datasets").joinpath(_MANIFEST)
        if isinstance(manifest, Path):
            roots.append(manifest.parent)
    except ModuleNotFoundError:
        pass  # a source tree whose install does not map sedxr._datasets (older editable install)
    roots.append(Path(__file__).resolve().parent.parent / "datasets")
    return roots


@lru_cache(maxsize=1)
def dataset_path() -> Path:
    """Folder of the bundled tables and their ``manifest.toml``.

    Returns
    -------
    Path
        The installed package-data folder ``sedxr._datasets`` or, in a source
        checkout, the top-level ``datasets/`` folder.

    Raises
    ------
    FileNotFoundError
        If neither location holds a ``manifest.toml``.
    """
    roots = _candidate_roots()
    for root in roots:
        if (root / _MANIFEST).is_file():
            return root
    raise FileNotFoundError(
        f"sedxr's bundled datasets were not found: no {_MANIFEST} in any of "
        f"{[str(r) for r in roots]}; reinstall sedxr with its package data"
    )


@lru_cache(maxsize=1)
def _manifest() -> dict[str, Any]:
    with open(dataset_path() / _MANIFEST, "rb") as f:
        return tomllib.load(f)


# --------------------------------------------------------------------------- public listing
def list_datasets(include_unbundled: bool = False) -> dict[str, str]:
    """Names and one-line descriptions of the bundled tables.

    Parameters
    ----------
    include_unbundled : bool, optional
        Also list the data sets of Pähtz & Durán (2018) that are *not*
        bundled; their description starts with ``"NOT BUNDLED: "`` and gives
        the reason.  Those names cannot be loaded.

    Returns
    -------
    dict of str to str
        ``{name: description}``, bundled tables first.

    Examples
    --------
    >>> "creyssels2009" in list_datasets()
    True
    """
    out = {name: entry["description"] for name, entry in _manifest()["datasets"].items()}
    out |= {name: entry["description"] for name, entry in _manifest().get("simulated", {}).items()}
    if include_unbundled:
        for entry in _manifest()["not_bundled"]:
            out[entry["name"]] = f"NOT BUNDLED: {entry['what']} ({entry['reason']})"
    return out


def list_unbundled() -> dict[str, dict[str, str]]:
    """Data sets of the paper that are not bundled, with the reason.

    Returns
    -------
    dict of str to dict
        ``{name: {"what": ..., "reason": ...}}``.
    """
    return {e["name"]: {"what": e["what"], "reason": e["reason"]} for e in _manifest()["not_bundled"]}


# --------------------------------------------------------------------------- loading
def load_dataset(name: str) -> xr.Dataset:
    """Load a bundled measurement table as a labelled Dataset (offline).

    Parameters
    ----------
    name : str
        One of :func:`list_datasets`: ``"creyssels2009"``, ``"ho2011"``
        (aeolian wind-tunnel transport rates), ``"buffington_montgomery1997"``
        (water threshold Shields numbers; variable ``method`` tells reference
        from visual observations), ``"meyer_peter_muller1948"`` (water bedload
        fluxes); sedxr's own simulations ``"simulated_thresholds"`` and
        ``"simulated_thresholds_all"`` (see :func:`load_simulated`, which returns
        them).

    Returns
    -------
    xarray.Dataset
        Dimension ``sample``.  Variables (each with ``units`` and
        ``long_name``): ``Theta`` [1], ``s`` [1], ``Ga`` [1], ``d`` [m],
        ``rho_p``, ``rho_f`` [kg m-3], ``nu`` [m2 s-1], ``g`` [m s-2], the
        columns of the table (for the aeolian tables ``u_star`` and the
        transport rates ``Q_mass``, ``Q_vol``, ``Q_star`` with ``_lo``/``_hi``
        error-bar bounds), and ``source_row``.  ``attrs`` hold the
        publication, DOI, digitisation (repository, path, commit, sha256),
        the assumed properties, caveats and ``references``.

    Raises
    ------
    ValueError
        If ``name`` is not a bundled table (the message lists the valid names
        and, for a known but unbundled data set, the reason).
    OSError
        If a bundled file does not match its sha256 in the manifest.

    Notes
    -----
    ``s`` and ``Ga`` are computed from the per-sample properties; where a
    property is assumed (e.g. nu of air or water) ``Ga`` depends on that
    assumption, as the attribute ``assumptions`` says.  The reference-method
    rows of the compilation are selected with
    ``ds.isel(sample=ds.method == "Reference")``.

    Examples
    --------
    >>> ds = load_dataset("creyssels2009")
    >>> ds.sizes["sample"], round(float(ds.s[0]), 1), round(float(ds.Ga[0]), 1)
    (6, 2040.8, 35.5)
    """
    datasets = _manifest()["datasets"]
    simulated = _manifest().get("simulated", {})
    if name in simulated:
        return load_simulated(name)
    if name not in datasets:
        unbundled = list_unbundled()
        why = f" {name!r} is not bundled: {unbundled[name]['reason']}." if name in unbundled else ""
        raise ValueError(f"unknown dataset name={name!r}.{why} Valid names: {sorted(datasets) + sorted(simulated)}")
    entry = datasets[name]
    frames = [_read_csv(rel, sha) for rel, sha in zip(entry["files"], entry["sha256"], strict=True)]
    if "select_citation_startswith" in entry:
        frames = [f[f["citation"].str.startswith(entry["select_citation_startswith"])] for f in frames]

    parts = []
    for i, frame in enumerate(frames):
        part = _columns_to_variables(frame, entry)
        if "settings" in entry:
            part["setting"] = ("sample", np.full(frame.shape[0], entry["settings"][i]))
        parts.append(part)
    ds = xr.concat(parts, dim="sample") if len(parts) > 1 else parts[0]
    ds = _add_properties(ds, entry)
    if "Q_mass_lo" in ds and "Q_vol" in ds:
        # The tables store Q_vol = Q_mass/rho_p (exactly, see the tests); only Q_mass has error bars.
        for bound in ["lo", "hi"]:
            ds[f"Q_vol_{bound}"] = ds[f"Q_mass_{bound}"] / ds.rho_p
    ds["s"] = ds.rho_p / ds.rho_f
    ds["Ga"] = np.sqrt((ds.s - 1.0) * ds.g * ds.d**3) / ds.nu
    ds = ds.assign_coords(sample=np.arange(ds.sizes["sample"]))
    ds["sample"].attrs = {"long_name": "measurement index within this dataset", "units": "1"}
    for var in ds.data_vars:
        ds[var].attrs = attrs(str(var))
    for var in ["Q_vol_lo", "Q_vol_hi", "s", "Ga"]:
        if var in ds:
            ds[var].attrs["comment"] = "derived by sedxr from the stored and assumed properties"
    ds.attrs = _provenance(name, entry)
    return ds


def _read_csv(rel: str, sha256: str) -> pd.DataFrame:
    path = dataset_path() / rel
    raw = path.read_bytes()
    digest = hashlib.sha256(raw).hexdigest()
    if digest != sha256:
        raise OSError(f"bundled file {path} has sha256 {digest}, the manifest says {sha256}: it was modified")
    # utf-8-sig: the compilation files start with a byte-order mark.  Leading '#' lines are the
    # digitisation's own header notes ('#' elsewhere is data).
    text = raw.decode("utf-8-sig")
    n_notes = next(i for i, line in enumerate(text.splitlines() + [""]) if not line.startswith("#"))
    frame = pd.read_csv(io.StringIO(text), skiprows=n_notes)
    frame.insert(0, "__row__", np.arange(1, frame.shape[0] + 1))
    return frame


def _columns_to_variables(frame: pd.DataFrame, entry: dict[str, Any]) -> xr.Dataset:
    data = {"source_row": ("sample", frame["__row__"].to_numpy())}
    for col in entry["columns"]:
        names = col["csv"] if isinstance(col["csv"], list) else [col["csv"]]
        present = [n for n in names if n in frame.columns]
        if len(present) != 1:
            raise KeyError(f"manifest column {names} not found exactly once in {list(frame.columns)}")
        values = frame[present[0]].to_numpy()
        if values.dtype.kind in "OUT":
            values = values.astype(str)
        elif "to_si" in col:
            values = values * col["to_si"]
        data[col["variable"]] = ("sample", values)
    return xr.Dataset(data)


def _add_properties(ds: xr.Dataset, entry: dict[str, Any]) -> xr.Dataset:
    """Per-sample d, rho_p, rho_f, nu, g: a table column already loaded or a constant."""
    for prop, spec in entry["properties"].items():
        if "value" in spec:
            ds[prop] = ("sample", np.full(ds.sizes["sample"], float(spec["value"])))
        elif prop not in ds:
            raise KeyError(f"property {prop!r} refers to column {spec['column']!r}, which is not loaded")
        ds[prop] = ds[prop].astype(float)
    return ds


def _provenance(name: str, entry: dict[str, Any]) -> dict[str, str]:
    props = entry["properties"]
    assumed = [
        f"{p} = {s['value']} {s['units']} ({s['note']})" for p, s in props.items() if s["status"] == "assumed"
    ]
    implied = [
        f"{p} = {s['value']} {s['units']} ({s['note']})" for p, s in props.items() if s["status"] == "implied"
    ]
    stated = [
        f"{p} = {s['value']} {s['units']}"
        if "value" in s
        else f"{p} per sample from column {s['column']!r} [{s['units']}]"
        for p, s in props.items()
        if s["status"] == "stated"
    ]
    doi = entry.get("doi") or entry.get("doi_note", "")
    source = (
        f"{entry['digitisation_repository']} {entry['digitisation_path']} "
        f"(commit {entry['digitisation_commit']})"
    )
    out = {
        "title": entry["description"],
        "dataset_name": name,
        "kind": entry["kind"],
        "environment": entry["environment"],
        "publication": entry["publication"],
        "doi": doi,
        "digitisation_repository": entry["digitisation_repository"],
        "digitisation_path": entry["digitisation_path"],
        "digitisation_commit": entry["digitisation_commit"],
        "digitisation_note": entry["digitisation_note"],
        "source_files": ", ".join(entry["files"]),
        "sha256": ", ".join(entry["sha256"]),
        "stated_properties": "; ".join(stated),
        "implied_properties": "; ".join(implied) if implied else "none",
        "assumptions": "; ".join(assumed) if assumed else "none",
        "caveats": " | ".join(entry["caveats"]),
        "use_in_paper": entry["use_in_paper"],
        "references": " | ".join(
            [f"{entry['publication']} doi:{doi}" if entry.get("doi") else entry["publication"]]
            + ([entry["compilation"]] if "compilation" in entry else [])
            + [f"Digitisation: {source}", PAPER_REFERENCE]
        ),
        "history": f"loaded by sedxr {__version__} from the bundled file(s) {', '.join(entry['files'])}",
    }
    if "compilation" in entry:
        out["compilation"] = entry["compilation"]
    if "methods" in entry:
        out["methods"] = " | ".join(entry["methods"])
    if "select_citation_startswith" in entry:
        out["row_selection"] = f"rows whose citation starts with {entry['select_citation_startswith']!r}"
    return out


# --------------------------------------------------------------------------- sedxr's own simulations
# scalars of a series (attributes of its file) kept as variables of the combined Dataset
_SERIES_ATTRS = {
    "length": ("domain length", "1"), "layers": ("grain layers of the bed", "1"),
    "seed": ("seed of the bed", "1"), "n_grains": ("number of grains", "1"),
    "dt_fraction": ("time step as a fraction of the contact time", "1"),
    "kn": ("normal contact stiffness, code units", "1"),
    "stage_duration": ("duration of each stage, in units of sqrt(d/g~)", "1"),
    "column_height": ("fluid column height, in d", "1"),
    "stop_ratio": ("stop criterion: Q of a ceased stage relative to the first stage's", "1"),
}


def load_simulated(name: str = "simulated_thresholds") -> xr.Dataset:
    """sedxr's own simulated cessation series, combined into one Dataset (offline).

    Parameters
    ----------
    name : {"simulated_thresholds", "simulated_thresholds_all"}
        ``"simulated_thresholds"``: one series per condition (the largest domain, seed 0),
        on the dimensions ``(s, Ga, Theta, window)``; ``"simulated_thresholds_all"``:
        every archived series along ``series`` (coordinates ``s``, ``Ga``, ``group``,
        ``varied``), then ``(Theta, window)``.  Θ increases along ``Theta``.

    Returns
    -------
    xarray.Dataset
        The stage averages (``M``, ``M_sem``, ``Q``, the layer quantities ``mu_b``, ``Vx``,
        ``Vz``, ``Ux``, ``Z``, ...), the decays ``M_t``, ``Q_t`` on ``window`` (the sampling
        window of the stage; ``stage_time``, the time since the stage start, is a variable:
        its window length differs between series in the last digits), the fit of
        each series (``theta_rt``, ``theta_rt_std``, ...), the series' numerics
        (``length``, ``layers``, ``seed``, ... as variables) and ``series`` (the file's name).
        Stages a series did not run are NaN (the series stop once transport has ceased),
        so ``sedxr.analysis.threshold_from_load(ds)`` fits every condition (weighted by ``M_sem``).
        ``attrs``: provenance (``source``, ``history``, ``references``).

    Raises
    ------
    ValueError
        ``name`` is not one of sedxr's simulated data sets.

    Examples
    --------
    >>> ds = load_simulated()
    >>> ds.M.dims, ds.s.values.tolist()
    (('s', 'Ga', 'Theta'), [1.1, 2.65, 2000.0])
    """
    simulated = _manifest().get("simulated", {})
    if name not in simulated:
        raise ValueError(f"unknown simulated dataset name={name!r}. Valid names: {sorted(simulated)}")
    entry = simulated[name]
    folder = dataset_path() / "simulated_thresholds"
    stems = sorted(f.stem for f in folder.glob("*.nc")) if entry["series"] == "all" else list(entry["series"])
    if not stems:
        raise FileNotFoundError(f"no simulated series in {folder}; reinstall sedxr with its package data")
    parts = []
    for stem in stems:
        path = folder / f"{stem}.nc"
        if not path.is_file():
            raise FileNotFoundError(f"the simulated series {path} listed in {_MANIFEST} is missing")
        with xr.open_dataset(path) as ds:
            ds = ds.load()
        for key, (long_name, units) in _SERIES_ATTRS.items():
            ds[key] = xr.DataArray(ds.attrs[key], attrs={"long_name": long_name, "units": units})
        # the windows of a stage end at (k + 1) sampling windows; the window length differs in
        # the last digits between series, so the decays share the window index, not the time
        t = xr.Variable("window", ds["stage_time"].values, ds["stage_time"].attrs)
        ds = ds.sortby("Theta").swap_dims(stage_time="window").drop_vars("stage_time")
        ds = ds.assign_coords(window=np.arange(1, ds.sizes["window"] + 1))
        ds["stage_time"] = t
        cond = {"s": float(ds.attrs["s"]), "Ga": float(ds.attrs["Ga"])}
        if entry["combine"] == "grid":
            ds["series"] = xr.DataArray(stem)
            ds = ds.expand_dims({k: [v] for k, v in cond.items()})
        else:
            ds = ds.expand_dims(series=[stem]).assign_coords(
                {k: ("series", [v]) for k, v in cond.items()}
                | {k: ("series", [ds.attrs[k]]) for k in ("group", "varied")})
        parts.append(ds)
    if entry["combine"] == "grid":
        conds = [(p.s.item(), p.Ga.item()) for p in parts]
        if len(set(conds)) != len(conds):
            raise ValueError(f"{name}: two series at one (s, Ga) in {stems}; use combine = 'series'")
        out = xr.merge(parts, join="outer", compat="no_conflicts", combine_attrs="drop_conflicts")
    else:
        # coords="minimal": the v_x bins (Figure 9) exist only in the series that kept histograms
        out = xr.concat(parts, dim="series", join="outer", coords="minimal", combine_attrs="drop_conflicts")
    assert isinstance(out, xr.Dataset)
    for key, text in (("s", "density ratio rho_p/rho_f"), ("Ga", "Galileo number sqrt((s-1) g d^3)/nu")):
        out[key].attrs = {"long_name": text, "units": "1"}
    if "series" in out.data_vars:
        out["series"] = out["series"].fillna("").astype(str).assign_attrs(
            long_name="archived series (file name; empty: no series at this (s, Ga))", units="1")
    out["window"].attrs = {"long_name": "sampling window of a stage (1: the first)", "units": "1"}
    if "series" in out.dims:
        out["series"].attrs = {"long_name": "archived series (file name)", "units": "1"}
        out["group"].attrs = {"long_name": "campaign group of the series", "units": "1"}
        out["varied"].attrs = {"long_name": "numerical choice the series varies", "units": "1"}
    for key in ("series", "seed", "group", "varied", "s", "Ga", "length", "layers"):
        out.attrs.pop(key, None)
    out.attrs["title"] = f"sedxr simulated cessation series: {name}"
    out.attrs["source"] = (f"sedxr's own DEM-RANS simulations (not measurements): {', '.join(stems)} in "
                           "datasets/simulated_thresholds, written by sedxr.sweep.write_series_summaries (the earliest "
                           "series by the since retired benchmarks/campaign_thresholds.py)")
    out.attrs["references"] = PAPER_REFERENCE
    out.attrs["history"] = out.attrs.get("history", "") + f"\nsedxr {__version__} datasets.load_simulated({name!r})"
    return out
