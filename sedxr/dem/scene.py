"""Scenes: the grains, the domain and the physics switched on, plus the standard builders.

A :class:`Scene` owns the complete mutable state of a simulation (grains, contact list
and tangential history, fluid column, counters), so that saving and loading a scene is
an exact checkpoint.  Units are the engine's code units (see :mod:`sedxr.dem.params`).
"""

from __future__ import annotations

import json
import math
import os
import warnings

import numpy as np

from ..io import atomic_path
from ..meta import SedxrWarning
from .kernels import contacts as C
from .kernels import stepper as K
from .kernels.fluid import march_mixing_length, steady_profile, volume_fraction
from .params import Params, _bad

__all__ = ["Scene", "binary_collision", "binary_restitution", "settling_grain", "fluid_column", "log_layer",
           "sediment_bed", "SimulationError", "check_drag_stability", "check_step_restitution",
           "stable_fluid_interval", "layer_room"]

_PARTICLE_ARRAYS = ("x", "z", "vx", "vz", "omega", "d")


# Largest overlap a new Scene accepts, as a fraction of the smaller diameter.  An overlap
# stores k_n delta^2/2 per unit effective mass, released at the first step (0.4 d gave grain
# speeds ~28 sqrt(g~ d)); a settled bed overlaps by its weight over k_n, 0.004 d for 10 layers
# at the default k_n and 0.04 d for 40 layers at k_n = 2000.
INITIAL_OVERLAP_MAX = 0.1


class SimulationError(RuntimeError):
    """A run stopped because the state blew up (overlap beyond the bound or non-finite)."""


# largest grain Reynolds number at which z0 ~ d/30 was verified with the paper's closure
RE_D_VERIFIED = 50.0


