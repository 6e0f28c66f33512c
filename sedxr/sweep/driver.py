"""The driver: the dask client, submitting the runs and keeping the manifest current."""

from __future__ import annotations

import contextlib
import html
import os
import sys
import time
import traceback
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..jupyter import html_table, progress_bar
from ..meta import SedxrWarning
from .archive import TMP, lock, recover
from .config import as_config, canonical, config_diff, normalise_config, ordered_keys, runs_of
from .errors import ArchiveError, ConfigError
from .manifest import (
    MANIFEST,
    Manifest,
    RunEntry,
    Session,
    Status,
    new_entry,
    new_manifest,
    new_session,
    now,
    read_manifest,
    write_manifest,
)
from .registry import Task
from .worker import execute


@dataclass(frozen=True)
class SweepReport:
    """What a call of :func:`run` found and did.

    Attributes
    ----------
    archive : Path
    total, done, failed, pending : int
        Runs of this config (not of the whole archive) by status at the end.
    ran : int
        Runs computed (successfully or not) in this call.
    skipped : int
        Runs already finished before this call.
    recovered : dict
        ``partial`` (temporary files removed), ``missing`` (recorded as done, file gone),
        ``corrupt`` (moved to quarantine), ``adopted`` (finished files the manifest did not
        record yet).
    failures : dict
        File name -> ``"Type: message"`` of each failed run.
    dashboard : str or None
        Link to the dask dashboard of the cluster the runs went to (None where nothing ran
        or the cluster has no dashboard); it is also printed when the sweep starts and kept
        in the manifest's session record.
    """

    archive: Path
    total: int
    done: int
    failed: int
    pending: int
    ran: int
    skipped: int
    recovered: dict = field(default_factory=dict)
    failures: dict = field(default_factory=dict)
    dashboard: str | None = None

    def __str__(self):
        rec = ", ".join(f"{v} {k}" for k, v in self.recovered.items() if v)
        lines = [f"sweep archive {self.archive}: {self.done}/{self.total} done, {self.failed} failed, "
                 f"{self.pending} pending; ran {self.ran}, skipped {self.skipped} finished"
                 + (f"; recovered: {rec}" if rec else "")]
        lines += [f"  failed {f}: {m}" for f, m in self.failures.items()]
        if self.dashboard:
            lines.append(f"  dask dashboard: {self.dashboard}")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        rows = [("archive", str(self.archive)), ("done", f"{self.done} of {self.total}"),
                ("failed", self.failed), ("pending", self.pending), ("ran", self.ran),
                ("skipped (already finished)", self.skipped)]
        rows += [(f"recovered: {k}", v) for k, v in self.recovered.items() if v]
        rows += [(f"failed: {f}", m) for f, m in self.failures.items()]
        rows = [(k, html.escape(str(v))) for k, v in rows]
        if self.dashboard:
            link = html.escape(self.dashboard)
            rows.insert(1, ("dask dashboard", f'<a href="{link}" target="_blank">{link}</a>'))
        return html_table("SweepReport", rows, escape_values=False)


def start_client(client, address, n_workers):
    """The client to use and a callable closing what this function started."""
    if client is not None and address is not None:
        raise TypeError("give client= or address=, not both")
    if client is not None:
        return client, lambda: None
    import dask
    from distributed import Client, LocalCluster

    if address is not None:
        c = Client(address)
        return c, c.close
    if n_workers is None:
        n_workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if not (isinstance(n_workers, int) and n_workers >= 1):
        raise ValueError(f"parameter n_workers={n_workers!r} is invalid: valid values are integers >= 1")
    env = {"NUMBA_NUM_THREADS": "1", "SEDXR_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    # saturation 1.0: queued runs stay on the scheduler until a worker is free (no run waits
    # behind a long one on a busy worker while another worker idles)
    pre_spawn = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **env}
    # the nannies live in this process and set the workers' variables in os.environ before
    # spawning; restore it, or this process's numba would read NUMBA_NUM_THREADS=1 later
    saved = dict(os.environ)
    try:
        with dask.config.set({"distributed.scheduler.worker-saturation": 1.0,
                              "distributed.nanny.pre-spawn-environ": pre_spawn}):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", env=env)
        c = Client(cluster)
    finally:
        _restore_environ(saved)

    def close():
        c.close()
        cluster.close()
        _restore_environ(saved)  # a nanny that restarted a worker set them again

    return c, close


def _restore_environ(saved: dict) -> None:
    for key in set(os.environ) - set(saved):
        del os.environ[key]
    os.environ.update(saved)


