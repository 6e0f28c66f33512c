"""What sets the bed friction mu_b and the layer thickness Z?  (issue 11, "the mu_b and Z gaps")

    SEDXR_NUM_THREADS=1 python benchmarks/bed_friction_probe.py [--length 100] [--duration 200] [--theta 0.1]
    python benchmarks/bed_friction_probe.py --cases baseline e0.01     # a subset

The paper's simulations give mu_b = mu(z_r) = 0.63 (its Figure S2); sedxr's bedload stages give
0.67-0.80 and a layer thickness Z 1.3-1.6 times eq. (7c).  For s = 2.65, Ga = 20 at one Shields
number (one bed each: sediment_bed, 30 d column, 100 time units of spin-up, then the steady part of
the next ``--duration``, sedxr.analysis.time_average) this probe varies, one at a time, what the
issue names: the restitution e, the contact friction mu_c, the tangential law, its damping and the
normal force of its Coulomb limit, the contact stiffness, the added mass, the number of bed layers,
the polydispersity, the seed (the noise of one bed) and the mixing length inside the bed
(``Params(mixing_phi_max=0.6)``: the fluid's turbulent stress damped where the bed is dense);
``--Ga`` moves the condition (s = 2.65 throughout).  For each it prints

* mu_b at z_r from the momentum-balance stresses and from the sampled ones (they must agree);
* the bed surface z_r, the volume fraction there and the top of the dense bed (where the density,
  smoothed over 1 d, falls to half its maximum), and mu at that height, an alternative surface;
* how far below z_r mu falls to the paper's 0.63;
* Z, eq. (7c)'s Z with the measured mu_b and V_z, and the slip U_x - V_x against eq. (7a);
* Q, M and the wall time.

Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sedxr import analysis, dem

GAMMA_N = dem.Params().gamma_n  # the normal dashpot at e = 0.9, 4.8 sqrt(g~/d)
CASES = {
    "baseline": ({}, {}),
    "seed1": ({}, {"seed": 1}),
    "seed2": ({}, {"seed": 2}),
    "e0.01": ({"e": 0.01}, {}),
    "e0.5": ({"e": 0.5}, {}),
    "mu_c0.3": ({"mu_c": 0.3}, {}),
    "coulomb": ({"tangential": "coulomb"}, {}),
    # a soft viscous tangential law, its damping that of the normal dashpot (no static friction below
    # a sliding speed of mu_c F_n/(m gamma_t), ~0.1-0.3 sqrt(g~ d) in the bed)
    "coulomb-gamma_n": ({"tangential": "coulomb", "gamma_t": GAMMA_N}, {}),
    "coulomb-10gamma_n": ({"tangential": "coulomb", "gamma_t": 10 * GAMMA_N}, {}),
    "gamma_t0": ({"gamma_t": 0.0}, {}),
    "e0.01-gamma_t0": ({"e": 0.01, "gamma_t": 0.0}, {}),
    "kn20000": ({"kn": 20000.0}, {}),
    "no-added-mass": ({"added_mass": 0.0}, {}),
    "elastic": ({"friction_limit": "elastic"}, {}),
    "e0.01-elastic": ({"e": 0.01, "friction_limit": "elastic"}, {}),
    "layers6": ({}, {"layers": 6}),
    "layers14": ({}, {"layers": 14}),
    "d0.9-1.1": ({}, {"diameters": (0.9, 1.1)}),
    "d0.7-1.3": ({}, {"diameters": (0.7, 1.3)}),
    "bidisperse": ({}, {"distribution": "bidisperse"}),
    "bidisperse-seed1": ({}, {"distribution": "bidisperse", "seed": 1}),
    "mixing-damped-in-bed": ({"mixing_phi_max": 0.6}, {}),
    "fluid-fraction-force": ({"force_weighting": "fluid_fraction"}, {}),
}
MU_PAPER = 0.63


def depth_to(mu, z_r, target=MU_PAPER):
    """How far below z_r the friction profile mu(z) first falls to ``target`` (scanning down)."""
    z = mu.z.values
    m = mu.values
    below = np.nonzero((z <= z_r) & np.isfinite(m))[0][::-1]
    for k in below:
        if m[k] <= target:
            return z_r - z[k]
    return float("nan")


def probe(label, params, bed, theta, length, duration, ga=20.0):
    t0 = time.perf_counter()
    kw = {"layers": 10, "seed": 0} | bed
    sc = dem.sediment_bed(2.65, ga, theta, length=length, params=dem.Params(**params),
                          sample_height=30.0, column_height=30.0, **kw)
    dem.run(sc, 100.0, sample_every=2.0, progress=False)
    avg = analysis.time_average(dem.run(sc, duration, sample_every=2.0, progress=False), steady="M")
    zr = float(analysis.bed_surface(avg))
    dense = float(analysis.dense_bed_top(avg))
    mu = analysis.friction_profile(avg)
    mc = analysis.model_comparison(avg.expand_dims(Theta=[theta]), theta_rt="model", drag="sphere")
    g = {v: float(mc[v].squeeze()) for v in ("mu_b", "Z", "Z_model", "slip", "slip_model_mu")}
    row = {
        "case": label, "Q": float(avg.Q), "M": float(avg.M),
        "mu_b": float(analysis.mu_b(avg, z_r=zr)), "mu_b_direct": float(analysis.mu_b(avg, z_r=zr, stress="direct")),
        "z_r": zr, "phi_zr": float(analysis.value_at(avg.phi, zr)), "z_dense": dense,
        "mu_dense": float(analysis.mu_b(avg, z_r=dense)), "depth_063": depth_to(mu, zr),
        "Z": g["Z"], "Z_7c": g["Z_model"], "slip": g["slip"], "slip_7a": g["slip_model_mu"],
        "wall": time.perf_counter() - t0,
    }
    return row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--length", type=float, default=100.0)
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--theta", type=float, default=0.1)
    ap.add_argument("--Ga", type=float, default=20.0, help="Galileo number (the Z excess grows with it)")
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    a = ap.parse_args()
    cols = ["case", "Q", "M", "mu_b", "mu_b_direct", "z_r", "phi_zr", "z_dense", "mu_dense", "depth_063",
            "Z", "Z_7c", "slip", "slip_7a", "wall"]
    print(f"s = 2.65, Ga = {a.Ga:g}, Theta = {a.theta}, L = {a.length:g} d, averaged over the steady part of "
          f"{a.duration:g} t after 100 t")
    print(" ".join(f"{c:>11}" for c in cols))
    for label in a.cases:
        params, bed = CASES[label]
        r = probe(label, params, bed, a.theta, a.length, a.duration, a.Ga)
        print(" ".join(f"{r[c]:>11}" if isinstance(r[c], str) else f"{r[c]:11.4f}" for c in cols), flush=True)


if __name__ == "__main__":
    main()