class Scene:
    """Grains, domain and physics of one DEM-RANS simulation.

    Parameters
    ----------
    x, z : array_like (N,), [d]
        Grain centres; ``x`` is wrapped into ``[0, length)``.
    d : array_like (N,), [d]
        Grain diameters (fixed).
    vx, vz, omega : array_like (N,), optional
        Velocities [sqrt(g~ d)] and spins about y [sqrt(g~/d)]; zero by default.
    glued : array_like of bool (N,), optional
        Grains glued in place (they feel no force and move not; the fluid feels them).
    length : float, [d]
        Periodic length in x.
    s, Ga, Theta : float
        Density ratio, Galileo number and Shields number (imposed top stress).  ``s`` is
        needed for added mass and any fluid, ``Ga`` for drag, ``Theta`` for the column.
    contacts, gravity, drag, added_mass, fluid, wall : bool
        Physics switched on.  ``drag`` without ``fluid`` is drag in still fluid;
        ``fluid`` (the RANS column) requires ``drag``.
    params : Params, optional
        Contact and numerical parameters (paper defaults).
    column_height : float, [d]
        Top of the fluid column (the imposed-stress boundary).
    sample_height : float, [d]
        Top of the uniform part of the grid (spacing ``params.dz``), which is also the
        sampling grid of the output profiles.  Default: 20 d above the highest grain.
    max_initial_overlap : float, [1]
        Largest overlap of two grains, or of a grain and the wall, accepted, as a fraction
        of the smaller diameter, in ``[0, 1)`` (default ``INITIAL_OVERLAP_MAX`` = 0.1).  An
        overlap is released as kinetic energy at the first step; raise it only on purpose.
    check_step : bool
        Measure a step coarser than the default one for ``params.e`` and refuse it where binary
        collisions miss e (:func:`check_step_restitution`; default True).  False only for a
        scene whose rebounds do not matter, such as the settling of :func:`sediment_bed`.

    Notes
    -----
    The engine's units: length d, density rho_p, acceleration (1 - 1/s) g (paper Section 2
    model, docs/dem_model.md "Units").
    """

    bed_top: float | None = None  # top of the bed, set by sediment_bed (and restored by load)

    def __init__(self, x, z, d, vx=None, vz=None, omega=None, glued=None, *, length,
                 s=math.inf, Ga=math.nan, Theta=0.0, contacts=True, gravity=True, drag=False,
                 added_mass=None, fluid=False, wall=True, params=None, column_height=None,
                 sample_height=None, name="custom", max_initial_overlap=INITIAL_OVERLAP_MAX,
                 check_step=True):
        self.params = params if params is not None else Params()
        if not isinstance(self.params, Params):
            raise TypeError("params must be a sedxr.dem.Params")
        x = np.array(x, dtype=float).ravel()
        n = x.size
        arr = lambda v: np.zeros(n) if v is None else np.array(v, dtype=float).ravel()  # noqa: E731
        z, d, vx, vz, omega = arr(z), arr(d), arr(vx), arr(vz), arr(omega)
        glued = np.zeros(n, bool) if glued is None else np.array(glued, dtype=bool).ravel()
        for nm, a in zip(("z", "d", "vx", "vz", "omega", "glued"), (z, d, vx, vz, omega, glued)):
            if a.size != n:
                raise ValueError(f"particle array {nm} has {a.size} entries, x has {n}")
        for nm, a in zip(_PARTICLE_ARRAYS, (x, z, vx, vz, omega, d)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"particle array {nm} contains non-finite values")
        if n and d.min() <= 0:
            raise _bad("d", float(d.min()), "(0, inf) for every grain")
        if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
            raise _bad("length", length, "(0, inf)")
        if added_mass is None:
            added_mass = bool(drag)
        needs_s = drag or fluid or added_mass
        if needs_s and not (s > 1.0 and not math.isnan(s)):
            raise _bad("s", s, "(1, inf] (s = rho_p/rho_f; buoyancy and drag need s > 1)")
        if drag and not (Ga > 0 and math.isfinite(Ga)):
            raise _bad("Ga", Ga, "(0, inf)")
        if fluid and not drag:
            raise ValueError("fluid=True needs drag=True: the column couples to the grains by drag")
        if not (math.isfinite(Theta) and Theta >= 0):
            raise _bad("Theta", Theta, "[0, inf)")
        self.name = name
        self.length = float(length)
        self.s, self.Ga, self.Theta = float(s), float(Ga), float(Theta)
        self.contacts, self.gravity, self.drag = bool(contacts), bool(gravity), bool(drag)
        self.added_mass, self.fluid, self.wall = bool(added_mass), bool(fluid), bool(wall)
        if contacts and n and self.length < 3.0 * (d.max() + self.params.skin):
            raise _bad("length", length, f"[{3.0 * (d.max() + self.params.skin):.3g}, inf) "
                       "(three contact cells across the periodic domain)")
        if not (0.0 <= max_initial_overlap < 1.0):
            raise _bad("max_initial_overlap", max_initial_overlap, "[0, 1)")
        if wall and n and np.any(z[~glued] < d[~glued] * (0.5 - max_initial_overlap)):
            k = int(np.argmin(np.where(~glued, z / d, np.inf)))
            raise ValueError(f"grain {k} overlaps the bottom wall at z = 0 by {0.5 - z[k] / d[k]:.3g} of its "
                             f"diameter; the valid range of initial overlaps is [0, max_initial_overlap = "
                             f"{max_initial_overlap}]")
        if contacts:
            _check_overlaps(np.mod(x, self.length), z, d, glued, self.length, max_initial_overlap)
        self.x = np.mod(x, self.length)
        self.z, self.d, self.vx, self.vz, self.omega = z, d, vx, vz, omega
        self.glued = glued
        self.vx[glued] = 0.0
        self.vz[glued] = 0.0
        self.omega[glued] = 0.0
        top = float((z + 0.5 * d).max()) if n else 0.0
        if sample_height is None:
            sample_height = top + 20.0
        self.sample_height = float(sample_height)
        if column_height is None:
            column_height = self.sample_height + 50.0
        if column_height < self.sample_height:
            raise _bad("column_height", column_height, f"[sample_height={self.sample_height}, inf)")
        self.column_height = float(column_height)
        self._build_grid()
        self._allocate()
        self._check_stability()
        if check_step and self.contacts and n > 1:
            check_step_restitution(self.params)
        if self.fluid:
            self._check_mixing_closure()
            self.reset_fluid()

    # ---- construction helpers -----------------------------------------------------------
    @property
    def n(self) -> int:
        return self.x.size

    @property
    def mass(self):
        return math.pi * self.d**3 / 6.0

    @property
    def ca(self) -> float:
        """Translational inertia factor 1 + C_m/s (1 without added mass)."""
        return 1.0 + self.params.added_mass / self.s if self.added_mass else 1.0

    @property
    def rho_f(self) -> float:
        return 1.0 / self.s if math.isfinite(self.s) else 0.0

    @property
    def nu(self) -> float:
        return math.sqrt(self.s) / self.Ga if self.drag else 0.0

    @property
    def time(self) -> float:
        return self.ist[K.S_STEP] * self.params.dt

    def _build_grid(self):
        p = self.params
        nu_ = max(int(math.ceil(self.sample_height / p.dz - 1e-9)), 2)
        top = nu_ * p.dz
        faces = []
        h = p.dz
        while top < self.column_height - 1e-9:
            h = h * p.stretch
            top = top + h
            faces.append(top)
        zf = np.concatenate([np.arange(nu_ + 1) * p.dz, np.array(faces)])
        if faces and zf[-1] > self.column_height:
            zf[-1] = self.column_height
            if zf[-1] - zf[-2] < 0.5 * (zf[-2] - zf[-3]):  # no sliver cell at the top
                zf = np.delete(zf, -2)
        self.zf = zf
        self.zc = 0.5 * (zf[1:] + zf[:-1])
        self.n_uniform = nu_

    def _allocate(self):
        n = self.n
        nc = self.zc.size
        self.ax, self.az, self.al = np.zeros(n), np.zeros(n), np.zeros(n)
        self.fdx, self.fdz, self.fdacc = np.zeros(n), np.zeros(n), np.zeros(n)
        self.fx, self.fz, self.tq = np.zeros(n), np.zeros(n), np.zeros(n)
        self.xref, self.zref = self.x.copy(), self.z.copy()
        self.hskin = np.full(n, 0.5 * self.params.skin)  # set at every list build
        self.mobile = (~self.glued).astype(np.int8)
        # every free grain starts awake (sleeping: Params.sleep)
        self.awake = self.mobile.copy()
        self.quiet, self.since = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.qx, self.qz, self.qang = self.x.copy(), self.z.copy(), np.zeros(n)
        self.fd0x, self.fd0z = np.zeros(n), np.zeros(n)
        self.wake = np.zeros(n, np.int32)
        self.pstart = np.zeros(n + 1, np.int64)
        self._set_pair_capacity(8 * n + 16)
        self.wxi, self.wfn, self.wft = np.zeros(n), np.zeros(n), np.zeros(n)
        self.u, self.lf = np.zeros(nc), np.zeros(nc + 1)
        self.fgrid, self.phig, self.zerog = np.zeros(nc), np.zeros(nc), np.zeros(nc)
        self.gdiag, self.uold = np.zeros(nc), np.zeros(nc)
        self.sa, self.sb, self.sc, self.sr = (np.zeros(nc) for _ in range(4))
        self.ist = np.zeros(K.N_IST, np.int64)
        self.ist[K.S_REBUILD] = 1
        self.ist[K.S_NAWAKE] = int(self.mobile.sum())
        self.err = np.zeros(K.N_ERR)
        self.bud = np.zeros(K.N_BUD)
        self._refresh_constants()

    def _set_pair_capacity(self, cap, keep=0):
        old = getattr(self, "pi", None)
        new = [np.zeros(cap, np.int32), np.zeros(cap, np.int32), np.zeros((C.N_H, cap))]
        if old is not None and keep:
            new[0][:keep], new[1][:keep], new[2][:, :keep] = self.pi[:keep], self.pj[:keep], self.phist[:, :keep]
        self.pi, self.pj, self.phist = new
        # active list, per-grain index and rebuild scratch: valid after the next list build
        self.alist, self.inact = np.zeros(cap, np.int32), np.zeros(cap, np.int8)
        self.padj = np.zeros(2 * cap, np.int32)
        self.npi, self.npj, self.nphist = np.zeros(cap, np.int32), np.zeros(cap, np.int32), np.zeros((C.N_H, cap))

    # per-pair history rows (views): tangential spring and the force of the last evaluation
    pxi = property(lambda self: self.phist[C.H_XI])
    pfn = property(lambda self: self.phist[C.H_FN])
    pft = property(lambda self: self.phist[C.H_FT])

    def _kernel_state(self):
        """The state as the stepping kernel's named tuples (views of the scene's arrays)."""
        g = K.Grains(self.x, self.z, self.vx, self.vz, self.omega, self.ax, self.az, self.al, self.d,
                     self.minv, self.iinv, self.mobile, self.xref, self.zref, self.fdx, self.fdz,
                     self.fdacc, self.fx, self.fz, self.tq, self.hskin, self.awake, self.quiet, self.qx, self.qz,
                     self.qang, self.since, self.fd0x, self.fd0z, self.wake)
        pr = K.Pairs(self.pi, self.pj, self.phist, self.alist, self.inact, self.pstart, self.padj,
                     self.npi, self.npj, self.nphist)
        col = K.Column(self.zc, self.zf, self.u, self.lf, self.fgrid, self.phig, self.sa, self.sb,
                       self.sc, self.sr, self.zerog, self.gdiag, self.uold)
        ctl = K.Control(self.prm, self.flg, self.ist, self.err, self.bud)
        return g, pr, K.Wall(self.wxi, self.wfn, self.wft), col, ctl

    def _refresh_constants(self):
        """Inverse inertias and the packed parameter arrays of the kernels."""
        p = self.params
        m = self.mass
        mob = ~self.glued
        self.minv = np.where(mob, 1.0 / (m * self.ca), 0.0) if self.n else np.zeros(0)
        self.iinv = np.where(mob, 10.0 / (m * self.d**2), 0.0) if self.n else np.zeros(0)
        prm = np.zeros(K.N_PRM)
        prm[K.P_DT], prm[K.P_KN], prm[K.P_GN] = p.dt, p.kn, p.gamma_n
        prm[K.P_KT], prm[K.P_GT], prm[K.P_MU] = p.kt, p.gamma_t_eff, p.mu_c
        prm[K.P_SKIN], prm[K.P_L], prm[K.P_ZWALL] = p.skin, self.length, 0.0
        prm[K.P_RHOF], prm[K.P_NU], prm[K.P_THETA] = self.rho_f, self.nu, self.Theta
        prm[K.P_KAPPA], prm[K.P_RC], prm[K.P_MAXOV] = p.kappa, p.R_c, p.max_overlap
        prm[K.P_GRAV], prm[K.P_CA], prm[K.P_DZ] = (1.0 if self.gravity else 0.0), self.ca, p.dz
        prm[K.P_PHIM] = p.mixing_phi_max
        prm[K.P_DSLEEP], prm[K.P_WAKEF] = p.sleep_distance, p.wake_force
        prm[K.P_ABSH], prm[K.P_ABSC] = p.absorb_height, p.absorb_rate
        flg = np.zeros(K.N_FLG, np.int64)
        flg[K.F_CONTACTS] = int(self.contacts and self.n > 1)
        flg[K.F_GRAVITY] = int(self.gravity)
        flg[K.F_DRAG] = int(self.drag)
        flg[K.F_FLUID] = int(self.fluid)
        flg[K.F_WALL] = int(self.wall)
        flg[K.F_SPRING] = int(p.tangential == "spring")
        flg[K.F_ELASTIC] = int(p.friction_limit == "elastic")
        flg[K.F_NC] = p.fluid_interval
        flg[K.F_WEIGHT] = int(p.force_weighting == "fluid_fraction")
        flg[K.F_IMPLICIT] = int(p.drag_coupling == "implicit")
        flg[K.F_NU] = self.n_uniform
        flg[K.F_SLEEP] = int(p.sleep and self.contacts)
        if not flg[K.F_SLEEP] and hasattr(self, "awake"):
            self._wake_all()
        flg[K.F_NQUIET] = max(int(math.ceil(p.sleep_time / p.dt)), 1)
        self.prm, self.flg = prm, flg

    def _wake_all(self):
        """Wake every sleeping grain (sleeping switched off); its drag while asleep in this
        fluid interval is accounted as the kernel does when a grain wakes."""
        asleep = (self.awake == 0) & self.mobile.astype(bool)
        if asleep.any():
            self.fdacc[asleep] += self.fdx[asleep] * (self.ist[K.S_SUBSTEP] - self.since[asleep])
            self.awake[asleep] = 1
            self.quiet[asleep] = 0
            self.ist[K.S_NAWAKE] = int(self.mobile.sum())
            self.ist[K.S_REBUILD] = 1  # the active list then holds every pair again

    def _check_mixing_closure(self):
        """Warn where the paper's mixing length is outside its verified range over a bed."""
        re_d = self.Ga * math.sqrt(self.Theta)
        if self.n and self.params.mixing_phi_max == 0.0 and re_d > RE_D_VERIFIED:
            warnings.warn(
                f"grain Reynolds number Re_d = Ga sqrt(Theta) = {re_d:.3g} > {RE_D_VERIFIED:g}: "
                "with the paper's mixing length (mixing_phi_max=0) turbulence penetrates the "
                "bed and z0 exceeds d/30 by 4x at Re_d = 100 and 10x at 200; "
                "Params(mixing_phi_max=0.6) keeps the rough-bed law of the wall "
                "(docs/dem.md)", SedxrWarning, stacklevel=3)

    def _check_stability(self):
        if self.drag and self.n:
            check_drag_stability(self.params, self.s, self.Ga, self.Theta, float(self.d.min()),
                                  self.ca, self.fluid)

    # ---- fluid ----------------------------------------------------------------------------
    def reset_fluid(self, relax=True, tol=1e-9, max_iter=20000):
        """Start the column from the steady particle-free profile, relaxed with the grains at rest.

        The particle-free steady profile (:func:`.kernels.fluid.steady_profile`) is
        interpolated to the cell centres; with grains present it is then relaxed to the
        steady state with the current grain velocities (:func:`.kernels.stepper.relax_fluid`).
        """
        uf = np.zeros(self.zf.size)
        lf = np.zeros(self.zf.size)
        steady_profile(self.zf, self.nu, self.params.kappa, self.params.R_c,
                       self.Theta / self.rho_f, uf, lf)
        self.u[:] = np.interp(self.zc, self.zf, uf)
        phi = self.volume_fraction() if self.n else np.zeros(self.zc.size)
        march_mixing_length(self.u, self.zf, self.nu, self.params.kappa, self.params.R_c, phi,
                            self.params.mixing_phi_max, self.lf)
        if relax and self.n:
            self.relax_fluid(tol=tol, max_iter=max_iter)
        self.fdacc[:] = 0.0
        self.ist[K.S_SUBSTEP] = 0

    def scale_fluid(self, factor: float) -> None:
        """Multiply the fluid velocity by ``factor`` (the grains keep their state).

        With ``factor = sqrt(Θ_new/Θ_old)`` after :meth:`set_theta`, the turbulent stress of the
        mixing-length closure, ``rho_f l^2 (du/dz)^2``, scales by ``Θ_new/Θ_old`` where the
        mixing length ``l`` is fully turbulent (``u l >> R_c nu``, :func:`.kernels.fluid.
        march_mixing_length`): where the column carried the old stress it carries the new one,
        as a stage start of the cessation protocol needs.  The viscous stress, and ``l`` in the
        damped layer at the wall, scale differently; the grains adjust their slip in the run.
        """
        if not (math.isfinite(factor) and factor > 0):
            raise _bad("factor", factor, "(0, inf)")
        self.u *= float(factor)

    def relax_fluid(self, *, tol=1e-9, max_iter=20000) -> int:
        """Pseudo-time march of the column to its steady state with the grains frozen.

        Uses the same implicit update as the coupled run (:func:`.kernels.stepper.relax_fluid`,
        whose cells with grains step by at most 1).  The grain-free column, whose slow part is
        the diffusion over its height (time ~ H/(kappa u*)), first steps by 100 then 1000;
        where that does not converge (a rough bed at Re_d >~ 1000) the march restarts with
        steps growing from 1.  A larger step only accelerates: when it oscillates, the state
        converged with the previous step is kept.  Returns the number of iterations; raises
        if no step converged in ``max_iter`` iterations.
        """
        start = self.u.copy(), self.lf.copy()
        total = 0
        for schedule in ((100.0, 1000.0), (1.0, 10.0, 100.0, 1000.0)):
            self.u[:], self.lf[:] = start
            converged = False
            for dtf in schedule:
                saved = self.u.copy(), self.lf.copy()
                its = K.relax_fluid(max_iter, dtf, tol, self.z, self.vx, self.vz, self.d, self.zc,
                                    self.zf, self.u, self.lf, self.fgrid, self.phig, self.sa, self.sb,
                                    self.sc, self.sr, self.n_uniform, self.params.dz, self.length,
                                    self.prm)
                total += its
                if its < max_iter:
                    converged = True
                    continue
                if converged or not np.all(np.isfinite(self.u)):
                    self.u[:], self.lf[:] = saved
                if converged:
                    break
            if converged:
                break
        self.phig[:] = 0.0
        if not converged:
            raise SimulationError(f"the fluid column did not reach steady state in {max_iter} "
                                  f"iterations (tol={tol})")
        return int(total)

    def volume_fraction(self):
        """Solid volume fraction phi on the fluid grid (all grains, glued included)."""
        out = np.zeros(self.zc.size)
        volume_fraction(self.z, self.d, self.zf, self.n_uniform, self.params.dz, self.length, out)
        return out

    def set_theta(self, Theta):
        """Change the imposed top stress (cessation protocol); the state is kept."""
        if not (math.isfinite(Theta) and Theta >= 0):
            raise _bad("Theta", Theta, "[0, inf)")
        self.Theta = float(Theta)
        self._refresh_constants()
        self._check_stability()

    # ---- stepping -------------------------------------------------------------------------
    def step(self, nsteps: int = 1):
        """Advance ``nsteps`` time steps (raises :class:`SimulationError` on blow-up)."""
        while True:
            code = K.advance(int(nsteps), *self._kernel_state())
            if code == K.ERR_OVERFLOW:
                start = self.ist[K.S_STEP]
                self._set_pair_capacity(2 * self.pi.size, keep=int(self.ist[K.S_NPAIRS]))
                nsteps = int(nsteps) - (self.ist[K.S_STEP] - start)
                continue
            break
        if code != K.OK:
            self._raise_blowup(code)

    def _raise_blowup(self, code):
        step, i, j = int(self.err[K.E_STEP]), int(self.err[K.E_PART]), int(self.err[K.E_OTHER])
        val = self.err[K.E_VALUE]
        p = self.params
        self.failed = True
        if code == K.ERR_OVERLAP:
            who = f"grains {i} and {j}" if j >= 0 else f"grain {i} and the bottom wall"
            raise SimulationError(
                f"blow-up at step {step} (t = {step * p.dt:.6g}): overlap of {who} is {val:.3g} of the "
                f"smaller diameter (bound max_overlap={p.max_overlap}). Likely cause: the impact is too "
                f"fast for kn={p.kn} (raise kn) or dt={p.dt:.3g} (dt_fraction={p.dt_fraction}) is too "
                "large for kn; reduce dt_fraction.")
        if code == K.ERR_SPEED:
            raise SimulationError(
                f"blow-up at step {step} (t = {step * p.dt:.6g}): grain {i} moves at speed {val:.3g}, "
                f"more than max_overlap={p.max_overlap} diameters per step (dt={p.dt:.3g}), so it could "
                f"pass through a neighbour. Likely cause: kn={p.kn} too soft (dt = t_c/{p.t_c / p.dt:.0f} "
                "grows with 1/sqrt(kn)) for such speeds; raise kn or reduce dt_fraction.")
        raise SimulationError(
            f"blow-up at step {step} (t = {step * p.dt:.6g}): grain {i} has a non-finite state. Likely "
            f"cause: dt={p.dt:.3g} (dt_fraction={p.dt_fraction}) too large for kn={p.kn} or for the drag; "
            "reduce dt_fraction or fluid_interval.")

    # ---- copies and checkpoints -----------------------------------------------------------
    _STATE = ("x", "z", "vx", "vz", "omega", "d", "glued", "ax", "az", "al", "fdx", "fdz", "fdacc",
              "xref", "zref", "hskin", "awake", "quiet", "qx", "qz", "qang", "since", "fd0x", "fd0z", "pstart",
              "pi", "pj", "phist", "alist", "inact", "padj", "wxi", "wfn", "wft", "u", "lf",
              "ist", "bud")

    def _meta(self):
        return dict(name=self.name, length=self.length, s=self.s, Ga=self.Ga, Theta=self.Theta,
                    contacts=self.contacts, gravity=self.gravity, drag=self.drag,
                    added_mass=self.added_mass, fluid=self.fluid, wall=self.wall,
                    column_height=self.column_height, sample_height=self.sample_height,
                    params=self.params.to_dict(), bed_top=getattr(self, "bed_top", None))

    def save(self, path):
        """Write the complete state to ``path`` (NumPy ``.npz``), atomically."""
        path = os.fspath(path)
        arrays = {k: getattr(self, k) for k in self._STATE}
        arrays["meta"] = np.array(json.dumps(self._meta()))
        with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    @classmethod
    def load(cls, path) -> Scene:
        """Read a scene written by :meth:`save`; stepping it continues bit for bit."""
        with np.load(os.fspath(path), allow_pickle=False) as f:
            # files from before per-grain skins (sedxr <= 0.1.0) lack hskin: their list was
            # built with the uniform skin, which is hskin = skin/2, the default
            missing = set(cls._STATE) - set(f.files) - {"hskin"}
            if missing or "meta" not in f.files:
                raise ValueError(f"{os.fspath(path)} is not a Scene file written by Scene.save: it lacks "
                                 f"{sorted(missing | ({'meta'} - set(f.files)))}")
            meta = json.loads(str(f["meta"]))
            arrays = {k: f[k].copy() for k in cls._STATE if k in f.files}
        return cls._from_state(meta, arrays)

    @classmethod
    def _from_state(cls, meta, arrays):
        meta = dict(meta)
        params = Params.from_dict(meta.pop("params"))
        bed_top = meta.pop("bed_top", None)
        name = meta.pop("name")
        # restore verbatim: no validation of the (already running) state, no fluid reset
        scene = cls.__new__(cls)
        scene.params = params
        scene.name = name
        for k, v in meta.items():
            setattr(scene, k, v)
        for k in ("x", "z", "vx", "vz", "omega", "d"):
            setattr(scene, k, arrays[k].astype(float))
        scene.glued = arrays["glued"].astype(bool)
        scene._build_grid()
        scene._allocate()
        cap = arrays["pi"].size
        scene._set_pair_capacity(cap)
        for k in arrays:
            getattr(scene, k)[...] = arrays[k]
        if bed_top is not None:
            scene.bed_top = bed_top
        return scene

    def copy(self) -> Scene:
        """Independent copy of the complete state."""
        return self._from_state(self._meta(), {k: getattr(self, k).copy() for k in self._STATE})

    def state_equal(self, other) -> bool:
        """True when every state array of ``other`` is bitwise equal to this one's."""
        return all(np.array_equal(getattr(self, k), getattr(other, k)) for k in self._STATE)

    def _repr_html_(self) -> str:
        from ..jupyter import html_table

        on = [k for k in ("contacts", "gravity", "drag", "added_mass", "fluid", "wall") if getattr(self, k)]
        p = self.params
        rows = [("grains", f"{self.n} ({int(self.glued.sum())} glued, {int((self.awake == 1).sum())} awake)"),
                ("length [d]", f"{self.length:g}"), ("s, Ga, Theta", f"{self.s:g}, {self.Ga:g}, {self.Theta:g}"),
                ("physics", ", ".join(on)), ("time [sqrt(d/g~)]", f"{self.time:.6g}"),
                ("dt, t_c [sqrt(d/g~)]", f"{p.dt:.4g}, {p.t_c:.4g}"),
                ("e, mu_c, kn", f"{p.e:g}, {p.mu_c:g}, {p.kn:g}"), ("sleeping grains", "on" if p.sleep else "off")]
        return html_table(f"sedxr.dem.Scene {self.name!r}", rows)

    def __repr__(self):
        on = [k for k in ("contacts", "gravity", "drag", "added_mass", "fluid", "wall") if getattr(self, k)]
        return (f"<sedxr.dem.Scene {self.name!r}: {self.n} grains ({int(self.glued.sum())} glued), "
                f"length {self.length:g} d, s={self.s:g}, Ga={self.Ga:g}, Theta={self.Theta:g}, "
                f"physics: {', '.join(on)}; t={self.time:.4g}>")


