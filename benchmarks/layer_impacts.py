"""How many bed layers absorb an impact?  Grain-bed impacts on beds of different depths (issue 10, part 4).

    SEDXR_NUM_THREADS=1 python benchmarks/layer_impacts.py [--trials 60] [--layers 3 4 6 8 10 14] [--e 0.9 0.01]
    python benchmarks/layer_impacts.py --layers 4 5 --absorb-height 2.5 --absorb-rate 30 100 300   # absorbing bed

The paper (Section 2.1) uses more than 10 bed layers, "more than sufficient to completely
dissipate the energy of particles impacting the bed surface", and notes that the number needed
grows with the restitution e.  A bed too thin returns part of the impact energy: the compression
wave reflects off the glued bottom row and comes back to the surface, where it adds to the
rebound of the impactor and to the ejecta.  This measures that directly, for dry beds (40 d,
sediment_bed) of each depth and each e: the impactor of ``sleep_impacts.trial`` (dropped from
12 d with v_x = 10, hitting at ~26 degrees and ~11 sqrt(g~ d), like a saltating grain near
threshold), the same impact points on every bed.  Printed per (e, layers): the impactor's
restitution, its vertical restitution, the number of ejected grains (speed > 1) and their
standard errors over the trials.  A depth is enough once the results stop changing within
their errors.  With ``--absorb-height`` the beds also run with the absorbing bottom zone
(``Params(absorb_height=, absorb_rate=)``, docs/dem.md "Absorbing bed") at each rate, to find a
thin absorbing bed that takes up an impact as a deep bed does.  Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from sleep_impacts import trial

from sedxr import dem


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--layers", type=int, nargs="+", default=[3, 4, 6, 8, 10, 14])
    ap.add_argument("--e", type=float, nargs="+", default=[0.9, 0.01])
    ap.add_argument("--absorb-height", type=float, default=0.0, help="top of the absorbing zone [d] (0: off)")
    ap.add_argument("--absorb-rate", type=float, nargs="+", default=[0.0], help="damping rates at the wall")
    a = ap.parse_args()
    xs = np.random.default_rng(1).uniform(0, 40.0, a.trials)
    print(f"{a.trials} impacts at ~26 deg, ~11 sqrt(g~ d) on dry beds of 40 d")
    print(f"{'e':>5} {'layers':>6} {'grains':>6} {'absorb':>10} {'e_impactor':>14} {'e_z':>14} {'ejecta':>12} "
          f"{'wall s':>7}")
    rates = a.absorb_rate if a.absorb_height > 0 else [0.0]
    for e in a.e:
        for layers in a.layers:
            bed = dem.sediment_bed(2.65, 20.0, 0.0, length=40, layers=layers, seed=5, fluid=False,
                                   params=dem.Params(e=e))
            for rate in rates:
                p = dem.Params(e=e, absorb_height=a.absorb_height if rate > 0 else 0.0, absorb_rate=rate)
                t0 = time.perf_counter()
                r = np.array([trial(bed, x, p)[:3] for x in xs], float)
                m, se = r.mean(0), r.std(0, ddof=1) / np.sqrt(len(r))
                tag = f"{a.absorb_height:g}/{rate:g}" if rate > 0 else "off"
                print(f"{e:5.2f} {layers:6d} {bed.n:6d} {tag:>10} {m[0]:7.3f}+-{se[0]:.3f} {m[1]:7.3f}+-{se[1]:.3f} "
                      f"{m[2]:5.2f}+-{se[2]:.2f} {time.perf_counter() - t0:7.1f}", flush=True)


if __name__ == "__main__":
    main()
