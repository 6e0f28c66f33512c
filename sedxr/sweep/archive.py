"""The archive folder: the lock, checks of finished files, recovery on resume, and reading."""

from __future__ import annotations

import contextlib
import datetime
import hashlib
import os
import socket
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

try:  # POSIX advisory lock; released by the kernel when the process dies
    import fcntl
except ImportError:  # pragma: no cover - Windows: no locking
    fcntl = None  # type: ignore[assignment]  # the lock is then a no-op

from ..meta import __version__
from .config import canonical, fmt_value, grid_points
from .errors import ArchiveError
from .manifest import MANIFEST, Manifest, RunEntry, Status, now, require_manifest

TMP = ".tmp"
CHECKPOINTS = ".checkpoints"  # per-run checkpoint folders (sedxr.sweep.checkpoint_folder)
_QUARANTINE = "quarantine"
_LOCK = ".lock"


def sha256_of(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_problem(path: Path, spec: dict, key: str, sha256: str | None = None,
                  size: int | None = None) -> str | None:
    """Why ``path`` is not the finished result of the run ``key`` (None when it is)."""
    import netCDF4

    try:
        st = path.stat()
    except FileNotFoundError:
        return "missing"
    if size is not None and st.st_size != size:
        return f"size {st.st_size} bytes, the manifest records {size}"
    try:
        with netCDF4.Dataset(path) as nc:
            attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    except Exception as err:  # netCDF4 raises OSError and others for damaged files
        return f"does not open as NetCDF ({type(err).__name__}: {err})"
    if attrs.get("sedxr_sweep_key") != key:
        return (f"carries sedxr_sweep_key={attrs.get('sedxr_sweep_key')!r}, not {key!r}"
                if "sedxr_sweep_key" in attrs else "has no sedxr sweep attributes")
    if attrs.get("sedxr_sweep_spec") != canonical(spec):
        return "carries a different run spec in its sedxr_sweep_spec attribute"
    if sha256 is not None and sha256_of(path) != sha256:
        return "its SHA-256 differs from the one the manifest records"
    return None


@contextlib.contextmanager
def lock(archive: Path):
    if fcntl is None:  # pragma: no cover
        yield
        return
    fd = os.open(archive / _LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.pread(fd, 200, 0).decode(errors="replace").strip()
            raise ArchiveError(f"archive {archive} is in use by another sweep ({other or 'unknown'}); "
                               "wait for it to finish or stop it") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


def driver_active(archive: Path) -> bool:
    if fcntl is None or not (archive / _LOCK).exists():  # pragma: no cover
        return False
    fd = os.open(archive / _LOCK, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)


def recover(archive: Path, man: Manifest, runs: list[dict[str, Any]], verify: str,
            retry_failed: bool) -> dict[str, int]:
    """Bring the manifest in line with the files before submitting (driver holds the lock)."""
    rec = {"partial": 0, "missing": 0, "corrupt": 0, "adopted": 0}
    tmpdir = archive / TMP
    tmpdir.mkdir(exist_ok=True)
    for leftover in list(tmpdir.iterdir()) + list(archive.glob(".run_*")):
        with contextlib.suppress(FileNotFoundError, IsADirectoryError):
            leftover.unlink()
            rec["partial"] += 1
    for p in runs:
        entry = man["runs"][p["key"]]
        path = archive / p["file"]
        recorded = entry["status"] == Status.DONE
        if not path.exists():
            if recorded:
                rec["missing"] += 1
                entry.setdefault("events", []).append(f"{now()} file missing, rerun")
            if entry["status"] != Status.FAILED or retry_failed:
                entry["status"] = Status.PENDING
            continue
        problem = file_problem(path, p["spec"], p["key"],
                                sha256=entry.get("sha256") if recorded and verify == "checksum" else None,
                                size=entry.get("size") if recorded else None)
        if problem is None:
            if not recorded:
                rec["adopted"] += 1
                entry.update({"status": Status.DONE, "size": path.stat().st_size, "sha256": sha256_of(path),
                              "wall_time": entry.get("wall_time")})
                entry.setdefault("events", []).append(f"{now()} adopted a file finished after its "
                                                      "driver stopped")
            continue
        qdir = archive / _QUARANTINE
        qdir.mkdir(exist_ok=True)
        stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%S%f")
        dest = qdir / f"{path.stem}.{stamp}{path.suffix}"
        os.replace(path, dest)
        rec["corrupt"] += 1
        entry.setdefault("quarantined", []).append({"file": str(dest.relative_to(archive)),
                                                    "reason": problem, "time": now()})
        entry.pop("size", None)
        entry.pop("sha256", None)
        entry["status"] = Status.PENDING
    for p in runs:  # stale "running" of a killed driver
        entry = man["runs"][p["key"]]
        if entry["status"] == Status.RUNNING:
            entry["status"] = Status.PENDING
    return rec


def _file_lost(archive: Path, entry: RunEntry) -> bool:
    """A run recorded as done whose file is gone or has another size than the manifest records."""
    try:
        return entry.get("size") is not None and (archive / entry["file"]).stat().st_size != entry["size"]
    except FileNotFoundError:
        return True


def _status_counts(man: Manifest, archive: Path) -> dict[str, Any]:
    states = [e["status"] for e in man["runs"].values()]
    out = {s.value: states.count(s) for s in Status}
    out["total"] = len(states)
    # "done" in the manifest, but the file is missing or damaged: the next sweep reruns these
    out["lost"] = sum(_file_lost(archive, e) for e in man["runs"].values() if e["status"] == Status.DONE)
    out["active"] = driver_active(archive)
    if not out["active"]:  # stale "running" entries of a killed driver
        out["pending"] += out["running"]
        out["running"] = 0
    return out


def counts(archive) -> dict:
    """Counts of runs by status in an archive's manifest.

    Parameters
    ----------
    archive : str or Path

    Returns
    -------
    dict
        ``total``, ``done``, ``running``, ``failed``, ``pending``, ``lost`` (of the done runs,
        those whose file is missing or not of the recorded size: the next sweep reruns them)
        and ``active`` (whether a driver holds the archive now; without one, runs recorded as
        running are counted as pending: their driver was stopped).
    """
    archive = Path(archive)
    man = require_manifest(archive)
    return _status_counts(man, archive)


def describe(archive) -> str:
    """A text summary of an archive: counts, the grid, failed runs with their messages.

    Parameters
    ----------
    archive : str or Path

    Returns
    -------
    str
    """
    archive = Path(archive)
    man = require_manifest(archive)
    n = _status_counts(man, archive)
    tasks = sorted({c["sweep"]["task"] for c in man["configs"]})
    lines = [f"archive {archive}",
             f"  task: {', '.join(tasks)}; configs: {len(man['configs'])}; created {man['created']}; "
             f"updated {man['updated']}",
             f"  runs: {n['total']} total, {n['done']} done, {n['running']} running, {n['failed']} failed, "
             f"{n['pending']} pending; " + ("a sweep is running now" if n["active"] else "no sweep running")]
    if n["lost"]:
        lines.append(f"  {n['lost']} done run(s) have lost their file (missing or of another size); rerun the "
                     "sweep to recompute them")
    keys = man["grid_keys"]
    lines.append("  grid:")
    for k in keys:
        vals = sorted({e["spec"]["point"][k] for e in man["runs"].values()})
        lines.append(f"    {k:<8} ({len(vals)}): " + ", ".join(fmt_value(v) for v in vals))
    walls = [w for e in man["runs"].values() if e["status"] == Status.DONE and (w := e.get("wall_time"))]
    if walls:
        lines.append(f"  wall time of finished runs: total {sum(walls):.4g} s, mean {np.mean(walls):.3g} s, "
                     f"max {max(walls):.3g} s")
    failed = [e for e in man["runs"].values() if e["status"] == Status.FAILED]
    if failed:
        lines.append("  failed runs:")
        for e in failed[:50]:
            lines.append(f"    {e['file']}: {e['error']['type']}: {e['error']['message']}")
        if len(failed) > 50:
            lines.append(f"    ... and {len(failed) - 50} more (see {MANIFEST})")
    quarantined = [q for e in man["runs"].values() for q in e.get("quarantined", [])]
    if quarantined:
        lines.append(f"  quarantined files: {len(quarantined)} (in {_QUARANTINE}/)")
        for q in quarantined[-5:]:
            lines.append(f"    {q['file']}: {q['reason']}")
    s = man["sessions"][-1] if man["sessions"] else None
    if s:
        lines.append(f"  last session: pid {s['pid']} on {s['host']}, started {s['started']}, "
                     f"{s['outcome'] or 'did not end normally (killed?)' if not n['active'] else 'running'}")
    return "\n".join(lines)


def _open_run(path: Path, key: str, chunks):
    try:
        ds = xr.open_dataset(path, chunks=chunks)
    except Exception as err:
        raise ArchiveError(f"cannot open {path}: it is corrupt ({type(err).__name__}: {err}); rerun "
                           "the sweep to move it to quarantine and recompute it") from err
    have = ds.attrs.get("sedxr_sweep_key")
    if have != key:
        ds.close()
        what = "has no sedxr sweep attributes" if have is None else f"holds run {have!r}"
        raise ArchiveError(f"{path} {what}, but the manifest names this file for run {key!r}: the file "
                           "is foreign or was replaced; move it out of the archive and rerun the sweep")
    return ds


def _missing_like(template: xr.Dataset, point: dict) -> xr.Dataset:
    out = {}
    for name, var in template.data_vars.items():
        if var.dtype.kind in "fc":
            out[name] = xr.full_like(var, np.nan)
        elif var.dtype.kind in "iub":
            out[name] = xr.full_like(var, np.nan, dtype=float)
        else:
            out[name] = xr.full_like(var, "", dtype=var.dtype)
    ds = xr.Dataset(out, coords=template.coords, attrs={})
    return ds.assign_coords({k: [v] for k, v in point.items()})


def open_archive(path, *, join: str = "exact", verify: str = "checksum", chunks=None) -> xr.Dataset:
    """Open an archive as one Dataset, combined by coordinates (lazily, with dask).

    Parameters
    ----------
    path : str or Path
        The archive folder.
    join : {"exact", "outer"}
        Alignment of the dimensions other than the grid keys.  ``"exact"``: every run must
        have the same coordinate values along them (the same ``time`` sampling, the same
        ``vx_bin`` edges), except ``z``, whose grids must agree where they overlap (same
        spacing) and are outer-joined, NaN above a run's sampled height, and the stage
        dimension ``Theta`` of ``dem.cessation`` series, which is outer-joined (NaN at the
        stages after a series stopped: each stops once its transport has ceased).  ``"outer"``: every
        such dimension is outer-joined (NaN where a run has no value), e.g. for cessation
        series that stop at different Θ or runs of different durations.
    verify : {"checksum", "size", "none"}
        Check each file against the manifest before opening: SHA-256 and size (default; a
        same-size corruption passes the size check and reads as wrong numbers), size only, or
        not at all.  Unless ``"none"``, a run recorded as done whose file is missing raises.
    chunks : dict, optional
        Passed to ``xr.open_dataset`` (default ``{}``: one dask chunk per file variable).

    Returns
    -------
    xarray.Dataset
        Dims: the grid keys (``s``, ``Ga``, ``Theta`` for a (s, Ga, Θ) sweep, then any other
        keys) followed by each run's own dims (``time``, ``z``, ``vx_bin`` for ``dem.run``).
        Grid points without a finished run are NaN.  Extra variables: ``run_file`` (the
        file of each point, "" if none), ``run_status`` (the manifest's status, or
        ``"not_asked"`` for points of the product grid that no config asked for) and
        ``wall_time`` [s].
        Its ``history`` says which archive was combined.  Write it with
        :func:`sedxr.io.write_netcdf` for a CF-compliant file (plain ``to_netcdf`` puts a
        ``_FillValue`` on the coordinates).

    Raises
    ------
    ArchiveError
        Naming the file: a NetCDF file in the archive that the manifest does not describe
        (foreign), one that does not open or does not carry its run's attributes (corrupt),
        one whose size or checksum differs from the manifest, or runs whose coordinates
        cannot be aligned under ``join``.
    """
    archive = Path(path)
    if join not in ("exact", "outer"):
        raise ValueError(f"parameter join={join!r} is invalid: valid values are 'exact', 'outer'")
    if verify not in ("size", "checksum", "none"):
        raise ValueError(f"parameter verify={verify!r} is invalid: valid values are 'size', 'checksum', "
                         "'none'")
    man = require_manifest(archive)
    by_file = {e["file"]: (k, e) for k, e in man["runs"].items()}
    for f in sorted(archive.glob("*.nc")):
        if f.name not in by_file:
            raise ArchiveError(f"{f} is a foreign file: the archive's {MANIFEST} describes no run with "
                               "this name; move it out of the archive")
    keys = tuple(man["grid_keys"])
    chunks = {} if chunks is None else chunks
    raw: list[xr.Dataset] = []
    try:
        return _combine(archive, man, by_file, keys, join, verify, chunks, raw)
    except BaseException:
        for ds in raw:
            ds.close()
        raise


def _combine(archive, man, by_file, keys, join, verify, chunks, raw):
    opened = []
    for name, (key, entry) in sorted(by_file.items()):
        fpath = archive / name
        if not fpath.exists():
            if verify != "none" and entry["status"] == Status.DONE:
                raise ArchiveError(f"{fpath} is missing, but the manifest records its run as done; rerun the "
                                   "sweep to recompute it (or open_archive(..., verify='none') to read the rest)")
            continue
        if verify != "none" and entry["status"] == Status.DONE:
            if entry.get("size") is not None and fpath.stat().st_size != entry["size"]:
                raise ArchiveError(f"{fpath} is corrupt: {fpath.stat().st_size} bytes, the manifest "
                                   f"records {entry['size']}; rerun the sweep to recompute it")
            if verify == "checksum" and entry.get("sha256") and sha256_of(fpath) != entry["sha256"]:
                raise ArchiveError(f"{fpath} is corrupt: its SHA-256 differs from the manifest's; rerun "
                                   "the sweep to recompute it")
        ds = _open_run(fpath, key, chunks)
        raw.append(ds)
        opened.append((name, entry, ds.expand_dims(list(keys))))
    if not opened:
        raise ArchiveError(f"{archive} holds no finished runs yet ({counts(archive)})")
    _check_alignment(opened, keys, join)
    # every run on the same union grid of z (and, with join="outer", of every other run dim):
    # left to combine_by_coords, differing z gave Q, M, ... a spurious z dimension
    union = _union_coords([ds for _, _, ds in opened], keys, join)
    opened = [(name, entry, ds.reindex(union)) for name, entry, ds in opened]
    points = grid_points([{k: sorted({e["spec"]["point"][k] for e in man["runs"].values()}) for k in keys}])
    have = {canonical({k: e["spec"]["point"][k] for k in keys}) for _, e, _ in opened}
    template = opened[0][2]
    pieces = [ds for _, _, ds in opened]
    pieces += [_missing_like(template, p) for p in points if canonical(p) not in have]
    try:
        combined = xr.combine_by_coords(pieces, compat="no_conflicts", data_vars="all",
                                        coords="different", join="outer",
                                        combine_attrs="drop_conflicts")
    except ValueError as err:
        raise ArchiveError(f"the runs of {archive} do not combine by coordinates: {err}") from err
    for k in ("sedxr_sweep_key", "sedxr_sweep_spec"):
        combined.attrs.pop(k, None)
    shape = tuple(combined.sizes[k] for k in keys)
    run_file = np.full(shape, "", dtype=object)
    status = np.full(shape, "not_asked", dtype=object)
    wall = np.full(shape, np.nan)
    index = {k: {canonical(v): i for i, v in enumerate(combined[k].values.tolist())} for k in keys}
    for e in man["runs"].values():
        try:
            idx = tuple(index[k][canonical(e["spec"]["point"][k])] for k in keys)
        except KeyError:
            continue
        status[idx] = e["status"]
        if e["status"] == Status.DONE and (archive / e["file"]).exists():
            run_file[idx] = e["file"]
            wall[idx] = e.get("wall_time", np.nan) or np.nan
    combined["run_file"] = (keys, run_file.astype(str),
                            {"long_name": "archive file of the run", "units": "1"})
    combined["run_status"] = (keys, status.astype(str), {"long_name": "status of the run in the manifest",
                                                         "units": "1"})
    combined["wall_time"] = (keys, wall, {"long_name": "wall time of the run on its worker", "units": "s"})
    combined.attrs["sedxr_archive"] = str(archive.resolve())
    # the runs' histories differ (their times), so combine_attrs dropped them; each file keeps its own
    combined.attrs["history"] = (f"{now()} sedxr {__version__} sedxr.sweep.open_archive: {len(opened)} runs of "
                                 f"{archive.resolve()} combined (the history of each run is in its file)")
    combined.attrs["sedxr_sweep_configs"] = canonical(man["configs"])
    return combined


# outer-joined also under join="exact": the height grid (checked above) and the stages of a
# cessation series, which stops at the first stage without transport
_OUTER_DIMS = ("z", "Theta")


def _union_coords(runs, keys, join):
    if join == "exact":
        dims = {d for d in _OUTER_DIMS if d not in keys}
    else:
        dims = {d for ds in runs for d in ds.dims if d not in keys and d in ds.coords}
    return {dim: np.unique(np.concatenate([ds[dim].values for ds in runs if dim in ds.coords]))
            for dim in sorted(dims) if any(dim in ds.coords for ds in runs)}


def _check_alignment(opened, keys, join):
    ref_name, _, ref = opened[0]
    zs = [(n, ds["z"].values) for n, _, ds in opened if "z" in ds.coords]
    if zs:
        longest = max(zs, key=lambda t: t[1].size)
        for n, z in zs:
            if not np.array_equal(z, longest[1][: z.size]):
                if join == "exact":
                    raise ArchiveError(f"the z grids of {n} and {longest[0]} disagree where they overlap "
                                       "(different dz?); open_archive(..., join='outer') joins them anyway")
    if join == "outer":
        return
    for dim in ref.dims:
        if dim in keys or dim in _OUTER_DIMS or dim not in ref.coords:
            continue
        a = ref[dim].values
        for n, _, ds in opened[1:]:
            b = ds[dim].values if dim in ds.coords else None
            if b is None or a.shape != b.shape or not np.array_equal(a, b):
                desc = lambda v: "none" if v is None else (  # noqa: E731
                    f"{v.size} values {v[0]!r}..{v[-1]!r}" if v.size else "0 values")
                raise ArchiveError(
                    f"runs differ in their {dim!r} coordinate: {ref_name} has {desc(a)}, {n} has {desc(b)}; "
                    "open_archive combines runs with the same sampling - pass join='outer' to align them "
                    "with NaN where a run has no value")

