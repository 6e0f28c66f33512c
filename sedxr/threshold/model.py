"""The rebound-threshold model as a function of labelled and unlabelled arrays.

Layers: :mod:`sedxr.threshold.kernels` (numba, plain floats), the array wrapper
:func:`solve_arrays` (validation, broadcasting, dtypes) and the labelled
:func:`rebound_threshold` (``xr.apply_ufunc`` with ``dask="parallelized"``,
Dataset assembly with attributes).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt
import xarray as xr

from ..conventions import PAPER_REFERENCE, attrs
from ..environment import Environment
from ..meta import __version__
from . import kernels, sensitivity
from .uncertainty import DEFAULT_QUANTILES, UncertainEnvironment, threshold_quantiles

__all__ = ["ModelParameters", "DRAG_LAWS", "rebound_threshold", "solve_arrays", "bed_friction", "drag_coefficients"]

Values: TypeAlias = Any
"""A float, a numpy array or a DataArray (possibly dask-backed): what the model takes and gives."""
Drag: TypeAlias = str | tuple[float, float]
"""``"natural"``, ``"sphere"`` or a (C_d∞, m) pair."""

DRAG_LAWS = {"natural": (1.0, 1.5), "sphere": (0.5, 2.0)}
"""Camenen (2007) drag parameters (C_d∞, m): naturally shaped grains and spheres."""

REFERENCES = (
    PAPER_REFERENCE + "; Guo, J., & Julien, P. Y. (2007). Buffer law and transitional roughness effect in "
    "turbulent open-channel flows. Fifth Int. Symp. Environmental Hydraulics, Tempe; "
    "Camenen, B. (2007). Simple and general formula for the settling velocity of particles. "
    "J. Hydraul. Eng. 133(2), 229-233. doi:10.1061/(ASCE)0733-9429(2007)133:2(229)"
)


@dataclass(frozen=True)
class ModelParameters:
    """Parameters of the analytical model, Pähtz & Durán (2018) Section 3.2.

    Parameters
    ----------
    mu_b0 : float, [1]
        Cohesionless bed friction coefficient μ_b^o (eqs (7a)-(7c), (7f)); 0.63.
    alpha : float, [1]
        α of eq. (7b), V_z = α μ_b^-1 V_x; 0.18.
    beta : float, [1]
        β of eq. (7c), contact contribution Z_c = β μ_b^-1 Θ; 0.9.
    gamma : float, [1]
        γ of eq. (7e); 0.79.  Must lie in (0, 1): the solve relies on
        V_x/U_x -> γ < 1 in the viscous limit.
    Z_Delta : float, [1]
        Z_Δ of eq. (7d), depth of the zero-velocity level below the bed surface in d; 0.7.
        Must be > 0: with Z_Δ = β = 0 the system degenerates (F(w) ≈ 0 over whole
        ranges of w) and its roots cannot be counted.
    kappa : float, [1]
        von Kármán constant κ of eqs (7e) and (A1); 0.4.

    The first five were fitted by the authors to their cohesionless simulations;
    they are defaults, not constants, so that sensitivity studies are possible.
    """

    mu_b0: float = 0.63
    alpha: float = 0.18
    beta: float = 0.9
    gamma: float = 0.79
    Z_Delta: float = 0.7
    kappa: float = 0.4

    def __post_init__(self) -> None:
        ranges = {
            "mu_b0": (0.0, np.inf), "alpha": (0.0, np.inf), "beta": (0.0, np.inf),
            "gamma": (0.0, 1.0), "Z_Delta": (0.0, np.inf), "kappa": (0.0, np.inf),
        }
        for name, (lo, hi) in ranges.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise TypeError(f"ModelParameters.{name} = {value!r} must be a real number")
            closed_lo = name == "beta"
            ok = np.isfinite(value) and (value >= lo if closed_lo else value > lo) and value < hi
            if not ok:
                bracket = "[" if closed_lo else "("
                raise ValueError(f"ModelParameters.{name} = {value!r} is outside the valid range {bracket}{lo}, {hi})")

    def _repr_html_(self) -> str:
        from ..jupyter import html_table

        return html_table("ModelParameters (Pähtz & Durán 2018, Section 3.2)",
                          [(f.name, getattr(self, f.name)) for f in fields(self)])

    def vector(self, drag: Drag) -> npt.NDArray[np.float64]:
        """The kernels' parameter vector (alpha, beta, gamma, Z_Delta, kappa, Cd_inf, m)."""
        Cd, m = drag_coefficients(drag)
        return np.array([self.alpha, self.beta, self.gamma, self.Z_Delta, self.kappa, Cd, m], dtype=np.float64)