def _check_overlaps(x, z, d, glued, length, max_overlap):
    """Refuse grains overlapping by more than ``max_overlap`` of the smaller diameter
    (coincident grains included: they divided by zero)."""
    from scipy.spatial import cKDTree

    free = ~glued
    if x.size < 2 or not free.any():
        return
    height = 2.0 * (float(z.max() - z.min()) + float(d.max())) + 1.0  # z is not periodic: a box that never wraps
    tree = cKDTree(np.column_stack([x, z - z.min()]), boxsize=[length, height])
    pairs = tree.query_pairs(float(d.max()), output_type="ndarray")
    if not pairs.size:
        return
    i, j = pairs[:, 0], pairs[:, 1]
    dx = np.abs(x[i] - x[j])
    dx = np.minimum(dx, length - dx)
    dist = np.hypot(dx, z[i] - z[j])
    overlap = (0.5 * (d[i] + d[j]) - dist) / np.minimum(d[i], d[j])
    bad = (overlap > max_overlap) & (free[i] | free[j])
    if bad.any():
        k = int(np.argmax(np.where(bad, overlap, -np.inf)))
        raise ValueError(f"grains {i[k]} and {j[k]} overlap by {overlap[k]:.3g} of the smaller diameter; the "
                         f"valid range of initial overlaps is [0, max_initial_overlap = {max_overlap}] "
                         "(coincident: 1)")


