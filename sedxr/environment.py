"""Dimensional inputs: grain, fluid and gravity -> s, Ga and the cohesion number C.

``Environment`` turns a grain size and fluid properties into the control
numbers of Pähtz & Durán (2018): s = ρ_p/ρ_f, Ga = sqrt((s-1) g d³)/ν and
C = d^-1 σ^(3/5) E^(-1/5) [(ρ_p - ρ_f) g]^(-2/5) (their Section 3.2), and
gives the dimensional threshold shear velocity and stress.  Named presets
hold well-documented conditions of several bodies; every number is cited in
:data:`PRESETS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from .conventions import attrs
from .units import to_si

if TYPE_CHECKING:
    from .threshold.uncertainty import UncertainEnvironment

__all__ = ["Environment", "PRESETS", "sutherland_viscosity", "SUTHERLAND_CO2", "SUTHERLAND_N2", "ideal_gas_density",
           "R_GAS", "MARS_MOLAR_MASS"]


@dataclass(frozen=True)
class Preset:
    """Fluid, gravity and grain density of a named environment, with sources."""

    description: str
    rho_p: float
    rho_f: float
    nu: float
    g: float
    sources: dict = field(default_factory=dict)
    # CF standard names that hold for this medium (CF's names are medium-specific: air_density
    # is the density of air; there is none for fresh water, CO2 or N2 atmospheres of other bodies)
    standard_names: dict = field(default_factory=dict)


PRESETS: dict[str, Preset] = {}


def _labelled(value, name):
    """Scalars stay floats, 1-D arrays become a dimension named ``name``, DataArrays pass;
    quantities and DataArrays with units are converted to SI (:func:`sedxr.units.to_si`)."""
    value = to_si(value, name, attrs(name)["units"])
    if isinstance(value, xr.DataArray):
        return value
    if hasattr(value, "ppf"):  # a sedxr.threshold.uncertainty distribution
        raise TypeError(f"{name} = {value}: an Environment holds values; for uncertain inputs use "
                        "Environment.preset(...) or sedxr.threshold.UncertainEnvironment")
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return float(arr)
    if arr.ndim == 1:
        return xr.DataArray(arr, dims=[name], coords={name: arr}, attrs=attrs(name))
    raise ValueError(f"{name} must be a scalar, a 1-D array or a DataArray, got an array of shape {arr.shape}")


def _check_positive(name, value):
    arr = np.asarray(value.values if isinstance(value, xr.DataArray) else value, dtype=np.float64)
    bad = ~np.isfinite(arr) | (arr <= 0)
    if np.any(bad):
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        raise ValueError(f"{name} = {first!r} is outside the valid range (0, inf)")


@dataclass(frozen=True)
class Environment:
    """A grain in a fluid under gravity, in SI units.

    Every property may be given with units: a pint quantity, a DataArray holding one
    (pint-xarray) or a DataArray with a ``units`` attribute is converted to the SI units
    below; a number, an array or a DataArray without ``units`` is taken in those units
    (:mod:`sedxr.units`).  Units of another dimension are refused.

    Parameters
    ----------
    d : float, 1-D array or DataArray, [m]
        Mean grain diameter; a 1-D array becomes the dimension ``d``.
    rho_p : float or DataArray, [kg m-3]
        Particle density (> rho_f).
    rho_f : float or DataArray, [kg m-3]
        Fluid density.
    nu : float or DataArray, [m2 s-1]
        Kinematic viscosity of the fluid.
    g : float or DataArray, [m s-2]
        Gravitational acceleration.
    surface_energy : float, [J m-2]
        Particle surface energy σ of the cohesion number; quartz: 3 (the paper).
    young_modulus : float, [Pa]
        Particle Young modulus E of the cohesion number; quartz: 7e10 (the paper).
    name : str
        Label (the preset's name for presets).

    Examples
    --------
    >>> import sedxr
    >>> env = sedxr.Environment(d=200e-6, rho_p=2650.0, rho_f=1000.0, nu=1e-6, g=9.81)
    >>> round(float(env.s), 2), round(float(env.Ga), 2)
    (2.65, 11.38)

    With units (``d`` in micrometres, here as an attribute; a pint quantity works alike):

    >>> import xarray as xr
    >>> d = xr.DataArray([200.0, 400.0], dims="d", attrs={"units": "um"})
    >>> sedxr.Environment.earth_water(d=d).d.values
    array([0.0002, 0.0004])
    """

    # a float, an array or a DataArray; a float or a DataArray after __post_init__
    d: Any
    rho_p: Any
    rho_f: Any
    nu: Any
    g: Any = 9.80665
    surface_energy: float = 3.0
    young_modulus: float = 7e10
    name: str = "custom"

    def __post_init__(self):
        for name in ("d", "rho_p", "rho_f", "nu", "g"):
            object.__setattr__(self, name, _labelled(getattr(self, name), name))
            _check_positive(name, getattr(self, name))
        for name, si in (("surface_energy", "J m-2"), ("young_modulus", "Pa")):
            object.__setattr__(self, name, to_si(getattr(self, name), name, si))
            _check_positive(name, getattr(self, name))
        diff = np.asarray(self.rho_p - self.rho_f)
        if np.any(diff <= 0):
            raise ValueError(f"rho_p = {self.rho_p!r} must exceed rho_f = {self.rho_f!r} (s = rho_p/rho_f > 1)")

    @property
    def s(self):
        """Density ratio ρ_p/ρ_f [1]."""
        return self.rho_p / self.rho_f

    @property
    def Ga(self):
        """Galileo number sqrt((s-1) g d³)/ν [1]."""
        return np.sqrt((self.s - 1.0) * self.g * self.d**3) / self.nu

    @property
    def C(self):
        """Cohesion number d^-1 σ^(3/5) E^(-1/5) [(ρ_p-ρ_f) g]^(-2/5) [1] (Section 3.2)."""
        return (self.surface_energy**0.6 * self.young_modulus**-0.2
                * ((self.rho_p - self.rho_f) * self.g) ** -0.4 / self.d)

    def _repr_html_(self) -> str:
        from .jupyter import html_table

        def show(value: Any) -> str:
            if isinstance(value, xr.DataArray):
                lo, hi = float(value.min()), float(value.max())
                dims = ", ".join(f"{d}: {n}" for d, n in value.sizes.items())
                return f"{lo:.4g} … {hi:.4g} ({dims})" if value.size > 1 else f"{lo:.4g}"
            return f"{value:.4g}"

        rows = [(f"{name} [{attrs(name)['units']}]", show(getattr(self, name)))
                for name in ("d", "rho_p", "rho_f", "nu", "g", "s", "Ga", "C")]
        rows += [("surface_energy [J m-2]", f"{self.surface_energy:.4g}"),
                 ("young_modulus [Pa]", f"{self.young_modulus:.4g}")]
        if self.name in PRESETS:
            rows.append(("preset", PRESETS[self.name].description))
        return html_table(f"Environment {self.name!r}", rows)

    def with_(self, **changes) -> Environment:
        """A copy with some properties changed (e.g. ``env.with_(d=...)``)."""
        return replace(self, **changes)

    def dimensionalise(self, ds: xr.Dataset) -> xr.Dataset:
        """Add the threshold shear velocity ``u_star_t`` [m s-1] and stress ``tau_t`` [Pa].

        u*_t = sqrt(Θ_t^r (s-1) g d) and τ_t = Θ_t^r (ρ_p - ρ_f) g d.
        """
        ds = ds.copy()
        theta = ds["theta_rt"]
        ds["u_star_t"] = np.sqrt(theta * (self.s - 1.0) * self.g * self.d)
        ds["tau_t"] = theta * (self.rho_p - self.rho_f) * self.g * self.d
        for name in ("d", "rho_p", "rho_f", "nu", "g"):
            if name not in ds.variables:
                ds = ds.assign_coords({name: getattr(self, name)})
        for name in ("u_star_t", "tau_t", "d", "rho_p", "rho_f", "nu", "g"):
            ds[name].attrs.update(attrs(name))
        ds.attrs.update({"environment": self.name, "surface_energy_J_m2": self.surface_energy,
                         "young_modulus_Pa": self.young_modulus})
        if self.name in PRESETS:
            for name, standard_name in PRESETS[self.name].standard_names.items():
                ds[name].attrs["standard_name"] = standard_name
            ds.attrs["environment_sources"] = "; ".join(f"{k}: {v}" for k, v in PRESETS[self.name].sources.items())
        return ds

    @classmethod
    def preset(cls, name: str, d: Any, T: Any = None, **overrides: Any) -> Environment | UncertainEnvironment:
        """Environment from a named preset (see :data:`PRESETS`), with optional overrides.

        ``T`` [°C]: the preset's fluid at that temperature (:data:`sedxr.fluids.FLUID_LAWS`).
        ``d``, ``T`` or an override may be a distribution (:mod:`sedxr.threshold.uncertainty`,
        e.g. ``d=LogNormal(250e-6, 1.5)``, ``T=Uniform(5, 25)``): the result is then an
        :class:`~sedxr.threshold.UncertainEnvironment`.
        """
        try:
            p = PRESETS[name]
        except KeyError:
            raise ValueError(f"unknown preset {name!r}; valid presets: {sorted(PRESETS)}") from None
        if T is not None or any(hasattr(v, "ppf") for v in (d, *overrides.values())):
            from .threshold.uncertainty import uncertain_preset

            return uncertain_preset(name, d, T=T, **overrides)
        values = {"rho_p": p.rho_p, "rho_f": p.rho_f, "nu": p.nu, "g": p.g, **overrides}
        return cls(d=d, name=name, **values)


def sutherland_viscosity(mu_ref, T_ref, S, T):
    """Dynamic viscosity of a dilute gas by Sutherland's law, μ = μ_ref (T/T_ref)^(3/2) (T_ref+S)/(T+S).

    Parameters
    ----------
    mu_ref : float, [Pa s]
        Dynamic viscosity at the reference temperature ``T_ref``.
    T_ref : float, [K]
        Reference temperature.
    S : float, [K]
        Sutherland constant of the gas (:data:`SUTHERLAND_CO2`, :data:`SUTHERLAND_N2` hold
        ``(mu_ref, T_ref, S)`` of White 2006, Table 1-2).
    T : float or array, [K]
        Temperature (absolute, > 0).

    Returns
    -------
    float or array, [Pa s]
        The dynamic viscosity μ(T); ``mu_ref`` at ``T = T_ref``.

    Examples
    --------
    >>> round(sutherland_viscosity(*SUTHERLAND_CO2, 210.0), 10)    # the Mars preset's CO2
    1.05908e-05
    """
    return mu_ref * (T / T_ref) ** 1.5 * (T_ref + S) / (T + S)


# Sutherland constants (μ_ref [Pa s] at T_ref = 273 K, S [K]) of White, F. M. (2006),
# Viscous Fluid Flow, 3rd ed., McGraw-Hill, Table 1-2.
SUTHERLAND_CO2 = (1.370e-5, 273.0, 222.0)
SUTHERLAND_N2 = (1.663e-5, 273.0, 107.0)
R_GAS = 8.314462618  # J mol-1 K-1, CODATA 2018 (exact in the 2019 SI)
MARS_MOLAR_MASS = 43.34e-3  # kg mol-1, mean molecular weight of the Mars fact sheet


def ideal_gas_density(p, T, M):
    """Density of an ideal gas, ρ = p M/(R T) [kg m-3].

    Parameters
    ----------
    p : float or array, [Pa]
        Pressure.
    T : float or array, [K]
        Temperature.
    M : float, [kg mol-1]
        Molar mass.

    Returns
    -------
    float or array

    Examples
    --------
    >>> round(ideal_gas_density(636.0, 210.0, MARS_MOLAR_MASS), 5)    # the Mars preset
    0.01579
    """
    return p * M / (R_GAS * T)


_FACT_SHEETS = "Williams, D. R., NASA Goddard Space Flight Center planetary fact sheets, https://nssdc.gsfc.nasa.gov/planetary/factsheet/"

PRESETS.update({
    "earth_air": Preset(
        "Earth, air at sea level (ISA, 15 °C), quartz sand",
        rho_p=2650.0, rho_f=1.225, nu=1.7894e-5 / 1.225, g=9.80665,
        sources={
            "rho_f, nu": "ISO 2533:1975 Standard Atmosphere at sea level: rho = 1.225 kg m-3, mu = 1.7894e-5 Pa s",
            "g": "standard gravity 9.80665 m s-2 (CGPM 1901)",
            "rho_p": "quartz, 2650 kg m-3 (assumed typical value; override with rho_p=)",
        },
        standard_names={"rho_f": "air_density"}),
    "earth_water": Preset(
        "Earth, water at 20 °C, quartz sand",
        rho_p=2650.0, rho_f=998.2063, nu=1.0016e-3 / 998.2063, g=9.80665,
        sources={
            "rho_f": "CRC Handbook of Chemistry and Physics, 90th ed. (Lide, ed.), density of water at 20 °C",
            "nu": "IAPWS 2008 formulation for the viscosity of water: mu = 1.0016e-3 Pa s at 20 °C, 0.1 MPa",
            "g": "standard gravity 9.80665 m s-2 (CGPM 1901)",
            "rho_p": "quartz, 2650 kg m-3 (assumed typical value; override with rho_p=)",
        }),
    "mars": Preset(
        "Mars, mean surface CO2 atmosphere (6.36 mbar, 210 K), basaltic sand",
        rho_p=3000.0, rho_f=ideal_gas_density(636.0, 210.0, MARS_MOLAR_MASS),
        nu=sutherland_viscosity(*SUTHERLAND_CO2, 210.0) / ideal_gas_density(636.0, 210.0, MARS_MOLAR_MASS), g=3.71,
        sources={
            "p, T, g": f"Mars fact sheet: surface pressure 6.36 mbar, mean temperature 210 K, g = 3.71 m s-2; "
                       f"{_FACT_SHEETS}",
            "rho_f": "ideal gas at that pressure and temperature, rho = p M/(R T) = 0.0158 kg m-3, with the fact "
                     "sheet's mean molecular weight M = 43.34 g mol-1 and R = 8.314462618 J mol-1 K-1 (CODATA "
                     "2018); the fact sheet's rounded 'surface density ~0.020 kg m-3' contradicts its own p and T "
                     "and is not used",
            "nu": "Sutherland's law for CO2 at 210 K (White 2006, Table 1-2) divided by rho_f",
            "rho_p": "basalt, 3000 kg m-3 (assumed typical value; override with rho_p=)",
        }),
    "venus": Preset(
        "Venus, surface CO2 atmosphere (92 bar, 737 K), basaltic sand",
        rho_p=3000.0, rho_f=65.0, nu=sutherland_viscosity(*SUTHERLAND_CO2, 737.0) / 65.0, g=8.87,
        sources={
            "rho_f, g": f"Venus fact sheet: surface density ~65 kg m-3 at 92 bar and 737 K, g = 8.87 m s-2; "
                        f"{_FACT_SHEETS}; an ideal gas would give 66.1 kg m-3 there (CO2 at 92 bar is not "
                        "quite ideal), so the fact sheet's density is kept",
            "nu": "Sutherland's law for CO2 at 737 K (White 2006, Table 1-2; dilute-gas law, the dense-gas "
                  "correction at 92 bar is neglected) divided by rho_f",
            "rho_p": "basalt, 3000 kg m-3 (assumed typical value; override with rho_p=)",
        }),
    "titan": Preset(
        "Titan, surface N2 atmosphere (1467 hPa, 93.65 K), organic/icy sand",
        rho_p=1000.0, rho_f=5.27, nu=sutherland_viscosity(*SUTHERLAND_N2, 93.65) / 5.27, g=1.352,
        sources={
            "T, p": "Fulchignoni et al. (2005), Nature 438, 785-791, doi:10.1038/nature04314 (Huygens HASI)",
            "rho_f": "Justus & Braun (2007), Atmospheric Environments for Entry, Descent and Landing, NASA: "
                     "5.27 kg m-3 (the ideal gas at 1467 hPa and 93.65 K: 5.28 kg m-3)",
            "g": "1.352 m s-2 (GM/R^2 of Titan)",
            "nu": "Sutherland's law for N2 at 93.65 K (White 2006, Table 1-2) divided by rho_f",
            "rho_p": "1000 kg m-3 (assumption: Titan sand is organic and/or icy, about a third of the density of "
                     "quartz; Burr et al. 2015, Nature 517, 60-63, doi:10.1038/nature14088; override with rho_p=)",
        }),
})


def _preset_constructor(name):
    def make(cls, d, **overrides):
        return cls.preset(name, d, **overrides)

    p = PRESETS[name]
    make.__name__ = name
    make.__doc__ = (f"{p.description}.\n\n" + "\n".join(f"- {k}: {v}" for k, v in p.sources.items())
                    + "\n\nOther properties can be overridden by keyword (e.g. ``rho_p=``).")
    return classmethod(make)


for _name in PRESETS:
    setattr(Environment, _name, _preset_constructor(_name))
