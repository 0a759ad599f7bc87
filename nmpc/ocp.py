"""The multiple-shooting NLP of the study (eqs 1-3, 17), built once, solved every sample.

Decision variables, stage-wise (the order structure-exploiting solvers need):

    w = [x_0, v_0, x_1, v_1, ..., x_{N-1}, v_{N-1}, x_N],   v_k = [u_k; slacks of stage k]

Constraint rows, stage-wise: for k = 0..N-1 the dynamics rows of stage k,

    x_{k+1} - F(x_k, u_k) - w_k = 0      (F: forward Euler, or RK4; w_k: preview, eq 17)

then the other rows of stage k: the initial-state rows x_0 - x_init = 0 at k = 0, and with
soft bounds the slack rows of stage k.

Cost (eq 1), with per-stage weights that are parameters:

    sum_k c_k (|x_k - xr_k|_Q^2 + |u_k - ur_k|_R^2) + sum_k t_k |x_k - xr_k|_P^2
    + rho sum(s) + eps_s |s|^2

Everything that changes between samples is a parameter (initial state, reference window,
preview w_k, stage weights c_k and t_k, terminal matrix P) or a bound passed at solve
time, so one built NLP serves every sample. The stage weights implement the shrinking
horizon (see :mod:`nmpc.controller`): one NLP of the longest horizon, the stages past the
reference end weighted ~0 and the terminal weight moved to the reference end.

Soft state bounds: x_min - s_k <= x_k <= x_max + s_k with s_k >= 0 and an exact L1
penalty rho (exact once rho exceeds the largest bound multiplier), so a problem whose
hard bounds are infeasible still returns the least-violating solution. The slack of x_N
sits in stage N-1 (stage N has no controls in a stage-wise QP), with rows on the
predicted F(x_{N-1}, u_{N-1}) + w_{N-1}, which equals x_N.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .checks import bound_vector, integer, nonnegative, positive, weight_matrix
from .errors import ConfigurationError
from .gauss_newton import GaussNewtonQP
from .stage_nlp import StageNLP
from .state_space import INTEGRATORS, StateSpace, discretize

__all__ = ["OCP", "StageDims", "discretize", "INTEGRATORS"]


@dataclass(frozen=True)
class StageDims:
    """Per-stage sizes of the stage-wise layout (for HPIPM / FATROP), length N+1."""

    nx: list[int]
    nu: list[int]  # controls and slacks of each stage; 0 at stage N
    ng: list[int]  # non-dynamics rows of each stage


class OCP(GaussNewtonQP):
    """The multiple-shooting NLP: symbolic expressions, layout, parameters, bounds.

    Args:
        f: continuous dynamics, a casadi.Function (x (nx,), u (nu,)) -> dx/dt (nx,).
        nx, nu: state and input sizes.
        dt: sampling period [s]. N: horizon (number of intervals).
        Q, R: running weights (nx x nx, nu x nu; a scalar or a diagonal is accepted).
        Q_term: default terminal weight P (nx x nx); Q if None.
        x_min, x_max, u_min, u_max: box bounds (None or +-inf: unbounded).
        integrator: "euler" (the study) or "rk4"; substeps per interval.
        soft_bounds: soften the state bounds with L1-penalized slacks.
        slack_weight: rho of the L1 penalty; slack_quadratic: eps_s (keeps QPs strictly
            convex in the slacks).
        path, path_min, path_max: optional path constraints path_min <= h(x_k, u_k) <=
            path_max at the stages k = 0..N-1 (h a casadi.Function (x, u) -> (nh,)),
            e.g. a contact force inside its friction cone.
        path_end_rows: the last this many rows of h hold only at the two stages whose
            intervals end at, or one sample before, the reference end, and only while
            that end is inside the horizon (:meth:`row_bounds` with ``end_stage``);
            elsewhere they are released. For rows about an event at the reference end,
            e.g. a contact force after an impact under the input held through it.
        output, output_weight: an optional output y = output(x) (ny,) tracked with
            weight W at every stage with that stage's weight, |y(x_k) - y_ref_k|_W^2
            (e.g. a swing-foot position); y_ref is a parameter like x_ref.
        state_difference, state_integrate: a state on a Lie group (a quaternion in x):
            (x0, x1) -> x1 (-) x0 (ndx,) and (x (nx,), dx (ndx,)) -> x (+) dx, given
            together; f then returns the tangent rate (ndx,), the errors x_k - xr_k
            are x_k (-) xr_k and Q, Q_term, P are (ndx, ndx) (see
            :mod:`nmpc.state_space`). None: a vector space, x1 - x0 and x + dx.
    """

    def __init__(
        self,
        f: ca.Function,
        nx: int,
        nu: int,
        dt: float,
        N: int,
        Q,
        R,
        Q_term=None,
        x_min=None,
        x_max=None,
        u_min=None,
        u_max=None,
        integrator: str = "euler",
        substeps: int = 1,
        soft_bounds: bool = False,
        slack_weight: float = 1e3,
        slack_quadratic: float = 1e-2,
        output: ca.Function | None = None,
        output_weight=None,
        path: ca.Function | None = None,
        path_min=None,
        path_max=None,
        path_end_rows: int = 0,
        state_difference: ca.Function | None = None,
        state_integrate: ca.Function | None = None,
    ):
        N = integer(N, "horizon N", 1)
        dt = positive(dt, "sampling period dt")
        if not isinstance(f, ca.Function):
            raise ConfigurationError(
                f"f is {f!r}; it must be a casadi.Function (x ({nx},), u ({nu},)) -> dx/dt"
            )
        self.space = StateSpace(nx, state_difference, state_integrate)
        ndx = self.space.ndx
        if f.n_in() != 2 or f.numel_in(0) != nx or f.numel_in(1) != nu or f.numel_out(0) != ndx:
            raise ConfigurationError(
                f"f must map (x ({nx},), u ({nu},)) to dx/dt ({ndx},); got {f}"
            )
        self.f, self.nx, self.nu, self.dt, self.N = f, int(nx), int(nu), float(dt), int(N)
        self.ndx = ndx
        self.Q = weight_matrix(Q, ndx, "Q")
        self.R = weight_matrix(R, nu, "R")
        self.Q_term = self.Q.copy() if Q_term is None else weight_matrix(Q_term, ndx, "Q_term")
        self.x_min = bound_vector(x_min, nx, -np.inf, "x_min")
        self.x_max = bound_vector(x_max, nx, np.inf, "x_max")
        self.u_min = bound_vector(u_min, nu, -np.inf, "u_min")
        self.u_max = bound_vector(u_max, nu, np.inf, "u_max")
        for lo, hi, name in ((self.x_min, self.x_max, "x"), (self.u_min, self.u_max, "u")):
            if np.any(lo > hi):
                k = int(np.flatnonzero(lo > hi)[0])
                raise ConfigurationError(
                    f"{name}_min[{k}] = {lo[k]} exceeds {name}_max[{k}] = {hi[k]}"
                )
        slack_weight = positive(slack_weight, "slack_weight")
        slack_quadratic = nonnegative(slack_quadratic, "slack_quadratic")
        self.output = output
        self.ny = 0 if output is None else int(output.numel_out(0))
        if output is not None:
            if output.n_in() != 1 or output.numel_in(0) != nx:
                raise ConfigurationError(f"output must map x ({nx},) to y; got {output}")
            self.W = weight_matrix(1.0 if output_weight is None else output_weight, self.ny, "W")
        self.path = path
        self.nh = 0 if path is None else int(path.numel_out(0))
        if path is not None:
            if path.n_in() != 2 or path.numel_in(0) != nx or path.numel_in(1) != nu:
                raise ConfigurationError(f"path must map (x ({nx},), u ({nu},)) to h; got {path}")
            self.path_min = bound_vector(path_min, self.nh, -np.inf, "path_min")
            self.path_max = bound_vector(path_max, self.nh, np.inf, "path_max")
        self.path_end_rows = integer(path_end_rows, "path_end_rows", 0)
        if self.path_end_rows > self.nh:
            raise ConfigurationError(
                f"path_end_rows is {path_end_rows}; the path has {self.nh} rows"
            )
        self.integrator, self.substeps = integrator, int(substeps)
        self.soft_bounds = bool(soft_bounds)
        self.slack_weight, self.slack_quadratic = float(slack_weight), float(slack_quadratic)
        self.F = discretize(f, nx, nu, dt, integrator, substeps, self.space)
        self._build()

    # ----------------------------------------------------------------- layout
    def _slacks_of_stage(self, k: int) -> list[int]:
        """State indices (stages) whose slacks stage k carries."""
        if not self.soft_bounds:
            return []
        owned = [k] if k >= 1 else []
        if k == self.N - 1:
            owned.append(self.N)
        return owned

    def _build(self) -> None:
        """The NLP as SX templates that leave the discrete step F as placeholders.

        Rows and cost are affine in the step values F(x_k, u_k), so the NLP is
        g = g_tmpl(w, p, F(X, U)), and its Jacobian is the constant part of g_tmpl plus
        the stage Jacobians A_k, B_k put in place. Generated code then holds one stage
        function run in a loop and a few small linear functions: its size does not
        grow with the stage count the way a flattened expression does.
        """
        nx, N = self.nx, self.N
        nv = self._layout()
        w = ca.SX.sym("w", self.n_w)
        F_ph = ca.SX.sym("V", nx + self.nh, N)  # placeholders for [F(x_k, u_k); h(x_k, u_k)]
        self._p_sizes = [nx, nx * (N + 1), self.nu * N, nx * N, N, N + 1, self.ndx**2]
        self._p_sizes.append(self.ny * (N + 1))
        self.n_p = int(sum(self._p_sizes))
        p = ca.SX.sym("p", self.n_p)
        g_tmpl, cost, lbg, ubg, ng = self._rows_and_cost(w, p, F_ph)
        self.lbg = np.concatenate(lbg)
        self.ubg = np.concatenate(ubg)
        self.dims = StageDims(nx=[nx] * (N + 1), nu=nv, ng=ng)
        self.n_g = g_tmpl.numel()
        self.dynamics_rows = [
            np.arange(k * nx, (k + 1) * nx) + self._rows_before(k) for k in range(N)
        ]
        self._templates(w, p, F_ph, g_tmpl, cost)
        self._build_qp_assembly()
        self._shift_indices()
        # the flattened SX NLP (inspection and the constraint check)
        self.w, self.p = w, p
        self.g = self.rows(w, p)
        self.cost = cost

    def _layout(self) -> list[int]:
        """Offsets of x_k and v_k = [u_k; slacks of stage k] in w; returns the stage
        sizes of v_k (0 at stage N)."""
        nx, nu, N = self.nx, self.nu, self.N
        self.x_index, self.u_index, self.s_index = [], [], {}
        nv, offset = [], 0
        for k in range(N + 1):
            self.x_index.append(np.arange(offset, offset + nx))
            offset += nx
            if k == N:
                break
            self.u_index.append(np.arange(offset, offset + nu))
            offset += nu
            stage_nv = nu
            for j in self._slacks_of_stage(k):
                self.s_index[j] = np.arange(offset, offset + nx)
                offset += nx
                stage_nv += nx
            nv.append(stage_nv)
        nv.append(0)
        self.n_w = offset
        return nv

    def _rows_and_cost(self, w, p, F_ph):
        """(g_tmpl, cost, lbg parts, ubg parts, ng per stage): the rows stage-wise (see
        the module docstring) and the cost, with F_ph standing for the stage values."""
        nx, N = self.nx, self.N
        X = [w[idx] for idx in self.x_index]
        U = [w[idx] for idx in self.u_index]
        S = {j: w[idx] for j, idx in self.s_index.items()}
        x_init, x_ref, u_ref, w_dist, c_run, t_term, P, y_ref = self.split_parameters(p)
        g_parts, lbg, ubg, ng = [], [], [], []
        self.path_rows: dict[int, np.ndarray] = {}  # stage k -> its path rows
        self.slack_rows: dict[int, np.ndarray] = {}  # state j -> its slack rows
        Q, R = ca.DM(self.Q), ca.DM(self.R)
        cost = 0
        for k in range(N + 1):
            dx = self.space.error(x_ref[:, k], X[k])
            cost = cost + t_term[k] * ca.bilin(P, dx, dx)
            if self.output is not None:
                dy = self.output(X[k]) - y_ref[:, k]
                weight = t_term[k] + (c_run[k] if k < N else 0)
                cost = cost + weight * ca.bilin(ca.DM(self.W), dy, dy)
            if k == N:
                break
            du = U[k] - u_ref[:, k]
            cost = cost + c_run[k] * (ca.bilin(Q, dx, dx) + ca.bilin(R, du, du))
            # dynamics rows of stage k
            x_pred = F_ph[:nx, k] + w_dist[:, k]
            g_parts.append(X[k + 1] - x_pred)
            lbg.append(np.zeros(nx))
            ubg.append(np.zeros(nx))
            # other rows of stage k
            rows = 0
            if k == 0:
                start = sum(len(b) for b in lbg)
                self.initial_rows = np.arange(start, start + nx)  # x_0 - x_init = 0
                g_parts.append(X[0] - x_init)
                lbg.append(np.zeros(nx))
                ubg.append(np.zeros(nx))
                rows += nx
            if self.nh:
                start = sum(len(b) for b in lbg)
                self.path_rows[k] = np.arange(start, start + self.nh)
                g_parts.append(F_ph[nx:, k])
                lbg.append(self.path_min)
                ubg.append(self.path_max)
                rows += self.nh
            for j in self._slacks_of_stage(k):
                start = sum(len(b) for b in lbg)
                self.slack_rows[j] = np.arange(start, start + 2 * nx)
                x_j = X[j] if j == k else x_pred  # x_N's rows use the prediction
                g_parts += [x_j - S[j], x_j + S[j]]
                lbg += [np.full(nx, -np.inf), self.x_min]
                ubg += [self.x_max, np.full(nx, np.inf)]
                rows += 2 * nx
                cost = cost + self.slack_weight * ca.sum1(S[j])
                cost = cost + self.slack_quadratic * ca.sumsqr(S[j])
            ng.append(rows)
        ng.append(0)
        return ca.vertcat(*g_parts), cost, lbg, ubg, ng

    def _templates(self, w, p, F_ph, g_tmpl, cost) -> None:
        """The stage functions, the row template and the Jacobian template."""
        nx, nu, N = self.nx, self.nu, self.N
        nv_out = nx + self.nh
        xs, us = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
        Fx = self.F(xs, us)
        if self.nh:
            Fx = ca.vertcat(Fx, self.path(xs, us))
        self.stage_value = ca.Function("stage_value", [xs, us], [Fx], ["x", "u"], ["V"])
        self.stage = ca.Function(
            "stage",
            [xs, us],
            [Fx, ca.jacobian(Fx, xs), ca.jacobian(Fx, us)],
            ["x", "u"],
            ["V", "A", "B"],
        )
        self.g_template = ca.Function("g_tmpl", [w, p, F_ph], [g_tmpl])
        A_ph = ca.SX.sym("A", nv_out, nx * N)
        B_ph = ca.SX.sym("B", nv_out, nu * N)
        dF_dw = ca.SX(nv_out * N, self.n_w)
        for k in range(N):
            rows = slice(k * nv_out, (k + 1) * nv_out)
            dF_dw[rows, self.x_index[k]] = A_ph[:, k * nx : (k + 1) * nx]
            dF_dw[rows, self.u_index[k]] = B_ph[:, k * nu : (k + 1) * nu]
        J = ca.jacobian(g_tmpl, w) + ca.mtimes(ca.jacobian(g_tmpl, ca.vec(F_ph)), dF_dw)
        self.jacobian_template = ca.Function("jac_g", [A_ph, B_ph], [J])
        self._x_sel = np.concatenate(self.x_index[:N])
        self._u_sel = np.concatenate(self.u_index)

    @property
    def preview_slice(self) -> slice:
        """Where p holds w (nx, N), the dynamics rows' right-hand sides (column-major)."""
        return self._p_parts()[3]

    def _p_parts(self) -> list[slice]:
        """The slices of p that split_parameters reads, in its order."""
        cuts = np.cumsum([0] + self._p_sizes)
        return [slice(int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:])]

    def split_parameters(self, p):
        """(x_init, x_ref (nx, N+1), u_ref (nu, N), w (nx, N), c (N,), t (N+1,), P,
        y_ref (ny, N+1)) as slices of the parameter vector p (SX or MX)."""
        nx, nu, N = self.nx, self.nu, self.N
        part = [p[cut] for cut in self._p_parts()]
        return (
            part[0],
            ca.reshape(part[1], nx, N + 1),
            ca.reshape(part[2], nu, N),
            ca.reshape(part[3], nx, N),
            part[4],
            part[5],
            ca.reshape(part[6], self.ndx, self.ndx),
            ca.reshape(part[7], self.ny, N + 1),
        )

    def rows(self, w, p):
        """g(w, p), every constraint row, for SX or MX w and p: the row template filled
        with one mapped call of the stage function."""
        X = ca.reshape(w[self._x_sel], self.nx, self.N)
        U = ca.reshape(w[self._u_sel], self.nu, self.N)
        return self.g_template(w, p, self.stage_value.map(self.N)(X, U))

    def stage_values(self, w):
        """(V (nx+nh, N), A (nx+nh, nx N), B (nx+nh, nu N)) at w, V_k = [F(x_k, u_k);
        h(x_k, u_k)], for SX or MX w: one call of the stage function mapped over the
        stages."""
        X = ca.reshape(w[self._x_sel], self.nx, self.N)
        U = ca.reshape(w[self._u_sel], self.nu, self.N)
        return self.stage.map(self.N)(X, U)

    def _rows_before(self, k: int) -> int:
        """Non-dynamics rows that precede stage k's dynamics rows."""
        return int(sum(self.dims.ng[:k]))

    # ------------------------------------------------------------ parameters
    def parameters(
        self,
        x_init,
        x_ref,
        u_ref,
        w=None,
        running_weight=None,
        terminal_weight=None,
        P=None,
        y_ref=None,
    ) -> np.ndarray:
        """The parameter vector of one sample.

        x_init (nx,): current state; x_ref (nx, N+1), u_ref (nu, N): reference window;
        w (nx, N): preview right-hand sides (zero by default); running_weight (N,): c_k
        (ones by default); terminal_weight (N+1,): t_k (one at N by default); P: terminal
        matrix (Q_term by default); y_ref (ny, N+1): output reference (with an output).
        """
        nx, nu, N = self.nx, self.nu, self.N
        x_init = np.asarray(x_init, float).reshape(nx)
        x_ref = np.asarray(x_ref, float).reshape(nx, N + 1)
        u_ref = np.asarray(u_ref, float).reshape(nu, N)
        w = np.zeros((nx, N)) if w is None else np.asarray(w, float).reshape(nx, N)
        c = np.ones(N) if running_weight is None else np.asarray(running_weight, float)
        if terminal_weight is None:
            t = np.zeros(N + 1)
            t[N] = 1.0
        else:
            t = np.asarray(terminal_weight, float).reshape(N + 1)
        P = self.Q_term if P is None else np.asarray(P, float).reshape(self.ndx, self.ndx)
        if self.ny and y_ref is None:
            raise ConfigurationError("this problem tracks an output: y_ref is needed")
        y_ref = np.zeros((0, N + 1)) if not self.ny else np.asarray(y_ref, float)
        parts = [x_ref, u_ref, w, c.reshape(N), t, P, y_ref.reshape(self.ny, N + 1)]
        p = self.parameter_rows(*(a[None] for a in parts))[0]
        p[:nx] = x_init
        return p

    def parameter_rows(self, x_ref, u_ref, w, c, t, P, y_ref) -> np.ndarray:
        """(K, n_p): the parameter vectors of K samples with x_0 = 0, from the parts of
        :meth:`parameters` stacked on a first axis of K (every part given, shapes as
        there: x_ref (K, nx, N+1), ..., y_ref (K, ny, N+1))."""
        K = len(x_ref)
        parts = [np.zeros((K, self.nx))]
        for a in (x_ref, u_ref, w, c, t, P, y_ref):
            a = np.asarray(a, float)
            # CasADi's column-major order within each sample
            parts.append(a.transpose(0, 2, 1).reshape(K, -1) if a.ndim == 3 else a)
        return np.concatenate(parts, axis=1)

    def row_bounds(self, live: int | None = None, end_stage: int | None = None):
        """(lbg, ubg) of the rows; with ``live`` < N the path and slack rows of the
        stages past the live horizon are released (those stages only continue the
        prediction past the reference end: a walker that has touched down need not keep
        its contact force there). With ``live`` given, the ``path_end_rows`` hold only
        at the stages ``end_stage`` (whose interval ends at the reference end) and
        ``end_stage`` - 1; None: the end is past the horizon and they hold nowhere.
        Without ``live`` every row holds (the nominal layout)."""
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        if live is not None and self.path_end_rows:
            held = () if end_stage is None else (end_stage - 1, end_stage)
            for k, rows in self.path_rows.items():
                if k not in held:
                    end = rows[self.nh - self.path_end_rows :]
                    lbg[end], ubg[end] = -np.inf, np.inf
        if live is not None and live < self.N:
            for k, rows in self.path_rows.items():
                if k >= live:
                    lbg[rows], ubg[rows] = -np.inf, np.inf
            for j, rows in self.slack_rows.items():
                if j > live:
                    lbg[rows], ubg[rows] = -np.inf, np.inf
        return lbg, ubg

    def variable_bounds(
        self, terminal_stage: int | None = None, terminal_box=None, live: int | None = None
    ):
        """(lbx, ubx) of w. Input bounds always; state bounds on x_1..x_N unless soft
        (x_0 is fixed by its equality rows, so a measured state outside the bounds stays
        feasible), and with ``live`` only up to the live horizon; slacks >= 0.
        ``terminal_box`` = (lo, hi) (nx,) bounds x at ``terminal_stage`` (a terminal
        set; lo = hi gives a terminal equality)."""
        lbx = np.full(self.n_w, -np.inf)
        ubx = np.full(self.n_w, np.inf)
        last = self.N if live is None else live
        for k in range(1, last + 1):
            if not self.soft_bounds:
                lbx[self.x_index[k]] = self.x_min
                ubx[self.x_index[k]] = self.x_max
        for k in range(self.N):
            lbx[self.u_index[k]] = self.u_min
            ubx[self.u_index[k]] = self.u_max
        for idx in self.s_index.values():
            lbx[idx] = 0.0
        if terminal_box is not None:
            k = self.N if terminal_stage is None else int(terminal_stage)
            lo, hi = (np.asarray(b, float).reshape(self.nx) for b in terminal_box)
            idx = self.x_index[k]
            lbx[idx] = np.maximum(lbx[idx], lo)
            ubx[idx] = np.minimum(ubx[idx], hi)
        return lbx, ubx

    def pack(self, X, U, S=None) -> np.ndarray:
        """w from states (nx, N+1), inputs (nu, N) and slacks ({stage: (nx,)})."""
        w = np.zeros(self.n_w)
        w[self._x_all_sel] = np.asarray(X, float).reshape(self.nx, self.N + 1).ravel(order="F")
        w[self._u_sel] = np.asarray(U, float).reshape(self.nu, self.N).ravel(order="F")
        if S:
            for j, idx in self.s_index.items():
                w[idx] = S.get(j, 0.0)
        return w

    def unpack(self, w):
        """(X (nx, N+1), U (nu, N), S {stage: (nx,)}) from w."""
        w = np.asarray(w, float).reshape(-1)
        X = w[self._x_all_sel].reshape(self.N + 1, self.nx).T
        U = w[self._u_sel].reshape(self.N, self.nu).T
        S = {j: w[idx] for j, idx in self.s_index.items()}
        return X, U, S

    def _shift_indices(self) -> None:
        """Index arrays that shift w and the rows by one stage (warm start): stage k
        takes stage k+1's values, the last stage keeps its own."""
        shift = np.arange(self.n_w)
        for k in range(self.N + 1):
            shift[self.x_index[k]] = self.x_index[min(k + 1, self.N)]
        for k in range(self.N):
            shift[self.u_index[k]] = self.u_index[min(k + 1, self.N - 1)]
        for j, idx in self.s_index.items():
            shift[idx] = self.s_index.get(j + 1, idx)
        rows = np.arange(self.n_g)
        for k in range(self.N - 1):
            rows[self.dynamics_rows[k]] = self.dynamics_rows[k + 1]
        self.shift_w, self.shift_g = shift, rows

    # ------------------------------------------------------------- inspection
    @property
    def stage_nlp(self) -> StageNLP:
        """The NLP built from per-stage functions (see :mod:`nmpc.stage_nlp`), built on
        first use."""
        if getattr(self, "_stage_nlp", None) is None:
            self._stage_nlp = StageNLP(self)
        return self._stage_nlp

    def nlp(self, compact: bool = False) -> dict:
        """The NLP as a dict for ``casadi.nlpsol`` (x, p, f, g): flattened SX, or with
        ``compact`` the MX graph over mapped stage calls that the back ends solve
        (:attr:`stage_nlp`)."""
        if not compact:
            return {"x": self.w, "p": self.p, "f": self.cost, "g": self.g}
        return self.stage_nlp.nlp()

    def describe(self) -> dict:
        """Sizes and sparsity: variables, rows, parameters, Jacobian and Hessian nnz."""
        jac = ca.jacobian(self.g, self.w)
        lam = ca.SX.sym("lam", self.n_g)
        hess = ca.hessian(self.cost + ca.dot(lam, self.g), self.w)[0]
        return {
            "N": self.N,
            "n_w": self.n_w,
            "n_g": self.n_g,
            "n_p": self.n_p,
            "jac_g_nnz": int(jac.nnz()),
            "hess_lag_nnz": int(hess.nnz()),
            "soft_bounds": self.soft_bounds,
            "integrator": self.integrator,
            "stage_nu": self.dims.nu,
            "stage_ng": self.dims.ng,
        }

    def constraint_violation(self, w, p, lbx=None, ubx=None, lbg=None, ubg=None) -> float:
        """Largest violation of the rows and of the variable bounds at w."""
        if not hasattr(self, "_g_fun"):
            self._g_fun = ca.Function("g", [self.w, self.p], [self.g])
        g = np.array(self._g_fun(w, p)).reshape(-1)
        lbg = self.lbg if lbg is None else lbg
        ubg = self.ubg if ubg is None else ubg
        viol = np.maximum(lbg - g, g - ubg)
        out = float(np.max(viol, initial=0.0))
        if lbx is not None:
            w = np.asarray(w, float).reshape(-1)
            out = max(out, float(np.max(np.maximum(lbx - w, w - ubx), initial=0.0)))
        return max(out, 0.0)

    def path_values(self, X, U) -> np.ndarray:
        """(nh, N): h(x_k, u_k) of the path constraints at states X, inputs U."""
        if not self.nh:
            return np.zeros((0, self.N))
        return np.array(self.path.map(self.N)(np.asarray(X)[:, : self.N], U))

    def previews(self, p) -> np.ndarray:
        """(nx, N): the right-hand sides w_k of the dynamics rows in the parameter
        vector p (n_p,) (previews and disturbance estimate)."""
        start = int(sum(self._p_sizes[:3]))
        block = np.asarray(p, float).reshape(-1)[start : start + self.nx * self.N]
        return block.reshape(self.N, self.nx).T

    def dynamics_residual(self, w, p) -> np.ndarray:
        """(nx, N): x_{k+1} - F(x_k, u_k) at w (equals the preview w_k at a solution)."""
        X, U, _ = self.unpack(w)
        F = self.F.map(self.N)
        return X[:, 1:] - np.array(F(X[:, :-1], U))


OCP.OPTIONS = tuple(list(inspect.signature(OCP.__init__).parameters)[8:])
"""the keyword options after (f, nx, nu, dt, N, Q, R), which the controllers pass on"""