def _drag_rates(s, Ga, Theta, dmin, ca):
    """Linearised drag rates of a grain (per its inertia) and of the fluid (per unit mass)."""
    nu = math.sqrt(s) / Ga
    w = 30.0 * math.sqrt(s * Theta) + 10.0
    cdw = (math.sqrt(24.0 * nu / dmin) + math.sqrt(0.5 * w)) ** 2
    return 1.5 * 0.75 * cdw / (s * ca * dmin), 0.65 * 1.5 * 0.75 * cdw / dmin


def check_drag_stability(p, s, Ga, Theta, dmin, ca, fluid):
    """Refuse explicit drag that would be unstable for dt (grains) or dt_f (fluid).

    Linearised drag rates: ``d(C_d|w| w)/dw <= 1.5 C_d|w|``; per grain divided by its
    inertia ``m c_a``, per unit fluid mass times ``phi/V_p`` with phi <= 0.65.  The relative
    speed is bounded by 30 u* + 10 (far above any grain-fluid slip in a run).  With
    ``drag_coupling="implicit"`` the fluid update is stable at any interval: only the grains'
    drag is checked.
    """
    rate_p, rate_f = _drag_rates(s, Ga, Theta, dmin, ca)
    if rate_p * p.dt > 0.5:
        raise _bad("dt_fraction", p.dt_fraction,
                   f"(0, {0.5 / (rate_p * p.t_c):.3g}] for s={s}, Ga={Ga}: "
                   "explicit drag on the grains is unstable for larger dt")
    if fluid and p.drag_coupling == "explicit" and rate_f * p.fluid_interval * p.dt > 1.0:
        if rate_f * p.dt > 1.0:  # even an update every step
            raise _bad("dt_fraction", p.dt_fraction,
                       f"(0, {1.0 / (rate_f * p.t_c):.3g}] for s={s}, Ga={Ga}: the fluid update with "
                       "explicit drag is unstable for larger dt even at every step")
        raise _bad("fluid_interval", p.fluid_interval,
                   f"[1, {int(1.0 / (rate_f * p.dt))}] for s={s}, Ga={Ga}: the fluid update with "
                   "explicit drag is unstable for longer intervals")


