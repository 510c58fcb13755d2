"""The MPC's nonlinear program: dynamics, objective, constraints, analytic derivatives.

Decision vector ``z = [a(0..N-1), s1(1..N)?, s2(1..N)?]`` (slack blocks only when a
constraint uses them; the slacks are stored divided by ``MpcParams.slack_unit`` so that
their curvature in the scaled objective is close to that of the accelerations, which
SLSQP's identity-initialised BFGS likes).

* Dynamics (eqdynamcisspd, eqxstate), explicit Euler without the 1/2 a dt^2 term::

      v_k = v_0 + dt * sum_{j<k} a_j,      x_k = x_0 + dt * sum_{j<k} v_j

  so speeds and positions are *linear* in the accelerations: ``v = v0 + Sv a``,
  ``x = x0 + k dt v0 + Sx a`` with constant lower-triangular ``Sv``, ``Sx``.  Between
  steps the speed is constant, so ``d(t0 + tau) = x_k + v_k (tau - k dt)`` exactly;
  beyond the horizon the plan is extrapolated at v_N.
* Objective (eqobjective2), road-load power plus penalties::

      J = sum_{k=0}^{N-1} [ E(P_k) + w1 a_k^2 + w2 (a_k - a_{k-1})^2 ]
          + w3 sum s1^2 + w4 sum s2^2  [+ cm (v0^2 - min(v_N, v_g)^2) / (2 dt)]
          [+ w3 max(0, x_target - d(t_target))^2]
          [+ w_pace sum_{k=1}^{N} max(0, x_p,k - x_k - d_min - h_pace v_k)^2]
          [+ w5 sum s3^2]

  with P_k = c3 v_k^3 + cr v_k + cm a_k v_k the signed road-load power and a_{-1} the
  last applied acceleration.  ``MpcParams.energy_objective`` picks E: "paper" is
  eqobjective2 verbatim, E(P) = P; "traction" is the evaluated energy
  E(P) = eta P + (1 - eta) softplus_s(P), softplus_s(P) = s log(1 + exp(P / s)) ~ max(P, 0),
  i.e. traction counted positive and braking recovering the fraction eta.  The
  bracketed terms are our additions and optional (``terminal_kinetic_energy``,
  ``arrival_target``, ``pace_weight`` and, for a predicted cut-in kept apart from the
  measured leader, its slack s3 of weight w5 = probability * w4; see ``MpcParams``); the
  hinge terms are C1, their gradients are continuous.  v_g is the glide speed of a
  queue-aware arrival still ahead (``SignalConstraints.glide_speed_mps``; v0 otherwise): the
  terminal term credits kinetic energy only up to the speed that reaches the line when
  the queue has cleared, since more would be braked away there (the min is a softplus of
  scale 1 m^2/s^2).  It is divided by
  ``cost_scale`` for the solver.
* Constraints (eqcons), every one linear in z, written ``c(z) >= 0``; regime "free"
  (signal out of range / behind): eqspdbound, eqaccbound (bounds), eqdmax, eqdmin; regime
  "spat": eqspdbound, eqaccbound, eqdmin, eqspdspat, eqdsig.  Plus the hard gap floor
  (``MpcParams.gap_floor_m``).  Without a real leader, eqdmax uses a virtual free-flow
  leader ``d_max`` ahead that speeds up from the ego speed to v0 at the ramp-up rate
  (mobility on a free road); with one, the nearer of the two.  In the "spat" regime the
  mobility slack s1 relaxes eqspdspat instead of the dropped eqdmax, and eqdsig is
  evaluated at t_green / t_red on the plan (extrapolated at v_N beyond the horizon).

``constraints(z)`` evaluates the rows from the simulated states; ``jacobian()`` is the
constant analytic matrix.  The two are built from the same row data in different ways,
which is what the finite-difference tests compare.
"""

from __future__ import annotations

from typing import Dict, List, Optional, Tuple

import numpy as np

from ecolc_model.vehicle import traction_power_w

from .cut_in_entry import entrant_rows
from .mpc_params import MpcParams
from .mpc_types import MpcInput
from .safe_set import (leader_advance_m, leader_stop_distance_m, stopping_distance_curvature,
                       stopping_distance_m, stopping_distance_slope)
from .signal_plan import SignalConstraints, plan_signal

__all__ = ["LinearDynamics", "ConstraintRows", "MpcProblem", "build_problem"]

_GLIDE_SMOOTHING_M2PS2 = 1.0  # softplus scale of the capped terminal credit [m^2/s^2]


class LinearDynamics:
    """Euler kinematics (eqdynamcisspd, eqxstate) as constant matrices."""

    def __init__(self, horizon_steps: int, dt_s: float):
        n = horizon_steps
        self.n, self.dt = n, dt_s
        k = np.arange(n + 1)[:, None]
        j = np.arange(n)[None, :]
        self.Sv = dt_s * (j < k).astype(float)  # (N+1, N): dv_k / da_j
        self.Sx = dt_s * dt_s * np.maximum(k - 1 - j, 0).astype(float)  # dx_k / da_j

    def states(self, a: np.ndarray, x0: float, v0: float) -> Tuple[np.ndarray, np.ndarray]:
        """(x, v), each k = 0..N, by cumulative sums (no matrices)."""
        v = np.empty(self.n + 1)
        v[0] = v0
        np.cumsum(a, out=v[1:])
        v[1:] *= self.dt
        v[1:] += v0
        x = np.empty(self.n + 1)
        x[0] = 0.0
        np.cumsum(v[:-1], out=x[1:])
        x *= self.dt
        x += x0
        return x, v