def run(config_or_grid, archive=None, *, task: str | None = None, options: Mapping | None = None,
        client=None, address: str | None = None, n_workers: int | None = None,
        progress: bool = True, extend: bool = False, retry_failed: bool = True,
        verify: str = "checksum", poll: float = 0.2) -> SweepReport:
    """Run a sweep into ``archive``, skipping what is already there.

    Parameters
    ----------
    config_or_grid : str, Path, mapping or list of mappings
        A TOML file, a config mapping with a ``grid`` section (see the module docs), or a
        bare grid (``{"s": [...], "Ga": [...], "Theta": [...]}`` or a list of such) used with
        ``task`` and ``options``.
    archive : str or Path, optional
        The archive folder (created if needed); default: the config's ``[sweep] archive``.
    task : str, optional
        With a bare grid: the task (default ``"dem.run"``).
    options : mapping, optional
        With a bare grid: the task's sections, e.g. ``{"scene": {...}, "run": {...}}``.
    client : distributed.Client, optional
        Run on this client's cluster (not closed at the end).
    address : str, optional
        Connect to this scheduler (e.g. ``"tcp://host:8786"``).
    n_workers : int, optional
        Workers of the default ``LocalCluster`` (one single-threaded process each; default:
        the usable cores).
    progress : bool
        Show a tqdm bar of done runs with running/failed counts.
    extend : bool
        Accept a config that differs from the one(s) the archive was made with; the archive
        then holds the union of the runs.
    retry_failed : bool
        Rerun runs that failed before (default); ``False`` keeps them failed.
    verify : {"checksum", "size"}
        How finished files are checked on resume: SHA-256 and size, or size only (plus, in
        both cases, opening the file and comparing its stored spec).
    poll : float, [s]
        Interval at which the driver polls the scheduler and writes the manifest.

    Returns
    -------
    SweepReport

    Notes
    -----
    The default ``LocalCluster`` spawns its worker processes, so a script that calls
    :func:`run` without ``client``/``address`` needs the ``if __name__ == "__main__":`` guard.
    A worker left over from a killed driver (on a remote cluster) loses its temporary file
    when the next sweep starts; its run is recomputed, never written twice.

    Raises
    ------
    ConfigError
        Invalid config (before anything runs).
    ArchiveError
        The archive holds another config (and not ``extend``), or another sweep holds it.
    """
    raw, cfg_archive = as_config(config_or_grid, task, options)
    if archive is None:
        archive = cfg_archive
    if archive is None:
        raise ConfigError("no archive: pass archive= or give [sweep] archive in the config")
    if verify not in ("checksum", "size"):
        raise ValueError(f"parameter verify={verify!r} is invalid: valid values are 'checksum', 'size'")
    norm, task_obj = normalise_config(raw)
    runs = runs_of(norm)
    archive = Path(archive)
    archive.mkdir(parents=True, exist_ok=True)
    with lock(archive):
        man = read_manifest(archive)
        canon = canonical(norm)
        if man is None:
            if any(archive.glob("*.nc")):
                raise ArchiveError(f"{archive} holds NetCDF files but no {MANIFEST}: it is not a sedxr "
                                   "sweep archive; choose an empty or new folder")
            man = new_manifest(list(ordered_keys(norm["grid"][0])))
        if canon not in (canonical(c) for c in man["configs"]):
            if man["configs"] and not extend:
                raise ArchiveError(
                    f"archive {archive} was made with a different config:\n"
                    f"{config_diff(man['configs'][-1], norm)}\n"
                    "pass extend=True (sedxr sweep --extend) to add this config's runs to it, or use "
                    "another archive")
            if man["configs"] and list(ordered_keys(norm["grid"][0])) != man["grid_keys"]:
                raise ArchiveError(f"archive {archive} has grid keys {man['grid_keys']}, this config "
                                   f"{list(ordered_keys(norm['grid'][0]))}: an archive combines runs "
                                   "over one set of grid keys")
            man["configs"].append(norm)
        for p in runs:
            man["runs"].setdefault(p["key"], new_entry(p))
        recovered = recover(archive, man, runs, verify, retry_failed)
        known = {e["file"] for e in man["runs"].values()}
        foreign = sorted(f.name for f in archive.glob("*.nc") if f.name not in known)
        if foreign:
            warnings.warn(f"{archive} holds NetCDF files that are not runs of its manifest (left "
                          f"untouched; open_archive refuses them): {', '.join(foreign[:5])}"
                          + (" ..." if len(foreign) > 5 else ""), SedxrWarning, stacklevel=2)
        session = new_session(len(man["configs"]) - 1)
        man["sessions"].append(session)
        todo = [p for p in runs if man["runs"][p["key"]]["status"] == Status.PENDING]
        skipped = sum(man["runs"][p["key"]]["status"] == Status.DONE for p in runs)
        write_manifest(archive, man)
        ran, dashboard = 0, None
        if todo:
            ran, dashboard = _drive(archive, man, runs, todo, task_obj, client, address, n_workers, progress,
                         poll, session, skipped)
        else:
            session.update({"ended": now(), "outcome": "nothing to run"})
            write_manifest(archive, man)
    entries = [man["runs"][p["key"]] for p in runs]
    return SweepReport(
        archive=archive, total=len(runs), done=sum(e["status"] == Status.DONE for e in entries),
        failed=sum(e["status"] == Status.FAILED for e in entries),
        pending=sum(e["status"] in (Status.PENDING, Status.RUNNING) for e in entries), ran=ran,
        skipped=skipped, recovered=recovered, dashboard=dashboard,
        failures={e["file"]: f"{e['error']['type']}: {e['error']['message']}" for e in entries
                  if e["status"] == Status.FAILED})