RESTITUTION_TOLERANCE = (0.01, 0.002)  # |e_step - e| <= max(1 % of e, 0.002) (issue 10)
STEP_PHASES = (0.0, 0.2, 0.4, 0.6, 0.8)  # where in its step a contact begins
_STEP_RESTITUTION: dict[tuple, float] = {}  # worst e of a step, per (e, kn, dt_fraction, damping_step)


def binary_restitution(params=None, d1=1.0, d2=1.0, *, normal_speed=1.0, phase=0.0, max_steps=100000) -> float:
    """Normal restitution of a head-on collision of two free grains through the engine's own step.

    The grains (:func:`binary_collision`) touch ``phase`` of a step after a gap of 0.02 d
    (the discrete error depends on where in its step a contact begins); the result is the
    ratio of the normal relative speeds after and before the contact.  With the linear
    spring-dashpot per unit effective mass it does not depend on the speed or the sizes,
    up to round-off.

    Parameters
    ----------
    params : Params, optional
        The contact law and the step to measure (default ``Params()``); any step, also one
        that a Scene would refuse (:func:`check_step_restitution` uses this to decide).
    d1, d2 : float, [d]
        Diameters of the two grains (default 1).
    normal_speed : float, [sqrt(g~ d)]
        Closing speed, > 0 (default 1).
    phase : float, [1]
        Where in its step the contact begins, in [0, 1) (default 0).
    max_steps : int
        Steps after which a collision that has not ended raises ``RuntimeError``.

    Returns
    -------
    float
        The measured restitution, to be compared with ``params.e``.

    Examples
    --------
    >>> from sedxr import dem
    >>> e = dem.binary_restitution(dem.Params(e=0.5))     # the default step: within 1 % of 0.5
    >>> abs(e - 0.5) < 0.005
    True
    """
    if not (isinstance(phase, (int, float)) and 0.0 <= phase < 1.0):
        raise _bad("phase", phase, "[0, 1) (the fraction of a step at which the contact begins)")
    p = params if params is not None else Params()
    # built at the default step, then given p: a Scene refuses a coarse step that misses e,
    # and this is what measures it (check_step_restitution)
    sc = binary_collision(d1, d2, normal_speed, gap=(0.02 + phase * p.dt) * normal_speed,
                          params=Params(e=p.e, kn=p.kn))
    sc.params = p
    sc._refresh_constants()
    rs = 0.5 * (d1 + d2)
    v0 = sc.vx[0] - sc.vx[1]
    touched = False
    for _ in range(max_steps):
        sc.step(1)
        if rs - math.hypot(sc.x[1] - sc.x[0], sc.z[1] - sc.z[0]) > 0.0:
            touched = True
        elif touched:
            return float(-(sc.vx[0] - sc.vx[1]) / v0)
    raise RuntimeError(f"the grains did not separate within {max_steps} steps")


def check_step_restitution(params):
    """Refuse a time step coarser than the default at which binary collisions miss e.

    At the default step (``Params(e=, kn=).dt``) e comes out within max(1 % of e, 0.002)
    for every e in [0.01, 1] (tests/dem/test_contacts.py).  A coarser step (a larger
    ``dt_fraction`` or ``damping_step``) is measured once per process: head-on collisions
    of equal and of 0.8/1.2 d grains, the contact beginning at five phases of a step
    (:func:`binary_restitution`); the worst must stay within that tolerance (at t_c/15:
    e = 0.9 is 0.5 % off, e = 0.5 2 %, refused).
    """
    default = Params(e=params.e, kn=params.kn)
    if params.dt <= default.dt * (1.0 + 1e-12):
        return
    key = (params.e, params.kn, params.dt_fraction, params.damping_step)
    if key not in _STEP_RESTITUTION:
        got = [binary_restitution(params, d1, d2, phase=phase)
               for d1, d2 in ((1.0, 1.0), (0.8, 1.2)) for phase in STEP_PHASES]
        _STEP_RESTITUTION[key] = max(got, key=lambda g: abs(g - params.e))
    worst = _STEP_RESTITUTION[key]
    rel, floor = RESTITUTION_TOLERANCE
    tol = max(rel * params.e, floor)
    if abs(worst - params.e) > tol:
        raise _bad("dt_fraction", params.dt_fraction,
                   f"(0, {default.dt_fraction:g}] for e={params.e:g} (the default step), or any step at which "
                   f"e comes out right: at dt = {params.dt:.4g} = t_c/{params.t_c / params.dt:.3g} two grains "
                   f"rebound with e = {worst:.4g}, off by more than max(1 % of e, 0.002) = {tol:.3g}")


