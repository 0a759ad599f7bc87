"""One step in single stance by Hermite–Simpson collocation: the NLP every stair step shares.

The step runs on the right toe, pinned at the origin, from just after one impact to the
next touchdown of the swing toe. Decision variables: node and midpoint states and
torques, accelerations and stance forces at nodes and midpoints (the dynamics enter in
implicit form, ``walker.residual = 0``), the Bezier coefficients of the virtual
constraints q[3:7] = B(s) in a time phase, and for a late reveal the free duration.
Rows: dynamics and Hermite–Simpson defects, virtual constraints, contact force in the
design friction cone, swing toe over the stair boxes (a C2 bound with a riser
clearance) and touchdown, impact (reset, impulse, trailing toe). Cost: the Simpson
integral of ||u||^2. The subclasses in :mod:`fivelink.gaits.problems` choose the
parameters and the boundary conditions. The formulation's reasons: docs/gaits.md.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import asdict

import casadi as ca
import numpy as np

from ..errors import GaitError, StateError
from ..robot.coordinates import ACTUATED, NQ, NU, NX, REDUCED, reset_map
from . import deadline
from .bezier import bezier, bezier_derivative, derivative_coefficients, fit_bezier
from .gait import Gait, GaitOptions
from .generated import generated_functions
from .ipopt_settings import FAST_MUMPS_OPTIONS, MUMPS_OPTIONS, WARM_START_OPTIONS
from .metrics import gait_metrics
from .stair_bound import hermite_positions, stair_bound

__all__ = ["StepNLP", "Rows"]


GRAVITY = 9.81  # [m/s^2], only to scale the force rows
# Variable scaling (IPOPT works on w / scale): contact forces in body weights,
# accelerations in units of 10 rad/s^2; without it IPOPT stalls on the cold start.
ACC_SCALE = 10.0


def _partial_hessian(w, params, cost, g, curved: np.ndarray) -> ca.Function:
    """IPOPT's Hessian of the Lagrangian (upper triangle) with only the rows `curved`
    of g: an inexact Newton step where the others bend (IPOPT still converges, to the
    same KKT tolerance, on the exact first derivatives)."""
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    idx = [int(i) for i in curved]
    lagrangian = lam_f * cost + ca.dot(lam_g[idx], g[idx])
    hess = ca.triu(ca.hessian(lagrangian, w)[0])
    return ca.Function(
        "nlp_hess_l",
        [w, params, lam_f, lam_g],
        [hess],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )


# ------------------------------------------------------------------ the NLP
class Rows:
    """Constraint rows with their bounds, collected while building the NLP."""

    def __init__(self) -> None:
        self.exprs: list = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.curved: list[np.ndarray] = []
        self.kinds: list[np.ndarray] = []
        self.kind = "rows"
        """what the rows added next are (named in a stopped solve's violation)"""

    def equal(self, expr) -> None:
        self.add(expr, 0.0, 0.0)

    def add(self, expr, lower: float, upper: float, curved: bool = True) -> None:
        """Rows lower <= expr <= upper; `curved` False leaves their curvature out of
        the Hessian of the Lagrangian (:meth:`curved_rows`)."""
        expr = ca.vec(expr)
        self.exprs.append(expr)
        self.lower.append(np.full(expr.numel(), lower))
        self.upper.append(np.full(expr.numel(), upper))
        self.curved.append(np.full(expr.numel(), bool(curved)))
        self.kinds.append(np.full(expr.numel(), self.kind, dtype=object))

    def stacked(self):
        return ca.vertcat(*self.exprs), np.concatenate(self.lower), np.concatenate(self.upper)

    def curved_rows(self) -> np.ndarray:
        """Indices of the rows whose curvature the Hessian holds."""
        return np.flatnonzero(np.concatenate(self.curved))


class StepNLP(ABC):
    """One step in single stance on the right toe by Hermite–Simpson collocation, for
    one walker and one set of options: the decision vector, the rows every step has
    (dynamics, virtual constraints, contact, swing toe and stairs, impact), the bounds,
    the solve. The subclasses choose the NLP parameters and the boundary conditions.

    Decision vector, by blocks: node states x (14, K+1) and torques u (4, K+1),
    midpoint states and torques, accelerations and stance forces at nodes and
    midpoints, Bezier coefficients (4, M+1).
    """

    _name = "step"
    _warm_start = False
    """True: IPOPT starts near its initial point (:attr:`_warm_start_options`)"""
    _warm_start_options = WARM_START_OPTIONS
    """IPOPT's options of a warm start"""
    _held_torque = False
    """True: the touchdown torque, held through the impact (legs relabelled), must keep
    the new stance toe's force in the design cone"""
    _reset_weight: float | None = None
    """None: the impact must reach the target exactly; a weight: its squared error in the
    cost instead"""
    _free = 0
    """first free node: the nodes before it, the intervals before it and its state are
    fixed by the variable bounds, and no row is built on them alone"""
    _tail_range: tuple[float, float] | None = None
    """None: the step's duration is the options'; (lo, hi): the duration of the free
    part is a decision variable ("tail", [s]) in these bounds"""

    def __init__(self, walker, options: GaitOptions | None = None):
        self.walker = walker
        self.options = options or GaitOptions()
        t0 = time.perf_counter()
        self._layout()
        self._build()
        self.build_s = time.perf_counter() - t0
        """time to build the NLP and the solver [s]"""

    # -------------------------------------------------------------- layout
    def _layout(self) -> None:
        K = self.options.nodes - 1
        sizes = {
            "x": (NX, K + 1),
            "u": (NU, K + 1),
            "x_mid": (NX, K),
            "u_mid": (NU, K),
            "ddq": (NQ, K + 1),
            "ddq_mid": (NQ, K),
            "lam": (2, K + 1),
            "lam_mid": (2, K),
            "bezier": (NU, self.options.bezier_degree + 1),
        }
        if self._tail_range is not None:
            sizes["tail"] = (1, 1)
        self._blocks, n = {}, 0
        for name, (rows, cols) in sizes.items():
            self._blocks[name] = (n, rows, cols)
            n += rows * cols
        self.n_variables = n
        weight = self.walker.total_mass * GRAVITY
        self._scale = {"lam": weight, "lam_mid": weight, "ddq": ACC_SCALE, "ddq_mid": ACC_SCALE}

    def _unpack(self, w) -> dict:
        """Decision vector -> dict of (rows, cols) blocks in physical units."""
        out = {}
        for name, (start, rows, cols) in self._blocks.items():
            block = w[start : start + rows * cols] * self._scale.get(name, 1.0)
            if isinstance(block, np.ndarray):
                out[name] = block.reshape(cols, rows).T
            else:
                out[name] = ca.reshape(block, rows, cols)
        return out

    def _pack(self, blocks: dict) -> np.ndarray:
        """dict of blocks in physical units -> (scaled) decision vector."""
        w = np.zeros(self.n_variables)
        for name, (start, rows, cols) in self._blocks.items():
            block = np.asarray(blocks[name], dtype=float).reshape(rows, cols).T.ravel()
            w[start : start + rows * cols] = block / self._scale.get(name, 1.0)
        return w

    # -------------------------------------------------------------- build
    def _build(self) -> None:
        walker, opt = self.walker, self.options
        xs = ca.SX.sym("x", NX)
        qs = xs[:NQ]
        # the model's mass matrix scaled by the NLP's last parameter (1: the walker's)
        self._stance, self._residual = walker.mass_scaled()
        self._toe_swing = ca.Function(
            "toe_swing", [xs], [walker.p_swing(qs), ca.mtimes(walker.J_swing(qs), xs[NQ:])]
        )
        self._toe_swing_q = ca.Function("toe_swing_q", [qs], [walker.p_swing(qs)])
        self._toe_stance_q = ca.Function("toe_stance_q", [qs], [walker.p_stance(qs)])

        w = ca.SX.sym("w", self.n_variables)
        v = self._unpack(w)
        params, behind, ahead, target, shift = self._parameters(v)
        scale = ca.SX.sym("mass_scale")
        params = ca.vertcat(params, scale)
        rows = Rows()
        rows.kind = "dynamics, collocation or stance toe"
        self._dynamics_rows(v, scale, rows)
        rows.kind = "virtual constraints"
        self._virtual_constraint_rows(v, rows)
        rows.kind = "stance force"
        self._contact_rows(v, rows)
        rows.kind = "swing toe over the stairs or touchdown"
        self._swing_rows(v, behind, ahead, shift, rows)
        rows.kind = "impact"
        self._impact_rows(v, target, scale, rows)
        self._row_kinds = np.concatenate(rows.kinds)
        # each kind's rows, found once: a plan stopped at its deadline reports them
        # inside that deadline
        self._kind_rows = {k: np.flatnonzero(self._row_kinds == k) for k in set(self._row_kinds)}
        cost = self._cost(v)
        g, self._lbg, self._ubg = rows.stacked()
        self.n_constraints = g.numel()
        self._lbw, self._ubw = self._variable_bounds()

        ipopt = {
            "tol": opt.tol,
            "acceptable_tol": opt.tol,
            "constr_viol_tol": opt.tol,
            "max_iter": opt.max_iter,
            **({"max_wall_time": opt.max_wall_s} if math.isfinite(opt.max_wall_s) else {}),
            "mu_strategy": "monotone",  # the adaptive strategy fails on cold starts
            "print_level": opt.print_level,
            "sb": "yes",
            "linear_solver": "mumps",
            **MUMPS_OPTIONS,
            **(self._warm_start_options | FAST_MUMPS_OPTIONS if self._warm_start else {}),
        }
        nlp = {"x": w, "p": params, "f": cost, "g": g}
        options = {"ipopt": ipopt, "print_time": False, "expand": True}
        curved = self.curved_rows = rows.curved_rows()
        if curved.size < g.numel():
            options["hess_lag"] = _partial_hessian(w, params, cost, g, curved)
        self.generated = False
        """whether IPOPT calls the NLP's generated C (:attr:`GaitOptions.generated`)"""
        if opt.generated:
            hess = options.get("hess_lag")  # the partial Hessian, else the whole one
            if hess is None:
                hess = _partial_hessian(w, params, cost, g, curved)
            made = generated_functions(self._name, w, params, cost, g, hess)
            if made is not None:
                nlp, functions = made
                options.update(functions, expand=False, calc_lam_p=False)
                self.generated = True
        self._stop = deadline.StopAtDeadline(self.n_variables, self.n_constraints)
        options["iteration_callback"] = self._stop
        self.solver = ca.nlpsol(self._name, "ipopt", nlp, options)
        self._cost_fun = ca.Function("cost", [w, params], [cost])
        self._rows_fun = ca.Function("rows", [w, params], [g])

    def _tail(self, v: dict):
        """Duration of the free part [s]: T - t0, or the decision variable."""
        if self._tail_range is not None:
            return v["tail"][0, 0]
        opt = self.options
        return opt.duration * (opt.nodes - 1 - self._free) / (opt.nodes - 1)

    def _interval_lengths(self, v: dict) -> list:
        """Length [s] of each of the K intervals: T / K in the fixed part, the free
        part's duration over its intervals after it."""
        opt = self.options
        K, f = opt.nodes - 1, self._free
        return [opt.duration / K] * f + [self._tail(v) / (K - f)] * (K - f)

    @abstractmethod
    def _parameters(self, v: dict) -> tuple:
        """(NLP parameter vector, rise behind the stance stair, rise ahead, the state
        (14,) the reset map must send the touchdown state to, how far [m] the stance
        toe stands past its planned landing point)."""

    @abstractmethod
    def _start_rows(self, X, rows: Rows) -> None:
        """Rows of the initial node X[:, 0] (the stance toe pinned there)."""

    def _dynamics_rows(self, v: dict, scale, rows: Rows) -> None:
        """Implicit stance dynamics at nodes and midpoints, Hermite–Simpson defects."""
        opt = self.options
        K = opt.nodes - 1
        h = self._interval_lengths(v)
        f = self._free
        X, Xm = v["x"], v["x_mid"]
        nodes = [X[:, f:], v["u"][:, f:], v["ddq"][:, f:], v["lam"][:, f:]]
        mids = [Xm[:, f:], v["u_mid"][:, f:], v["ddq_mid"][:, f:], v["lam_mid"][:, f:]]
        rows.equal(self._residual.map(K + 1 - f)(*nodes, scale))
        rows.equal(self._residual.map(K - f)(*mids, scale))
        F = ca.vertcat(X[NQ:, :], v["ddq"])
        Fm = ca.vertcat(Xm[NQ:, :], v["ddq_mid"])
        for k in range(f, K):
            mid = (X[:, k] + X[:, k + 1]) / 2 + h[k] / 8 * (F[:, k] - F[:, k + 1])
            rows.equal(Xm[:, k] - mid)
            rows.equal(X[:, k + 1] - X[:, k] - h[k] / 6 * (F[:, k] + 4 * Fm[:, k] + F[:, k + 1]))
        # the stance toe: pinned at the start, its collocation drift bounded elsewhere
        self._start_rows(X, rows)
        toe = self._toe_stance_q.map(K - f)
        drift = ca.horzcat(toe(X[:NQ, f + 1 :]), toe(Xm[:NQ, f:]))
        rows.add(drift, -opt.max_toe_drift, opt.max_toe_drift)

    def _virtual_constraint_rows(self, v: dict, rows: Rows) -> None:
        """q[3:7] = B(s) and dq[3:7] = B'(s) / T_vc at every free node, in the phase
        s = (t - t0) / T_vc of the free part (t0 its start, T_vc = T - t0; s = t / T
        when the whole step is free); at its first node ddq[3:7] = B''(0) / T_vc^2."""
        opt = self.options
        K, f = opt.nodes - 1, self._free
        T_vc = self._tail(v)
        alpha = v["bezier"]
        for k in range(f, K + 1):
            s = (k - f) / (K - f)
            rows.equal(v["x"][ACTUATED, k] - bezier(alpha, s))
            rows.equal(v["x"][NQ + 3 : NX, k] - bezier_derivative(alpha, s) / T_vc)
        ddalpha = derivative_coefficients(alpha)
        rows.equal(v["ddq"][ACTUATED, f] - bezier_derivative(ddalpha, 0.0) / T_vc**2)

    def _contact_rows(self, v: dict, rows: Rows) -> None:
        """Normal force margin and design friction cone at every node and midpoint, in
        body weights so that the rows are O(1)."""
        opt = self.options
        weight = self.walker.total_mass * GRAVITY
        f = self._free
        lam = ca.horzcat(v["lam"][:, f:], v["lam_mid"][:, f:]) / weight
        rows.add(lam[1, :], opt.normal_force_min / weight, ca.inf)
        rows.add(lam[0, :] - opt.mu_design * lam[1, :], -ca.inf, 0.0)
        rows.add(-lam[0, :] - opt.mu_design * lam[1, :], -ca.inf, 0.0)

    def _swing_rows(self, v: dict, behind, ahead, shift, rows: Rows) -> None:
        """Touchdown at (L - shift, ahead) moving down (its x within the options'
        landing window of that point, when it has one), mid-step clearance, stair boxes
        (the stance stair's top at 0, the one behind at -behind, the next at ahead;
        the risers `shift` nearer than for a stance toe on its planned landing point),
        so that a step from a toe that landed `shift` long lands where it was meant to."""
        opt = self.options
        K = opt.nodes - 1
        f = self._free
        dt = self._interval_lengths(v)[f]  # every free interval's
        X, Xm = v["x"], v["x_mid"]
        L = opt.step_length
        p_T, v_T = self._toe_swing(X[:, K])
        # the touchdown's distance past its planned point: 0, or within the window
        self._landing_offset = p_T[0] - (L - shift)
        if opt.landing_window > 0:
            rows.equal(p_T[1] - ahead)
            rows.add(self._landing_offset, -opt.landing_window, opt.landing_window)
        else:  # the rows every stored step was solved with
            rows.equal(p_T - ca.vertcat(L - shift, ahead))
        rows.add(v_T[1], -ca.inf, opt.touchdown_vz_max)
        if (K % 2 == 0 and K // 2 > f) or (K % 2 == 1 and K // 2 >= f):  # else fixed
            x_half = X[:, K // 2] if K % 2 == 0 else Xm[:, K // 2]
            rows.add(self._toe_swing(x_half)[0][1], opt.clearance, ca.inf)
        # stair checks at the free inner nodes (the contact points are exempt) and
        # inside each free interval on the Hermite cubic of the positions (its midpoint
        # is x_mid)
        points = [self._toe_swing_q.map(K - 1 - f)(X[:NQ, f + 1 : K])]
        toe = self._toe_swing_q.map(K - f)
        n_sub = opt.stair_checks_per_interval
        for j in range(1, n_sub):
            q_sub = Xm[:NQ, :] if 2 * j == n_sub else hermite_positions(X, j / n_sub, dt)
            points.append(toe(q_sub[:, f:]))
        p = ca.horzcat(*points)
        x_lift = self._toe_swing(X[:, 0])[0][0] + shift
        clear = p[1, :] - stair_bound(p[0, :] + shift, behind, ahead, L, opt, x_lift)
        rows.add(clear, 0.0, ca.inf, curved=opt.stair_curvature)

    def _impact_rows(self, v: dict, target, scale, rows: Rows) -> None:
        """Reset map sends x_T to the target (or, with a reset weight, near it: see
        :meth:`_cost`); physical impulse; trailing toe lifts off. With the mass matrix
        scaled by `scale` the velocities after the impact are the same and the impulse
        is `scale` times the walker's."""
        opt = self.options
        x_reset, impulse, v_trailing = reset_map(self.walker, v["x"][:, -1])
        impulse = scale * impulse
        # the stance coordinates (pitch, joints, rates); base x, z and their rates follow
        # from the new stance toe at the origin and at rest, as in the target (imposing
        # them too would repeat those rows)
        self._reset_residual = x_reset[REDUCED] - target[REDUCED]
        if self._reset_weight is None:
            rows.equal(self._reset_residual)
        mu = opt.mu_design
        rows.add(impulse[1], opt.impulse_min, ca.inf)
        rows.add(impulse[0] - mu * impulse[1], -ca.inf, 0.0)
        rows.add(-impulse[0] - mu * impulse[1], -ca.inf, 0.0)
        rows.add(v_trailing[1], 0.0, ca.inf)
        if self._held_torque:
            # the torque of the touchdown sample is held through the impact until the
            # next control update: on the new stance toe (legs relabelled) it must
            # keep that toe's force in the design cone too
            u_held = v["u"][[2, 3, 0, 1], -1]
            weight = self.walker.total_mass * GRAVITY
            lam = self._stance(x_reset, u_held, scale)[1] / weight
            rows.add(lam[1], opt.normal_force_min / weight, ca.inf)
            rows.add(lam[0] - mu * lam[1], -ca.inf, 0.0)
            rows.add(-lam[0] - mu * lam[1], -ca.inf, 0.0)

    def _cost(self, v: dict):
        """Simpson quadrature of ||u||^2 (+ regularization times that of ||dq||^2,
        + the reset weight times the squared reset error, + with a landing window the
        landing weight times the squared landing offset)."""
        opt = self.options
        h = ca.horzcat(*self._interval_lengths(v))

        def simpson(nodes, mids):
            return ca.sum2(h / 6 * (nodes[:, :-1] + 4 * mids + nodes[:, 1:]))

        cost = simpson(ca.sum1(v["u"] ** 2), ca.sum1(v["u_mid"] ** 2))
        if self._reset_weight is not None:
            cost = cost + self._reset_weight * ca.sumsqr(self._reset_residual)
        if opt.landing_window > 0:
            cost = cost + opt.landing_weight * self._landing_offset**2
        if opt.regularization > 0:
            dq2 = ca.sum1(v["x"][NQ:, :] ** 2)
            dq2_mid = ca.sum1(v["x_mid"][NQ:, :] ** 2)
            cost = cost + opt.regularization * simpson(dq2, dq2_mid)
        return cost

    def _variable_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Torque bounds; the posture bounds on the torso pitch and the knees; wide
        bounds on the rest of the state that keep IPOPT's iterates where the model is
        meaningful (hip above the toe, hips within one turn)."""
        opt = self.options
        K = opt.nodes - 1
        q_lo = np.array([-3.0, 0.0, opt.pitch_min, 0.0, opt.knee_min, 0.0, opt.knee_min])
        q_hi = np.array([3.0, 2.0, opt.pitch_max, 2 * np.pi, opt.knee_max, 2 * np.pi, opt.knee_max])
        dq_max = np.full(NQ, 30.0)  # [m/s], [rad/s]
        x_lo, x_hi = np.r_[q_lo, -dq_max], np.r_[q_hi, dq_max]
        ddq_max, alpha_max = 1000.0, 10.0
        lo, hi = {}, {}
        for suffix, n in (("", K + 1), ("_mid", K)):
            lo["x" + suffix] = np.tile(x_lo[:, None], n)
            hi["x" + suffix] = np.tile(x_hi[:, None], n)
            lo["u" + suffix] = np.full((NU, n), -opt.torque_max)
            hi["u" + suffix] = np.full((NU, n), opt.torque_max)
            lo["ddq" + suffix] = np.full((NQ, n), -ddq_max)
            hi["ddq" + suffix] = np.full((NQ, n), ddq_max)
            lo["lam" + suffix] = np.full((2, n), -np.inf)
            hi["lam" + suffix] = np.full((2, n), np.inf)
        lo["bezier"] = np.full((NU, opt.bezier_degree + 1), -alpha_max)
        hi["bezier"] = np.full((NU, opt.bezier_degree + 1), alpha_max)
        if self._tail_range is not None:
            lo["tail"] = np.array([[self._tail_range[0]]])
            hi["tail"] = np.array([[self._tail_range[1]]])
        return self._pack(lo), self._pack(hi)

    # -------------------------------------------------------------- solve
    def initial_vector(self, initial: Gait) -> np.ndarray:
        """Decision vector from a gait, resampled with its own interpolants when its grid
        or Bezier degree differ from this problem's; accelerations and forces from the
        model the gait was solved on (its ``meta["mass_scale"]``, 1 when it has none)
        at its states and torques.

        Not from the model of the problem's own mass scale: the gait's states follow
        its own model's accelerations, so other accelerations break its collocation
        defects at every node, where its own leave the mismatch in the dynamics rows
        alone. Real-time step plans on an estimate of about 0.9 from the stored steps
        (solved at 1) took a mean of 13.3 IPOPT iterations, 7 of 420 more than 25, against
        15.0 and 13 of 420 (tuning seeds 1060-1089, D x 0.9, noise 0 and 0.1)."""
        opt = self.options
        K = opt.nodes - 1
        same_grid = self._same_grid(initial)
        if same_grid or (initial.nodes == opt.nodes and np.isclose(initial.duration, opt.duration)):
            x, u, xm, um = initial.x, initial.u, initial.x_mid, initial.u_mid
        else:
            t = np.linspace(0.0, initial.duration, opt.nodes)
            tm = (t[:-1] + t[1:]) / 2
            x, u = initial.state_at(t), initial.input_at(t)
            xm, um = initial.state_at(tm), initial.input_at(tm)
        t0 = self._bezier_start()
        if initial.bezier.shape[1] == opt.bezier_degree + 1 and initial.bezier_start == t0:
            alpha = initial.bezier
        else:  # fitted in this problem's phase to the guess's own polynomials
            s = np.linspace(0.0, 1.0, 2 * K + 1)
            t_fit = (t0 + s * (opt.duration - t0)) * initial.duration / opt.duration
            alpha = fit_bezier(initial.bezier_at(t_fit), s, opt.bezier_degree)
        own = float(initial.meta.get("mass_scale", 1.0))
        dx, lam = (np.array(a) for a in self._stance.map(K + 1)(x, u, own))
        dx_mid, lam_mid = (np.array(a) for a in self._stance.map(K)(xm, um, own))
        blocks = {"x": x, "u": u, "x_mid": xm, "u_mid": um, "bezier": alpha}
        if self._tail_range is not None:
            tail = initial.duration - t0 if same_grid else opt.duration - t0
            blocks["tail"] = np.array([[np.clip(tail, *self._tail_range)]])
        blocks.update(ddq=dx[NQ:], ddq_mid=dx_mid[NQ:], lam=lam, lam_mid=lam_mid)
        return self._pack(blocks)

    def _same_grid(self, gait: Gait) -> bool:
        """Whether `gait` was solved on this problem's grid: a step whose free part
        starts at this problem's node, its own duration there (a late-reveal step's
        solution, the warm start of the next plan onto the same stair)."""
        if self._tail_range is None or gait.nodes != self.options.nodes:
            return False
        return gait.meta.get("reveal_node") == self._free and np.isclose(
            gait.bezier_start, self._bezier_start()
        )

    def _bezier_start(self) -> float:
        """Time [s] of the first free node, where the virtual constraints start."""
        opt = self.options
        return opt.duration * self._free / (opt.nodes - 1)

    def _fixed_bounds(self, past: Gait) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds with everything before the first free node, and its state,
        fixed to the gait `past` (on this problem's grid)."""
        if past.nodes != self.options.nodes or not np.isclose(past.duration, self.options.duration):
            raise StateError(
                f"the fixed part must come from a gait on this problem's grid "
                f"({self.options.nodes} nodes over {self.options.duration:g} s); got "
                f"{past.nodes} nodes over {past.duration:g} s"
            )
        w_past = self.initial_vector(past)
        lbw, ubw = self._lbw.copy(), self._ubw.copy()
        for name, (start, rows, _) in self._blocks.items():
            cols = {"x": self._free + 1, "bezier": 0, "tail": 0}.get(name, self._free)
            fixed = slice(start, start + rows * cols)
            lbw[fixed] = ubw[fixed] = w_past[fixed]
        return lbw, ubw

    def _run(
        self, w0: np.ndarray, params, bounds: tuple, what: str, mass_scale: float = 1.0
    ) -> tuple[np.ndarray, dict]:
        """Solve from w0 with parameters params and variable bounds (lbw, ubw), on the
        model with the mass matrix scaled by `mass_scale`; returns the solution and its
        meta (status, iterations, solve_s, cost, mass_scale). Raises GaitError when
        IPOPT fails, its message starting with `what`, except for an iterate stopped
        at its deadline that :meth:`_accept_stopped` accepts."""
        lbw, ubw = bounds
        params = np.r_[params, float(mass_scale)]
        t0 = time.perf_counter()
        sol = self.solver(
            x0=np.clip(w0, lbw, ubw), p=params, lbx=lbw, ubx=ubw, lbg=self._lbg, ubg=self._ubg
        )
        solve_s = time.perf_counter() - t0
        stats = self.solver.stats()
        status = str(stats["return_status"])
        iterations = int(stats["iter_count"])
        w = np.array(sol["x"]).ravel()
        meta = {"status": status, "iterations": iterations, "solve_s": solve_s}
        if not stats["success"]:
            self._accept_stopped(w, params, meta, what)
        meta["mass_scale"] = float(mass_scale)
        meta["cost"] = float(self._cost_fun(w, params))
        return w, meta

    def _accept_stopped(self, w: np.ndarray, params: np.ndarray, meta: dict, what: str):
        """A solve stopped at its deadline or time limit returns its iterate when no
        row is violated by more than ``options.accept_violation``, or the deadline's
        ``accept`` when larger (``meta["stopped"]`` True, ``meta["violation"]``, and
        ``meta["violation_by_kind"]``: the largest of each kind of row); raises
        GaitError otherwise, and for every other failure."""
        status, iterations = meta["status"], meta["iterations"]
        if status == "User_Requested_Stop" and deadline.past():
            status = meta["status"] = deadline.STOPPED
        stopped = status in (deadline.STOPPED, "Maximum_WallTime_Exceeded")
        detail = ""
        accept = deadline.accepted(self.options.accept_violation)
        if stopped and accept > 0:
            g = np.array(self._rows_fun(w, params)).ravel()
            excess = np.maximum(self._lbg - g, g - self._ubg)
            worst = int(np.argmax(excess))
            violation = max(float(excess[worst]), 0.0)
            if violation <= accept:
                by_kind = {
                    kind: max(float(excess[rows].max()), 0.0)
                    for kind, rows in self._kind_rows.items()
                }
                meta.update(stopped=True, violation=violation, violation_by_kind=by_kind)
                return
            detail = f" (a row violated by {violation:.2g} > {accept:g}: {self._row_kinds[worst]})"
        raise GaitError(
            f"{what} failed: IPOPT status {status!r} after {iterations} iterations{detail}",
            status=status,
            iterations=iterations,
        )

    def _gait(self, height: float, w: np.ndarray, meta: dict, target=None) -> Gait:
        opt = self.options
        K = opt.nodes - 1
        v = self._unpack(w)
        # slopes and forces from the explicit model the step was solved on (they equal
        # the solved ddq, lam to the solver tolerance), so that the interpolant uses it
        scale = meta["mass_scale"]
        dx, lam = (np.array(a) for a in self._stance.map(K + 1)(v["x"], v["u"], scale))
        if self._free:
            meta.update(bezier_start_s=self._bezier_start(), reveal_node=self._free)
        t0, f = self._bezier_start(), self._free
        tail = float(v["tail"][0, 0]) if self._tail_range is not None else opt.duration - t0
        t = np.r_[np.linspace(0.0, t0, f + 1)[:-1], t0 + np.linspace(0.0, tail, K - f + 1)]
        gait = Gait(
            height=height,
            t=t,
            x=v["x"],
            u=v["u"],
            x_mid=v["x_mid"],
            u_mid=v["u_mid"],
            dx=dx,
            lam=lam,
            bezier=v["bezier"],
            meta=meta,
        )
        lam_mid = np.array(self._stance.map(K)(v["x_mid"], v["u_mid"], scale)[1])
        meta.update(gait_metrics(self.walker, gait, lam_mid=lam_mid, target=target))
        meta["options"] = asdict(opt)
        return gait
