"""Speed of the DEM-RANS engine (issue 3): prints, does not assert.

    python benchmarks/bench_dem.py [--quick]

1. particle-steps per second on one core: coupled bed (~2,500 grains, contacts + drag +
   fluid) at rest and in transport, and the dry bed; ratios against the anchors measured on
   this kind of machine (docs/dem_model.md): Yade HydroForceEngine 0.74 M (coupled, mobile
   grains), LAMMPS gran/hooke/history 9.5 M (dry).
2. scaling with the number of grains (1k, 4k, 16k).
3. time per part (contacts, integration + drag, fluid, sampling) in bedload and in saltation
   (the thin bed at t_c/15 of the paper-scale series).
4. speed against error: dt/t_c, kn and the fluid update interval against Q, M, run time.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from bench_absorb import CONFIGS
from bench_sleep import saltation

from sedxr import dem
from sedxr.dem import runner
from sedxr.dem.kernels import contacts as C
from sedxr.dem.kernels import stepper as K

YADE_COUPLED = 0.74e6
LAMMPS_DRY = 9.5e6
S, GA = 2.65, 20.0


def rate(scene, seconds=3.0):
    """Particle-steps per second of scene.step (all grains; mobile ones separately)."""
    scene.step(50)  # warm: compiled, list built
    n = 200
    t0 = time.perf_counter()
    steps = 0
    while time.perf_counter() - t0 < seconds:
        scene.step(n)
        steps += n
    el = time.perf_counter() - t0
    mob = int((~scene.glued).sum())
    return scene.n * steps / el, mob * steps / el


def bed(length, layers=10, theta=0.3, fluid=True, params=None, seed=0):
    return dem.sediment_bed(S, GA, theta, length=length, layers=layers, seed=seed, fluid=fluid,
                            params=params)


def parts(scene, reps=200):
    """Seconds per step spent in each kernel, timed on the scene's current state."""
    sc = scene
    out = {}
    g, pr, wl, col, ctl = sc._kernel_state()
    keep = g.fx.copy(), g.fz.copy(), g.tq.copy(), pr.hist.copy()
    p = sc.prm
    spring = sc.flg[K.F_SPRING] == 1
    elastic = sc.flg[K.F_ELASTIC] == 1
    for r in range(reps + 1):
        if r == 1:  # the first call compiles this specialisation: not timed
            t0 = time.perf_counter()
        C.pair_forces(g, pr, int(sc.ist[K.S_NALIST]), 0.0, p[K.P_L], p[K.P_KN],
                      p[K.P_GN], p[K.P_KT], p[K.P_GT], p[K.P_MU], spring, elastic, p[K.P_DT], False, None)
    out["contacts (pair forces)"] = (time.perf_counter() - t0) / reps
    g.fx[:], g.fz[:], g.tq[:], pr.hist[:] = keep
    nb = 20
    for r in range(nb + 1):
        if r == 1:
            t0 = time.perf_counter()
        C.build_pairs(sc.x, sc.z, sc.d, sc.hskin, sc.mobile, sc.length, sc.npi, sc.npj)
    per_build = (time.perf_counter() - t0) / nb
    builds_per_step = sc.ist[K.S_NBUILDS] / max(sc.ist[K.S_STEP], 1)
    out["contacts (list rebuilds, amortised)"] = per_build * builds_per_step
    u0, l0, b0 = sc.u.copy(), sc.lf.copy(), sc.bud.copy()
    acc = sc.fdacc.copy()
    for r in range(reps + 1):
        if r == 1:
            t0 = time.perf_counter()
        K.fluid_step(g, col, ctl, sc.length, sc.params.fluid_interval)
    out["fluid (per step, amortised)"] = (time.perf_counter() - t0) / reps / sc.params.fluid_interval
    sc.u[:], sc.lf[:], sc.bud[:], sc.fdacc[:] = u0, l0, b0, acc
    smp = runner._Sampler(sc, np.linspace(-1, 15, 161), (sc.bed_top - 1, sc.bed_top + 1))
    for r in range(reps + 1):
        if r == 1:
            t0 = time.perf_counter()
        smp.sample()
    out["sampling (per sample)"] = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    sc.step(reps)
    total = (time.perf_counter() - t0) / reps
    out["integration + drag + rest"] = total - sum(v for k, v in out.items() if not k.startswith("sampling"))
    return total, out