def drag_coefficients(drag: Drag) -> tuple[float, float]:
    """(C_d∞, m) of the Camenen drag law from ``"natural"``, ``"sphere"`` or a pair.

    Parameters
    ----------
    drag : {"natural", "sphere"} or (Cd_inf, m)
        A name of :data:`DRAG_LAWS` (natural grains: (1, 1.5); spheres: (0.5, 2)) or a pair
        of finite positive numbers: C_d∞ and the exponent m of the drag law.

    Returns
    -------
    (float, float)
        C_d∞ and m.

    Raises
    ------
    ValueError
        An unknown name, or a pair that is not two finite numbers > 0.

    Examples
    --------
    >>> drag_coefficients("sphere"), drag_coefficients((0.4, 1.8))
    ((0.5, 2.0), (0.4, 1.8))
    """
    if isinstance(drag, str):
        try:
            return DRAG_LAWS[drag]
        except KeyError:
            raise ValueError(f"drag = {drag!r} is not a known drag law; use one of {sorted(DRAG_LAWS)} "
                             "or a (Cd_inf, m) pair of positive numbers") from None
    try:
        Cd, m = (float(v) for v in drag)
    except (TypeError, ValueError):
        raise ValueError(f"drag = {drag!r} must be 'natural', 'sphere' or a (Cd_inf, m) pair") from None
    if not (np.isfinite(Cd) and Cd > 0 and np.isfinite(m) and m > 0):
        raise ValueError(f"drag = ({Cd}, {m}): Cd_inf and m must be finite and > 0")
    return Cd, m


def bed_friction(c_coh: Values, C: Values, mu_b0: float = 0.63) -> Values:
    """Bed friction coefficient with cohesion, eq. (7f): μ_b = μ_b^o [1 + 1.5 (c_coh C)^(5/3)].

    Works on scalars, arrays and DataArrays alike.

    Parameters
    ----------
    c_coh : float, array or DataArray, [1]
        Adhesion parameter of eq. (7f), >= 0 (0: cohesionless; not checked here).
    C : float, array or DataArray, [1]
        Cohesion number d^-1 σ^(3/5) E^(-1/5) ((ρ_p - ρ_f) g)^(-2/5), >= 0 (not checked here).
    mu_b0 : float, [1]
        Cohesionless bed friction coefficient μ_b^o (default 0.63, as
        :class:`ModelParameters`).

    Returns
    -------
    float, array or DataArray, [1]
        The bed friction coefficient μ_b, broadcast over the inputs; ``mu_b0`` where
        ``c_coh C = 0``.

    Examples
    --------
    >>> bed_friction(0.0, 5.0), round(bed_friction(0.1, 2.2), 4)
    (0.63, 0.7058)
    """
    return mu_b0 * (1.0 + 1.5 * (c_coh * C) ** (5.0 / 3.0))


GA_RANGE = (1e-200, 1e200)
"""Accepted Galileo numbers.  Θ_t^r has reached its viscous limit (0.17534707881306 for the
defaults) to 1e-15 at Ga = 1e-20 and its large-Ga limit (0.05332152954117 at s = 2.65) at
Ga = 1e20; beyond these bounds the kernel's floating-point range ends (the slip velocity
D ~ Ga underflows in the tail search below Ga ~ 1e-230, products of Ga overflow near 1e308)."""
S_MAX = 1e50
"""Largest accepted density ratio (every physical s is below 1e5; s Vz² overflows the
transport-layer height for s ~ 1e200)."""