def _drive(archive: Path, man: Manifest, runs: list[dict[str, Any]], todo: list[dict[str, Any]], task_obj: Task,
           client: Any, address: str | None, n_workers: int | None, progress: bool, poll: float,
           session: Session, skipped: int) -> tuple[int, str | None]:
    """Submit ``todo``, track the futures and keep the manifest current; the runs made and
    the dashboard link."""
    try:
        c, close = start_client(client, address, n_workers)
    except BaseException as err:
        session.update({"ended": now(), "outcome": f"no cluster: {type(err).__name__}: {err}"})
        write_manifest(archive, man)
        raise
    dashboard = getattr(c, "dashboard_link", None)
    if dashboard:
        session["dashboard"] = dashboard
        if progress:
            print(f"sweep {archive.name}: dask dashboard at {dashboard}", file=sys.stderr, flush=True)
    futures = {}
    bar = progress_bar(total=len(runs), initial=skipped, disable=not progress, unit="run",
               desc=f"sweep {archive.name}")
    ran = 0
    outcome = "interrupted"
    started: set[str] = set()  # runs of this session seen running or finished: an attempt each

    def attempt(key: str) -> None:
        if key not in started:
            started.add(key)
            man["runs"][key]["attempts"] = man["runs"][key].get("attempts", 0) + 1

    try:
        for p in todo:
            entry = man["runs"][p["key"]]
            entry.pop("error", None)
            fut = c.submit(execute, task_obj.func, p["spec"], p["key"], str(archive), p["file"],
                           key=f"sedxr-run-{p['key']}", pure=False, retries=0)
            futures[fut] = p
        pending = set(futures)
        last_write = 0.0
        while pending:
            changed = False
            for fut in [f for f in pending if f.done()]:
                pending.discard(fut)
                p = futures[fut]
                attempt(p["key"])
                _record(man["runs"][p["key"]], fut)
                ran += 1
                changed = True
                bar.update(1)
            running = _executing(c) if pending else set()
            for fut in pending:
                entry = man["runs"][futures[fut]["key"]]
                is_running = fut.key in running
                if is_running and entry["status"] != Status.RUNNING:
                    attempt(futures[fut]["key"])
                    entry.update({"status": Status.RUNNING, "started": now()})
                    changed = True
                elif not is_running and entry["status"] == Status.RUNNING:
                    entry["status"] = Status.PENDING
                    changed = True
            states = [man["runs"][p["key"]]["status"] for p in runs]
            bar.set_postfix(done=states.count(Status.DONE), running=states.count(Status.RUNNING),
                            failed=states.count(Status.FAILED), refresh=False)
            bar.refresh()
            if changed and (not pending or time.monotonic() - last_write > poll):
                write_manifest(archive, man)
                last_write = time.monotonic()
            if pending:
                time.sleep(poll)
        outcome = "finished"
    finally:
        bar.close()
        for fut, p in futures.items():
            if not fut.done():
                fut.cancel()
                entry = man["runs"][p["key"]]
                if entry["status"] == Status.RUNNING:
                    entry["status"] = Status.PENDING
        session.update({"ended": now(), "outcome": outcome})
        write_manifest(archive, man)
        with contextlib.suppress(FileNotFoundError):  # nothing of this sweep is writing now
            for leftover in (archive / TMP).iterdir():
                leftover.unlink()
        close()
    return ran, dashboard


def worker_executing(dask_worker) -> list:
    """Keys a worker is executing now (run on the workers by :func:`_executing`)."""
    return [str(ts.key) for ts in dask_worker.state.executing | dask_worker.state.long_running]


def _executing(client) -> set:
    """Keys being executed on any worker; the scheduler's *processing* keys as a fallback."""
    try:
        return {k for keys in client.run(worker_executing, on_error="ignore").values()
                if isinstance(keys, list) for k in keys}
    except Exception:  # noqa: BLE001 - the view is advisory; fall back to the scheduler's
        with contextlib.suppress(Exception):
            return {str(k) for keys in client.processing().values() for k in keys}
    return set()


def _record(entry: RunEntry, fut) -> None:
    if fut.status == "finished":
        info = fut.result()
    else:
        try:
            exc = fut.exception()
            tb = fut.traceback()
            summary = (traceback.format_tb(tb) if tb is not None else [])[-6:]
            err = {"type": type(exc).__name__, "message": str(exc),
                   "traceback": [line for s in summary for line in s.rstrip().splitlines()]}
        except Exception as e2:  # cancelled futures raise on exception()
            err = {"type": type(e2).__name__, "message": str(e2) or fut.status, "traceback": []}
        info = {"status": Status.FAILED, "error": err, "finished": now()}
    info = dict(info)
    info.pop("key", None)
    entry.pop("error", None)
    entry.pop("note", None)
    entry.pop("size", None)
    entry.pop("sha256", None)
    entry.update({k: v for k, v in info.items() if v is not None})  # type: ignore[typeddict-item]  # keys of RunEntry

