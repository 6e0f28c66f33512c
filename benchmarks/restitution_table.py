"""Restitution of binary collisions at the default settings, every e in [0.01, 1] (issue 10).

    python benchmarks/restitution_table.py
    python benchmarks/restitution_table.py --dt-fractions 0.02 0.04 0.0667 0.1 --e 0.9 0.5 --kn 30000 \
        --speeds 0.1 1 10 60

Prints, per e: the time step (dt/t_c, gamma_n dt), the measured restitution over size
pairs in [0.8, 1.2] and approach speeds 0.1-10 (``dem.binary_restitution``, the contact
beginning at five phases of a step), and the largest error relative to the tolerance
max(1 % of e, 0.002).  A verification table, not a timing.  A Scene refuses a step coarser
than the default where that error exceeds 1 (``dem.scene.check_step_restitution``).
``--dt-fractions``: the same at other steps than the default t_c/50 (the error against the
step: how coarse a step a scene at a given e may use; 60 sqrt(g~ d) is a saltating impact at
s = 2000).
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from sedxr import dem
from sedxr.dem.scene import STEP_PHASES


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--e", nargs="*", type=float,
                    default=[1.0, 0.9, 0.7, 0.5, 0.3, 0.2, 0.1, 0.05, 0.03, 0.02, 0.01])
    ap.add_argument("--dt-fractions", nargs="*", type=float, default=[dem.Params().dt_fraction])
    ap.add_argument("--kn", type=float, default=dem.Params().kn)
    ap.add_argument("--speeds", nargs="*", type=float, default=[0.1, 1.0, 10.0])
    a = ap.parse_args()
    sizes = [(1.0, 1.0), (0.8, 1.2), (1.2, 1.2), (0.8, 0.8)]
    print(f"kn = {a.kn:g}, approach speeds {a.speeds}")
    print(f"{'e':>6} {'dt/t_c':>8} {'gamma_n dt':>10} {'e min':>9} {'e max':>9} {'max err/tol':>11}")
    for e, fraction in itertools.product(a.e, a.dt_fractions):
        p = dem.Params(e=e, kn=a.kn, dt_fraction=fraction)
        got = []
        got = [dem.binary_restitution(p, d1, d2, normal_speed=v, phase=phase)
               for (d1, d2), v, phase in itertools.product(sizes, a.speeds, STEP_PHASES)]
        got = np.array(got)
        tol = max(0.01 * e, 0.002)
        print(f"{e:6.2f} {p.dt / p.t_c:8.4f} {p.gamma_n * p.dt:10.4f} {got.min():9.5f} {got.max():9.5f} "
              f"{np.abs(got - e).max() / tol:11.2f}", flush=True)


if __name__ == "__main__":
    main()
