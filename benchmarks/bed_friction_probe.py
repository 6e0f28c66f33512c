"""Does the contact law set the bed friction mu_b?  (issue 11, "the mu_b and Z gaps")

    SEDXR_NUM_THREADS=1 python benchmarks/bed_friction_probe.py [--length 100] [--duration 200]

The paper's simulations give mu_b = mu(z_r) = 0.63 (its Figure S2); sedxr's bedload stages give
0.67-0.80 and a layer thickness Z 1.3-1.6 times eq. (7c).  This probe measures mu_b, Z, eq.
(7c)'s Z with the measured mu_b and V_z, and the slip U_x - V_x against eq. (7a), for the
tangential contact laws sedxr offers and for a lower contact friction: s = 2.65, Ga = 20,
Theta = 0.1 and 0.13, one bed each (sediment_bed, 10 layers, 30 d column), 100 time units of
spin-up, then averaged over the steady part of the next ``--duration``
(sedxr.analysis.time_average, model_comparison).  Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import time

from sedxr import analysis, dem

CASES = [("spring, mu_c = 0.5 (default)", {}), ("regularised Coulomb, mu_c = 0.5", {"tangential": "coulomb"}),
         ("spring, mu_c = 0.3", {"mu_c": 0.3})]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--length", type=float, default=100.0)
    ap.add_argument("--duration", type=float, default=200.0)
    a = ap.parse_args()
    print(f"{'contact law':>32} {'Theta':>6} {'Q':>7} {'M':>7} {'mu_b':>6} {'Z':>6} {'Z (7c)':>7} {'slip':>6} "
          f"{'slip (7a)':>9} {'wall s':>7}")
    for label, kw in CASES:
        for theta in (0.1, 0.13):
            t0 = time.perf_counter()
            sc = dem.sediment_bed(2.65, 20.0, theta, length=a.length, layers=10, seed=0, params=dem.Params(**kw),
                                  sample_height=30.0, column_height=30.0)
            dem.run(sc, 100.0, sample_every=2.0, progress=False)
            avg = analysis.time_average(dem.run(sc, a.duration, sample_every=2.0, progress=False), steady="M")
            mc = analysis.model_comparison(avg.expand_dims(Theta=[theta]), theta_rt="model", drag="sphere")
            g = {v: float(mc[v].squeeze()) for v in ("mu_b", "Z", "Z_model", "slip", "slip_model_mu")}
            print(f"{label:>32} {theta:6.3f} {float(avg.Q):7.4f} {float(avg.M):7.4f} {g['mu_b']:6.3f} {g['Z']:6.3f} "
                  f"{g['Z_model']:7.3f} {g['slip']:6.3f} {g['slip_model_mu']:9.3f} {time.perf_counter() - t0:7.0f}",
                  flush=True)


if __name__ == "__main__":
    main()
