"""Receding-horizon controllers: TT-NMPC (eqs 1-2, 13) and R-NMPC (eq 3).

``step(x, k)`` solves the NLP for the current state x at sample k and returns a
:class:`SolveResult` whose ``u0`` is the input to apply (eq 13).

Warm start: the previous solution shifted by one stage (primal, and the multipliers
where the back end takes them); the first solve starts from the reference window (on a
Lie-group state from the measured state held over the horizon: q and -q are one
rotation, but the dynamics rows, in x's own coordinates, see them 2 apart).

Shrinking horizon (finite references): one NLP of the longest horizon N is built; at
sample k with R = T - k reference intervals left and R < N, the stages 0..R-1 carry
the running cost, the stage R carries the terminal cost (and terminal constraint, if
any), and the stages past R are weighted by ``dead_weight`` (1e-6) on the reference end
point, which keeps them well posed and decouples them from the live stages to that
relative order; their path constraints and state bounds are released (they only
continue the prediction past the reference end). This is the shrunk problem with no
solver to rebuild; the last live predicted state is the final reference state. Past
the end (k >= T) one live stage keeps aiming at the final reference state.

Failures: a solve that fails (status, exception, non-finite point) never raises from
``step``: the result says so, ``u0`` is the next input of the last successful plan
(or the reference input clipped to the bounds when there is none), and
``failed_solves`` counts the events.
"""

from __future__ import annotations

import abc
import inspect
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .backend import all_finite
from .checks import integer, nonnegative, vector
from .errors import ConfigurationError, NMPCError
from .ocp import OCP
from .solvers import make_backend
from .terminal import linearize, lqr_terminal_cost, riccati_sequence

__all__ = ["SolveResult", "ProblemData", "TrackingNMPC", "RegulatorNMPC", "DEFAULT_BACKEND"]

DEFAULT_BACKEND = "rti"


@dataclass
class SolveResult:
    """One control step."""

    u0: np.ndarray
    """(nu,) input to apply now (eq 13, or the fallback)"""
    X: np.ndarray
    """(nx, N+1) predicted states"""
    U: np.ndarray
    """(nu, N) predicted inputs"""
    status: str
    success: bool
    iterations: int
    """solver iterations (-1: not reported)"""
    solve_time: float
    """[s] wall time of the solver call"""
    constraint_violation: float
    """largest row / bound violation of the returned point"""
    horizon: int
    """live stages (shrinks near the reference end)"""
    fallback: bool = False
    """True when u0 is not this solve's u_0"""
    max_slack: float = 0.0
    """largest slack (soft bounds) [state units]"""
    info: dict = field(default_factory=dict)


@dataclass
class ProblemData:
    """What one solve at (x, k) hands to the back end."""

    w0: np.ndarray
    """(n_w,) initial guess: the shifted previous solution, or the reference window"""
    p: np.ndarray
    """(n_p,) parameters (state, reference window, previews, weights)"""
    lbx: np.ndarray
    """(n_w,) variable bounds"""
    ubx: np.ndarray
    lbg: np.ndarray
    """(n_g,) row bounds"""
    ubg: np.ndarray
    lam_g0: np.ndarray | None
    """(n_g,) row multipliers of the warm start (None: cold)"""
    lam_x0: np.ndarray | None
    """(n_w,) bound multipliers of the warm start (None: cold)"""
    warm: bool
    """True when w0 is the shifted previous solution"""
    live: int
    """live stages of this window"""
    u_ref0: np.ndarray
    """(nu,) the reference input at k (what the fallback clips)"""


MAX_CACHED_SAMPLES = 4096
"""samples whose problem data (all but the state) a controller keeps"""
SAMPLES_PER_BUILD = 32
"""samples built at once when a solve meets one not kept (see _keep_samples_from)"""


@dataclass(frozen=True)
class _Sample:
    """The problem data of sample k that does not depend on the state."""

    p: np.ndarray  # (n_p,) parameters with x_0 = 0
    bounds: tuple  # (lbx, ubx, lbg, ubg)
    live: int
    x_ref: np.ndarray  # (nx, N+1) reference window
    u_ref: np.ndarray  # (nu, N)


def _sample_indices(ks) -> np.ndarray:
    """ks (K sample indices) as an int array, each checked as checks.integer checks one."""
    arr = np.asarray(ks)
    if arr.dtype.kind in "iu" and arr.ndim == 1 and (arr.size == 0 or arr.min() >= 0):
        return arr.astype(int)
    return np.array([integer(k, "sample index k", 0) for k in ks], dtype=int)


