"""Cost where the grains move (issue 10): a thin absorbing bed, and the time step, against the full bed.

    SEDXR_NUM_THREADS=1 python benchmarks/bench_absorb.py [--length 400] [--duration 400] [--theta 0.016]
    SEDXR_NUM_THREADS=1 python benchmarks/bench_absorb.py --scaling 400 1181 2400   # cost against length
    SEDXR_NUM_THREADS=1 python benchmarks/bench_absorb.py --bedload                 # the coarse step on bedload

Saltation, s = 2000, Ga = 10 (kn = 30000, fluid_interval = 6, kicked start at Θ = 0.02 for 40 t,
then 20 t at ``--theta`` before the measurement), in the configurations

* ``full``: 12 rows, dt = t_c/50 (the reference);
* ``thin``: 6 rows with the absorbing bottom zone (``Params(absorb_height=4.2,
  absorb_rate=300)``: the four lower free rows damped, the top two free), dt = t_c/50;
* ``thin, dt/25``: the same with dt = t_c/25 (and fluid_interval 3: the same fluid interval in time);
* ``full, dt/25``: 12 rows with dt = t_c/25 (the time step alone);
* ``thin, dt/15``: the thin bed with dt = t_c/15, the coarsest step that keeps binary restitution
  at e = 0.9 within 1 % (0.5 %; ``restitution_table.py --dt-fractions``), and the implicit drag
  coupling updating the fluid every 10 steps (the explicit one would need every step);
* ``full, dt/15``: 12 rows with that step and coupling (the step alone).

Each is an independent realisation (its own bed and history).  Printed: wall seconds per time
unit and its ratio to ``full`` (measured in the same run), and Q, M, mu_b with their batch-means
standard errors (10 batches), and the difference to ``full`` in combined standard errors.  The
layer_impacts benchmark is the single-impact check of the absorbing zone.  Prints; asserts nothing.

``--bedload``: the step alone on bedload (s = 2.65, Ga = 20, 10 rows, 100 d), ``full`` against
``full, dt/15`` at rest (Θ = 0.03) and in transport (Θ = 0.1): CPU seconds per time unit, particle-
steps per second and the ratio (the thin bed is not for bedload, docs/dem.md).

``--scaling L...``: the cost alone, at each domain length, after a short start (kicked 10 t, then
6 t at ``--theta``), over ``--scaling-duration`` time units: wall seconds per time unit, particle-
steps per second, the cost per grain and time unit, and the grains in flight (centres more than 2 d
above the bed top), each configuration against ``full`` at the same length.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_sleep import saltation

from sedxr import analysis, dem
from sedxr.dem.kernels import stepper as K

ZONE = {"absorb_height": 4.2, "absorb_rate": 300.0}
STEP25 = {"dt_fraction": 0.04, "fluid_interval": 3}
STEP15 = {"dt_fraction": 1.0 / 15.0, "drag_coupling": "implicit", "fluid_interval": 10}
CONFIGS = {
    "full": dict(layers=12, params={}),
    "thin": dict(layers=6, params=ZONE),
    "thin, dt/25": dict(layers=6, params=ZONE | STEP25),
    "full, dt/25": dict(layers=12, params=STEP25),
    "thin, dt/15": dict(layers=6, params=ZONE | STEP15),
    "full, dt/15": dict(layers=12, params=STEP15),
}


def batches(ds, n=10):
    k = ds.sizes["time"] // n
    rows = []
    for b in range(n):
        part = ds.isel(time=slice(b * k, (b + 1) * k)).mean("time")
        rows.append((float(part.Q), float(part.M), float(analysis.mu_b(part))))
    a = np.array(rows)
    return a.mean(0), a.std(0, ddof=1) / np.sqrt(n)


def scaling(lengths, configs, theta, duration):
    """Cost per time unit against the domain length: is it linear in the number of grains?"""
    print(f"{'L':>6} {'config':>12} {'grains':>7} {'in flight':>9} {'wall/t':>8} {'M ps/s':>7} "
          f"{'us/(grain t)':>12} {'speed-up':>8}")
    for length in lengths:
        ref = None
        for name in configs:
            cfg = CONFIGS[name]
            sc = saltation(length, cfg["layers"], spinup=10.0, theta=theta, params=cfg["params"], settle=6.0)
            steps0 = int(sc.ist[K.S_STEP])
            t0 = time.perf_counter()
            dem.run(sc, duration, sample_every=1.0, progress=False)
            el = time.perf_counter() - t0
            wall = el / duration
            flying = int(((~sc.glued) & (sc.z > sc.bed_top + 2.0)).sum())
            ps = sc.n * (int(sc.ist[K.S_STEP]) - steps0) / el
            ref = ref or wall
            print(f"{length:6g} {name:>12} {sc.n:7d} {flying:9d} {wall:8.3f} {ps / 1e6:7.2f} "
                  f"{1e6 * wall / sc.n:12.1f} {ref / wall:7.2f}x", flush=True)


def bedload_cost(duration):
    """The coarse step on bedload (s = 2.65, Ga = 20, 10 rows, 100 d, the configuration verified
    there): cost at rest and in transport, each configuration from its own start (20 t)."""
    print(f"{'Θ':>5} {'config':>12} {'grains':>6} {'dt':>9} {'CPU/t':>8} {'M ps/s':>7} {'speed-up':>8} {'Q':>8}")
    for theta in (0.03, 0.1):
        ref = None
        for name in ("full", "full, dt/15"):
            p = dem.Params(**CONFIGS[name]["params"])
            sc = dem.sediment_bed(2.65, 20.0, theta, length=100.0, layers=10, sample_height=30.0,
                                  column_height=30.0, params=p)
            dem.run(sc, 20.0, sample_every=2.0, progress=False)
            steps0 = int(sc.ist[K.S_STEP])
            t0 = time.process_time()
            ds = dem.run(sc, duration, sample_every=duration / 2, progress=False)
            cpu = (time.process_time() - t0) / duration
            ps = sc.n * (int(sc.ist[K.S_STEP]) - steps0) / (cpu * duration)
            ref = ref or cpu
            print(f"{theta:5.2f} {name:>12} {sc.n:6d} {sc.params.dt:9.2e} {cpu:8.3f} {ps / 1e6:7.2f} "
                  f"{ref / cpu:7.2f}x {float(ds.Q.mean()):8.5f}", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--length", type=float, default=400.0)
    ap.add_argument("--duration", type=float, default=400.0)
    ap.add_argument("--theta", type=float, default=0.016)
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--scaling", nargs="*", type=float, help="cost only, at these lengths [d]")
    ap.add_argument("--scaling-duration", type=float, default=3.0)
    ap.add_argument("--bedload", action="store_true", help="the coarse step on bedload: at rest, in transport")
    a = ap.parse_args()
    if a.bedload:
        bedload_cost(4.0)
        return
    if a.scaling:
        scaling(a.scaling, a.configs, a.theta, a.scaling_duration)
        return
    print(f"saltation s = 2000, Ga = 10, L = {a.length:g} d, Θ = {a.theta}, {a.duration:g} t measured")
    print(f"{'config':>12} {'grains':>6} {'dt':>9} {'wall/t':>8} {'speed-up':>8} {'Q':>17} {'M':>17} {'mu_b':>13} "
          f"{'dQ/σ':>5} {'dM/σ':>5} {'dmu/σ':>5}")
    ref = None
    for name in a.configs:
        cfg = CONFIGS[name]
        sc = saltation(a.length, cfg["layers"], theta=a.theta, params=cfg["params"])
        t0 = time.perf_counter()
        ds = dem.run(sc, a.duration, sample_every=2.0, progress=False)
        wall = (time.perf_counter() - t0) / a.duration
        m, se = batches(ds)
        if ref is None:
            ref = (wall, m, se)
        z = (m - ref[1]) / np.sqrt(se**2 + ref[2] ** 2) if name != a.configs[0] else np.zeros(3)
        print(f"{name:>12} {sc.n:6d} {sc.params.dt:9.2e} {wall:8.3f} {ref[0] / wall:7.2f}x "
              f"{m[0]:8.5f}+-{se[0]:.5f} {m[1]:8.5f}+-{se[1]:.5f} {m[2]:6.3f}+-{se[2]:.3f} "
              f"{z[0]:5.1f} {z[1]:5.1f} {z[2]:5.1f}", flush=True)


if __name__ == "__main__":
    main()
