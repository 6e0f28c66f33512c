"""``run(scene, duration, ...)``: step a scene, sample it, and return a labelled Dataset.

Output (docs/dem_model.md "Sampling", paper Section 2.2): profiles on dims (``time``, ``z``)
averaged over each sampling window, time series on ``time``, the near-bed v_x histogram on
(``time``, ``vx_bin``), optional grain snapshots on (``time``, ``particle``); scalar
coordinates ``s``, ``Ga``, ``Theta``.  Values are in the engine's code units (length d,
density rho_p, velocity sqrt(g~ d), stress rho_p g~ d = (rho_p - rho_f) g d, with
g~ = (1 - 1/s) g); multiply velocities by ``attrs["velocity_to_paper_units"]`` = 1/sqrt(s)
for the paper's unit sqrt((s - 1) g d).
"""

from __future__ import annotations

import contextlib
import datetime
import math
import signal
import threading

import numpy as np
import xarray as xr

from ..conventions import PAPER_REFERENCE, attrs
from ..io import write_netcdf
from ..jupyter import progress_bar
from ..meta import __version__
from .kernels import sampling as S
from .scene import Scene

__all__ = ["run", "sampling_window", "window_count"]

DURAN_2012 = ("Durán, O., Andreotti, B., & Claudin, P. (2012). Numerical simulation of turbulent "
              "sediment transport, from bed load to saltation. Phys. Fluids, 24, 103306. "
              "doi:10.1063/1.4757662")

_PROFILE_ROWS = {"rho": S.Q_MASS, "rho_vx": S.Q_MVX, "rho_vz": S.Q_MVZ, "rho_vxvx": S.Q_MVXX,
                 "rho_vzvz": S.Q_MVZZ, "rho_vxvz": S.Q_MVXZ, "rho_ax": S.Q_MAX, "rho_az": S.Q_MAZ,
                 "Pc_zx": S.Q_PCZX, "Pc_zz": S.Q_PCZZ}
_UP_ROWS = {"rho": S.Q_UMASS, "rho_vx": S.Q_UMVX, "rho_vz": S.Q_UMVZ, "rho_vxvx": S.Q_UMVXX,
            "rho_vzvz": S.Q_UMVZZ, "rho_vxvz": S.Q_UMVXZ}


def _advance(scene, nsteps):
    """One call into the stepping kernel (a seam for tests that interrupt a run)."""
    scene.step(nsteps)


class _Sampler:
    def __init__(self, scene, edges, band):
        self.scene = scene
        nb = scene.n_uniform
        self.acc = np.zeros((S.N_Q, nb))
        self.ts = np.zeros(S.N_T)
        self.edges = edges
        self.hist = np.zeros(max(edges.size - 1, 0))
        self.band = band
        self.phis = np.zeros(scene.zc.size)
        dv = (edges[-1] - edges[0]) / max(self.hist.size, 1)
        self.band_settings = np.array([edges[0], edges[-1], dv, band[0], band[1]], float)

    def reset(self):
        self.acc[:] = 0.0
        self.ts[:] = 0.0
        self.hist[:] = 0.0

    def sample(self):
        sc = self.scene
        S.sample(*sc._kernel_state(), self.phis, self.band_settings, self.acc, self.ts, self.hist)

    def record(self):
        """Window averages of the accumulators (sums divided by samples and bin volume)."""
        sc = self.scene
        ns = max(self.ts[S.T_N], 1.0)
        area = sc.length * 1.0
        vol = area * sc.params.dz
        out = {}
        for name, row in _PROFILE_ROWS.items():
            out[name] = self.acc[row] / (ns * vol)
        for name, row in _UP_ROWS.items():
            out[name + "_up"] = self.acc[row] / (ns * vol)
            out[name + "_down"] = out[name] - out[name + "_up"]
        out["phi"] = self.acc[S.Q_PHI] / ns
        out["ux"] = self.acc[S.Q_U] / ns
        rho = out["rho"]
        safe = np.where(rho > 0, rho, 1.0)
        out["Pt_zx"] = np.where(rho > 0, out["rho_vxvz"] - out["rho_vx"] * out["rho_vz"] / safe, 0.0)
        out["Pt_zz"] = np.where(rho > 0, out["rho_vzvz"] - out["rho_vz"] ** 2 / safe, 0.0)
        Q = self.ts[S.T_MVX] / (ns * area)
        qq = self.ts[S.T_MVXX] / (ns * area)
        out["Q"] = Q
        out["vq"] = qq / Q if Q != 0 else 0.0
        # no load without downstream transport: a static bed drifting by ~1e-7 would give Q²/qq = its mass
        out["M"] = Q * Q / qq if (qq > 0 and Q > 0) else 0.0
        out["kinetic_energy"] = self.ts[S.T_KE] / (ns * area)
        tot = self.hist.sum()
        dv = (self.edges[-1] - self.edges[0]) / max(self.hist.size, 1)
        out["vx_count"] = self.hist.copy()
        out["vx_pdf"] = self.hist / (tot * dv) if tot > 0 else np.zeros_like(self.hist)
        return out


