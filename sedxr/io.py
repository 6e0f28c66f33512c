"""File output: CF-compliant NetCDF, written atomically.

Results are written under a temporary name and renamed into place, so an interrupted write
never leaves a truncated file under the final name.  :func:`write_netcdf` encodes the
dataset for the CF conventions (:func:`cf_encode`): a ``Conventions`` and a ``history``
attribute, the registry's attributes on registered variables that have none, no
``_FillValue`` on coordinate variables, and string-valued dimension
coordinates (``environment``, ``set``, ...) written as CF label variables ``<dim>_label``
(CF 1.11 section 6.1; CF coordinate variables are numeric).  Such a file opens with plain
``xr.open_dataset``; :func:`open_dataset` also turns the labels back into the index
(``ds.set_index(environment="environment_label")`` does the same by hand).
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

import xarray as xr

from .conventions import REGISTRY
from .meta import __version__

__all__ = ["atomic_path", "check_output_path", "write_netcdf", "cf_encode", "open_dataset", "CONVENTIONS",
           "LABEL_SUFFIX"]

CONVENTIONS = "CF-1.11"
LABEL_SUFFIX = "_label"


def _read_umask() -> int:
    # os.umask can only be read by setting it: do it once, at import, not in threads
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def check_output_path(path: str | os.PathLike[str]) -> Path:
    """The file that writing ``path`` replaces: ``path``, or the target of a symbolic link there.

    Parameters
    ----------
    path : str or PathLike
        The file to be written.

    Returns
    -------
    Path
        The file that will be replaced (the link's target for a symbolic link).

    Raises
    ------
    OSError
        Naming the path, before any work is done, when the file could not be written:
        ``path`` is a directory or another non-regular file (a device, a FIFO), lies under a
        file, or its folder exists but is not writable.  Missing folders are fine
        (:func:`atomic_path` creates them).

    Examples
    --------
    >>> check_output_path("results/run.nc").name
    'run.nc'
    """
    target = Path(os.path.realpath(path))  # write through links, never replace them
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        mode = None
    except NotADirectoryError:
        raise NotADirectoryError(errno.ENOTDIR, "a folder on the path is a file", str(path)) from None
    if mode is not None and stat.S_ISDIR(mode):
        raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", str(path))
    if mode is not None and not stat.S_ISREG(mode):
        raise OSError(errno.EEXIST, "exists and is not a regular file (refusing to replace it)", str(path))
    folder = target.parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, f"{folder} is a file, not a folder", str(path))
    if not os.access(folder, os.W_OK):
        raise PermissionError(errno.EACCES, f"folder {folder} is not writable", str(path))
    return target


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it to ``path`` (``os.replace``).

    A symbolic link at ``path`` is written through (its target is replaced); a path that is
    not a regular file is refused (:func:`check_output_path`).

    Parameters
    ----------
    path : str or PathLike
        The file to write; missing folders are created.
    suffix : str, optional
        Ending of the temporary file's name (for writers that choose the format by it);
        default the suffix of ``path`` (``".nc"`` for ``run.nc``).

    Yields
    ------
    Path
        An empty temporary file ``.<name>.<random><suffix>`` in the folder of the file to be
        replaced, with the usual permissions (0666 less the umask).  When the ``with``
        block ends normally it is renamed to ``path``; when the block raises (also on
        KeyboardInterrupt) it is removed, ``path`` is left as it was and the exception
        propagates.

    Raises
    ------
    OSError
        Before the block runs, as :func:`check_output_path`.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     target = Path(folder) / "out" / "notes.txt"
    ...     with atomic_path(target) as tmp:
    ...         n = tmp.write_text("done")
    ...     print(target.read_text(), sorted(p.name for p in target.parent.iterdir()))
    done ['notes.txt']
    """
    path = check_output_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix or path.suffix)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; results get the usual permissions
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def cf_encode(ds: xr.Dataset) -> xr.Dataset:
    """A copy of ``ds`` ready to write as CF-compliant NetCDF (see the module docs).

    Parameters
    ----------
    ds : Dataset
        Any sedxr result.

    Returns
    -------
    Dataset
        With ``Conventions`` and an extended ``history``, registry attributes where missing,
        ``_FillValue`` switched off on coordinate variables and string dimension coordinates
        as ``<dim>_label`` variables.

    Examples
    --------
    >>> import xarray as xr
    >>> ds = xr.Dataset({"a": ("set", [1.0, 2.0])}, coords={"set": ["x", "y"]})
    >>> enc = cf_encode(ds)
    >>> enc.attrs["Conventions"], list(enc.coords), enc.set_label.dims
    ('CF-1.11', ['set_label'], ('set',))
    """
    out = ds.copy()
    for name in out.variables:  # a registered variable that lost its attributes gets them back
        if isinstance(name, str) and name in REGISTRY and "units" not in out[name].attrs:
            out[name].attrs.update(REGISTRY[name].attrs())
    labels = [str(d) for d in ds.dims if d in ds.coords and ds[d].dtype.kind in "OUS"]
    for dim in labels:
        if f"{dim}{LABEL_SUFFIX}" in ds.variables:
            raise ValueError(f"ds has both a string coordinate {dim!r} and a variable {dim}{LABEL_SUFFIX!r}")
        label = ds[dim].variable.to_base_variable()
        out = out.drop_vars(dim).assign_coords({f"{dim}{LABEL_SUFFIX}": label})
        out[f"{dim}{LABEL_SUFFIX}"].encoding = {}
    for name in out.dims:
        if name in out.variables:
            out[name].encoding["_FillValue"] = None
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    history = str(out.attrs.get("history", "")).rstrip("\n")
    line = f"{now} written by sedxr {__version__} (sedxr.io.write_netcdf)"
    out.attrs = {"Conventions": CONVENTIONS, **{k: v for k, v in out.attrs.items() if k != "Conventions"},
                 "history": f"{history}\n{line}" if history else line}
    return out


