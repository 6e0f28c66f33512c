"""Cost where the grains move (issue 10): wall time per time unit with and without sleeping.

    SEDXR_NUM_THREADS=1 python benchmarks/bench_sleep.py [--lengths 400 1181 2400] [--quick]

Scenes, each measured from one state with Params(sleep=False) and then Params(sleep=True):
1. saltation, s = 2000, Ga = 10, Theta = 0.0105, 12 layers (kicked start at Theta = 0.02,
   kn = 30000, fluid_interval = 6 as in the threshold campaign), for each length;
2. bedload, s = 2.65, Ga = 20, L = 200 d, 10 layers, at rest (Theta = 0.03) and in transport
   (Theta = 0.1).
Printed per scene: wall seconds per time unit, the integrated grain-steps per time unit
(awake grains only), the awake fraction, the speed-up (ratio of wall times measured in the
same run) and Q, M over the measured interval.  Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import time

from sedxr import dem
from sedxr.dem.kernels import stepper as K


def saltation(length, layers=12, seed=0, spinup=40.0, theta=0.0105, params=None, settle=20.0):
    """s = 2000, Ga = 10: kicked start at Θ = 0.02 for ``spinup``, then ``settle`` t at ``theta``.

    ``params``: changes to the campaign's Params(kn=30000, fluid_interval=6).
    """
    p = dem.Params(**({"kn": 30000.0, "fluid_interval": 6} | (params or {})))
    sc = dem.sediment_bed(2000.0, 10.0, 0.02, length=length, layers=layers, seed=seed, params=p)
    dem.kick_surface(sc, 6.0)
    dem.run(sc, spinup, sample_every=2.0, progress=False)
    sc.set_theta(theta)
    dem.run(sc, settle, sample_every=2.0, progress=False)
    return sc


def bedload(theta, length=200.0, layers=10):
    sc = dem.sediment_bed(2.65, 20.0, theta, length=length, layers=layers, sample_height=30.0,
                          column_height=30.0)
    dem.run(sc, 30.0, sample_every=2.0, progress=False)
    return sc


def measure(base, sleep, duration):
    sc = base.copy()
    sc.params = sc.params.replace(sleep=sleep)
    sc._refresh_constants()
    if sleep:  # let the quiet grains fall asleep before timing
        dem.run(sc, 2.0, sample_every=1.0, progress=False)
    a0, s0 = sc.ist[K.S_AWAKE_STEPS], sc.ist[K.S_STEP]
    t0 = time.perf_counter()
    ds = dem.run(sc, duration, sample_every=1.0, progress=False)
    wall = time.perf_counter() - t0
    steps = sc.ist[K.S_STEP] - s0
    gs = sc.ist[K.S_AWAKE_STEPS] - a0
    return dict(wall=wall / duration, gsteps=gs / duration, awake=gs / (steps * (~sc.glued).sum()),
                Q=float(ds.Q.mean()), M=float(ds.M.mean()))


def report(label, base, duration):
    off = measure(base, False, duration)
    on = measure(base, True, duration)
    for tag, r in (("full", off), ("sleep", on)):
        print(f"{label:>34} {tag:>6} {base.n:6d} {r['wall']:9.3f} {r['gsteps'] / 1e6:9.2f} "
              f"{100 * r['awake']:7.1f} {off['wall'] / r['wall']:6.2f}x {r['Q']:9.5f} {r['M']:9.5f}", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lengths", type=float, nargs="*", default=[400.0, 1181.0, 2400.0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--quick", action="store_true", help="L = 200 saltation and the bedload scenes only")
    ap.add_argument("--bedload-only", action="store_true", help="only the bedload scenes")
    a = ap.parse_args()
    lengths = [] if a.bedload_only else [200.0] if a.quick else a.lengths
    print(f"{'scene':>34} {'':>6} {'grains':>6} {'wall/t':>9} {'M gs/t':>9} {'awake%':>7} {'speedup':>7} "
          f"{'Q':>9} {'M':>9}")
    for L in lengths:
        report(f"saltation s=2000 Ga=10 L={L:g}", saltation(L), a.duration)
    report("bedload s=2.65 Ga=20 at rest", bedload(0.03), a.duration)
    report("bedload s=2.65 Ga=20 transport", bedload(0.1), a.duration)


if __name__ == "__main__":
    main()