def sampling_window(sample_every: float, dt: float) -> tuple[int, float]:
    """Steps per sampling window and the window's length: ``sample_every`` rounded to whole steps of ``dt``."""
    nwin = max(int(round(sample_every / dt)), 1)
    return nwin, nwin * dt


def window_count(duration: float, sample_every: float) -> int | None:
    """Sampling windows in ``duration``; None unless it is a whole multiple of ``sample_every`` (to 1e-9)."""
    ratio = duration / sample_every
    if not ratio < 2.0**53:  # also inf and nan
        return None
    nrec = int(round(ratio))
    return nrec if nrec >= 1 and abs(nrec * sample_every - duration) <= 1e-9 * duration else None


def run(scene: Scene, duration: float, *, sample_every: float, sample_interval: float | None = None,
        progress: bool = True, snapshots: bool = False, hist_edges=None, hist_band=None,
        checkpoint=None, checkpoint_every: int = 1, output=None) -> xr.Dataset:
    """Advance ``scene`` by ``duration`` and return the sampled Dataset.

    Parameters
    ----------
    scene : Scene
        Advanced in place (its state after the run is the state at the end).
    duration : float, [sqrt(d/g~)]
        Simulated time; a whole number of sampling windows.
    sample_every : float, [sqrt(d/g~)]
        Length of one sampling window = one entry along ``time``.
    sample_interval : float, optional
        Time between snapshots accumulated within a window (default ``sample_every/20``,
        at least one step).
    progress : bool
        Show a tqdm progress bar (switch off in non-interactive use).
    snapshots : bool
        Add the grain state at the end of each window on dim ``particle``.
    hist_edges : array_like, optional, [sqrt(g~ d)]
        Uniform bin edges of the near-bed v_x histogram (default -1..15 in 160 bins).
    hist_band : (float, float), optional, [d]
        Heights of the grain centres counted in the histogram (default: within one
        diameter of the bed surface estimate ``scene.bed_top``).
    checkpoint : path, optional
        Save the scene there (atomically) every ``checkpoint_every`` windows, at the end and
        when interrupted; ``Scene.load(checkpoint)`` resumes bit for bit.
    checkpoint_every : int
        Number of sampling windows between the saves of ``checkpoint`` and ``output``
        during the run, an integer >= 1 (default 1: after every window); the saves at the
        end and on an interruption happen regardless.  Without ``checkpoint`` and
        ``output`` it is only checked.
    output : path, optional
        Write the Dataset there (NetCDF, atomically) at every checkpoint and at the end.

    Returns
    -------
    xarray.Dataset
        Dims ``time``, ``z`` (plus ``vx_bin``, ``particle``); scalar coords ``s``, ``Ga``,
        ``Theta``.  A KeyboardInterrupt stops the run cleanly: the windows completed so far
        are returned (``attrs["interrupted"] = 1``) and saved if paths were given; the
        checkpoint then holds the state at the end of the last complete window, so that a
        run resumed from it continues the output bit for bit (``scene`` itself is left
        where the interruption stopped it).  Ctrl-C during a save waits for the save.

    Notes
    -----
    Profiles are the coarse-grained ensemble averages of the paper's Section 2.2 (eqs (2),
    (3)); the kinetic stress ``P^t_zi = rho <v_z v_i> - rho <v_z><v_i>`` is formed from the
    window-averaged moments.  ``Q = int rho <v_x> dz`` and ``M = Q/vbar_x^q`` with
    ``vbar_x^q = int rho <v_x^2> dz / Q`` (paper Section 3.1.2) are computed from all free
    grains, also those above the sampling grid.
    """
    if not isinstance(scene, Scene):
        raise TypeError("scene must be a sedxr.dem.Scene")
    if getattr(scene, "failed", False):
        raise ValueError("this scene blew up in an earlier run; build or load a fresh one")
    dt = scene.params.dt
    for name, v in (("duration", duration), ("sample_every", sample_every)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"parameter {name}={v!r} is invalid: valid range is (0, inf)")
    if sample_interval is None:
        sample_interval = sample_every / 20.0
    if not (sample_interval > 0 and sample_interval <= sample_every):
        raise ValueError(f"parameter sample_interval={sample_interval!r} is invalid: valid range is "
                         f"(0, sample_every={sample_every}]")
    nrec = window_count(duration, sample_every)
    if nrec is None:
        raise ValueError(f"parameter duration={duration!r} is invalid: valid values are whole "
                         f"multiples of sample_every={sample_every!r}")
    if sample_every / dt >= 2.0**53:  # whole steps of dt are counted in integers
        raise ValueError(f"parameter sample_every={sample_every!r} is invalid: valid range is "
                         f"(0, {2.0**53 * dt:.3g}] (2^53 steps of dt)")
    nwin, window = sampling_window(sample_every, dt)
    nsamp = min(max(int(round(sample_every / sample_interval)), 1), nwin)
    # chunk sizes between samples: as even as possible, summing to nwin exactly
    chunks = [nwin // nsamp + (1 if k < nwin % nsamp else 0) for k in range(nsamp)]
    stride = nwin // nsamp
    if not (isinstance(checkpoint_every, int) and not isinstance(checkpoint_every, bool) and checkpoint_every >= 1):
        raise ValueError(f"parameter checkpoint_every={checkpoint_every!r} is invalid: valid values are integers >= 1")
    if hist_edges is None:
        hist_edges = np.linspace(-1.0, 15.0, 161)
    hist_edges = np.asarray(hist_edges, dtype=float)
    if hist_edges.ndim != 1 or hist_edges.size < 2 or not np.all(np.isfinite(hist_edges)) \
            or not np.all(np.diff(hist_edges) > 0) or not np.allclose(np.diff(hist_edges), np.diff(hist_edges)[0]):
        raise ValueError("parameter hist_edges is invalid: valid values are uniform, increasing edges")
    if hist_band is None:
        zb = getattr(scene, "bed_top", None)
        hist_band = (zb - 1.0, zb + 1.0) if zb is not None else (0.0, scene.sample_height)
    band = np.asarray(hist_band, dtype=float)
    if band.shape != (2,) or not np.all(np.isfinite(band)) or not band[0] < band[1]:
        raise ValueError(f"parameter hist_band={hist_band!r} is invalid: valid values are (low, high) with low < high")
    sampler = _Sampler(scene, hist_edges, hist_band)
    records: list[dict] = []
    times: list[float] = []
    snaps: list[tuple] = []
    interrupted = False
    bar = progress_bar(total=nrec * nsamp, disable=not progress, unit="sample", desc=f"dem {scene.name}")

    def dataset():
        return _assemble(scene, records, times, snaps, sampler, window, nsamp, stride, interrupted,
                         snapshots)

    # the state at the end of the last complete window: what an interrupted run checkpoints,
    # so that a resume from it continues the output exactly
    window_end = scene.copy() if checkpoint is not None else None
    try:
        for r in range(nrec):
            sampler.reset()
            for c in chunks:
                _advance(scene, c)
                sampler.sample()
                bar.update(1)
            with _interrupts_deferred():  # a window is recorded whole or not at all
                records.append(sampler.record())
                times.append(scene.time)
                if snapshots:
                    snaps.append((scene.x.copy(), scene.z.copy(), scene.vx.copy(), scene.vz.copy(),
                                  scene.omega.copy()))
                if window_end is not None:
                    window_end = scene.copy()
                if (checkpoint is not None or output is not None) and (r + 1) % checkpoint_every == 0 \
                        and r + 1 < nrec:
                    _save(window_end, dataset(), checkpoint, output)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    ds = dataset()
    with contextlib.suppress(KeyboardInterrupt), _interrupts_deferred():
        _save(window_end, ds, checkpoint, output)
    return ds


@contextlib.contextmanager
def _interrupts_deferred():
    """SIGINT during the block is raised as KeyboardInterrupt when the block is done.

    A second Ctrl-C inside ``to_netcdf`` left xarray's HDF5 lock held (the final save then
    waited on it forever) and a temporary file behind.
    """
    if threading.current_thread() is not threading.main_thread():
        yield  # signals are delivered to the main thread only
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _save(scene, ds, checkpoint, output):
    if checkpoint is not None:
        scene.save(checkpoint)
    if output is not None:
        write_netcdf(ds, output)


def _attr_value(v):
    if isinstance(v, bool):
        return int(v)
    if v is None:
        return "none"
    return v


def _assemble(scene, records, times, snaps, sampler, window, nsamp, stride, interrupted, snapshots):
    nb = scene.n_uniform
    z = scene.zc[:nb]
    nt = len(records)
    data = {}
    profile_names = list(_PROFILE_ROWS) + [n + s for n in _UP_ROWS for s in ("_up", "_down")] + \
        ["phi", "ux", "Pt_zx", "Pt_zz"]
    for name in profile_names:
        arr = np.array([rec[name] for rec in records]).reshape(nt, nb)
        data[name] = (("time", "z"), arr)
    for name in ("Q", "M", "vq", "kinetic_energy"):
        data[name] = (("time",), np.array([rec[name] for rec in records], dtype=float))
    nh = sampler.hist.size
    for name in ("vx_pdf", "vx_count"):
        data[name] = (("time", "vx_bin"), np.array([rec[name] for rec in records]).reshape(nt, nh))
    coords = {"time": np.array(times, dtype=float), "z": z,
              "vx_bin": 0.5 * (sampler.edges[1:] + sampler.edges[:-1]),
              "s": scene.s, "Ga": scene.Ga, "Theta": scene.Theta}
    if snapshots:
        for k, name in enumerate(("xp", "zp", "vxp", "vzp", "omegap")):
            data[name] = (("time", "particle"), np.array([sn[k] for sn in snaps]).reshape(nt, scene.n))
        data["dp"] = (("particle",), scene.d.copy())
        data["glued"] = (("particle",), scene.glued.astype(np.int8))
        coords["particle"] = np.arange(scene.n)
    ds = xr.Dataset(data, coords=coords)
    for name in ds.variables:
        ds[name].attrs.update(attrs(name))
    if not math.isfinite(scene.s):
        ds["s"].attrs["comment"] = "inf: no fluid (dry scene)"
    if not math.isfinite(scene.Ga):
        ds["Ga"].attrs["comment"] = "nan: no fluid (dry scene)"
    p = scene.params
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    ds.attrs.update({
        "title": f"sedxr DEM-RANS run of scene {scene.name!r}",
        "references": PAPER_REFERENCE + "\n" + DURAN_2012,
        "history": f"{now} sedxr {__version__} sedxr.dem.run(scene={scene.name!r}, "
                   f"{nt} windows of {window:.6g})",
        "units_convention": "code units: length d, density rho_p, acceleration g~ = (1 - 1/s) g, "
                            "time sqrt(d/g~), velocity sqrt(g~ d), stress rho_p g~ d",
        "velocity_to_paper_units": (1.0 / math.sqrt(scene.s)) if math.isfinite(scene.s) else 1.0,
        "sample_window": window, "samples_per_window": nsamp, "sample_stride_steps": stride,
        "dt": p.dt, "t_c": p.t_c, "length": scene.length, "n_grains": scene.n,
        "n_glued": int(scene.glued.sum()), "bed_top": _attr_value(getattr(scene, "bed_top", None)),
        "hist_band": np.array(sampler.band, dtype=float), "interrupted": int(interrupted),
        "physics": ", ".join(k for k in ("contacts", "gravity", "drag", "added_mass", "fluid", "wall")
                             if getattr(scene, k)),
    })
    for k, v in p.to_dict().items():
        ds.attrs[f"param_{k}"] = _attr_value(v)
    return ds