def _check(name: str, value: Values, lower: float, *, inclusive: bool = False, allow_nan: bool = True,
           upper: float = np.inf, inclusive_upper: bool = False) -> None:
    """Raise ValueError if a concrete (non-dask) value is not finite and within (``lower``, ``upper``)."""
    arr = np.asarray(value, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        bad = np.isinf(arr) | ((arr < lower) if inclusive else (arr <= lower))
        bad |= (arr > upper) if inclusive_upper else (arr >= upper)
    if not allow_nan:
        bad |= np.isnan(arr)
    if np.any(bad):
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        bracket = ("[" if inclusive else "(", "]" if inclusive_upper else ")")
        where = "" if arr.ndim == 0 else f" (first of {int(np.count_nonzero(bad))} invalid values)"
        raise ValueError(f"{name} = {first!r}{where} is outside the valid range "
                         f"{bracket[0]}{lower}, {upper:g}{bracket[1]}")


def solve_arrays(s: Values, Ga: Values, mu_b: Values, par: npt.NDArray[np.float64], *, xtol: float = 1e-13,
                 parallel: bool = True, sensitivities: bool = False) -> tuple[npt.NDArray[np.float64], ...]:
    """Array wrapper: validate, broadcast and solve; returns a tuple in ``kernels.OUTPUTS`` order.

    Parameters
    ----------
    s, Ga, mu_b : array_like, broadcastable, [1]
        Density ratio in (1, ``S_MAX``], Galileo number in ``GA_RANGE`` and bed friction coefficient (> 0).
        NaN entries of array inputs give NaN outputs and ``n_roots = 0``; a
        scalar NaN, an infinite value or a value out of range raises ValueError.
    par : ndarray, shape (7,)
        :meth:`ModelParameters.vector`.
    xtol : float
        Relative tolerance on w = U_x/sqrt(Θ) of the final Brent refinement.
    parallel : bool
        Use the multi-threaded kernel (False inside dask worker threads).
    sensitivities : bool
        Append ∂Θ_t^r/∂q for q in ``sensitivity.INPUTS`` (implicit differentiation at the root,
        :mod:`sedxr.threshold.sensitivity`) to the returned tuple.
    """
    scalar_input = all(np.ndim(v) == 0 for v in (s, Ga, mu_b))
    _check("s", s, 1.0, upper=S_MAX, inclusive_upper=True, allow_nan=not scalar_input)
    _check("Ga", Ga, GA_RANGE[0], upper=GA_RANGE[1], inclusive=True, inclusive_upper=True,
           allow_nan=not scalar_input)
    _check("mu_b", mu_b, 0.0, allow_nan=not scalar_input)
    if not (np.isfinite(xtol) and 0 < xtol < 1e-2):
        raise ValueError(f"xtol = {xtol!r} is outside the valid range (0, 0.01)")
    s, Ga, mu_b = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (s, Ga, mu_b)))
    shape = s.shape
    out = np.empty((len(kernels.OUTPUTS), s.size))
    flat = [np.array(v, dtype=np.float64).ravel() for v in (s, Ga, mu_b)]  # writeable contiguous copies
    if sensitivities:
        grad = np.empty((len(sensitivity.INPUTS), s.size))
        solver = sensitivity.sensitivity_grid if parallel else sensitivity.sensitivity_grid_serial
        solver(*flat, par, float(xtol), out, grad)
        out = np.concatenate([out, grad])
    else:
        solver = kernels.solve_grid if parallel else kernels.solve_grid_serial
        solver(*flat, par, float(xtol), out)
    return tuple(row.reshape(shape) for row in out)


def _solve_block(s: Values, Ga: Values, mu_b: Values, par: npt.NDArray[np.float64],
                 xtol: float, sensitivities: bool) -> tuple[npt.NDArray[np.float64], ...]:
    """Block function for dask: single-threaded kernel (dask provides the parallelism)."""
    return solve_arrays(s, Ga, mu_b, par, xtol=xtol, parallel=False, sensitivities=sensitivities)


def _label_inputs(*values: Values) -> list[xr.DataArray]:
    """DataArrays pass through; unlabelled arrays are broadcast as numpy does, dims ``dim_0``, ...."""
    plain = [i for i, v in enumerate(values) if not isinstance(v, xr.DataArray) and np.ndim(v) > 0]
    arrays = np.broadcast_arrays(*(np.asarray(values[i], dtype=np.float64) for i in plain))
    out = list(values)
    for i, arr in zip(plain, arrays):
        out[i] = xr.DataArray(arr, dims=[f"dim_{k}" for k in range(arr.ndim)])
    for i, v in enumerate(out):
        if not isinstance(v, xr.DataArray):
            out[i] = xr.DataArray(float(v))
    return out