def _check_x(x, nx: int) -> np.ndarray:
    arr = np.asarray(x, dtype=float).reshape(-1)
    if arr.size != nx:
        raise ConfigurationError(f"state has {arr.size} entries, expected {nx}")
    if not all_finite(arr):
        k = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise NMPCError(f"state entry {k} is {arr[k]}; the controller needs a finite state")
    return arr


class _RecedingHorizon(abc.ABC):
    """What TT- and R-NMPC share: the NLP, the back end, warm start, fallback."""

    def __init__(
        self,
        f: ca.Function,
        nx: int,
        nu: int,
        dt: float,
        N: int,
        Q,
        R,
        *,
        backend: str = DEFAULT_BACKEND,
        codegen: bool | None = None,
        solver_options: dict | None = None,
        codegen_options: dict | None = None,
        terminal_cost=None,
        terminal_constraint=None,
        dead_weight: float = 1e-3,
        **ocp_options,
    ):
        unknown = sorted(set(ocp_options) - set(OCP.OPTIONS))
        if unknown:
            raise ConfigurationError(
                f"{type(self).__name__}: unknown option(s) {', '.join(unknown)}; valid: "
                f"{', '.join(sorted([*OCP.OPTIONS, *self._own_options()]))}"
            )
        self.ocp = OCP(f, nx, nu, dt, N, Q, R, **ocp_options)
        output = self.ocp.output
        N, dt = self.ocp.N, self.ocp.dt
        self._y_window = None if output is None else output.map(N + 1)
        if codegen is None:  # the fastest thing that works (see nmpc.solvers)
            codegen = backend in ("rti", "sqp")
        self.backend_name = backend
        self.backend = make_backend(self.ocp, backend, codegen, solver_options, codegen_options)
        self.nx, self.nu, self.N, self.dt = nx, nu, N, dt
        self.dead_weight = float(dead_weight)
        self._terminal_cost = self._check_terminal_cost(terminal_cost)
        self._terminal_constraint = self._check_terminal_constraint(terminal_constraint)
        self._P_cache: dict[int, np.ndarray] = {}
        self._live_cache: dict = {}  # what depends on the live stage count alone
        self._forget_samples()
        self.reset()

    # ------------------------------------------------------------------ setup
    @classmethod
    def _own_options(cls) -> list[str]:
        """The keyword options of the controller itself (the rest go to the OCP)."""
        params = inspect.signature(_RecedingHorizon.__init__).parameters.values()
        return [p.name for p in params if p.kind is p.KEYWORD_ONLY]

    def _check_terminal_cost(self, terminal_cost):
        lie = not self.ocp.space.euclidean
        if lie and isinstance(terminal_cost, str) and terminal_cost == "tvlqr":
            raise ConfigurationError(
                "terminal_cost 'tvlqr' linearizes along the reference in x's own "
                "coordinates; with state_difference give 'lqr' or an (ndx, ndx) matrix"
            )
        if terminal_cost is None or (
            isinstance(terminal_cost, str) and terminal_cost in ("lqr", "tvlqr")
        ):
            return terminal_cost
        n = self.ocp.ndx
        kinds = "None, 'lqr'" if lie else "None, 'lqr', 'tvlqr'"
        valid = f"{kinds} or a finite ({n}, {n}) matrix"
        try:
            P = None if isinstance(terminal_cost, str) else np.asarray(terminal_cost, float)
        except (TypeError, ValueError):
            P = None
        if P is None or P.shape != (n, n) or not np.all(np.isfinite(P)):
            shown = repr(terminal_cost) if P is None else f"a {P.shape} array"
            raise ConfigurationError(f"terminal_cost is {shown}; valid: {valid}")
        return P

    def _check_terminal_constraint(self, tc):
        """None, "equality", a tolerance (x within +-tol of the reference end) or a
        (lo, hi) pair of offsets around it."""
        if tc is None:
            return None
        if isinstance(tc, str):
            if tc != "equality":
                raise ConfigurationError(
                    f"terminal_constraint {tc!r}: valid are None, 'equality', a tolerance "
                    f"or a (lo, hi) pair"
                )
            return (np.zeros(self.nx), np.zeros(self.nx))
        if np.isscalar(tc):
            tol = nonnegative(tc, "terminal_constraint (a tolerance)")
            return (-tol * np.ones(self.nx), tol * np.ones(self.nx))
        try:
            lo, hi = tc
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"terminal_constraint is {tc!r}; valid: None, 'equality', a tolerance >= 0 "
                f"or a (lo, hi) pair of ({self.nx},) offsets"
            ) from None
        lo = vector(lo, self.nx, "terminal_constraint's lo")
        hi = vector(hi, self.nx, "terminal_constraint's hi")
        if np.any(lo > hi):
            raise ConfigurationError(
                f"terminal_constraint: lo {lo.tolist()} exceeds hi {hi.tolist()}"
            )
        return lo, hi

    @property
    def generated(self) -> bool:
        """True when the solver runs as generated C."""
        return self.backend.generated

    disturbance: np.ndarray | None = None
    """(nx,) model-error estimate on the right-hand side of every dynamics row,
    x_{k+1} = F(x_k, u_k) + w (see :meth:`set_disturbance`); None: none"""

    def set_disturbance(self, w) -> None:
        """Offset-free NMPC: predict with x_{k+1} = F(x_k, u_k) + w over the whole
        horizon, w (nx,) an estimate of the model's one-step error (added to any eq 17
        preview); None clears it. It is added to each solve's parameters: the kept
        samples stay (an estimate that changes every sample rebuilds nothing)."""
        if w is None:
            self.disturbance = None
            return
        w = np.asarray(w, float).reshape(-1)
        if w.shape != (self.nx,) or not np.all(np.isfinite(w)):
            raise ConfigurationError(f"disturbance must be finite of shape ({self.nx},), got {w}")
        self.disturbance = w

    def reset(self) -> None:
        """Forget the previous solution (the next solve is cold)."""
        self._prev = None  # (w, lam_g, lam_x) of the last successful solve
        self._plan_U = None  # inputs of the last successful plan, (nu, N)
        self._plan_age = 0  # samples since that plan was made
        self.failed_solves = 0
        self.solves = 0

    # --------------------------------------------------------------- one step
    @abc.abstractmethod
    def _windows(self, ks) -> tuple:
        """The windows of the samples ks (K indices): (x_ref (K, nx, N+1), u_ref (K,
        nu, N), running weights (K, N), terminal weights (K, N+1), live stages (K,),
        reference index of the terminal stage (K,))."""

    def _terminal_matrix(self, end_index: int, x_end, u_end) -> np.ndarray | None:
        if self._terminal_cost is None:
            return None
        if not isinstance(self._terminal_cost, str):
            return self._terminal_cost
        if self._terminal_cost == "tvlqr":
            return self._riccati()[end_index]
        if end_index not in self._P_cache:
            if self.ocp.space.euclidean:
                A, B = linearize(self.ocp.F, x_end, u_end)
            else:  # in tangent coordinates, where Q_term and P live
                A, B = self.ocp.space.linearize(self.ocp.F, x_end, u_end)
            self._P_cache[end_index] = lqr_terminal_cost(A, B, self.ocp.Q_term, self.ocp.R)
        return self._P_cache[end_index]

    def problem_data(self, x, k: int = 0, w_preview=None) -> ProblemData:
        """What one solve at state x (nx,), sample k hands to the back end."""
        x = np.asarray(x, float).reshape(self.nx)
        # only an index _windows would accept is looked up (numpy ints too: the climb's)
        cached = w_preview is None and isinstance(k, (int, np.integer)) and not isinstance(k, bool)
        sample = self._samples.get(k) if cached else None
        if sample is None and cached:
            self._keep_samples_from(int(k))
            sample = self._samples.get(k)
        if sample is None:
            sample = self._build_samples([k], w_preview)[0]
        p = sample.p.copy()
        p[: self.nx] = x  # the parameter vector opens with x_0 (OCP.parameters)
        if self.disturbance is not None:  # on every dynamics row, on top of the previews
            p[self.ocp.preview_slice] += np.tile(self.disturbance, self.N)
        w0, lam_g0, lam_x0, warm = self._initial_guess(x, sample.x_ref, sample.u_ref)
        return ProblemData(
            w0, p, *sample.bounds, lam_g0, lam_x0, warm, sample.live, sample.u_ref[:, 0]
        )

    def _forget_samples(self) -> None:
        """The reference, a preview or the set point changed."""
        self._samples: dict[int, _Sample] = {}

    def _keep_samples_from(self, k: int) -> None:
        """Build and keep samples k, k+1, ... (SAMPLES_PER_BUILD of them, within
        MAX_CACHED_SAMPLES): built together their code runs from a warm cache, where a
        control loop's single sample finds it cold after the plant's step."""
        room = MAX_CACHED_SAMPLES - len(self._samples)
        ks = [j for j in range(k, k + min(SAMPLES_PER_BUILD, room)) if j not in self._samples]
        if ks:
            self._samples.update(zip(ks, self._build_samples(ks, None)))

    def _build_samples(self, ks, w_preview) -> list[_Sample]:
        """What a solve at each sample k of ks needs besides the state: the same at every
        call until the reference, a preview or the set point changes (each of their
        setters forgets the kept samples). Their parameter vectors are built in one
        pass (OCP.parameter_rows)."""
        ocp, nx, N, K = self.ocp, self.nx, self.N, len(ks)
        X_ref, U_ref, c, t, lives, ends = self._windows(ks)
        if w_preview is not None:
            W = np.broadcast_to(np.reshape(np.asarray(w_preview, float), (nx, N)), (K, nx, N))
        else:
            W = np.zeros((K, nx, N))
            if self._has_previews():
                for i, k in enumerate(ks):
                    W[i] = self._preview_window(k)
        P = np.broadcast_to(ocp.Q_term, (K, *ocp.Q_term.shape))
        if self._terminal_cost is not None:
            P = np.stack(
                [
                    self._terminal_matrix(int(e), x[:, n], u[:, max(n - 1, 0)])
                    for e, x, u, n in zip(ends, X_ref, U_ref, lives)
                ]
            )
        Y_ref = np.zeros((K, 0, N + 1))
        if self._y_window is not None:
            Y_ref = np.stack([np.array(self._y_window(x)) for x in X_ref])
        rows = ocp.parameter_rows(X_ref, U_ref, W, c, t, P, Y_ref)
        samples = []
        end_stages = self._end_stages(ks)
        for p, x_ref, u_ref, live, end in zip(rows, X_ref, U_ref, lives.tolist(), end_stages):
            box = None
            if self._terminal_constraint is not None:
                lo, hi = self._terminal_constraint
                box = (x_ref[:, live] + lo, x_ref[:, live] + hi)
            bounds = (*self._bounds(live, box), *self._rows(live, end))
            samples.append(_Sample(p, bounds, live, x_ref, u_ref))
        return samples

    def controller_state(self, x) -> np.ndarray:
        """The controller's own state of a plant state x (the identity here; a
        controller in reduced coordinates maps the plant's state to its own)."""
        return np.asarray(x, float).reshape(-1)

    def predict(self, x, u) -> np.ndarray:
        """(nx,) the model's state one sample after x (nx,) under the held input u (nu,),
        without preview or disturbance: F(x, u) of the NLP's discretization."""
        x = _check_x(x, self.nx)
        return np.array(self.ocp.F(x, np.asarray(u, float).reshape(self.nu))).reshape(-1)

    def _bounds(self, live: int, box):
        if box is not None:
            return self.ocp.variable_bounds(live, box, live)
        if live not in self._live_cache:
            self._live_cache[live] = self.ocp.variable_bounds(live, None, live)
        return self._live_cache[live]

    def _rows(self, live: int, end_stage: int | None):
        key = ("rows", live, end_stage)
        if key not in self._live_cache:
            self._live_cache[key] = self.ocp.row_bounds(live, end_stage)
        return self._live_cache[key]

    def _end_stages(self, ks) -> list:
        """Per sample of ks, the stage whose interval ends at the reference end (None:
        the end is past the horizon, or there is none)."""
        return [None] * len(ks)

    def step(self, x, k: int = 0, w_preview=None) -> SolveResult:
        """Solve at state x (nx,), sample k; ``w_preview`` (nx, N) overrides the preview
        right-hand sides of this window (see TrackingNMPC.set_preview)."""
        x = _check_x(x, self.nx)
        data = self.problem_data(x, k, w_preview)
        t0 = time.perf_counter()
        try:
            raw = self.backend.solve(data)
            error = None
        except RuntimeError as err:  # CasADi raises RuntimeError on evaluation errors
            raw, error = None, str(err).strip().splitlines()[-1]
        solve_time = time.perf_counter() - t0
        self.solves += 1
        if raw is not None and raw.success and all_finite(raw.w):
            return self._accepted(raw, data, solve_time)
        return self._failed(raw, data, solve_time, error)

    def _accepted(self, raw, data: ProblemData, solve_time: float) -> SolveResult:
        ocp = self.ocp
        X, U, S = ocp.unpack(raw.w)
        self._prev = (raw.w, raw.lam_g, raw.lam_x)
        self._plan_U, self._plan_age = U, 0
        viol = raw.violation
        if viol is None:
            viol = ocp.constraint_violation(raw.w, data.p, data.lbx, data.ubx, data.lbg, data.ubg)
        return SolveResult(
            u0=U[:, 0].copy(),
            X=X,
            U=U,
            status=raw.status,
            success=True,
            iterations=raw.iterations,
            solve_time=solve_time,
            constraint_violation=viol,
            horizon=data.live,
            max_slack=max((float(np.max(s)) for s in S.values()), default=0.0),
            info=raw.info,
        )

    def _failed(self, raw, data: ProblemData, solve_time: float, error) -> SolveResult:
        """The fallback input, with the failed solve's point where it is finite."""
        ocp = self.ocp
        self.failed_solves += 1
        self._prev = None  # the next solve starts cold
        finite = raw is not None and np.all(np.isfinite(raw.w))
        if finite:
            X, U, _ = ocp.unpack(raw.w)
            viol = ocp.constraint_violation(raw.w, data.p, data.lbx, data.ubx, data.lbg, data.ubg)
        else:
            X, U = np.full((self.nx, self.N + 1), np.nan), np.full((self.nu, self.N), np.nan)
            viol = float("inf")
        return SolveResult(
            u0=self._fallback_input(data.u_ref0),
            X=X,
            U=U,
            status=f"failed: {error if raw is None else raw.status}",
            success=False,
            iterations=-1 if raw is None else raw.iterations,
            solve_time=solve_time,
            constraint_violation=viol,
            horizon=data.live,
            fallback=True,
        )

    def _fallback_input(self, u_ref0) -> np.ndarray:
        """Next input of the last successful plan, else the reference input clipped."""
        if self._plan_U is not None and self._plan_age + 1 < self._plan_U.shape[1]:
            self._plan_age += 1
            return self._plan_U[:, self._plan_age].copy()
        return np.clip(u_ref0, self.ocp.u_min, self.ocp.u_max)

    def _initial_guess(self, x, x_ref, u_ref):
        ocp = self.ocp
        if self._prev is None:
            if ocp.space.euclidean:
                X0 = x_ref.copy()
            else:  # hold x: the rows join a quaternion q and a reference's -q by a jump
                X0 = np.repeat(x[:, None], ocp.N + 1, axis=1)
            X0[:, 0] = x
            U0 = np.clip(u_ref, ocp.u_min[:, None], ocp.u_max[:, None])
            return ocp.pack(X0, U0), None, None, False
        w, lam_g, lam_x = self._prev
        w0 = w[ocp.shift_w]
        w0[ocp.x_index[0]] = x
        if lam_g is None:  # a back end that keeps no multipliers
            return w0, None, None, True
        return w0, lam_g[ocp.shift_g], lam_x[ocp.shift_w], True

    def _has_previews(self) -> bool:
        """Whether some sample's dynamics rows get a preview (_preview_window)."""
        return False


