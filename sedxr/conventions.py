"""Variable registry: one table of names, symbols, units and long names.

Every labelled output of sedxr takes its attributes from here, so that a
variable means the same thing in the analytical model, the DEM engine, the
analysis layer and the bundled datasets; a name appears once (building the
table refuses a second row).  Units are CF strings; ``"1"`` means
dimensionless.  Lengths of the analytical model are in units of the mean grain
diameter d and its velocities in units of sqrt((s-1) g d), as in
Pähtz & Durán (2018).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from types import MappingProxyType

import xarray as xr

__all__ = ["Variable", "REGISTRY", "CODE_SCALES", "attrs", "stamp", "scale_text", "physical_units", "PAPER_REFERENCE"]

PAPER_REFERENCE = (
    "Pähtz, T., & Durán, O. (2018). The cessation threshold of nonsuspended sediment "
    "transport across aeolian and fluvial environments. J. Geophys. Res. Earth Surf., "
    "123, 1638-1666. doi:10.1029/2017JF004580"
)


@dataclass(frozen=True)
class Variable:
    name: str
    symbol: str
    units: str
    long_name: str

    def attrs(self) -> dict[str, str]:
        out = {"units": self.units, "long_name": self.long_name, "symbol": self.symbol}
        if self.name in CODE_SCALES:
            out["code_scale"] = scale_text(CODE_SCALES[self.name])
        return out


Row = tuple[str, str, str, str]  # name, symbol, units, long_name

_CORE: list[Row] = [
    # control parameters
    ("s", "s", "1", "particle-fluid density ratio rho_p/rho_f"),
    ("Ga", "Ga", "1", "Galileo number sqrt((s-1) g d^3)/nu"),
    ("Theta", "Θ", "1", "Shields number tau/((rho_p-rho_f) g d)"),
    ("C", "C", "1", "cohesion number d^-1 sigma^(3/5) E^(-1/5) ((rho_p-rho_f) g)^(-2/5)"),
    ("c_coh", "c_coh", "1", "adhesion strength parameter of eq. (7f)"),
    # analytical rebound-threshold model, eqs (7a)-(7f)
    ("theta_rt", "Θ_t^r", "1", "rebound threshold Shields number"),
    ("Re_d", "Re_d", "1", "particle Reynolds number Ga sqrt(Θ_t^r) at threshold"),
    ("Ux", "U_x", "1", "transport-layer average fluid velocity in units of sqrt((s-1) g d)"),
    ("Vx", "V_x", "1", "transport-layer average horizontal particle velocity in units of sqrt((s-1) g d)"),
    ("Vz", "V_z", "1", "transport-layer rms vertical particle velocity in units of sqrt((s-1) g d)"),
    ("Z", "Z", "1", "characteristic transport-layer thickness (zbar - z_r)/d"),
    ("Zc", "Z_c", "1", "contact contribution to the transport-layer thickness beta Θ/mu_b"),
    ("S", "S", "1", "relative contribution of particle hops to Z, (Z - Z_c)/Z, eq. (18)"),
    ("Re_zbar", "Re_zbar", "1", "transport-layer Reynolds number Re_d (Z + Z_Delta)"),
    ("mu_b", "μ_b", "1", "bed friction coefficient -P_zx/P_zz at the bed surface"),
    ("n_roots", "n_roots", "1", "number of steady rebound states (roots of eqs (7a)-(7e)) found"),
    ("regime", "regime", "1", "transport regime at threshold: 'saltation' where S >= 0.9, else 'bedload'"),
    ("intermittency", "regime", "1", "intermittency regime of Section 4.3: 1 (I), 2 (II) or 3 (III)"),
    # dimensional
    ("d", "d", "m", "mean grain diameter"),
    ("rho_p", "ρ_p", "kg m-3", "particle density"),
    ("rho_f", "ρ_f", "kg m-3", "fluid density"),
    ("nu", "ν", "m2 s-1", "kinematic viscosity of the fluid"),
    ("g", "g", "m s-2", "gravitational acceleration"),
    ("u_star_t", "u*_t", "m s-1", "rebound threshold shear velocity"),
    ("tau_t", "τ_t", "Pa", "rebound threshold fluid shear stress"),
]

# the DEM engine's output (sedxr.dem.run); lengths in d, code velocity unit sqrt(g~ d)
_V = "sqrt(g~ d)"
_ENGINE: list[Row] = [
    # a window is a whole number of time steps, so the stamps are near, not at, multiples of
    # sample_every (3.001, ...): select with ds.sel(time=3.0, method="nearest")
    ("time", "t", "1", "simulated time at the end of the sampling window (a whole number of time steps; "
     "select with method='nearest'), in units of sqrt(d/g~)"),
    ("z", "z", "1", "height above the bottom wall (bin centre), in units of d"),
    ("vx_bin", "v_x", "1", f"centre of the v_x histogram bin, in units of {_V}"),
    ("particle", "n", "1", "grain index"),
    ("rho", "ρ", "1", "particle mass density of free grains, in units of rho_p"),
    ("phi", "φ", "1", "solid volume fraction of all grains (exact sphere-slice overlap)"),
    ("ux", "u_x", "1", f"horizontal fluid velocity, in units of {_V}"),
    ("rho_ax", "ρ<a_x>", "1", "mass density times mean horizontal non-contact acceleration, "
     "in units of rho_p g~"),
    ("rho_az", "ρ<a_z>", "1", "mass density times mean vertical non-contact acceleration, "
     "in units of rho_p g~"),
    ("Pt_zx", "P^t_zx", "1", "kinetic (transport) particle shear stress, in units of rho_p g~ d"),
    ("Pt_zz", "P^t_zz", "1", "kinetic (transport) particle normal stress, in units of rho_p g~ d"),
    ("Pc_zx", "P^c_zx", "1", "contact particle shear stress, in units of rho_p g~ d"),
    ("Pc_zz", "P^c_zz", "1", "contact particle normal stress, in units of rho_p g~ d"),
    ("Q", "Q", "1", f"transport rate integral of rho<v_x> dz, in units of rho_p d {_V}"),
    ("M", "M", "1", "transport load Q/vbar_x^q, in units of rho_p d"),
    ("vq", "vbar_x^q", "1", f"flux-weighted mean horizontal grain velocity, in units of {_V}"),
    ("kinetic_energy", "E_k", "1", "kinetic energy (translation + rotation) of free grains per unit "
     "bed area, in units of rho_p g~ d^2"),
    ("vx_pdf", "p(v_x)", "1", f"probability density of v_x of near-bed grains, in units of 1/{_V}"),
    ("vx_count", "N(v_x)", "1", "number of near-bed grain samples per v_x bin"),
    ("xp", "x", "1", "grain centre x, in units of d"),
    ("zp", "z", "1", "grain centre z, in units of d"),
    ("vxp", "v_x", "1", f"grain velocity x, in units of {_V}"),
    ("vzp", "v_z", "1", f"grain velocity z, in units of {_V}"),
    ("omegap", "ω", "1", "grain spin about y, in units of sqrt(g~/d)"),
    ("dp", "d_p", "1", "grain diameter, in units of d"),
    ("glued", "glued", "1", "1 for grains glued to the bottom wall"),
]
for _suf, _who in (("_up", "ascending grains (v_z > 0)"), ("_down", "descending grains (v_z <= 0)")):
    _ENGINE.append((f"rho{_suf}", f"ρ{_suf}", "1", f"particle mass density of {_who}, in units of rho_p"))
for _moment, _sym, _u, _ln in [
    ("vx", "<v_x>", _V, "horizontal velocity"), ("vz", "<v_z>", _V, "vertical velocity"),
    ("vxvx", "<v_x^2>", "g~ d", "horizontal velocity squared"),
    ("vzvz", "<v_z^2>", "g~ d", "vertical velocity squared"),
    ("vxvz", "<v_x v_z>", "g~ d", "velocity product v_x v_z")]:
    for _suf, _who in (("", "free grains"), ("_up", "ascending grains (v_z > 0)"),
                       ("_down", "descending grains (v_z <= 0)")):
        _ENGINE.append((f"rho_{_moment}{_suf}", f"ρ{_sym}{_suf}", "1",
                        f"mass density times mean {_ln} of {_who}, in units of rho_p {_u}"))

# The engine's code units: a variable in CODE_SCALES is dimensionless, its value times
# rho_p^a d^b g~^c (the exponents (a, b, c) below, g~ = (1 - 1/s) g) is the physical
# quantity; its files say so in the attribute ``code_scale`` and
# sedxr.analysis.to_physical(ds, env) converts (physical_units gives the CF units).
_LENGTH, _VELOCITY, _MASS_DENSITY, _STRESS = (0.0, 1.0, 0.0), (0.0, 0.5, 0.5), (1.0, 0.0, 0.0), (1.0, 1.0, 1.0)
CODE_SCALES: MappingProxyType[str, tuple[float, float, float]] = MappingProxyType({
    "time": (0.0, 0.5, -0.5), "z": _LENGTH, "xp": _LENGTH, "zp": _LENGTH, "dp": _LENGTH, "z_r": _LENGTH,
    "zbar": _LENGTH, "vx_bin": _VELOCITY, "ux": _VELOCITY, "vq": _VELOCITY, "vxp": _VELOCITY, "vzp": _VELOCITY,
    "omegap": (0.0, -0.5, 0.5), "rho": _MASS_DENSITY, "rho_up": _MASS_DENSITY, "rho_down": _MASS_DENSITY,
    "rho_ax": (1.0, 0.0, 1.0), "rho_az": (1.0, 0.0, 1.0),
    "Pt_zx": _STRESS, "Pt_zz": _STRESS, "Pc_zx": _STRESS, "Pc_zz": _STRESS,
    "Q": (1.0, 1.5, 0.5), "M": (1.0, 1.0, 0.0), "M_r": (1.0, 1.0, 0.0), "kinetic_energy": (1.0, 2.0, 1.0),
    "vx_pdf": (0.0, -0.5, -0.5),
    **{f"rho_{m}{suf}": (1.0, 0.5, 0.5) if m in ("vx", "vz") else _STRESS
       for m in ("vx", "vz", "vxvx", "vzvz", "vxvz") for suf in ("", "_up", "_down")},
})


def scale_text(exponents: tuple[float, float, float]) -> str:
    """The code-unit scale ``rho_p^a d^b g~^c`` as text.

    Parameters
    ----------
    exponents : tuple of float
        (a, b, c), as in :data:`CODE_SCALES`.

    Returns
    -------
    str

    Examples
    --------
    >>> scale_text(CODE_SCALES["Q"])
    'rho_p d^1.5 g~^0.5'
    """
    parts = [f"{sym}^{e:g}" if e != 1 else sym for sym, e in zip(("rho_p", "d", "g~"), exponents) if e]
    return " ".join(parts) or "1"


def physical_units(exponents: tuple[float, float, float]) -> str:
    """CF units of rho_p^a d^b g~^c with rho_p [kg m-3], d [m], g~ [m s-2].

    Parameters
    ----------
    exponents : tuple of float
        (a, b, c), as in :data:`CODE_SCALES`.

    Returns
    -------
    str

    Examples
    --------
    >>> physical_units(CODE_SCALES["Q"]), physical_units(CODE_SCALES["time"])
    ('kg m-1 s-1', 's')
    """
    a, b, c = exponents
    powers = {"kg": a, "m": -3 * a + b + c, "s": -2 * c}
    out = [unit if p == 1 else f"{unit}{p:g}" for unit, p in powers.items() if p]
    return " ".join(out) or "1"


# the analysis layer's outputs (sedxr.analysis)
_ANALYSIS: list[Row] = [
    ("z_r", "z_r", "1", "bed surface elevation, height of maximal P_zz d<v_x>/dz, in units of d"),
    ("zbar", "zbar", "1", "transport-layer average height, in units of d"),
    ("M_r", "M_r", "1", "transport load above the bed surface int_{z_r}^inf rho dz, in units of rho_p d"),
    ("Q_r_star", "Q_r*", "1", "transport rate above the bed surface int_{z_r}^inf rho<v_x> dz, "
     "in units of rho_p d sqrt((s-1) g d)"),
    ("vq_star", "vbar_x^q", "1", "flux-weighted mean horizontal particle velocity "
     "int rho<v_x^2> dz / Q, in units of sqrt((s-1) g d)"),
    ("mu", "μ", "1", "particle friction coefficient -P_zx/P_zz"),
    ("mu_bar", "μbar", "1", "transport-layer average of the friction coefficient -P_zx/P_zz"),
    ("Zt", "sV_z^2", "1", "transport (kinetic) contribution to Z, mean(P^t_zz/rho)/(g~ d)"),
    ("Z_P", "Z_P", "1", "transport-layer thickness from the vertical momentum balance, "
     "mean(P_zz/rho)/(g~ d)"),
    ("alpha", "α", "1", "ratio (mean <v_x>_down - mean <v_x>_up)/(2 mean v_x) of eq. (9)"),
    ("theta_rt_std", "σ(Θ_t^r)", "1",
     "standard uncertainty of the rebound threshold Shields number extrapolated from transport data"),
]

# measured against predicted thresholds (sedxr.compare)
_COMPARISON: list[Row] = [
    ("theta_measured", "Θ_t,meas", "1", "measured threshold Shields number"),
    ("theta_measured_std", "σ(Θ_t,meas)", "1",
     "standard uncertainty of the measured threshold (NaN where the source gives none)"),
    ("theta_predicted", "Θ_t^r", "1", "rebound threshold Shields number predicted by the analytical model"),
    ("ratio", "Θ_t,meas/Θ_t^r", "1", "measured over predicted threshold Shields number"),
    ("ratio_std", "σ(Θ_t,meas)/Θ_t^r", "1",
     "standard uncertainty of the ratio from the measured threshold's uncertainty"),
    ("log10_ratio", "log10(Θ_t,meas/Θ_t^r)", "1", "decimal logarithm of measured over predicted threshold"),
    ("count", "n", "1", "number of measured thresholds compared (finite ratio)"),
    ("median_ratio", "median ratio", "1", "median of measured over predicted threshold"),
    ("log10_ratio_mean", "mean log10 ratio", "1", "mean of log10(measured/predicted)"),
    ("log10_ratio_std", "std log10 ratio", "1",
     "sample standard deviation (ddof = 1) of log10(measured/predicted); NaN for fewer than 2 values"),
    ("ratio_p16", "ratio 16 %", "1", "16th percentile of measured over predicted threshold (numpy, linear)"),
    ("ratio_p84", "ratio 84 %", "1", "84th percentile of measured over predicted threshold (numpy, linear)"),
    ("n_used", "n_used", "1", "number of transport-rate points in the extrapolation"),
]

# the bundled measurement tables (sedxr.datasets)
_MEASURED: list[Row] = [
    ("u_star", "u*", "m s-1", "fluid shear velocity"),
    ("Q_mass", "Q_m", "kg m-1 s-1", "sediment mass transport rate per unit width"),
    ("Q_vol", "Q_v", "m2 s-1", "volumetric sediment transport rate per unit width Q_mass/rho_p"),
    ("Q_star", "Q*", "1", "dimensionless transport rate per unit width Q_vol/(d sqrt((s-1) g d))"),
    ("h", "h", "m", "flow depth"),
    ("slope", "S_b", "1", "slope as compiled"),
    ("method", "method", "1",
     "observation method of the threshold as compiled ('Reference', 'Visual', 'Competence')"),
    ("setting", "setting", "1", "experimental setting: 'flume' or 'field'"),
    ("used_by_feehan2023", "used", "1",
     "compilers' flag 'used in this study' of Feehan et al. (2023): 'yes' or 'no'"),
    ("source_row", "row", "1", "1-based data row (header excluded) of the measurement in its source CSV file"),
    ("run_id", "ID", "1", "run identifier of the compilation"),
    ("width", "W", "m", "flume width"),
    ("sorting", "σ_g", "1", "grain sorting coefficient as compiled"),
    ("discharge", "Q_w", "m3 s-1", "water discharge"),
    ("U", "U", "m s-1", "depth-averaged flow velocity"),
    ("Fr", "Fr", "1", "Froude number as compiled"),
    ("Re_flow", "Re", "1", "flow Reynolds number as compiled"),
]


def _error_bounds(rows: Iterable[Row]) -> Iterator[Row]:
    """Lower and upper error-bar bounds of the measured quantities that have them."""
    by_name = {r[0]: r for r in rows}
    for name in ("u_star", "Theta", "Q_mass", "Q_vol", "Q_star"):
        _, symbol, units, long_name = by_name[name]
        for bound, word in (("lo", "lower"), ("hi", "upper")):
            yield (f"{name}_{bound}", f"{symbol}_{bound}", units, f"{word} error-bar bound of the {long_name}")


def _build(rows: Iterable[Row]) -> MappingProxyType[str, Variable]:
    table: dict[str, Variable] = {}
    for row in rows:
        if row[0] in table:
            raise ValueError(f"variable {row[0]!r} appears twice in the registry")
        table[row[0]] = Variable(*row)
    return MappingProxyType(table)


_ROWS = _CORE + _ENGINE + _ANALYSIS + _COMPARISON + _MEASURED
REGISTRY = _build(_ROWS + list(_error_bounds(_ROWS)))
"""Every variable of sedxr by name (read-only)."""


def attrs(name: str) -> dict[str, str]:
    """Attributes (units, long_name, symbol) of a registered variable.

    Parameters
    ----------
    name : str
        A name of :data:`REGISTRY` (``"theta_rt"``, ``"Ga"``, ``"rho_vx"``, ...).

    Returns
    -------
    dict of str to str
        ``units`` (CF), ``long_name`` and ``symbol``, and ``code_scale``
        (:func:`scale_text`) for a variable in the engine's code units (:data:`CODE_SCALES`).
        A new dict on every call: changing it leaves the registry as it is.

    Raises
    ------
    KeyError
        ``name`` is not registered.

    Examples
    --------
    >>> attrs("theta_rt")
    {'units': '1', 'long_name': 'rebound threshold Shields number', 'symbol': 'Θ_t^r'}
    >>> attrs("Q")["code_scale"]
    'rho_p d^1.5 g~^0.5'
    """
    try:
        return REGISTRY[name].attrs()
    except KeyError:
        raise KeyError(f"{name!r} is not in the sedxr variable registry") from None


def stamp(obj: xr.Dataset) -> xr.Dataset:
    """Set registry attributes on every registered variable and coordinate of ``obj`` (in place).

    Parameters
    ----------
    obj : xarray.Dataset
        Modified in place: every variable or coordinate whose name is in :data:`REGISTRY`
        gets the attributes of :func:`attrs` (replacing those keys, keeping any others);
        other variables are left as they are.

    Returns
    -------
    xarray.Dataset
        ``obj`` itself.

    Examples
    --------
    >>> ds = stamp(xr.Dataset({"theta_rt": ("s", [0.08])}, coords={"s": [2.65]}))
    >>> ds["theta_rt"].attrs["long_name"], ds["s"].attrs["units"]
    ('rebound threshold Shields number', '1')
    """
    for name in list(obj.variables):
        if isinstance(name, str) and name in REGISTRY:
            obj[name].attrs.update(REGISTRY[name].attrs())
    return obj