def speed_vs_error(length, duration, quick):
    print(f"\n4. speed against error (bed length {length:g} d, 8 rows, Theta = 0.3, s = 2.65, Ga = 20,"
          f" {duration:g} time units, Q and M averaged over the second half)")
    print(f"{'setting':>26} {'Q':>8} {'M':>8} {'run s':>7} {'M ps/s':>7}")
    cases = [("default (t_c/50, 5000, 10)", {})]
    cases += [(f"dt = t_c/{n}", {"dt_fraction": 1 / n}) for n in ((25, 100) if not quick else (25,))]
    cases += [(f"kn = {k}", {"kn": k}) for k in ((2000.0, 20000.0) if not quick else (20000.0,))]
    cases += [(f"fluid_interval = {n}", {"fluid_interval": n}) for n in ((1, 30) if not quick else (30,))]
    for label, kw in cases:
        p = dem.Params(**kw)
        sc = bed(length, layers=8, params=p)
        t0 = time.perf_counter()
        ds = dem.run(sc, duration, sample_every=duration / 10, progress=False)
        el = time.perf_counter() - t0
        half = ds.isel(time=slice(5, None))
        ps = sc.n * duration / p.dt / el
        print(f"{label:>26} {float(half.Q.mean()):8.4f} {float(half.M.mean()):8.4f} {el:7.2f} {ps / 1e6:7.2f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller scaling and error sweeps")
    args = ap.parse_args()
    print(f"numba {numba.__version__}, threads used: 1 (kernels are serial)")
    print("\n1. particle-steps per second, one core")
    rows = []
    for label, theta, fluid in (("coupled bed at rest (Theta 0.01)", 0.01, True),
                                ("coupled bed in transport (Theta 0.3)", 0.3, True),
                                ("dry bed", 0.0, False)):
        sc = bed(250, theta=theta, fluid=fluid)
        if theta == 0.3:
            sc.step(int(5.0 / sc.params.dt))  # develop transport first
        allr, mobr = rate(sc)
        rows.append((label, sc.n, allr, mobr))
    print(f"{'scene':>38} {'grains':>7} {'M ps/s':>8} {'mobile M ps/s':>14} {'vs Yade':>8} {'vs LAMMPS':>10}")
    for label, n, allr, mobr in rows:
        print(f"{label:>38} {n:7d} {allr / 1e6:8.2f} {mobr / 1e6:14.2f} {mobr / YADE_COUPLED:8.1f}x "
              f"{allr / LAMMPS_DRY:9.2f}x")
    print("   target: coupled >= 5 M particle-steps/s (7x Yade HydroForceEngine 0.74 M, "
          "half of LAMMPS dry 9.5 M)")

    print("\n2. scaling with the number of grains (coupled, Theta 0.3, 10 rows)")
    sizes = (100, 400) if args.quick else (100, 400, 1600)
    base = None
    for length in sizes:
        sc = bed(length)
        allr, _ = rate(sc, seconds=2.0)
        base = base or allr
        print(f"   {sc.n:6d} grains: {allr / 1e6:6.2f} M ps/s  (cost per grain-step x{base / allr:.2f} vs smallest)")

    print("\n3. time per part, microseconds per step")
    bedload = bed(250)
    bedload.step(int(5.0 / bedload.params.dt))
    thin = CONFIGS["thin, dt/15"]
    scenes = (("coupled bed in transport, ~2,500 grains", bedload),
              ("saltation, s = 2000, Ga = 10, 400 d, 6 rows + zone, t_c/15 implicit",
               saltation(400.0, thin["layers"], params=thin["params"], spinup=20.0, settle=10.0)))
    for label, sc in scenes:
        total, out = parts(sc)
        print(f"   {label}")
        for k, v in out.items():
            print(f"   {k:>38}: {v * 1e6:9.1f} us  ({100 * v / total:5.1f} % of a step)")
        print(f"   {'one full step':>38}: {total * 1e6:9.1f} us ({sc.n} grains); sampling runs once per "
              f"{max(1, round(0.05 / sc.params.dt))} steps by default")

    speed_vs_error(60, 10.0 if not args.quick else 4.0, args.quick)


if __name__ == "__main__":
    main()