_ROW_FIELDS = ("kx", "tx", "cx", "kv", "cv", "kq", "cq", "scol", "cs", "c0")
_ROW_DTYPES = {"kx": int, "kv": int, "kq": int, "scol": int}  # the rest are float
_ROW_DEFAULTS = {"kx": 0, "tx": 0.0, "cx": 0.0, "kv": 0, "cv": 0.0, "kq": 0, "cq": 0.0,
                 "scol": -1, "cs": 0.0, "c0": 0.0}


class ConstraintRows:
    """Rows ``c = cx (x[kx] + tx v[kx]) + cv v[kv] + cq D(v[kq]) + cs z[scol] + c0 >= 0``.

    Every row is linear in z but for the optional ``cq D(v)`` term, which only the
    safe-set rows use: D is the safe set's stopping distance
    (:func:`ecolc_controller.safe_set.stopping_distance_m`, C1 and convex; with
    ``cq <= 0`` the row is convex).

    :meth:`add` only notes a block's coefficients (a scalar or one value per row);
    :meth:`stacked` writes all blocks into one preallocated array per coefficient, once.
    """

    def __init__(self) -> None:
        self.names: List[Tuple[str, int, int]] = []  # (block, start, stop)
        self.count = 0
        self._blocks: List[Tuple[int, int, Dict[str, object]]] = []

    def add(self, name: str, m: int, **coefficients) -> None:
        """Rows ``count .. count + m`` of block ``name``; ``coefficients`` are the keyword
        names of the class docstring (absent ones: 0, ``scol`` -1 = no slack column)."""
        if m == 0:
            return
        unknown = set(coefficients) - set(_ROW_FIELDS)
        if unknown:
            raise TypeError(f"unknown row coefficients {sorted(unknown)}")
        self.names.append((name, self.count, self.count + m))
        self._blocks.append((self.count, self.count + m, coefficients))
        self.count += m

    def stacked(self) -> Dict[str, np.ndarray]:
        """One new array per coefficient over all rows (int for the indices, else float);
        a block's values broadcast over its rows."""
        out = {}
        for key in _ROW_FIELDS:
            dtype = _ROW_DTYPES.get(key, float)
            arr = np.empty(self.count, dtype=dtype)
            arr.fill(_ROW_DEFAULTS[key])
            for start, stop, coefficients in self._blocks:
                if key in coefficients:   # numpy's assignment casts as astype(dtype) would
                    arr[start:stop] = coefficients[key]
            out[key] = arr
        return out


class _PointValues:
    """The quantities at one decision vector that objective, gradient, Hessian, rows and
    Jacobian all start from: the plan's states, the power terms, the jerk differences and
    the hinge terms, each computed on first use by the one method that defines it."""

    __slots__ = ("_prob", "a", "x", "v", "vk", "_power", "_energy", "_dpower_dv", "_da",
                 "_excess", "_deficit", "objective_unscaled", "rows")

    def __init__(self, prob: "MpcProblem", z: np.ndarray):
        self._prob = prob
        self.a = z[:prob.n].copy()   # a copy: the caller may reuse z's buffer
        self.x, self.v = prob.dyn.states(self.a, prob.x0, prob.v0)
        self.vk = self.v[:-1]
        self._power = self._energy = self._dpower_dv = self._da = self._excess = None
        self._deficit = None
        self.objective_unscaled: Optional[float] = None   # set by MpcProblem.objective_unscaled
        self.rows: Optional[np.ndarray] = None            # set by MpcProblem.constraints

    def power_w(self) -> np.ndarray:
        if self._power is None:
            self._power = self._prob.power_w(self.a, self.vk)
        return self._power

    def energy(self) -> Tuple[np.ndarray, np.ndarray]:
        """(E(P_k), dE/dP_k)."""
        if self._energy is None:
            self._energy = self._prob.energy_terms(self.power_w())
        return self._energy

    def dpower_dv(self) -> np.ndarray:
        """dP_k/dv_k = 3 c3 v_k^2 + cr + cm a_k."""
        if self._dpower_dv is None:
            prob = self._prob
            self._dpower_dv = 3.0 * prob.c3 * self.vk ** 2 + prob.cr + prob.cm * self.a
        return self._dpower_dv

    def da(self) -> np.ndarray:
        """a_k - a_{k-1}, a_{-1} the last applied acceleration."""
        if self._da is None:
            a = self.a
            da = np.empty(a.shape[0])
            da[0] = a[0] - self._prob.a_prev
            np.subtract(a[1:], a[:-1], out=da[1:])
            self._da = da
        return self._da

    def pace_excess(self) -> np.ndarray:
        if self._excess is None:
            self._excess = self._prob.pace_excess(self.x, self.v)
        return self._excess

    def arrival_deficit(self) -> float:
        if self._deficit is None:
            self._deficit = self._prob.arrival_deficit(self.x, self.v)
        return self._deficit


