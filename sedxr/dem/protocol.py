"""The cessation protocol: step Θ down from a steady mobile bed (paper Sections 3.1.2 and 4.1).

Pähtz & Durán (2018) obtain the simulated rebound threshold from steady, continuous
transport: starting from the steady state of a simulation at a larger Θ, Θ is lowered in
stages, each stage starting from the previous stage's state; the load M = Q/vbar_x^q of each
stage decays towards its equilibrium (the insets of their Figure 8) and is averaged over the
steady part; M(Θ) is then extrapolated linearly to M = 0
(:func:`sedxr.analysis.threshold_from_load`).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import xarray as xr

from ..io import atomic_path, write_netcdf
from ..jupyter import progress_bar
from ..meta import __version__
from .runner import run, window_count
from .scene import Scene

__all__ = ["cessation", "kick_surface", "run_stage", "validate_cessation"]

_DECAY_VARS = ("Q", "M", "kinetic_energy")


SCALE = "scale"  # relax_fluid = "scale": the stage start that scales the fluid velocity


def validate_cessation(thetas, stage_duration, sample_every, spinup, stop_ratio, spinup_theta=None, kick=0.0,
                       relax_fluid=SCALE):
    """Check the arguments of :func:`cessation` (``ValueError`` naming the bad one); ``thetas`` as floats."""
    if not (isinstance(relax_fluid, bool) or relax_fluid == SCALE):
        raise ValueError(f"relax_fluid = {relax_fluid!r} is invalid: valid values are True, False and {SCALE!r}")
    thetas = np.asarray(thetas, dtype=float)
    if thetas.ndim != 1 or thetas.size < 2:
        raise ValueError(f"thetas = {thetas.tolist()!r}: give at least two Shields numbers, in decreasing order")
    if not (np.all(np.isfinite(thetas)) and np.all(thetas > 0)):
        raise ValueError(f"thetas = {thetas.tolist()!r}: every Shields number must be finite and > 0")
    if np.any(np.diff(thetas) >= 0):
        raise ValueError(f"thetas = {thetas.tolist()!r} must decrease strictly (the protocol steps Θ down)")
    for name, value, lower in (("stage_duration", stage_duration, 0.0), ("sample_every", sample_every, 0.0),
                               ("spinup", spinup, -1.0)):
        if not (math.isfinite(value) and value > lower) or (name == "spinup" and value < 0):
            bound = "[0, inf)" if name == "spinup" else "(0, inf)"
            raise ValueError(f"{name} = {value!r} is outside the valid range {bound}")
    if stage_duration < 10 * sample_every:
        raise ValueError(f"stage_duration = {stage_duration!r} must hold at least 10 sampling windows "
                         f"(sample_every = {sample_every!r}) for the steady-state detection")
    for name, value in (("stage_duration", stage_duration), ("spinup", spinup)):
        if value > 0 and window_count(value, sample_every) is None:
            raise ValueError(f"{name} = {value!r} is invalid: valid values are whole multiples of "
                             f"sample_every = {sample_every!r} (sedxr.dem.run's windows)")
    if not 0 <= stop_ratio < 1:
        raise ValueError(f"stop_ratio = {stop_ratio!r} is outside the valid range [0, 1)")
    if spinup_theta is not None and not (math.isfinite(spinup_theta) and spinup_theta > 0):
        raise ValueError(f"spinup_theta = {spinup_theta!r} is outside the valid range (0, inf)")
    if not (math.isfinite(kick) and kick >= 0):
        raise ValueError(f"kick = {kick!r} is outside the valid range [0, inf) (grain speed, sqrt(g~ d))")
    return thetas


def kick_surface(scene: Scene, speed: float, depth: float = 1.5) -> None:
    """Launch the free grains of the top ``depth`` of the bed at ``(speed, 0.3 speed)``.

    A start for saltation: a static bed of heavy grains in air is not entrained by the fluid
    near the threshold (s = 2000, Ga = 10: no transport at Θ = 0.03 within 120 time units),
    so the protocol starts from grains already in flight, as the paper's steady states do.

    Parameters
    ----------
    scene : Scene
        A bed with ``bed_top`` (:func:`sedxr.dem.sediment_bed`); changed in place.
    speed : float, [sqrt(g~ d)]
        Horizontal launch speed; the vertical one is 0.3 times it.
    depth : float, [d]
        The grains with centres less than ``depth`` below ``bed_top`` are launched.

    Examples
    --------
    >>> from sedxr import dem
    >>> sc = dem.Scene([1.0, 3.0], [0.5, 2.5], [1.0, 1.0], length=10.0)
    >>> sc.bed_top = 3.0
    >>> dem.kick_surface(sc, 4.0)
    >>> sc.vx.tolist(), sc.vz.tolist()
    ([0.0, 4.0], [0.0, 1.2])
    """
    if scene.bed_top is None:
        raise ValueError("kick needs a bed with a surface (scene.bed_top): build it with sedxr.dem.sediment_bed")
    m = (~scene.glued) & (scene.z > scene.bed_top - depth)
    scene.vx[m] = speed
    scene.vz[m] = 0.3 * speed


CPU_TIME_ATTRS = {"units": "s", "long_name": "CPU time of the stage's thread: one core's work, not slowed "
                                             "by other processes sharing the machine"}


def run_stage(scene, theta, stage_duration, sample_every, hist_band, relax_fluid):
    """Run one stage at ``theta``: its steady average and its decay time series."""
    from ..analysis import steady_drift, time_average

    t_wall, t_cpu = time.perf_counter(), time.thread_time()
    old = scene.Theta
    scene.set_theta(float(theta))
    if relax_fluid == SCALE:
        scene.scale_fluid(math.sqrt(float(theta) / old) if old > 0 else 1.0)
    elif relax_fluid:
        scene.relax_fluid()
    ds = run(scene, stage_duration, sample_every=sample_every, progress=False, hist_band=hist_band)
    if ds.attrs.get("interrupted"):
        raise KeyboardInterrupt
    # window k ends at (k + 1) windows after the stage start: the same grid for every stage
    stage_time = (np.arange(ds.sizes["time"]) + 1.0) * float(ds.attrs["sample_window"])
    decay = ds[list(_DECAY_VARS)].assign_coords(stage_time=("time", stage_time)).swap_dims(
        time="stage_time").drop_vars("time")
    decay["stage_time"].attrs = {"units": "1", "long_name": "time since the start of the stage, in units of sqrt(d/g~)"}
    avg = time_average(ds, steady="M", errors=True)
    drift = steady_drift(ds, "M", start=avg["time_start"])
    avg["M_drift"], avg["M_drift_sem"] = drift.drift, drift.drift_sem
    t0 = float(ds.time[0]) - float(ds.attrs["sample_window"])
    avg["time_start"] = (avg["time_start"] - t0).assign_attrs(
        units="1", long_name="end of the first averaged window, since the start of the stage, in units of sqrt(d/g~)")
    for name in _DECAY_VARS:
        avg[f"{name}_t"] = decay[name]
    # both clocks read before anything else runs, CPU inside wall, so that cpu <= wall holds
    cpu = time.thread_time() - t_cpu
    wall = time.perf_counter() - t_wall
    avg["stage_wall_time"] = xr.DataArray(wall, attrs={
        "units": "s", "long_name": "wall time of the stage (fluid relaxation, run and averaging)"})
    avg["stage_cpu_time"] = xr.DataArray(cpu, attrs=CPU_TIME_ATTRS)
    return avg.expand_dims(Theta=[float(theta)])


def cessation(scene: Scene, thetas, *, stage_duration: float, sample_every: float, spinup: float = 0.0,
              spinup_theta: float | None = None, kick: float = 0.0, stop_ratio: float = 0.02,
              relax_fluid: bool | str = SCALE, hist_band=None, checkpoint=None, progress: bool = True) -> xr.Dataset:
    """Cessation protocol: average the steady load of each stage of a decreasing Θ sequence.

    Parameters
    ----------
    scene : Scene
        A sediment bed (e.g. :func:`sedxr.dem.sediment_bed`); it is advanced in place.
    thetas : sequence of float, [1]
        Strictly decreasing Shields numbers; the first should give steady mobile transport.
    stage_duration : float, [sqrt(d/g~)]
        Duration of each stage (at least 10 sampling windows).
    sample_every : float, [sqrt(d/g~)]
        Sampling window.
    spinup : float, [sqrt(d/g~)]
        Extra time at ``spinup_theta`` before the first stage, to reach the mobile steady state.
    spinup_theta : float, optional
        Shields number of the spin-up (default ``thetas[0]``); a larger one reaches a
        developed transport layer sooner.
    kick : float, [sqrt(g~ d)]
        Before the spin-up, launch the grains of the bed's top 1.5 d at this speed
        (:func:`kick_surface`; 0, the default: no kick).  For saltation, whose static bed is
        not entrained near the threshold.
    stop_ratio : float
        Transport has ceased, and the protocol stops, once a stage's average transport rate Q
        falls below ``stop_ratio`` times the first stage's (0: run every stage).  Q, not the
        load M: a static bed creeping as a whole has a tiny Q but an M near its whole mass.
        It also stops after the first stage if that one's Q is below ``stop_ratio`` times the
        spin-up's (the mean over the spin-up's second half, attribute ``spinup_Q``): a series
        dead from its first stage on has no reference of its own, and ran every stage on a
        static bed before (s = 2.65, Ga = 100, seed 1 of the campaign: 5 stages, 980 s).
    relax_fluid : {"scale", True, False}
        How a stage starts, so that the bed feels the new Θ at once.  ``"scale"`` (default):
        multiply the fluid velocity by sqrt(Θ_new/Θ_old) (:meth:`Scene.scale_fluid`): the
        mixing-length stress l^2 (du/dz)^2 then equals the new Θ wherever it equalled the old
        one, and the grains keep their state.  ``True``: relax the fluid column to its steady
        state under the new Θ with the grains held in their current state
        (:meth:`Scene.relax_fluid`).  ``False``: neither; the new top stress then reaches the
        bed only by momentum diffusion through the column, in a time ~ H/(kappa u*) of
        several hundred time units for the paper's bedload conditions (measured, s = 1.1,
        Ga = 20, a 76 d column, Θ stepped 0.13 -> 0.08: the fluid stress 1 d above the bed is
        still 0.122 after 200 and 0.110 after 800 time units), and every stage is averaged at
        a larger stress than its label, which biases the threshold low.

        Relaxing with the grains frozen (``True``, the default before 2026-12-18, and the
        start of every archived series made before) is not neutral for a mobile bed: at an
        *unchanged* Θ it changed u by 5 % (s = 2.65, Ga = 20) and 19 % (s = 1.1, Ga = 100) and
        cut Q by 30 % and 4x within 10 t (100 d after 300 t of spin-up); the coupled state then
        takes some 200 t to return.  From Θ = 0.19 to 0.14 (s = 1.1, Ga = 100) transport died
        within 30 t after relaxing, stayed at 0.06 +- 0.01 from 10 t on after scaling, and kept
        the old stress's 0.13-0.16 for 150 t with neither.  Scaling is bitwise neutral at an
        unchanged Θ.  The campaign's thresholds with it: s = 2.65, Ga = 20: 0.0767 (relaxed:
        0.0730, 0.0714); s = 2.65, Ga = 100: 0.0442, 1.07x the model (relaxed: transport died
        at 2x); s = 1.1, Ga = 100: died at 2x with either start (docs/dem_model.md).

        Changes of the bed (less transport, a settling surface) reach the upper column only
        by diffusion with every start; for bedload a column 20 d above the bed
        (``sediment_bed(..., sample_height=H, column_height=H)``) keeps the lag short
        (measured after relaxing, same case: the stress 5 d above a static bed 3 % below
        the new Θ with H = 30 d, 17 % below with the default 76 d).
    hist_band : optional
        Passed to :func:`sedxr.dem.run` (height band of the near-bed v_x histogram).
    checkpoint : path, optional
        Folder holding ``scene.npz`` and ``stages.nc`` after every finished stage, and
        ``spinup.npz`` with ``spinup.json`` from the end of the spin-up until the first stage
        has finished (all written atomically); rerunning with the same arguments resumes after
        the last finished stage, or after the spin-up.
    progress : bool
        Show a tqdm bar over the stages.

    Returns
    -------
    xr.Dataset
        Dimension ``Theta`` (decreasing) with the steady averages of every stage
        (:func:`sedxr.analysis.time_average`: profiles on ``z``, ``Q``, ``M``, ``M_sem``, ...),
        ``stage_wall_time`` and ``stage_cpu_time`` [s] of every stage (the CPU time of the
        thread that ran it: one core's work even on a shared machine), and the decay time
        series ``Q_t``, ``M_t``, ``kinetic_energy_t`` on (``Theta``, ``stage_time``).
        ``threshold_from_load(result)`` gives Θ_t^r.

    Notes
    -----
    The steady part of each stage is found by the marginal-standard-error rule on M
    (:func:`sedxr.analysis.steady_state_start`); near the threshold M decays slowly and the
    stage may end before it is steady, which the stage's ``time_start`` close to half the
    stage duration reveals, and so does its ``M_drift`` (the relative change of M across
    the averaged part, :func:`sedxr.analysis.steady_drift`): ``M_drift`` well below
    ``-2 M_drift_sem`` means M was still decaying and the average overestimates the
    steady load; lengthen ``stage_duration`` then.
    """
    thetas = validate_cessation(thetas, stage_duration, sample_every, spinup, stop_ratio, spinup_theta, kick,
                                relax_fluid)
    stages = []
    spinup_wall = float("nan")
    folder = Path(checkpoint) if checkpoint is not None else None
    if folder is not None and (folder / "stages.nc").exists():
        with xr.open_dataset(folder / "stages.nc") as done:
            done = done.load()
        n_done = done.sizes["Theta"]
        if n_done > thetas.size or not np.allclose(done.Theta.values, thetas[:n_done]):
            raise ValueError(f"checkpoint {folder} holds stages {done.Theta.values.tolist()} that are not a "
                             f"prefix of thetas = {thetas.tolist()}")
        stages = [done.isel(Theta=[i]) for i in range(done.sizes["Theta"])]
        if "stage_cpu_time" not in done:  # checkpoints before 2026-12-21 timed the wall clock only
            stages = [st.assign(stage_cpu_time=("Theta", [np.nan], CPU_TIME_ATTRS)) for st in stages]
        spinup_wall = float(done.attrs.get("spinup_wall_time", np.nan))
        spinup_q = float(done.attrs.get("spinup_Q", np.nan))  # checkpoints before 2026-12-18: none
        scene = Scene.load(folder / "scene.npz")
    else:
        spin = {"kick": float(kick), "spinup": float(spinup), "sample_every": float(sample_every),
                "spinup_theta": float(thetas[0] if spinup_theta is None else spinup_theta)}
        if folder is not None and (folder / "spinup.json").exists() and (folder / "spinup.npz").exists():
            record = json.loads((folder / "spinup.json").read_text())
            if {k: record[k] for k in spin} != spin:
                raise ValueError(f"checkpoint {folder} holds a spin-up with {({k: record[k] for k in spin})}, "
                                 f"not {spin}")
            scene = Scene.load(folder / "spinup.npz")
            spinup_wall = float(record["spinup_wall_time"])
            spinup_q = float(record.get("spinup_Q", np.nan))
        else:
            t_wall = time.perf_counter()
            spinup_q = np.nan
            if kick > 0:
                kick_surface(scene, kick)
            if spinup > 0:
                scene.set_theta(spin["spinup_theta"])
                q_t = run(scene, spinup, sample_every=sample_every, progress=False).Q
                spinup_q = float(q_t.isel(time=slice(q_t.sizes["time"] // 2, None)).mean())
            spinup_wall = time.perf_counter() - t_wall
            if folder is not None:  # a long spin-up is not lost if the first stage is interrupted
                folder.mkdir(parents=True, exist_ok=True)
                scene.save(folder / "spinup.npz")
                with atomic_path(folder / "spinup.json") as tmp:
                    tmp.write_text(json.dumps(spin | {"spinup_wall_time": spinup_wall, "spinup_Q": spinup_q}))

    bar = progress_bar(total=thetas.size, initial=len(stages), desc="cessation stages", disable=not progress)
    try:
        for theta in thetas[len(stages):]:
            first, last = (stages[0].Q.item(), stages[-1].Q.item()) if stages else (0.0, 0.0)
            if first > 0 and last < stop_ratio * first:
                break
            if stages and first < stop_ratio * spinup_q:  # dead from the first stage on
                break
            stages.append(run_stage(scene, theta, stage_duration, sample_every, hist_band, relax_fluid))
            bar.update(1)
            if folder is not None:
                folder.mkdir(parents=True, exist_ok=True)
                scene.save(folder / "scene.npz")
                write_netcdf(xr.concat(stages, dim="Theta").assign_attrs(spinup_wall_time=spinup_wall,
                                                                         spinup_Q=spinup_q),
                             folder / "stages.nc")
                for name in ("spinup.npz", "spinup.json"):  # the stages supersede it
                    (folder / name).unlink(missing_ok=True)
    except KeyboardInterrupt:
        pass  # keep the finished stages
    finally:
        bar.close()
    if not stages:
        raise KeyboardInterrupt("cessation interrupted before the first stage finished")
    out = xr.concat(stages, dim="Theta")
    out["Theta"].attrs = {"units": "1", "long_name": "Shields number of the stage"}
    out.attrs.update({
        "protocol": "cessation: Theta stepped down, each stage from the previous state (Pähtz & Durán 2018, "
                    "Sections 3.1.2 and 4.1)",
        "stage_duration": float(stage_duration), "sample_every": float(sample_every), "spinup": float(spinup),
        "spinup_theta": float(thetas[0] if spinup_theta is None else spinup_theta), "kick": float(kick),
        "spinup_wall_time": spinup_wall, "spinup_Q": spinup_q,
        "stop_ratio": float(stop_ratio), "relax_fluid": relax_fluid if relax_fluid == SCALE else int(relax_fluid),
        "stages_requested": thetas.size, "stages_run": out.sizes["Theta"],
        "history": f"sedxr {__version__} dem.cessation",
    })
    return out