def stable_fluid_interval(p, s, Ga, Theta, at_most=10):
    """The largest fluid update interval ``N_c <= at_most`` that :func:`check_drag_stability`
    accepts for a bed of the diameters of :func:`sediment_bed` (0.8-1.2 d) up to ``Theta``
    (``at_most`` with ``drag_coupling="implicit"``, which is stable at any interval).

    Parameters
    ----------
    p : Params
        The engine parameters (their ``dt``; ``fluid_interval`` is ignored).
    s, Ga : float
        Density ratio and Galileo number.
    Theta : float
        The largest Shields number the run will see.
    at_most : int
        Upper bound (the default 10 is ``Params``' default interval).

    Returns
    -------
    int

    Raises
    ------
    ValueError
        If even ``N_c = 1`` is unstable, or the grains' drag is unstable for ``dt``
        (reduce ``dt_fraction``), naming the parameter and its valid range.

    Examples
    --------
    >>> from sedxr import dem
    >>> stable_fluid_interval(dem.Params(), 2.65, 0.5, 0.35)
    6
    """
    ca = 1.0 + p.added_mass / s
    _, rate_f = _drag_rates(s, Ga, Theta, 0.8, ca)
    n = int(at_most) if p.drag_coupling == "implicit" else max(min(int(1.0 / (rate_f * p.dt)), int(at_most)), 1)
    check_drag_stability(p.replace(fluid_interval=n), s, Ga, Theta, 0.8, ca, True)
    return n


# ---- builders ------------------------------------------------------------------------------

def binary_collision(d1=1.0, d2=1.0, normal_speed=1.0, tangential_speed=0.0, *, spin1=0.0,
                     spin2=0.0, gap=0.02, params=None) -> Scene:
    """Two free grains approaching each other: contacts only (no gravity, fluid or wall).

    The grains (diameters ``d1`` left, ``d2`` right) would touch with a horizontal line of
    centres after travelling the ``gap``; their relative velocity has the normal component
    ``normal_speed`` (closing) and the tangential component ``tangential_speed`` (along z),
    split so that the centre of mass is at rest.

    Parameters
    ----------
    d1, d2 : float, [d]
        Diameters of the left and the right grain, > 0 (default 1).
    normal_speed : float, [sqrt(g~ d)]
        Closing speed along the line of centres (x), > 0 (default 1).
    tangential_speed : float, [sqrt(g~ d)]
        Relative velocity of the right grain with respect to the left one along z
        (default 0; either sign).
    spin1, spin2 : float, [sqrt(g~/d)]
        Initial spins of the left and the right grain about y (default 0).
    gap : float, [d]
        Distance the grains close before they touch (default 0.02): their centres start
        ``0.5 (d1 + d2) + gap`` apart in x and touch at the time ``gap/normal_speed``.
    params : Params, optional
        Contact and numerical parameters (default ``Params()``, the paper's).

    Returns
    -------
    Scene
        Named ``"binary_collision"``; periodic length ``4 (d1 + d2) + 10``, the contact at
        height 10 d.
    """
    for name, value in (("d1", d1), ("d2", d2), ("normal_speed", normal_speed)):
        if not (math.isfinite(value) and value > 0):
            raise _bad(name, value, "(0, inf)")
    m1, m2 = d1**3, d2**3
    f1, f2 = m2 / (m1 + m2), m1 / (m1 + m2)
    L = 4.0 * (d1 + d2) + 10.0
    vx = np.array([normal_speed * f1, -normal_speed * f2])
    vz = np.array([-tangential_speed * f1, tangential_speed * f2])
    t0 = gap / normal_speed
    x = np.array([0.5 * L - 0.25 * (d1 + d2), 0.5 * L + 0.25 * (d1 + d2)]) - vx * t0
    z = np.array([10.0, 10.0]) - vz * t0
    return Scene(x, z, [d1, d2], vx, vz, [spin1, spin2], length=L,
                 contacts=True, gravity=False, drag=False, added_mass=False, fluid=False,
                 wall=False, params=params, sample_height=20.0, column_height=20.0,
                 name="binary_collision")


def settling_grain(s, Ga, *, d=1.0, height=50.0, params=None, added_mass=True) -> Scene:
    """One grain released from rest in still fluid: gravity, buoyancy, drag, added mass.

    No contact search, no fluid column, no wall (the grain starts ``height`` above z = 0).

    Parameters
    ----------
    s : float, [1]
        Density ratio ρ_p/ρ_f in (1, inf] (buoyancy and drag need s > 1).
    Ga : float, [1]
        Galileo number sqrt((s-1) g d³)/ν of the length unit d, finite and > 0.
    d : float, [d]
        Diameter of the grain (default 1).
    height : float, [d]
        Initial height of its centre (default 50); it falls freely below z = 0.
    params : Params, optional
        Contact and numerical parameters (default ``Params()``, the paper's).
    added_mass : bool
        Include the added mass of the surrounding fluid (default True).

    Returns
    -------
    Scene
        Named ``"settling_grain"``, the grain at rest; its terminal speed is
        :func:`~sedxr.dem.terminal_velocity`.
    """
    # the sampling grid only needs to exist: profiles of one falling grain mean little
    return Scene([0.0], [height], [d], length=10.0, s=s, Ga=Ga, contacts=False, gravity=True,
                 drag=True, added_mass=added_mass, fluid=False, wall=False, params=params,
                 sample_height=10.0, column_height=10.0, name="settling_grain")


def _draw_diameters(rng, lo, hi, distribution, size=None):
    """Diameters uniform in [lo, hi], or each lo or hi with equal probability ("bidisperse")."""
    if distribution == "bidisperse":
        return rng.choice(np.array([lo, hi]), size)
    return rng.uniform(lo, hi, size)


def _glued_layer(length, rng, lo=0.8, hi=1.2, distribution="uniform"):
    """One row of grains resting on the wall, diameters drawn as :func:`_draw_diameters`.

    Grains are drawn while they fit in ``length``; the remaining gap is shared equally
    between neighbours, so the periodic row has no overlaps.
    """
    ds = [_draw_diameters(rng, lo, hi, distribution)]
    while True:
        nxt = _draw_diameters(rng, lo, hi, distribution)
        if sum(ds) + nxt > length:
            break
        ds.append(nxt)
    ds = np.array(ds)
    gap = (length - ds.sum()) / ds.size
    centres = 0.5 * ds[0] + np.concatenate([[0.0], np.cumsum(0.5 * (ds[:-1] + ds[1:]) + gap)])
    return centres, 0.5 * ds, ds


