"""Fluid density and kinematic viscosity as functions of temperature, for the named presets.

Each law is written as a ratio to the preset's own reference state, so that at the
preset's reference temperature it returns exactly the preset's ``rho_f`` and ``nu``
(:data:`sedxr.environment.PRESETS`) and only the temperature dependence comes from here:

* liquid water (``earth_water``, reference 20 °C), valid 0-40 °C:
  viscosity ratio of Kestin, Sokolov & Wakeham (1978), J. Phys. Chem. Ref. Data 7, 941-948,
  doi:10.1063/1.555581 (their 0-40 °C equation, ±0.05 %),
  log10(μ_T/μ_20) = [1.2378 (20-t) - 1.303e-3 (20-t)² + 3.06e-6 (20-t)³ + 2.55e-8 (20-t)⁴]/(96+t);
  density of Tanaka, Girard, Davis, Peuto & Bignell (2001), Metrologia 38, 301-309,
  doi:10.1088/0026-1394/38/4/3 (0-40 °C),
  ρ = a5 [1 - (t+a1)² (t+a2) / (a3 (t+a4))];
* gases (``earth_air``, ``mars``, ``venus``, ``titan``): viscosity by Sutherland's law
  (White 2006, Table 1-2; the constants of :mod:`sedxr.environment`) and density of an ideal
  gas at the preset's pressure, ρ ∝ 1/T.  Accepted temperatures (sedxr's choice) span
  roughly each body's surface temperatures, where the gas is dilute and far from
  condensation: air -60 to 60 °C, Mars 140-300 K, Venus 640-800 K, Titan 85-100 K.

Temperatures are in degrees Celsius (t) as the command line takes them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .environment import PRESETS, SUTHERLAND_CO2, SUTHERLAND_N2, sutherland_viscosity

__all__ = ["FluidLaw", "FLUID_LAWS", "water_viscosity_ratio", "water_density_ratio"]

_KELVIN = 273.15
# Sutherland constants for air, White (2006) Table 1-2: mu_ref [Pa s] at T_ref = 273 K, S [K].
_SUTHERLAND_AIR = (1.716e-5, 273.0, 111.0)
_TANAKA = (-3.983035, 301.797, 522528.9, 69.34881, 999.974950)  # a1 [°C], a2 [°C], a3 [°C²], a4 [°C], a5 [kg m-3]


def water_viscosity_ratio(t):
    """μ(t)/μ(20 °C) of liquid water at 0.1 MPa, Kestin et al. (1978), 0 <= t <= 40 °C.

    Parameters
    ----------
    t : float or array_like, [°C]
        Temperature; the equation is valid for 0 <= t <= 40 °C (not checked here:
        :meth:`FluidLaw.properties` checks it).

    Returns
    -------
    numpy.float64 or ndarray, [1]
        The ratio of the dynamic viscosities, of the shape of ``t``; exactly 1 at 20 °C.

    Examples
    --------
    >>> round(float(water_viscosity_ratio(10.0)), 4), float(water_viscosity_ratio(20.0))
    (1.3049, 1.0)
    """
    t = np.asarray(t)
    x = 20.0 - t
    return 10.0 ** ((1.2378 * x - 1.303e-3 * x**2 + 3.06e-6 * x**3 + 2.55e-8 * x**4) / (96.0 + t))


def water_density(t):
    """Density [kg m-3] of air-free water at 0.1 MPa, Tanaka et al. (2001), 0 <= t <= 40 °C."""
    a1, a2, a3, a4, a5 = _TANAKA
    t = np.asarray(t)
    return a5 * (1.0 - (t + a1) ** 2 * (t + a2) / (a3 * (t + a4)))


def water_density_ratio(t):
    """ρ(t)/ρ(20 °C) of water, Tanaka et al. (2001).

    Parameters
    ----------
    t : float or array_like, [°C]
        Temperature; the density equation is valid for 0 <= t <= 40 °C (not checked here).

    Returns
    -------
    numpy.float64 or ndarray, [1]
        The ratio of the densities of air-free water at 0.1 MPa, of the shape of ``t``;
        1 at 20 °C.

    Examples
    --------
    >>> round(float(water_density_ratio(4.0)), 5)    # the density maximum near 4 °C
    1.00177
    """
    return water_density(t) / water_density(20.0)


@dataclass(frozen=True)
class FluidLaw:
    """ρ_f(t) and ν(t) of a preset's fluid, scaled to the preset's reference state."""

    preset: str
    kind: str  # "water" or "gas"
    t_ref: float  # [°C]
    t_min: float
    t_max: float
    sutherland: tuple | None = None
    source: str = ""

    def properties(self, t):
        """(ρ_f [kg m-3], ν [m2 s-1]) at temperature ``t`` [°C] (scalar or array)."""
        t = np.asarray(t, dtype=float)
        bad = ~np.isfinite(t) | (t < self.t_min) | (t > self.t_max)
        if np.any(bad):
            first = float(t[bad].flat[0]) if t.ndim else float(t)
            raise ValueError(f"T = {first!r} °C is outside the valid range [{self.t_min}, {self.t_max}] "
                             f"of the {self.preset} fluid law ({self.source})")
        return self._laws(t)

    def log_derivatives(self, t):
        """(d ln ρ_f/dt, d ln ν/dt) [1/°C] at ``t``, exact by the complex step (the laws are analytic)."""
        self.properties(t)  # validates t
        h = 1e-30
        rho, nu = self._laws(np.asarray(t, dtype=complex) + 1j * h)
        return float(np.imag(np.log(rho)) / h), float(np.imag(np.log(nu)) / h)

    def _laws(self, t):
        p = PRESETS[self.preset]
        mu_ref = p.nu * p.rho_f
        if self.kind == "water":
            rho = p.rho_f * water_density_ratio(t) / water_density_ratio(self.t_ref)
            mu = mu_ref * water_viscosity_ratio(t) / water_viscosity_ratio(self.t_ref)
        else:
            T, T_ref = t + _KELVIN, self.t_ref + _KELVIN
            rho = p.rho_f * T_ref / T
            mu = mu_ref * sutherland_viscosity(*self.sutherland, T) / sutherland_viscosity(*self.sutherland, T_ref)
        return rho, mu / rho


def _gas(preset, T_ref_K, T_range_K, constants, gas):
    lo, hi = (T - _KELVIN for T in T_range_K)
    return FluidLaw(preset, "gas", T_ref_K - _KELVIN, lo, hi, constants,
                    f"{gas}: Sutherland's law (White 2006, Table 1-2) and ideal-gas density at the preset's pressure")


FLUID_LAWS: dict[str, FluidLaw] = {
    "earth_water": FluidLaw("earth_water", "water", 20.0, 0.0, 40.0, None,
                            "Kestin et al. 1978 viscosity ratio, Tanaka et al. 2001 density, 0-40 °C"),
    "earth_air": _gas("earth_air", 288.15, (213.15, 333.15), _SUTHERLAND_AIR, "air"),
    "mars": _gas("mars", 210.0, (140.0, 300.0), SUTHERLAND_CO2, "CO2"),
    "venus": _gas("venus", 737.0, (640.0, 800.0), SUTHERLAND_CO2, "CO2"),
    "titan": _gas("titan", 93.65, (85.0, 100.0), SUTHERLAND_N2, "N2"),
}
"""Temperature laws of the presets' fluids, by preset name."""
