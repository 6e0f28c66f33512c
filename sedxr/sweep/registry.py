"""The task registry: names (or import paths) -> task functions with their option checks."""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path

from .errors import ConfigError


@dataclass(frozen=True)
class Task:
    """A task function with its option validation.

    Parameters
    ----------
    name : str
        Registered name (stored in every run's spec).
    func : callable
        ``func(point: dict, options: dict) -> xarray.Dataset``.
    validate : callable, optional
        ``validate(options: dict, grid_keys: tuple) -> dict``: raise :class:`ConfigError`
        for invalid options, return them normalised (the returned dict is what the spec,
        and hence the file's key, is made of).
    sections : tuple of str, optional
        The config sections the task reads; ``None`` accepts any.
    """

    name: str
    func: Callable
    validate: Callable | None = None
    sections: tuple | None = None

    def check_options(self, options: dict, grid_keys: tuple, own_sections: str) -> dict:
        """Refuse sections the task does not read, then its own validation (``own_sections``:
        the config's other sections, named in the error)."""
        if self.sections is not None:
            for k in options:
                if k not in self.sections:
                    raise ConfigError(f"unknown section [{k}] for task {self.name}: valid sections are "
                                      f"{own_sections}, {', '.join(self.sections)}")
        return self.validate(options, grid_keys) if self.validate is not None else options


_REGISTRY: dict[str, Task] = {}

_CHECKPOINT: ContextVar[Path | None] = ContextVar("sedxr_sweep_checkpoint", default=None)


def checkpoint_folder() -> Path | None:
    """The folder a task may keep checkpoints in, during a sweep run; ``None`` outside one.

    It is ``<archive>/.checkpoints/<run key>``: the same for every attempt of the run, so a
    task that resumes from what it finds there (``sedxr.dem.cessation(checkpoint=...)``
    does) continues an interrupted run instead of starting it again.  The worker removes it
    once the run's file is in the archive.  The folder is not created in advance.

    Returns
    -------
    pathlib.Path or None

    Examples
    --------
    >>> from sedxr.sweep import checkpoint_folder
    >>> checkpoint_folder() is None  # not inside a sweep run
    True
    """
    return _CHECKPOINT.get()


@contextmanager
def run_checkpoint(folder: Path) -> Iterator[None]:
    """Within the block, :func:`checkpoint_folder` returns ``folder`` (the worker's side)."""
    token = _CHECKPOINT.set(folder)
    try:
        yield
    finally:
        _CHECKPOINT.reset(token)


def register_task(name: str, func: Callable, *, validate: Callable | None = None,
                  sections: Sequence[str] | None = None, replace: bool = False) -> Task:
    """Make ``func`` available to sweeps as ``[sweep] task = name``.

    Parameters
    ----------
    name : str
    func : callable
        ``func(point, options) -> xarray.Dataset``; must be importable on the workers
        (it is pickled by reference).
    validate : callable, optional
        ``validate(options, grid_keys) -> options`` (see :class:`Task`).
    sections : sequence of str, optional
        Config sections the task reads (others are refused).
    replace : bool
        Allow replacing an existing registration.

    Returns
    -------
    Task
    """
    if not isinstance(name, str) or not name or ":" in name:
        raise ValueError(f"task name {name!r} is invalid: valid names are non-empty strings "
                         "without ':' (':' marks an import path)")
    if name in _REGISTRY and not replace and _REGISTRY[name].func is not func:
        raise ValueError(f"task {name!r} is already registered; pass replace=True to replace it")
    if not callable(func):
        raise TypeError("func must be callable")
    task = Task(name, func, validate, tuple(sections) if sections is not None else None)
    _REGISTRY[name] = task
    return task


def resolve_task(name) -> Task:
    if isinstance(name, Task):
        return name
    if not isinstance(name, str):
        raise ConfigError(f"[sweep] task = {name!r} is invalid: valid values are a registered task "
                          f"name ({', '.join(sorted(_REGISTRY))}) or 'package.module:function'")
    if name in _REGISTRY:
        return _REGISTRY[name]
    if ":" in name:
        mod, _, attr = name.partition(":")
        try:
            obj = importlib.import_module(mod)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as err:
            raise ConfigError(f"[sweep] task = {name!r} cannot be imported: {err}") from err
        if isinstance(obj, Task):
            return Task(name, obj.func, obj.validate, obj.sections)
        if not callable(obj):
            raise ConfigError(f"[sweep] task = {name!r} is not callable")
        try:  # os:system is callable too: a task takes (point, options)
            inspect.signature(obj).bind({}, {})
        except (TypeError, ValueError):
            raise ConfigError(f"[sweep] task = {name!r} is not a task function: valid tasks take "
                              "(point, options) and return an xarray.Dataset") from None
        return Task(name, obj)
    raise ConfigError(f"[sweep] task = {name!r} is invalid: valid values are a registered task "
                      f"name ({', '.join(sorted(_REGISTRY))}) or 'package.module:function'")