def fluid_column(s, Ga, Theta, *, height=100.0, rough=False, length=20.0, seed=0,
                 params=None) -> Scene:
    """The fluid column alone: over a smooth wall, or over one glued row of grains (``rough``).

    No free grains, so no contact search and no grain integration.  The column starts from
    the steady particle-free profile; over a rough bed it is relaxed to steady state.

    Parameters
    ----------
    s : float, [1]
        Density ratio ρ_p/ρ_f in (1, inf] (``rho_f = 1/s`` in code units).
    Ga : float, [1]
        Galileo number sqrt((s-1) g d³)/ν, finite and > 0 (it sets the viscosity).
    Theta : float, [1]
        Shields number of the shear stress imposed at the top of the column, >= 0.
    height : float, [d]
        Height of the column, its imposed-stress top (default 100).  The sampled profiles
        cover the lowest ``min(10, height)`` d.
    rough : bool
        False (default): a smooth wall at z = 0; True: one row of glued grains on the wall,
        diameters uniform in [0.8, 1.2] d, spaced evenly over ``length``.
    length : float, [d]
        Periodic length in x (default 20).
    seed : int
        Seed of the generator that draws the glued grains' diameters (used only with
        ``rough``; default 0).
    params : Params, optional
        Contact and numerical parameters (default ``Params()``, the paper's).

    Returns
    -------
    Scene
        Named ``"fluid_column"``.
    """
    if rough:
        x, z, d = _glued_layer(length, np.random.default_rng(seed))
        glued = np.ones(x.size, bool)
    else:
        x = z = d = np.zeros(0)
        glued = np.zeros(0, bool)
    return Scene(x, z, d, glued=glued, length=length, s=s, Ga=Ga, Theta=Theta, contacts=False,
                 gravity=False, drag=True, added_mass=False, fluid=True, wall=True, params=params,
                 sample_height=min(10.0, height), column_height=height, name="fluid_column")


def log_layer(scene, z_lo, z_hi, kappa=0.4):
    """Fit the log layer of a scene's fluid column between ``z_lo`` and ``z_hi`` [d].

    The zero plane z_d from the mixing length, l = slope (z - z_d) (a straight-line fit), and
    the roughness length from u = (u*/κ) ln((z - z_d)/z0) at every cell, u* = sqrt(s Θ) (code
    units): over a static or particle-free bed the fluid carries Θ above the grains.

    Parameters
    ----------
    scene : Scene
        A scene with a fluid column (``fluid=True``) and Θ > 0, its column relaxed.
    z_lo, z_hi : float, [d]
        The heights between which the log layer is fitted.
    kappa : float
        von Karman constant of the roughness length (0.4).

    Returns
    -------
    slope : float
        dl/dz of the fit (κ in a log layer).
    z_d : float, [d]
        Zero plane.
    z0 : ndarray, [d]
        Roughness length at each cell of the range (constant along a log layer).

    Raises
    ------
    ValueError
        A scene without a fluid column or with Θ <= 0, or fewer than 3 fluid cells between
        ``z_lo`` and ``z_hi``.

    Examples
    --------
    >>> col = fluid_column(2.65, 20.0, 1.0, rough=True, height=60.0)
    >>> slope, z_d, z0 = log_layer(col, 10.0, 30.0)
    >>> round(slope, 2), bool(z0.std() < 0.05 * z0.mean())
    (0.4, True)
    """
    if not (scene.fluid and scene.Theta > 0):
        raise ValueError(f"log_layer needs a scene with a fluid column and Theta > 0 (fluid={scene.fluid}, "
                         f"Theta={scene.Theta})")
    m = (scene.zc > z_lo) & (scene.zc < z_hi)
    if int(m.sum()) < 3:
        raise _bad("z_lo, z_hi", (z_lo, z_hi), f"a range holding >= 3 fluid cells (column {scene.zc[0]:.3g}-"
                   f"{scene.zc[-1]:.3g} d)")
    us = math.sqrt(scene.s * scene.Theta)
    lc = 0.5 * (scene.lf[1:] + scene.lf[:-1])
    slope, icpt = np.polyfit(scene.zc[m], lc[m], 1)
    zd = -icpt / slope
    return float(slope), float(zd), (scene.zc[m] - zd) * np.exp(-kappa * scene.u[m] / us)


SALTATION_ROOM_Z = 20.0
"""Sampling grid above the bed for s >= 100, in multiples of the model's layer thickness Z."""
ROOM_MAX = 1000.0
"""Largest default grid above the bed, [d]: 20,000 bins, whose profiles of one sampling window
take 6 MB (every window of a run is kept)."""


def layer_room(s: float, Ga: float) -> float:
    """How far above the bed top :func:`sediment_bed` samples by default, [d].

    The grid must hold the transport layer: eq. (11) and the layer averages Z, V_x, V_z miss
    the grains above it (:func:`sedxr.analysis.grid_top_share`).  Bedload (s < 100, Z <= 1 d):
    20 d.  s >= 100: the larger of 60 d and ``SALTATION_ROOM_Z`` (20) times Z of the model at
    its threshold (eq. (7c), :func:`sedxr.rebound_threshold`, sphere drag).  At s = 2000,
    Ga = 10 (Z = 14 d) the density decays over 30-37 d, 2.4 Z (measured on the paper's 1181 d),
    so 20 Z puts the top 8 decay lengths above the bed (grid_top_share ~ 0); 60 d cut that
    layer (grid_top_share 0.09-0.42, eq. (11) off by 23-87 %, mu_b 17 % low).  At s = 100 the
    60 d held it (Z = 1.6-2.4 d, nothing reached the top).  At most ``ROOM_MAX`` (1000 d; Mars,
    s ~ 1e5, would need 2,800 d): beyond, pass ``sample_height`` and mind the memory of the
    windows; ``transport_layer`` warns where the grid cuts the layer.

    Parameters
    ----------
    s : float
        Density ratio rho_p/rho_f.
    Ga : float
        Galileo number sqrt((s-1) g d^3)/nu.

    Returns
    -------
    float, [d]
        Height of the sampling grid above the bed top.

    Examples
    --------
    >>> layer_room(2.65, 20.0), layer_room(100.0, 20.0), round(layer_room(2000.0, 10.0))
    (20.0, 60.0, 279)
    """
    if s < 100:
        return 20.0
    from ..threshold import rebound_threshold

    z = float(rebound_threshold(s, Ga, drag="sphere").Z)
    return min(max(60.0, SALTATION_ROOM_Z * z), ROOM_MAX) if math.isfinite(z) else 60.0