class TrackingNMPC(_RecedingHorizon):
    """TT-NMPC: track a reference x_ref (nx, T+1), u_ref (nu, T) sampled at dt.

    ``shrinking`` (default True): shrink the horizon at the reference end (see the
    module docstring). Other arguments as in :class:`nmpc.ocp.OCP`, plus ``backend``
    (``ipopt``, ``fatrop``, ``sqp``, ``rti``), ``codegen`` (None: generated C for the
    back ends where it pays, ``rti`` and ``sqp``), ``solver_options``,
    ``terminal_cost`` (None: Q_term; "lqr": the LQR cost-to-go of the linearization at
    the window end; "tvlqr": the time-varying LQR cost-to-go from the window end to the
    reference end, by a Riccati recursion along the reference; or a matrix),
    ``terminal_constraint``.
    """

    def __init__(self, f, nx, nu, dt, N, Q, R, x_ref, u_ref, shrinking: bool = True, **kwargs):
        self.shrinking = bool(shrinking)
        super().__init__(f, nx, nu, dt, N, Q, R, **kwargs)
        self.set_reference(x_ref, u_ref)

    def set_reference(self, x_ref, u_ref) -> None:
        """Replace the reference (e.g. a new gait after a stair-height change)."""
        x_ref = np.asarray(x_ref, float)
        u_ref = np.asarray(u_ref, float)
        if x_ref.ndim != 2 or x_ref.shape[0] != self.nx or x_ref.shape[1] < 2:
            raise ConfigurationError(
                f"x_ref must be ({self.nx}, T+1) with T >= 1, got {x_ref.shape}"
            )
        T = x_ref.shape[1] - 1
        if u_ref.shape != (self.nu, T):
            raise ConfigurationError(f"u_ref must be ({self.nu}, {T}), got {u_ref.shape}")
        if not (np.all(np.isfinite(x_ref)) and np.all(np.isfinite(u_ref))):
            raise ConfigurationError("the reference contains NaN or inf")
        self.x_ref, self.u_ref, self.T = x_ref, u_ref, T
        # the reference held at its last sample for N more, one row per sample: the
        # shrinking horizon's clipped window is then a slice, its transpose a view
        hold = self.N
        self._x_rows = np.hstack([x_ref, np.repeat(x_ref[:, -1:], hold, axis=1)]).T.copy()
        self._u_rows = np.hstack([u_ref, np.repeat(u_ref[:, -1:], hold, axis=1)]).T.copy()
        self._preview: dict[int, np.ndarray] = {}
        self._P_cache = {}
        self._forget_samples()

    def _riccati(self) -> np.ndarray:
        """P_k along the reference (terminal_cost="tvlqr"), computed once per reference."""
        if "riccati" not in self._P_cache:
            self._P_cache["riccati"] = riccati_sequence(
                self.ocp.F, self.x_ref, self.u_ref, self.ocp.Q, self.ocp.R, self.ocp.Q_term
            )
        return self._P_cache["riccati"]

    def set_preview(self, k_abs: int, w) -> None:
        """Eq 17: the dynamics row from sample k_abs to k_abs + 1 gets right-hand side w."""
        k_abs = integer(k_abs, "preview sample k_abs", 0)
        self._preview[k_abs] = vector(w, self.nx, "preview w")
        self._forget_samples()

    def clear_preview(self) -> None:
        self._preview = {}
        self._forget_samples()

    def _has_previews(self) -> bool:
        return bool(self._preview)

    def _preview_window(self, k: int):
        W = np.zeros((self.nx, self.N))
        for j in range(self.N):
            if k + j in self._preview:
                W[:, j] = self._preview[k + j]
        return W

    def _windows(self, ks):
        N, T = self.N, self.T
        ks = _sample_indices(ks)
        remaining = T - ks
        live = np.full(ks.size, N)
        if self.shrinking:  # past the end one live stage keeps aiming at the final state
            live = np.where(remaining >= N, N, np.maximum(remaining, 1))
        first = np.minimum(ks, T)[:, None]  # from T on every window entry is the last
        x_ref = self._x_rows[first + np.arange(N + 1)].transpose(0, 2, 1)
        u_ref = self._u_rows[first + np.arange(N)].transpose(0, 2, 1)
        c = np.where(np.arange(N) < live[:, None], 1.0, self.dead_weight)
        t = (np.arange(N + 1) == live[:, None]).astype(float)
        return x_ref, u_ref, c, t, live, np.minimum(ks + live, T)

    def _end_stages(self, ks) -> list:
        """The reference's end is inside the window from N samples before it; past it
        (a plant late on its reference) it is the coming interval, stage 0."""
        remaining = self.T - _sample_indices(ks)
        return [int(max(r, 1)) - 1 if r <= self.N else None for r in remaining.tolist()]


