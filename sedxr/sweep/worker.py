"""The worker side: run one task and link its file into the archive, never overwriting."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import time
import traceback
import uuid
from pathlib import Path

import numpy as np
import xarray as xr

from .._numba import single_threaded
from ..io import write_netcdf
from .archive import CHECKPOINTS, TMP, file_problem, sha256_of
from .config import canonical
from .errors import ArchiveError
from .manifest import Status, now
from .registry import run_checkpoint


def _traceback_summary(exc: BaseException, limit: int = 12) -> list[str]:
    lines = traceback.format_exception(type(exc), exc, exc.__traceback__)
    text = "".join(lines).rstrip().splitlines()
    return text if len(text) <= 2 * limit else text[:2] + ["..."] + text[-(2 * limit - 3):]


def stamp(ds, spec, key):
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"task {spec['task']!r} returned {type(ds).__name__}, not an xarray.Dataset")
    for name, value in spec["point"].items():
        if name in ds.dims:
            raise ValueError(f"task {spec['task']!r} returned a Dataset with the grid key {name!r} as a "
                             "dimension; grid keys must be scalar coordinates of each run")
        if name in ds.coords:
            have = ds.coords[name].values
            if have.ndim != 0 or not np.isclose(float(have), float(value), rtol=1e-12, atol=0.0):
                raise ValueError(f"task {spec['task']!r} returned {name} = {have!r} at the grid point "
                                 f"{name} = {value!r}")
        else:
            ds = ds.assign_coords({name: value})
            ds[name].attrs.setdefault("long_name", f"sweep parameter {name}")
    ds = ds.copy()
    ds.attrs.update({"sedxr_sweep_key": key, "sedxr_sweep_task": spec["task"],
                     "sedxr_sweep_spec": canonical(spec)})
    return ds


def execute(func, spec: dict, key: str, archive: str, file: str) -> dict:
    """Run one task on a worker and link its file into the archive (never overwriting).

    Returns a status dict; exceptions of the task are caught and returned as ``failed``.
    """
    started, t0 = now(), time.perf_counter()
    info = {"key": key, "started": started, "host": socket.gethostname(), "pid": os.getpid()}
    try:
        from distributed import get_worker

        info["worker"] = get_worker().address
    except (ImportError, ValueError):
        info["worker"] = None
    final = Path(archive) / file
    tmp = Path(archive) / TMP / f"{final.stem}.{uuid.uuid4().hex}.nc"
    try:
        with single_threaded(), run_checkpoint(Path(archive) / CHECKPOINTS / key):
            ds = func(dict(spec["point"]), json.loads(json.dumps(spec["options"])))
        ds = stamp(ds, spec, key)
        write_netcdf(ds, tmp)
        try:
            os.link(tmp, final)  # atomic, and fails if the final name exists
            info["note"] = None
        except FileExistsError:
            info["note"] = "a complete file was already present; kept it, discarded this result"
            if file_problem(final, spec, key) is not None:
                raise ArchiveError(f"{final.name} appeared while this run was computing and is not a "
                                   "valid result of this run; rerun the sweep to quarantine it") from None
        except OSError:  # a filesystem without hard links: check, then rename
            if final.exists():
                info["note"] = "a complete file was already present; kept it, discarded this result"
            else:
                os.replace(tmp, final)
                info["note"] = None
        info.update(status=Status.DONE, size=final.stat().st_size, sha256=sha256_of(final))
        shutil.rmtree(Path(archive) / CHECKPOINTS / key, ignore_errors=True)  # the run is in the archive
    except Exception as exc:  # recorded in the manifest by the driver
        info.update(status=Status.FAILED, error={"type": type(exc).__name__, "message": str(exc),
                                                 "traceback": _traceback_summary(exc)})
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    info["finished"] = now()
    info["wall_time"] = time.perf_counter() - t0
    return info