def sediment_bed(s, Ga, Theta, length=100.0, layers=10, seed=0, *, params=None, fluid=True,
                 sample_height=None, column_height=None, settle_time=40.0, diameters=(0.8, 1.2),
                 distribution="uniform") -> Scene:
    """A settled polydisperse bed under the fluid column (the paper's Section 2 scene).

    Diameters uniform in ``diameters`` (the paper's [0.8, 1.2] d), quasi-2D, periodic in x with ``length``; about
    ``layers`` rows of grains (``round(length)`` grains per row), the bottom row glued to
    the wall.  The free grains are dropped from a loose lattice (positions jittered by the
    seeded generator) and settle under gravity with strong dissipation (e = 0.1, dry) until
    at rest; then velocities are set to zero and, with ``fluid``, the column is relaxed to
    steady state over the static bed at ``Theta``.  Deterministic for a given ``seed``.

    Parameters
    ----------
    s, Ga, Theta : float
        Density ratio, Galileo number, Shields number.
    length : float, [d]
        Periodic length in x (default 100), at least three contact cells of the largest
        grain, ``3 (1.2 + params.skin)``.
    layers : int
        Number of rows including the glued one, >= 2 (default 10; the paper: > 10).
    seed : int
        Seed of the generator that draws the diameters and the jitter of the initial
        lattice (default 0).
    params : Params, optional
        Contact and numerical parameters of the bed (default ``Params()``, the paper's);
        the settling uses them with the restitution coefficient ``e`` set to 0.1.
    fluid : bool
        False gives a dry bed (contacts and gravity only).
    sample_height : float, [d], optional
        Top of the uniform grid; default bed top + :func:`layer_room` (20 d for s < 100; for
        saltation the larger of 60 d and 20 times the model's layer thickness Z: 280 d at
        s = 2000, Ga = 10).
    column_height : float, [d], optional
        Top of the fluid column (the imposed-stress boundary), >= ``sample_height``;
        default ``sample_height + 50`` (as :class:`Scene`).
    settle_time : float, [sqrt(d/g~)]
        Longest duration of the dry settling (default 40), run in chunks of about one time
        unit; it ends earlier, after more than 5 time units, once the mean squared grain
        speed is below 1e-6 g~ d.
    diameters : (float, float), [d]
        Range of the uniform diameter distribution, ``0 < lo <= hi``, mean 1 within 1e-9
        (d is the mean diameter; default the paper's (0.8, 1.2)).  For the polydispersity
        sensitivity of the bed friction; the initial lattice scales with ``hi``.
    distribution : {"uniform", "bidisperse"}
        ``"uniform"`` (default): diameters uniform in ``diameters``.  ``"bidisperse"``: each
        grain ``lo`` or ``hi`` with equal probability, the other reading of the paper's
        "diameters evenly distributed within two sizes (0.8d and 1.2d)"; for the bed-friction
        probe.

    Returns
    -------
    Scene
        Named ``"sediment_bed"``, grains at rest, with ``bed_top`` set (the height where
        the volume fraction falls to half its bulk value).
    """
    if not (isinstance(layers, (int, np.integer)) and layers >= 2):
        raise _bad("layers", layers, "integer >= 2")
    params = params if params is not None else Params()
    try:
        lo, hi = (float(v) for v in diameters)
    except (TypeError, ValueError):
        raise _bad("diameters", diameters, "a pair (lo, hi) of diameters in d") from None
    if not (0.0 < lo <= hi and math.isfinite(hi) and abs(0.5 * (lo + hi) - 1.0) < 1e-9):
        raise _bad("diameters", diameters, "0 < lo <= hi with mean (lo + hi)/2 = 1 (d is the mean diameter)")
    if distribution not in ("uniform", "bidisperse"):
        raise _bad("distribution", distribution, "'uniform' or 'bidisperse'")
    shortest = 3.0 * (hi + params.skin)  # three contact cells of the largest grain (Scene's rule)
    if not (math.isfinite(length) and length >= shortest):
        raise _bad("length", length, f"[{shortest:.3g}, inf) (grain diameters)")
    if not (math.isfinite(Theta) and Theta >= 0):
        raise _bad("Theta", Theta, "[0, inf)")
    if fluid:  # fail before the (slow) settling, not after it
        if not (s > 1.0):
            raise _bad("s", s, "(1, inf] (s = rho_p/rho_f; buoyancy and drag need s > 1)")
        if not (Ga > 0 and math.isfinite(Ga)):
            raise _bad("Ga", Ga, "(0, inf)")
        check_drag_stability(params, s, Ga, Theta, lo, 1.0 + params.added_mass / s, True)
    rng = np.random.default_rng(seed)
    xg, zg, dg = _glued_layer(length, rng, lo, hi, distribution)
    nrow = int(round(length))
    nfree = (layers - 1) * nrow
    pitch = 1.25 * hi / 1.2
    per_row = int(length // pitch)
    rows = int(math.ceil(nfree / per_row))
    xs: list[float] = []
    zs: list[float] = []
    for r in range(rows):
        for c in range(per_row):
            if len(xs) == nfree:
                break
            xs.append((c + 0.5 + 0.5 * (r % 2)) * length / per_row + rng.uniform(-0.05, 0.05))
            zs.append(1.3 * hi / 1.2 + pitch * r + rng.uniform(-0.02, 0.02))
    df = _draw_diameters(rng, lo, hi, distribution, nfree)
    x = np.concatenate([xg, np.array(xs)])
    z = np.concatenate([zg, np.array(zs)])
    d = np.concatenate([dg, df])
    glued = np.concatenate([np.ones(xg.size, bool), np.zeros(nfree, bool)])
    # the first row starts overlapping the glued one (up to 0.43 d): released at once, it
    # scatters the grains, which settle as a random rain.  (From a lattice without overlaps
    # the bed settles ordered, with a smoother top: z0 over it 3.6x smaller, measured with
    # tests/dem/test_fluid.py's hindered-mixing check.)
    settle = Scene(x, z, d, glued=glued, length=length, contacts=True, gravity=True, max_initial_overlap=0.5,
                   drag=False, added_mass=False, fluid=False, wall=True,
                   params=params.replace(e=0.1), sample_height=z.max() + 2.0, column_height=z.max() + 2.0,
                   check_step=False)  # a strongly damped settling: its rebounds do not matter
    # settle: chunks of one time unit until the mean speed is below 1e-3 sqrt(g~ d)
    chunk = max(int(round(1.0 / settle.params.dt)), 1)
    t = 0.0
    while t < settle_time:
        settle.step(chunk)
        t += chunk * settle.params.dt
        v2 = np.mean(settle.vx**2 + settle.vz**2)
        if t > 5.0 and v2 < 1e-6:
            break
    top = float(np.sort(settle.z + 0.5 * settle.d)[-max(nrow // 2, 1)])
    if sample_height is None:
        sample_height = top + layer_room(s, Ga) if fluid else top + 20.0
    bed = Scene(settle.x, settle.z, d, glued=glued, length=length, s=s if fluid else math.inf,
                Ga=Ga if fluid else math.nan, Theta=Theta if fluid else 0.0, contacts=True,
                gravity=True, drag=fluid, added_mass=fluid, fluid=fluid, wall=True, params=params,
                sample_height=sample_height, column_height=column_height,
                name="sediment_bed")
    # keep the settled contact network (tangential springs hold the static packing)
    npairs = int(settle.ist[K.S_NPAIRS])
    if bed.pi.size < npairs:
        bed._set_pair_capacity(settle.pi.size)
    bed.pi[:npairs], bed.pj[:npairs] = settle.pi[:npairs], settle.pj[:npairs]
    bed.pxi[:npairs] = settle.pxi[:npairs]
    bed.ist[K.S_NPAIRS] = npairs
    bed.wxi[:] = settle.wxi
    bed.ist[K.S_REBUILD] = 1  # rebuild with the bed's own skin; history carries over
    bed.bed_top = _bed_top(bed)
    return bed


def _bed_top(scene):
    """Height where the volume fraction falls to half its bulk value (a bed-surface estimate)."""
    phi = scene.volume_fraction()[: scene.n_uniform]
    zc = scene.zc[: scene.n_uniform]
    bulk = np.median(phi[(zc > 1.5) & (phi > 0.2)]) if np.any((zc > 1.5) & (phi > 0.2)) else phi.max()
    above = np.nonzero(phi > 0.5 * bulk)[0]
    return float(zc[above[-1]]) if above.size else 0.0
