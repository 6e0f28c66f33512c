"""Two versions of the engine side by side on one saved state: the CPU time of a change (issue 10).

    python benchmarks/bench_engines.py --baseline 50f79d0 [--rounds 3] [--duration 4] [--length 1181]

On a shared machine, one run after the other can differ by 5-10 % in either direction for the
same code (measured 2026-12-21, process time, the other core busy); two runs at the same time,
one per core, see the same machine.  So this runs the engine of the working tree and the one of
``--baseline`` (a commit, extracted with ``git archive`` into a temporary folder) at the same time,
each in its own process on one thread and pinned to its own core (swapped every round), from the
same saved state, and prints each round's CPU time per time unit, the ratio, and the geometric
mean of the ratios (even rounds cancel a difference between the cores).  Nothing else should run on
the machine meanwhile.

The state: saltation, s = 2000, Ga = 10, 6 rows with the absorbing zone, dt = t_c/15 with the
implicit drag coupling (the step of ``examples/saltation_1181_fast.toml``), 10 t after the kicked
start and 6 t at Θ = 0.0105, made once by the working tree's engine (``--state`` reuses a file).
Each process runs ``dem.run`` with the cessation's sampling (2 t windows) for ``--duration``
time units after 0.5 t of warm-up (which compiles).  Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

import numpy as np
from bench_absorb import STEP15, ZONE
from bench_sleep import saltation

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import sys, time
from sedxr import dem
sc = dem.Scene.load(sys.argv[1])
dem.run(sc, 0.5, sample_every=0.5, progress=False)
t0 = time.process_time()
dem.run(sc, float(sys.argv[2]), sample_every=2.0, progress=False)
print((time.process_time() - t0) / float(sys.argv[2]))
"""


def extract(commit, folder):
    """The package of ``commit`` in ``folder`` (git archive, no checkout)."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "sedxr"], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(tar)) as t:
        t.extractall(folder, filter="data")
    return folder


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", required=True, help="commit of the engine to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--length", type=float, default=1181.0)
    ap.add_argument("--state", type=Path, help="a saved state (Scene.save) to use instead of making one")
    a = ap.parse_args()
    if not (a.duration >= 2.0 and float(a.duration / 2.0).is_integer()):
        ap.error(f"--duration {a.duration:g} must be a positive multiple of the 2 t sampling window")
    with tempfile.TemporaryDirectory() as tmp:
        state = a.state
        if state is None:
            state = Path(tmp) / "state.npz"
            saltation(a.length, 6, spinup=10.0, theta=0.0105, params=ZONE | STEP15, settle=6.0).save(state)
        base = extract(a.baseline, Path(tmp) / "baseline")
        env = os.environ | {"SEDXR_NUM_THREADS": "1"}
        print(f"state {state}, {a.duration:g} t per round; CPU s per time unit")
        print(f"{'round':>5} {a.baseline:>10} {'working':>10} {'ratio':>6}")
        ratios = []
        for r in range(a.rounds):
            # each on its own core, the cores swapped every round: the two cores of a shared
            # machine need not be equally fast (measured: the same engine 0.82-1.08x of itself)
            cores = (0, 1) if r % 2 == 0 else (1, 0)
            procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(state), str(a.duration)],
                                      env=env | {"PYTHONPATH": str(path)}, stdout=subprocess.PIPE, text=True,
                                      preexec_fn=lambda c=core: os.sched_setaffinity(0, {c}))
                     for path, core in zip((base, ROOT), cores)]
            outs = [p.communicate()[0] for p in procs]
            if any(p.returncode for p in procs):
                sys.exit(f"round {r + 1}: a run failed (exit codes {[p.returncode for p in procs]})")
            old, new = (float(o.split()[-1]) for o in outs)
            ratios.append(old / new)
            print(f"{r + 1:5d} {old:10.3f} {new:10.3f} {old / new:5.2f}x  (cores {cores[0]}, {cores[1]})", flush=True)
        print(f"geometric mean of the ratios: {np.exp(np.mean(np.log(ratios))):.2f}x")


if __name__ == "__main__":
    main()