def open_dataset(path: str | os.PathLike[str], **kwargs: object) -> xr.Dataset:
    """``xr.open_dataset(path, **kwargs)`` with CF label variables ``<dim>_label`` (as
    :func:`write_netcdf` writes string dimension coordinates) made the index of ``<dim>`` again.

    Parameters
    ----------
    path : str or PathLike
        A NetCDF file.
    **kwargs
        Passed to :func:`xarray.open_dataset` (e.g. ``chunks={}``).

    Returns
    -------
    Dataset
    """
    ds = xr.open_dataset(path, **kwargs)  # type: ignore[arg-type]
    labels = {str(d): f"{d}{LABEL_SUFFIX}" for d in ds.dims
              if d not in ds.variables and ds.get(f"{d}{LABEL_SUFFIX}") is not None
              and ds[f"{d}{LABEL_SUFFIX}"].dims == (d,)}
    return ds.set_index(labels) if labels else ds


def write_netcdf(ds: xr.Dataset, path: str | os.PathLike[str]) -> Path:
    """Write ``ds`` to NetCDF atomically, CF-encoded (:func:`cf_encode`); the file opens with
    plain ``xr.open_dataset``, and with its string indexes restored by :func:`open_dataset`.

    Parameters
    ----------
    ds : Dataset
        The result to write.
    path : str or PathLike
        The file; its folder is created if needed.  A symbolic link is written through.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        ``path`` cannot be written (:func:`check_output_path`), or ENOSPC for a full disk (the
        NetCDF library reports it as "HDF error").
    """
    with atomic_path(path) as tmp:
        try:
            cf_encode(ds).to_netcdf(tmp)
        except (RuntimeError, OSError) as err:
            if shutil.disk_usage(tmp.parent).free < (1 << 20):
                raise OSError(errno.ENOSPC, f"no space left on the device ({err})", str(path)) from err
            raise
    return Path(path)
