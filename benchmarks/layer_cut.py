"""Layer quantities of cessation runs beside each other, with the cut of their sampling grid.

    python benchmarks/layer_cut.py examples/saltation_1181_fast/run_s2000_Ga10_length1181_seed4_*.nc \
        examples/saltation_1181_tall/run_s2000_Ga10_length1181_seed4_*.nc

For each stage of each run: the load M, Z, eq. (11)'s Z_c + s V_z^2 (``Z_P``), the grid's cut
(:func:`sedxr.analysis.grid_top_share`), eq. (7c)'s Z with the measured mu_b and V_z, V_x, V_z,
U_x and mu_b (:func:`sedxr.analysis.transport_layer`, :func:`sedxr.analysis.model_comparison`).
A grid that holds the layer has grid_top_share 0 and Z = Z_P.  Prints; asserts nothing.
"""

from __future__ import annotations

import argparse
import warnings

import xarray as xr

from sedxr import SedxrWarning, analysis


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", help="run files of a dem.cessation sweep (with profiles)")
    a = ap.parse_args(argv)
    for path in a.runs:
        with xr.open_dataset(path) as d:
            ds = d.load()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SedxrWarning)  # the cut is printed below
            lay = analysis.transport_layer(ds)
            mc = analysis.model_comparison(ds, theta_rt="model", drag="sphere")
        print(f"{path}: grid top {float(lay.grid_top_share.attrs['grid_top']):.1f} d")
        for th in ds.Theta.values:
            t, m = lay.sel(Theta=th), mc.sel(Theta=th)
            print(f"  Θ={th:.4f} M={float(ds.M.sel(Theta=th)):.4f} Z={float(t.Z):6.2f} Z_P={float(t.Z_P):6.2f} "
                  f"cut={float(t.grid_top_share):.3f} Z(7c)={float(m.Z_model):6.2f} Vx={float(t.Vx):.3f} "
                  f"Vz={float(t.Vz):.4f} Ux={float(t.Ux):.3f} mu_b={float(t.mu_b):.3f}")


if __name__ == "__main__":
    main()