class RegulatorNMPC(_RecedingHorizon):
    """R-NMPC (eq 3): drive the state to a set point (x_set (nx,), u_set (nu,))."""

    def __init__(self, f, nx, nu, dt, N, Q, R, x_set, u_set, **kwargs):
        if kwargs.get("path_end_rows"):
            raise ConfigurationError(
                f"path_end_rows is {kwargs['path_end_rows']!r}; a regulator has no "
                f"reference end for them to hold at (valid: 0)"
            )
        super().__init__(f, nx, nu, dt, N, Q, R, **kwargs)
        self.set_point(x_set, u_set)

    def set_point(self, x_set, u_set) -> None:
        self.x_set = vector(x_set, self.nx, "x_set")
        self.u_set = vector(u_set, self.nu, "u_set")
        self._P_cache = {}
        self._forget_samples()

    def _windows(self, ks):
        N, K = self.N, _sample_indices(ks).size
        x_ref = np.broadcast_to(self.x_set[None, :, None], (K, self.nx, N + 1))
        u_ref = np.broadcast_to(self.u_set[None, :, None], (K, self.nu, N))
        t = np.zeros((K, N + 1))
        t[:, N] = 1.0
        return x_ref, u_ref, np.ones((K, N)), t, np.full(K, N), np.zeros(K, int)
