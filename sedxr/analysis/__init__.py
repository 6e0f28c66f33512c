"""Free functions on sedxr Datasets (the source of truth behind the ``.sed`` accessor).

* :mod:`~sedxr.analysis.extrapolate`: weighted linear extrapolation to vanishing transport
  (measured thresholds, and the core of :func:`threshold_from_load`);
* :mod:`~sedxr.analysis.intervals`: asymmetric confidence intervals of those thresholds
  (Fieller, profile likelihood, bootstrap);
* :mod:`~sedxr.analysis.steady`: steady-state detection and time averaging;
* :mod:`~sedxr.analysis.layer`: bed surface, transport-layer averages (paper eq. (6)) and
  the dimensionless layer properties of Section 3.2;
* :mod:`~sedxr.analysis.balance`: residuals of the steady mass and momentum balances;
* :mod:`~sedxr.analysis.cessation`: the simulated threshold from M(Θ);
* :mod:`~sedxr.analysis.compare_model`: simulations beside the analytical model (Figs 4, 5);
* :mod:`~sedxr.analysis.physical`: engine output in SI units for a chosen environment.
"""

from ._common import MissingVariableError, velocity_factor
from .balance import mass_balance, momentum_balance
from .cessation import threshold_from_load
from .compare_model import model_comparison
from .extrapolate import (
    ExtrapolationError,
    LinearExtrapolation,
    extrapolate_along,
    extrapolate_to_zero,
    threshold_from_transport,
)
from .intervals import intervals_along, x0_intervals
from .layer import (
    GRID_TOP_SHARE_MAX,
    M_r,
    Q_r,
    S,
    Ux,
    Vx,
    Vz,
    Z,
    Zc,
    alpha_ratio,
    bed_surface,
    ceased_stages,
    dense_bed_top,
    flux_weighted_velocity,
    friction_profile,
    grid_top_share,
    layer_average,
    layer_integral,
    load,
    mu_b,
    mu_bar,
    particle_stress,
    production_rate,
    transport_layer,
    transport_rate,
    updown_averages,
    value_at,
    velocity_distribution,
    zbar,
)
from .physical import to_physical
from .refit import REFIT_PARAMETERS, own_parameter_thresholds, refit_parameters
from .steady import collapsed_stages, steady_drift, steady_state_start, time_average

__all__ = [
    "REFIT_PARAMETERS",
    "refit_parameters",
    "own_parameter_thresholds",
    "ExtrapolationError",
    "LinearExtrapolation",
    "extrapolate_along",
    "extrapolate_to_zero",
    "threshold_from_transport",
    "x0_intervals",
    "intervals_along",
    "MissingVariableError",
    "velocity_factor",
    "steady_state_start",
    "steady_drift",
    "collapsed_stages",
    "time_average",
    "to_physical",
    "bed_surface",
    "dense_bed_top",
    "grid_top_share",
    "GRID_TOP_SHARE_MAX",
    "particle_stress",
    "production_rate",
    "layer_integral",
    "value_at",
    "layer_average",
    "M_r",
    "Q_r",
    "transport_rate",
    "flux_weighted_velocity",
    "ceased_stages",
    "load",
    "friction_profile",
    "mu_b",
    "mu_bar",
    "zbar",
    "Z",
    "Zc",
    "S",
    "Vx",
    "Vz",
    "Ux",
    "updown_averages",
    "alpha_ratio",
    "transport_layer",
    "velocity_distribution",
    "mass_balance",
    "momentum_balance",
    "threshold_from_load",
    "model_comparison",
]