def rebound_threshold(s: Values | Environment | UncertainEnvironment = None, Ga: Values = None, *,
                      drag: Drag = "natural", c_coh: Values = 0.0, C: Values = 0.0,
                      params: ModelParameters | None = None, xtol: float = 1e-13, sensitivities: bool = False,
                      quantiles: npt.ArrayLike | None = None) -> xr.Dataset:
    """Rebound (cessation) threshold Θ_t^r of nonsuspended sediment transport.

    Solves eqs (7a)-(7f) of Pähtz & Durán (2018) with the law of the wall of
    their Appendix A and the Camenen (2007) drag law.

    Parameters
    ----------
    s : float, array, DataArray, Environment or UncertainEnvironment, [1]
        Density ratio ρ_p/ρ_f in (1, 1e50], or an :class:`sedxr.Environment` (then ``Ga``
        and ``C`` come from it and ``u_star_t``, ``tau_t`` are added), or an
        :class:`~sedxr.threshold.UncertainEnvironment`: then the median and ``quantiles`` of
        Θ_t^r, u*_t and τ_t by the linearised and the sampled method
        (:func:`~sedxr.threshold.threshold_quantiles`, which has further options).
    Ga : float, array or DataArray, [1]
        Galileo number sqrt((s-1) g d³)/ν in [1e-200, 1e200] (``GA_RANGE``; the threshold has
        reached its limits to machine precision long before these bounds).
    drag : {"natural", "sphere"} or (Cd_inf, m)
        Camenen drag law: natural grains (1, 1.5, default), spheres (0.5, 2).
    c_coh : float, array or DataArray, [1]
        Adhesion parameter of eq. (7f), >= 0 (0: cohesionless).
    C : float, array or DataArray, [1]
        Cohesion number, >= 0.
    params : ModelParameters, optional
        Model parameters (defaults of the paper).
    xtol : float
        Relative tolerance of the root refinement; the default gives a
        relative error below 1e-12 in Θ_t^r.
    sensitivities : bool
        Also return the exact derivatives ``dtheta_rt_d<q>`` = ∂Θ_t^r/∂q for q in s, Ga,
        c_coh, C and the model parameters mu_b0, alpha, beta, gamma, Z_Delta, kappa,
        Cd_inf, m (implicit differentiation of the scalar residual at the certified root,
        :mod:`sedxr.threshold.sensitivity`); NaN where ∂F/∂w <= 0 (an unresolved tangency,
        where Θ_t^r jumps).
    quantiles : sequence of float, optional
        Quantile levels for an UncertainEnvironment (default 2.5, 16, 50, 84, 97.5 %).

    Returns
    -------
    xr.Dataset
        ``theta_rt, Re_d, Ux, Vx, Vz, Z, Zc, S, Re_zbar, n_roots`` and ``mu_b``,
        broadcast over the inputs' dimensions; dask-backed inputs give a lazy
        Dataset (a dask input on a dimension of its own name, e.g. ``s`` on ``s``, becomes a
        coordinate without an index, which would compute it: ``.set_xindex("s")`` after
        ``.compute()``).  Velocities are in units of sqrt((s-1) g d), lengths in d.

    Notes
    -----
    Every steady rebound state (root of the system) with 0 < Θ is found and
    counted in ``n_roots``; the threshold is the smallest Θ for which a steady
    rebound state exists (Section 3.2), so the returned state is the root with
    the smallest Θ.  See :mod:`sedxr.threshold.kernels` for the formulation.
    NaN inside array inputs propagates to NaN outputs (``n_roots = 0``) at
    those points; scalar NaN, infinities, s outside (1, 1e50], Ga outside [1e-200, 1e200],
    c_coh < 0 or C < 0 raise ``ValueError`` (for dask inputs, when the block is computed).

    Examples
    --------
    >>> import sedxr
    >>> ds = sedxr.rebound_threshold(2.65, 20.0)
    >>> round(float(ds.theta_rt), 4)
    0.0791
    """
    if isinstance(s, UncertainEnvironment):
        if sensitivities:
            raise ValueError("sensitivities=True needs a certain Environment; threshold_quantiles reports "
                             "the linearisation gradient of an UncertainEnvironment")
        return threshold_quantiles(s, quantiles=DEFAULT_QUANTILES if quantiles is None else quantiles,
                                   drag=drag, c_coh=c_coh, params=params, xtol=xtol)
    env = None
    if isinstance(s, Environment):
        env, s, Ga, C = s, s.s, s.Ga, s.C
    if s is None or Ga is None:
        raise TypeError("rebound_threshold needs s and Ga, or an Environment")
    params = ModelParameters() if params is None else params
    if not isinstance(params, ModelParameters):
        raise TypeError(f"params must be a ModelParameters, not {type(params).__name__}")
    par = params.vector(drag)
    for name, value in (("c_coh", c_coh), ("C", C)):
        if not _is_dask(value):
            _check(name, value, 0.0, inclusive=True, allow_nan=np.ndim(value) > 0)

    s, Ga, c_coh, C = _label_inputs(s, Ga, c_coh, C)
    c_coh, C = (_checked_lazily(name, v) for name, v in (("c_coh", c_coh), ("C", C)))
    mu_b = bed_friction(c_coh, C, params.mu_b0)
    lazy = any(_is_dask(v) for v in (s, Ga, mu_b))
    n_out = len(kernels.OUTPUTS) + (len(sensitivity.INPUTS) if sensitivities else 0)
    results = xr.apply_ufunc(
        _solve_block if lazy else solve_arrays,
        s, Ga, mu_b,
        kwargs={"par": par, "xtol": xtol, "sensitivities": bool(sensitivities)},
        output_core_dims=[[] for _ in range(n_out)],
        dask="parallelized",
        output_dtypes=[np.float64] * n_out,
    )
    ds = xr.Dataset({name: da for name, da in zip(kernels.OUTPUTS, results)})
    if sensitivities:
        grads = dict(zip(sensitivity.INPUTS, results[len(kernels.OUTPUTS):]))
        for name, da in sensitivity.public_gradients(grads, mu_b, params.mu_b0, c_coh, C).items():
            ds[sensitivity.variable_name(name)] = da.broadcast_like(ds["theta_rt"]).assign_attrs(
                sensitivity.sensitivity_attrs(name))
    ds["n_roots"] = ds["n_roots"].astype(np.int32)
    ds["mu_b"] = mu_b.broadcast_like(ds["theta_rt"])
    for name, value in (("s", s), ("Ga", Ga), ("c_coh", c_coh), ("C", C)):
        if name not in ds.variables:
            # a dask input on a dimension of its own name stays lazy: no index (which would compute it)
            indexes: dict[str, Any] | None = {} if _is_dask(value) and value.dims == (name,) else None
            ds = ds.assign_coords(xr.Coordinates({name: value}, indexes=indexes))
    for var in list(map(str, ds.variables)):
        if var in kernels.OUTPUTS or var in ("mu_b", "s", "Ga", "c_coh", "C"):
            ds[var].attrs.update(attrs(var))
    Cd, m = drag_coefficients(drag)
    ds.attrs.update({
        "title": "Rebound threshold of nonsuspended sediment transport (Pähtz & Durán 2018, eqs 7a-7f)",
        "drag_law": drag if isinstance(drag, str) else "custom",
        "Cd_inf": Cd,
        "drag_exponent_m": m,
        **{f"param_{k}": v for k, v in asdict(params).items()},
        "xtol": xtol,
        "references": REFERENCES,
        "history": f"computed by sedxr {__version__} rebound_threshold",
    })
    if env is not None:
        ds = env.dimensionalise(ds)
    return ds


def _nonnegative_block(block: npt.NDArray[np.float64], name: str) -> npt.NDArray[np.float64]:
    _check(name, block, 0.0, inclusive=True)
    return block


def _checked_lazily(name: str, value: xr.DataArray) -> xr.DataArray:
    """A dask-backed ``value`` that raises the ValueError of :func:`_check` (>= 0) when computed."""
    if not _is_dask(value):
        return value
    return value.copy(data=value.data.map_blocks(_nonnegative_block, name, dtype=value.dtype))


def _is_dask(value: Values) -> bool:
    data = value.data if isinstance(value, xr.DataArray) else value
    return type(data).__module__.startswith("dask")