class MpcProblem:
    """One instance of the program; see the module docstring.

    The functions of z share the quantities of the last z they saw (:class:`_PointValues`,
    keyed by z's bytes): a solver asks for objective, rows, gradient, Jacobian and
    Hessian at the same point, and each of them would simulate the plan again."""

    def __init__(self, inp: MpcInput, p: MpcParams, dyn: LinearDynamics,
                 regime: str, signal: Optional[SignalConstraints], rows: ConstraintRows,
                 use_s1: bool, use_s2: bool, use_s3: bool = False, w_cut_in: float = 0.0,
                 pace: Optional[Tuple[np.ndarray, np.ndarray]] = None):
        self.inp, self.p, self.dyn = inp, p, dyn
        self.regime, self.signal = regime, signal
        self.rows = rows
        n = p.horizon_steps
        self.n = n
        self.use_s1, self.use_s2, self.use_s3 = use_s1, use_s2, use_s3
        self.off_s1, self.off_s2, self.off_s3 = slack_offsets(n, use_s1, use_s2, use_s3)
        self.n_z = n * (1 + int(use_s1) + int(use_s2) + int(use_s3))
        self.w_cut_in = float(w_cut_in)  # w5: weight of s3, the cut-in's min-gap slack
        self._pace = pace  # (k, leader rear position at k) of the pace term, or None
        # d(x_k + h_pace v_k)/da at the pace term's steps (constant)
        self._pace_rows = None if pace is None else \
            dyn.Sx[pace[0]] + p.pace_headway_s * dyn.Sv[pace[0]]
        rl = self._vehicle = p.road_load
        self.c3 = rl.aero_coeff_w_per_m3s3
        self.cr = rl.rolling_grade_coeff_n
        self.cm = rl.inertia_kg
        self.scale = 1.0 / p.cost_scale
        self.x0 = float(inp.ego_position_m)
        self.v0 = float(inp.ego_speed_mps)
        self.a_prev = float(inp.last_accel_mps2)
        self._r = rows.stacked()
        self._quad = np.nonzero(self._r["cq"] != 0.0)[0]  # rows with a stopping distance
        self._ss = p.safe_set
        self._jac = self._build_jacobian()
        self._arrival = self._build_arrival()
        # the terminal credit for kinetic energy stops at the glide speed (signal_plan)
        glide = None if signal is None else signal.glide_speed_mps
        self._v_cap = glide if glide is not None and glide < p.speed_max_mps else None
        self._point_key: Optional[bytes] = None
        self._point: Optional[_PointValues] = None
        self._z_ext = np.zeros(self.n_z + 1)   # constraints(): z with a zero appended

    def _at(self, z: np.ndarray) -> _PointValues:
        """:class:`_PointValues` at ``z``, reused while z's values stay the same."""
        if not (type(z) is np.ndarray and z.dtype == np.float64 and z.ndim == 1):
            return _PointValues(self, z)   # not a solver's iterate: nothing to share
        key = z.tobytes()
        if key != self._point_key:
            self._point, self._point_key = _PointValues(self, z), key
        return self._point

    def _build_arrival(self):
        """(k, tau - k dt, target position, d/da row) of the arrival target, or None."""
        sig = self.signal
        if sig is None or sig.arrival_time_s is None or not np.isfinite(sig.arrival_position_m):
            return None
        tau = sig.arrival_time_s - self.inp.time_s
        k = int(min(max(np.floor(tau / self.p.dt_s), 0), self.n))
        if k == 0:
            return None
        frac = tau - k * self.p.dt_s
        return k, frac, float(sig.arrival_position_m), self.dyn.Sx[k] + frac * self.dyn.Sv[k]

    def arrival_deficit(self, x: np.ndarray, v: np.ndarray) -> float:
        """max(0, x_target - d(t_target)) [m] (0 without an arrival target)."""
        if self._arrival is None:
            return 0.0
        k, frac, target, _ = self._arrival
        return max(0.0, target - (x[k] + frac * v[k]))

    # ------------------------------------------------------------------ layout
    def split(self, z: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, s1, s2) in physical units (z holds the slacks / slack_unit)."""
        n = self.n
        a = z[:n]
        u = self.p.slack_unit
        s1 = u * z[self.off_s1:self.off_s1 + n] if self.use_s1 else np.zeros(n)
        s2 = u * z[self.off_s2:self.off_s2 + n] if self.use_s2 else np.zeros(n)
        return a, s1, s2

    def states(self, z: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(x, v) of the plan in z, k = 0..N (:meth:`LinearDynamics.states`; new arrays)."""
        pt = self._at(z)
        return pt.x.copy(), pt.v.copy()

    def slack_cut_in(self, z: np.ndarray) -> np.ndarray:
        """s3 [m] (zeros without a separate cut-in constraint)."""
        if not self.use_s3:
            return np.zeros(self.n)
        return self.p.slack_unit * z[self.off_s3:self.off_s3 + self.n]

    def bounds(self) -> List[Tuple[float, Optional[float]]]:
        p = self.p
        b = [(p.accel_min_mps2, p.accel_max_mps2)] * self.n
        b += [(0.0, None)] * (self.n_z - self.n)
        return b

    def bound_arrays(self) -> Tuple[np.ndarray, np.ndarray]:
        lo = np.zeros(self.n_z)
        hi = np.full(self.n_z, np.inf)
        lo[:self.n] = self.p.accel_min_mps2
        hi[:self.n] = self.p.accel_max_mps2
        return lo, hi

    # ------------------------------------------------------------------ objective
    def power_w(self, a: np.ndarray, vk: np.ndarray) -> np.ndarray:
        """Signed road-load power P_k [W] at k = 0..N-1 (eqobjective2), from the one
        implementation (:func:`ecolc_model.vehicle.traction_power_w`)."""
        return np.asarray(traction_power_w(vk, a, self._vehicle))

    def energy_terms(self, power_w: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(E(P_k), dE/dP_k) of the chosen energy objective (module docstring)."""
        p = self.p
        if p.energy_objective == "paper":
            return power_w, np.ones_like(power_w)
        eta, s = p.recuperation_efficiency, p.traction_smoothing_w
        u = power_w / s
        soft = s * np.logaddexp(0.0, u)  # s log(1 + e^u), no overflow
        sigm = 0.5 * (1.0 + np.tanh(0.5 * u))  # d softplus / dP, no overflow
        return eta * power_w + (1.0 - eta) * soft, eta + (1.0 - eta) * sigm

    def pace_excess(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """max(0, gap_k - d_min - h_pace v_k) [m] at the leader's steps (empty if off)."""
        if self._pace is None:
            return np.zeros(0)
        kp, xp = self._pace
        return np.maximum(0.0, xp - x[kp] - self.p.gap_min_m - self.p.pace_headway_s * v[kp])

    def objective_unscaled(self, z: np.ndarray) -> float:
        """J of eqobjective2 (+ optional terms), in the paper's units."""
        pt = self._at(z)
        if pt.objective_unscaled is None:
            pt.objective_unscaled = self._objective_unscaled(z, pt)
        return pt.objective_unscaled

    def _objective_unscaled(self, z: np.ndarray, pt: _PointValues) -> float:
        p = self.p
        a, s1, s2 = self.split(z)
        s3 = self.slack_cut_in(z)
        v = pt.v
        da = pt.da()
        energy, _ = pt.energy()
        excess = pt.pace_excess()
        j = (energy.sum()  # road-load energy (per step, / dt)
             + p.w_accel * a.dot(a) + p.w_jerk * da.dot(da)
             + p.w_slack_max_gap * s1.dot(s1) + p.w_slack_min_gap * s2.dot(s2)
             + self.w_cut_in * s3.dot(s3)
             + p.w_slack_max_gap * pt.arrival_deficit() ** 2
             + p.pace_weight * excess.dot(excess))
        if p.terminal_kinetic_energy:
            j += self.cm * (p.speed_max_mps ** 2 - v[-1] ** 2) / (2.0 * p.dt_s)
            if self._v_cap is not None:
                u = (v[-1] ** 2 - self._v_cap ** 2) / _GLIDE_SMOOTHING_M2PS2
                j += self.cm * _GLIDE_SMOOTHING_M2PS2 * np.logaddexp(0.0, u) / (2.0 * p.dt_s)
        return float(j)

    def objective(self, z: np.ndarray) -> float:
        return self.objective_unscaled(z) * self.scale

    def gradient(self, z: np.ndarray) -> np.ndarray:
        """Analytic dJ/dz (scaled): reverse cumulative sums through v = v0 + Sv a."""
        p = self.p
        n, dt = self.n, p.dt_s
        pt = self._at(z)
        a, s1, s2 = self.split(z)
        v, vk = pt.v, pt.vk
        _, de_dp = pt.energy()
        dj_dv = de_dp * pt.dpower_dv()  # dJ/dv_k, k = 0..N-1
        tail = np.cumsum(dj_dv[::-1])[::-1] - dj_dv  # sum_{k > j} dJ/dv_k
        g_a = dt * tail + de_dp * self.cm * vk + 2.0 * p.w_accel * a
        da = pt.da()
        g_a += 2.0 * p.w_jerk * da
        g_a[:-1] -= 2.0 * p.w_jerk * da[1:]
        if p.terminal_kinetic_energy:
            g_a -= self.cm * v[-1]  # d/da_j of -cm v_N^2 / (2 dt), dv_N/da_j = dt
            if self._v_cap is not None:
                u = (v[-1] ** 2 - self._v_cap ** 2) / _GLIDE_SMOOTHING_M2PS2
                g_a += self.cm * v[-1] * 0.5 * (1.0 + np.tanh(0.5 * u))
        deficit = pt.arrival_deficit()
        if deficit > 0.0:
            g_a -= 2.0 * p.w_slack_max_gap * deficit * self._arrival[3]
        excess = pt.pace_excess()
        if excess.size and (excess > 0.0).any():
            g_a -= 2.0 * p.pace_weight * excess.dot(self._pace_rows)
        g = np.empty(self.n_z)
        g[:n] = g_a
        u = p.slack_unit  # d s / d z_slack
        if self.use_s1:
            g[self.off_s1:self.off_s1 + n] = 2.0 * p.w_slack_max_gap * s1 * u
        if self.use_s2:
            g[self.off_s2:self.off_s2 + n] = 2.0 * p.w_slack_min_gap * s2 * u
        if self.use_s3:
            g[self.off_s3:self.off_s3 + n] = 2.0 * self.w_cut_in * self.slack_cut_in(z) * u
        return g * self.scale

    def hessian(self, z: np.ndarray) -> np.ndarray:
        """Exact d^2J/dz^2 (scaled) of :meth:`objective`: the road-load power through
        ``v = v0 + Sv a`` (d^2P_k = 6 c3 v_k Sv_k Sv_k' + cm (e_k Sv_k' + Sv_k e_k')),
        the energy function's E'' (softplus) on dP_k dP_k', the active hinge terms
        (arrival, pace) as their one-sided second derivative, and the constant part
        (comfort, terminal kinetic energy, slacks; slacks are decoupled from a)."""
        p = self.p
        n = self.n
        pt = self._at(z)
        v, vk = pt.v, pt.vk
        power = pt.power_w()
        _, de_dp = pt.energy()
        sv = self.dyn.Sv[:n]                           # dv_k/da, k = 0..N-1
        h = (sv.T * (6.0 * self.c3 * de_dp * vk)) @ sv
        cross = (de_dp * self.cm)[:, None] * sv                # rows u_k Sv_k
        h += cross
        h += cross.T
        if p.energy_objective != "paper":
            eta, s = p.recuperation_efficiency, p.traction_smoothing_w
            grad_p = pt.dpower_dv()[:, None] * sv
            grad_p.flat[::n + 1] += self.cm * vk               # dP_k/da
            sigm = 0.5 * (1.0 + np.tanh(0.5 * power / s))
            h += (grad_p.T * ((1.0 - eta) * sigm * (1.0 - sigm) / s)) @ grad_p
        if pt.arrival_deficit() > 0.0:
            row = self._arrival[3]
            h += 2.0 * p.w_slack_max_gap * np.outer(row, row)
        excess = pt.pace_excess()
        if excess.size and (excess > 0.0).any():
            rows = self._pace_rows[excess > 0.0]
            h += 2.0 * p.pace_weight * rows.T @ rows
        if p.terminal_kinetic_energy and self._v_cap is not None:
            # cm S softplus((v_N^2 - v_g^2)/S)/(2dt): d2/dv_N^2 = (cm/dt)(sig + 2 v_N^2 sig(1-sig)/S),
            # dv_N/da_j = dt
            u = (v[-1] ** 2 - self._v_cap ** 2) / _GLIDE_SMOOTHING_M2PS2
            sig = 0.5 * (1.0 + np.tanh(0.5 * u))
            h += self.cm * p.dt_s * (sig + 2.0 * v[-1] ** 2 * sig * (1.0 - sig) / _GLIDE_SMOOTHING_M2PS2)
        out = self._constant_hessian().copy()
        out[:n, :n] += h * self.scale
        return out

    def constraint_curvature(self, z: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """``sum_i weights_i d^2 c_i / dz^2`` of the rows (for an SQP's Lagrangian Hessian):
        only the ``cq D(v_kq)`` terms curve, ``cq D''(v_kq) Sv_kq' Sv_kq`` (D'' is 0 on the
        stopping distance's linear piece, 1/b_e above)."""
        out = np.zeros((self.n_z, self.n_z))
        rows = self._quad
        if rows.size:
            kq = self._r["kq"][rows]
            v = self._at(z).v
            curv = stopping_distance_curvature(v[kq], self._ss)
            sv = self.dyn.Sv[kq]
            out[:self.n, :self.n] = (sv.T * (self._r["cq"][rows] * curv * weights[rows])) @ sv
        return out

    def _constant_hessian(self) -> np.ndarray:
        """The z-independent part of :meth:`hessian` (scaled), built once per problem:
        w1 a'a, w2 sum (a_k - a_{k-1})^2, the terminal kinetic energy, the slack weights."""
        if getattr(self, "_h_const", None) is None:
            p, n = self.p, self.n
            h = np.zeros((self.n_z, self.n_z))
            idx = np.arange(n)
            h[idx, idx] = 2.0 * p.w_accel + 4.0 * p.w_jerk
            h[n - 1, n - 1] -= 2.0 * p.w_jerk                   # a_{N-1} has no successor
            h[idx[:-1], idx[1:]] = h[idx[1:], idx[:-1]] = -2.0 * p.w_jerk
            if p.terminal_kinetic_energy:
                h[:n, :n] -= self.cm * p.dt_s                   # -cm v_N^2/(2dt), dv_N/da = dt
            u2 = p.slack_unit ** 2
            for used, off, w in ((self.use_s1, self.off_s1, p.w_slack_max_gap),
                                 (self.use_s2, self.off_s2, p.w_slack_min_gap),
                                 (self.use_s3, self.off_s3, self.w_cut_in)):
                if used:
                    j = np.arange(off, off + n)
                    h[j, j] = 2.0 * w * u2
            self._h_const = h * self.scale
        return self._h_const

    # ------------------------------------------------------------------ constraints
    @property
    def n_constraints(self) -> int:
        return self.rows.count

    def constraints(self, z: np.ndarray) -> np.ndarray:
        """All rows c(z) >= 0, evaluated from the simulated states."""
        if self.rows.count == 0:
            return np.zeros(0)
        pt = self._at(z)
        if pt.rows is None:
            pt.rows = self._constraints(z, pt)
        return pt.rows.copy()

    def _constraints(self, z: np.ndarray, pt: _PointValues) -> np.ndarray:
        r = self._r
        x, v = pt.x, pt.v
        zs = self._z_ext     # z and, at scol = -1, a zero
        if z.shape == (self.n_z,):
            zs[:-1] = z
        else:
            zs = np.append(z, 0.0)
        out = (r["cx"] * (x[r["kx"]] + r["tx"] * v[r["kx"]]) + r["cv"] * v[r["kv"]]
               + r["cs"] * zs[r["scol"]] + r["c0"])
        q = self._quad
        if q.size:
            out[q] += r["cq"][q] * stopping_distance_m(v[r["kq"][q]], self._ss)
        return out

    def _build_jacobian(self) -> np.ndarray:
        r = self._r
        m = self.rows.count
        jac = np.zeros((m, self.n_z))
        if m == 0:
            return jac
        dyn = self.dyn
        jac[:, :self.n] = (r["cx"][:, None] * (dyn.Sx[r["kx"]] + r["tx"][:, None] * dyn.Sv[r["kx"]])
                           + r["cv"][:, None] * dyn.Sv[r["kv"]])
        has = r["scol"] >= 0
        jac[np.nonzero(has)[0], r["scol"][has]] = r["cs"][has]
        return jac

    @property
    def is_linear(self) -> bool:
        """True when every row is linear in z (the Jacobian does not depend on z)."""
        return self._quad.size == 0

    def jacobian(self, z: Optional[np.ndarray] = None) -> np.ndarray:
        """Analytic Jacobian of :meth:`constraints`: the constant linear part, plus
        ``cq D'(v_kq) dv_kq/da`` on the stopping-distance rows (needs ``z`` then)."""
        if self._quad.size == 0:
            return self._jac
        if z is None:
            raise ValueError("the safe-set rows make the Jacobian depend on z")
        v = self._at(z).v
        rows = self._quad
        kq = self._r["kq"][rows]
        jac = self._jac.copy()
        slope = stopping_distance_slope(v[kq], self._ss)
        jac[rows, :self.n] += (self._r["cq"][rows] * slope)[:, None] * self.dyn.Sv[kq]
        return jac

    def block(self, name: str) -> slice:
        for nm, start, stop in self.rows.names:
            if nm == name:
                return slice(start, stop)
        raise KeyError(name)

    @property
    def block_names(self) -> List[str]:
        return [nm for nm, _, _ in self.rows.names]

    def max_violation(self, z: np.ndarray) -> float:
        """Largest violation of any row or bound (0 when feasible)."""
        lo, hi = self.bound_arrays()
        viol = [np.maximum(lo - z, 0.0).max(), np.maximum(z - hi, 0.0).max()]
        if self.rows.count:
            viol.append(np.maximum(-self.constraints(z), 0.0).max())
        return float(max(viol))

    # ------------------------------------------------------------------ start point
    def initial_point(self, accels: Optional[np.ndarray]) -> np.ndarray:
        """z0 from an acceleration guess: clipped to bounds and to 0 <= v <= v_max,
        slacks set to the smallest values that satisfy their rows."""
        p, n = self.p, self.n
        a = np.zeros(n) if accels is None else np.array(accels, dtype=float)
        if not np.isfinite(a).all():
            a = np.nan_to_num(a)
        a = np.clip(a, p.accel_min_mps2, p.accel_max_mps2).tolist()
        dt, v_lo, v_hi = p.dt_s, p.speed_min_mps, p.speed_max_mps
        a_lo, a_hi = p.accel_min_mps2, p.accel_max_mps2
        v = self.v0
        for k in range(n):  # keep the guess inside the speed bounds (Python floats: no
            ak = min(max(a[k], (v_lo - v) / dt), (v_hi - v) / dt)  # numpy scalar overhead)
            ak = min(max(ak, a_lo), a_hi)
            a[k] = ak
            v += ak * dt
        z = np.zeros(self.n_z)
        z[:n] = a
        if self.rows.count and (self.use_s1 or self.use_s2 or self.use_s3):
            c = self.constraints(z)
            r = self._r
            need = np.maximum(-c, 0.0).tolist()
            soft = (r["scol"] >= 0) & (r["cs"] > 0)
            cols, cs = r["scol"].tolist(), r["cs"].tolist()
            zl = z.tolist()
            for row in np.flatnonzero(soft).tolist():
                col = cols[row]
                zl[col] = max(zl[col], need[row] / cs[row])
            z = np.array(zl)
        return z


def slack_offsets(n: int, use_s1: bool, use_s2: bool, use_s3: bool) -> Tuple[int, int, int]:
    """Start columns of the slack blocks s1, s2, s3 in z (-1: block absent)."""
    off, out = n, []
    for used in (use_s1, use_s2, use_s3):
        out.append(off if used else -1)
        off += n if used else 0
    return out[0], out[1], out[2]


def _leader_on_grid(t_k: np.ndarray, sampled) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Predicted leader (rear position, sigma, present) at the step times, from its
    ``PrecedingTrajectory.sample`` there (None: no leader)."""
    if sampled is None:
        nan = np.full(t_k.shape, np.nan)
        return nan, nan, np.zeros(t_k.shape, dtype=bool)
    x, _, s, present = sampled
    present = present & np.isfinite(x) & np.isfinite(s)
    return x, np.where(present, np.maximum(s, 0.0), 0.0), present


def _ramp_distance(v0_mps: float, p: MpcParams, k: np.ndarray) -> np.ndarray:
    """Distance covered by k = 1..N in the Euler model at speed min(v0, v + r t)."""
    t = p.dt_s * np.arange(k.max())
    v = np.minimum(p.speed_max_mps, max(v0_mps, 0.0) + p.ramp_up_rate_mps2 * t)
    v = np.maximum(v, min(v0_mps, p.speed_max_mps))  # never slower than the ego now
    return p.dt_s * np.cumsum(v)[k - 1]


def _add_safe_set_rows(rows: ConstraintRows, inp: MpcInput, p: MpcParams, k: np.ndarray,
                       leader_sampled, off_s2: int, present: np.ndarray) -> None:
    """The safe set of :mod:`ecolc_controller.safe_set` as rows.

    Hard, on k = 1..safe_set_steps, against the measured leader braking at b_l from now
    (gap0, v_l), in both discretisations (MPC ``x_k``; SUMO ``x_k + dt (v_k - v_0)``) and,
    from k = 2, SUMO's up to k - 1 then the MPC's (``x_k + dt (v_k-1 - v_0)``):

        x0 + gap0 + adv_l(k dt) - d_min - x_k              >= 0    (worst-case gap)
        x0 + gap0 + v_l^2/(2 b_l) - d_min - x_k - D(v_k)  >= 0    (stopping room)

    with D the safe set's stopping distance.  Soft (slack s2), on the later steps with a
    predicted leader (rear x_p, speed v_p, sigma): x_p - beta sigma + v_p^2/(2 b_l) -
    d_min - x_k - D(v_k) + s2_k >= 0.  The MPC row at k = 1 of the gap does not depend
    on the plan and is left to the plan check.  ``leader_sampled``: the predicted
    leader's ``sample`` at the step times (None without one).
    """
    ss = p.safe_set
    dt, n_hard = p.dt_s, min(p.safe_set_steps, p.horizon_steps)
    if inp.has_measured_leader:
        x0, v0 = inp.ego_position_m, inp.ego_speed_mps
        kh = k[:n_hard]
        vl = inp.measured_leader_speed_mps
        front = x0 + inp.measured_gap_m - ss.gap_min_m
        gap_c0 = front + leader_advance_m(vl, dt * kh, ss)
        room_c0 = front + leader_stop_distance_m(vl, ss)
        kg = kh[kh >= 2]
        rows.add("safe_gap_mpc", kg.size, kx=kg, cx=-1.0, c0=gap_c0[kh >= 2])
        rows.add("safe_gap_sumo", kh.size, kx=kh, tx=dt, cx=-1.0, c0=gap_c0 + dt * v0)
        rows.add("safe_room_mpc", kh.size, kx=kh, cx=-1.0, kq=kh, cq=-1.0, c0=room_c0)
        rows.add("safe_room_sumo", kh.size, kx=kh, tx=dt, cx=-1.0, kq=kh, cq=-1.0,
                 c0=room_c0 + dt * v0)
        # SUMO's update up to k - 1, the MPC's for step k: the held step, re-checked from
        # the state SUMO reached, must pass the safety filter (which takes the further of
        # the two advances) even when the plan accelerates and then brakes
        km = kh[kh >= 2]
        rows.add("safe_gap_held", km.size, kx=km, cx=-1.0, kv=km - 1, cv=-dt,
                 c0=gap_c0[kh >= 2] + dt * v0)
        rows.add("safe_room_held", km.size, kx=km, cx=-1.0, kv=km - 1, cv=-dt, kq=km, cq=-1.0,
                 c0=room_c0 + dt * v0)
    if leader_sampled is None or off_s2 < 0:
        return
    xp, vp, sp, _ = leader_sampled
    later = present & (k > n_hard) & np.isfinite(vp)
    if not np.any(later):
        return
    kl = k[later]
    stop_l = np.maximum(vp[later], 0.0) ** 2 / (2.0 * ss.leader_decel_mps2)
    rows.add("safe_room_predicted", kl.size, kx=kl, cx=-1.0, kq=kl, cq=-1.0,
             scol=off_s2 + kl - 1, cs=p.slack_unit,
             c0=xp[later] - p.confidence_beta * np.maximum(sp[later], 0.0) + stop_l - ss.gap_min_m)


def build_problem(inp: MpcInput, p: MpcParams, dyn: Optional[LinearDynamics] = None,
                  skip_greens: int = 0) -> MpcProblem:
    """Assemble the constraint rows of eqcons for one input (``skip_greens``: aim past
    that many reachable greens, :func:`signal_plan.plan_signal`)."""
    n, dt = p.horizon_steps, p.dt_s
    dyn = dyn or LinearDynamics(n, dt)
    k = np.arange(1, n + 1)
    t_k = inp.time_s + dt * k
    x0 = inp.ego_position_m

    regime, signal = "free", None
    if inp.spat is not None:
        ahead = inp.spat.stop_line_m - x0
        if 0.0 < ahead <= p.spat_range_m:
            regime = "spat"
            signal = plan_signal(inp.time_s, x0, inp.ego_speed_mps, inp.spat, inp.leader,
                                 p, inp.ramp_up, inp.vehicles_ahead, skip_greens)

    leader_sampled = None if inp.leader is None else inp.leader.sample(t_k)
    xp, sig, present = _leader_on_grid(t_k, leader_sampled)
    beta = p.confidence_beta
    use_s2 = bool(np.any(present))
    v_lower = signal.v_lower_mps if signal is not None else np.zeros(n)
    use_s1 = regime == "free" or bool(np.any(v_lower > 0.0))
    # A predicted cut-in kept apart from the measured leader (MpcInput.cut_in, i.e.
    # MpcParams.cut_in_mode "probabilistic"): its own eqdmin rows from its entry on, with
    # a slack s3 of weight w5 = probability * w4 (the expected penalty of a violation).
    cut = inp.cut_in if inp.cut_in is not None and inp.cut_in_probability > 0.0 else None
    if cut is not None:   # the entrant's own model (MpcParams.entrant_model): cut_in_entry
        xc, sigc, presc, h_cut = entrant_rows(cut, p, t_k, *_leader_on_grid(t_k, cut.sample(t_k)))
    else:
        presc = np.zeros(n, dtype=bool)
    use_s3 = bool(np.any(presc))
    off_s1, off_s2, off_s3 = slack_offsets(n, use_s1, use_s2, use_s3)

    rows = ConstraintRows()
    # eqspdbound (speed bounds at k = 1..N; a bounds are box bounds: eqaccbound)
    rows.add("speed_max", n, kv=k, cv=-1.0, c0=p.speed_max_mps)
    rows.add("speed_min", n, kv=k, cv=1.0, c0=-p.speed_min_mps)
    # eqdmin: x_k <= x_p - beta sigma - (d_min + h_min v_k) + s2_k
    kp = k[present]
    rows.add("gap_min", kp.size, kx=kp, cx=-1.0, kv=kp, cv=-p.time_headway_min_s,
             scol=off_s2 + kp - 1, cs=p.slack_unit,
             c0=xp[present] - beta * sig[present] - p.gap_min_m)
    # hard floor (our addition): x_k <= x_p - gap_floor (x_1 does not depend on a)
    kf = kp[kp >= 2]
    rows.add("gap_floor", kf.size, kx=kf, cx=-1.0, c0=xp[kf - 1] - p.gap_floor_m)
    _add_safe_set_rows(rows, inp, p, k, leader_sampled, off_s2, present)
    if use_s3:
        kc = k[presc]
        rows.add("gap_min_cut_in", kc.size, kx=kc, cx=-1.0, kv=kc, cv=-h_cut[presc],
                 scol=off_s3 + kc - 1, cs=p.slack_unit,
                 c0=xc[presc] - beta * sigc[presc] - p.gap_min_m)
    if regime == "free":
        # eqdmax against the nearer of the real and a virtual free-flow leader: it
        # starts d_max ahead and speeds up from the ego speed to v0 at the ramp-up
        # rate (the paper's uniform increase to free-flow speed), then cruises at v0.
        virt = x0 + p.d_max_m + _ramp_distance(inp.ego_speed_mps, p, k)
        xp_eff = np.where(present & (xp < virt), xp, virt)
        sig_eff = np.where(present & (xp < virt), sig, 0.0)
        rows.add("gap_max", n, kx=k, cx=1.0, scol=off_s1 + k - 1, cs=p.slack_unit,
                 c0=-xp_eff - beta * sig_eff + p.d_max_m)
    else:
        # eqspdspat: v_k >= v_optimal (soft through s1, capped to be reachable)
        kl = k[v_lower > 0.0]
        rows.add("v_optimal", kl.size, kv=kl, cv=1.0, scol=off_s1 + kl - 1, cs=p.slack_unit,
                 c0=-v_lower[kl - 1])
        line = inp.spat.stop_line_m
        # eqdsig: d(t_green) <= d_signal <= d(t_red); d(t) = x_k + v_k (tau - k dt), and
        # the same in SUMO's discretisation, d(t) = x_k + dt (v_k - v_0) + v_k+1 (tau - k dt),
        # which the plan check also tests (a crossing on red in either is rejected)
        for name, t_ev, sign, c0 in (
                ("signal_green", signal.t_green_s, -1.0, signal.stop_position_m),
                ("signal_red", signal.t_red_s, 1.0, -(line + p.stop_line_margin_m))):
            if t_ev is None:
                continue
            tau = t_ev - inp.time_s
            ki = int(min(max(np.floor(tau / dt), 0), n))
            frac = tau - ki * dt
            if ki > 0:  # at ki = 0, d(t) = x0 + v0 tau does not depend on the plan
                rows.add(name, 1, kx=ki, tx=frac, cx=sign, c0=c0)
            if tau > 0.0:
                rows.add(name + "_sumo", 1, kx=ki, tx=dt, cx=sign, kv=min(ki + 1, n),
                         cv=sign * frac, c0=c0 - sign * dt * inp.ego_speed_mps)
    # the pace term keeps up with the leader; while gliding to a queue or a green that is
    # still ahead only with MpcParams.pace_while_gliding (the gap it opens invites cut-ins)
    gliding = signal is not None and signal.glide_speed_mps is not None
    pace = (k[present], xp[present]) if p.pace_weight > 0.0 and np.any(present) \
        and (not gliding or p.pace_while_gliding) else None
    w5 = min(max(float(inp.cut_in_probability), 0.0), 1.0) * p.w_slack_min_gap  # clipped to [0, 1]
    return MpcProblem(inp, p, dyn, regime, signal, rows, use_s1, use_s2, use_s3, w5, pace)
