"""The archive's manifest.json: its typed model, reading and writing.

On disk the manifest is JSON in the format ``FORMAT`` version ``FORMAT_VERSION`` (see
:mod:`sedxr.sweep`); in memory it is the same nesting of dicts, typed by :class:`Manifest`,
with each run's status a :class:`Status` (a ``str``, so it is written as before).
"""

from __future__ import annotations

import datetime
import json
import os
import socket
from enum import StrEnum
from pathlib import Path
from typing import Any, NotRequired, TypedDict

from ..io import atomic_path
from .errors import ArchiveError

MANIFEST = "manifest.json"
FORMAT = "sedxr.sweep archive"
FORMAT_VERSION = 1


class Status(StrEnum):
    """A run's status."""

    PENDING = "pending"
    RUNNING = "running"  # executing on a worker now (the driver asks the workers at every poll)
    DONE = "done"
    FAILED = "failed"


class RunError(TypedDict):
    type: str
    message: str
    traceback: list[str]


class Quarantined(TypedDict):
    file: str  # relative to the archive
    reason: str
    time: str


class RunEntry(TypedDict):
    """One run; the optional keys are written as the run goes (by the worker and the driver)."""

    file: str
    spec: dict[str, Any]
    status: Status
    attempts: int  # times the run started executing (queued runs that never ran do not count)
    size: NotRequired[int]
    sha256: NotRequired[str]
    wall_time: NotRequired[float | None]
    started: NotRequired[str]
    finished: NotRequired[str]
    host: NotRequired[str]
    pid: NotRequired[int]
    worker: NotRequired[str]
    note: NotRequired[str]
    error: NotRequired[RunError]
    events: NotRequired[list[str]]
    quarantined: NotRequired[list[Quarantined]]


class Session(TypedDict):
    """One call of :func:`sedxr.sweep.run` on the archive."""

    pid: int
    host: str
    started: str
    ended: str | None
    outcome: str | None
    config: int  # index into Manifest.configs
    dashboard: NotRequired[str]  # the dask dashboard link of the cluster used


class Manifest(TypedDict):
    format: str
    version: int
    created: str
    updated: str | None
    configs: list[dict[str, Any]]
    grid_keys: list[str]
    runs: dict[str, RunEntry]  # by run key
    sessions: list[Session]


def now() -> str:
    return datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def new_manifest(grid_keys: list[str]) -> Manifest:
    return {"format": FORMAT, "version": FORMAT_VERSION, "created": now(), "updated": None, "configs": [],
            "grid_keys": grid_keys, "runs": {}, "sessions": []}


def read_manifest(archive: Path) -> Manifest | None:
    path = archive / MANIFEST
    if not path.exists():
        return None
    try:
        with open(path) as fh:
            man: Manifest = json.load(fh)
    except (OSError, json.JSONDecodeError) as err:
        raise ArchiveError(f"{path} is unreadable ({err}); the run files are intact - move the "
                           "manifest aside and rerun the sweep to rebuild it") from err
    if not isinstance(man, dict) or man.get("format") != FORMAT:
        fmt = man.get("format") if isinstance(man, dict) else None
        raise ArchiveError(f"{path} is not a sedxr sweep manifest (format={fmt!r})")
    for name, kind in (("configs", list), ("grid_keys", list), ("runs", dict), ("sessions", list)):
        if not isinstance(man.get(name), kind):
            raise ArchiveError(f"{path} is damaged: its {name!r} entry is {type(man.get(name)).__name__}, not a "
                               f"{kind.__name__}; move the manifest aside and rerun the sweep to rebuild it")
    for key, entry in man["runs"].items():
        if not (isinstance(entry, dict) and isinstance(entry.get("file"), str) and isinstance(entry.get("spec"), dict)):
            raise ArchiveError(f"{path}: run {key} is damaged (it needs a file and a spec); move the manifest aside "
                               "and rerun the sweep to rebuild it")
        try:
            entry["status"] = Status(entry.get("status"))
        except ValueError:
            raise ArchiveError(f"{path}: run {key} has the status {entry.get('status')!r}; valid statuses are "
                               f"{', '.join(Status)}") from None
        entry.setdefault("attempts", 0)
        if entry["status"] == Status.FAILED:  # a hand-edited failed run may have lost its error record
            recorded = entry.get("error")
            have: dict[str, Any] = dict(recorded) if isinstance(recorded, dict) else {}
            entry["error"] = {"type": str(have.get("type", "unknown")),
                              "message": str(have.get("message", "no error recorded in the manifest")),
                              "traceback": list(have.get("traceback", []))}
    return man


def require_manifest(archive: Path) -> Manifest:
    """The manifest of an existing archive (``ArchiveError`` if ``archive`` has none)."""
    man = read_manifest(archive)
    if man is None:
        raise ArchiveError(f"{archive} is not a sedxr sweep archive: no {MANIFEST}")
    return man


def write_manifest(archive: Path, man: Manifest) -> None:
    man["updated"] = now()
    with atomic_path(archive / MANIFEST) as tmp:
        with open(tmp, "w") as fh:
            json.dump(man, fh, indent=1, allow_nan=True)
            fh.write("\n")


def new_entry(run: dict[str, Any]) -> RunEntry:
    """The entry of a planned run (:func:`sedxr.sweep.plan`) not run yet."""
    return {"file": run["file"], "spec": run["spec"], "status": Status.PENDING, "attempts": 0}


def new_session(config: int) -> Session:
    """A session of this process, started now, on the archive's config number ``config``."""
    return {"pid": os.getpid(), "host": socket.gethostname(), "started": now(), "ended": None, "outcome": None,
            "config": config}

