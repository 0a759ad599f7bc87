"""TT-NMPC of the walker in the stance leg's coordinates, and the package's default one.

With the stance toe pinned the base follows from the angles, so the controller predicts
in x_r = x[REDUCED] (10 states, :mod:`fivelink.robot.coordinates`): its QP loses the
four modes no input reaches (toe position and velocity) and is about half the work per
Riccati stage ((10 + 4)^3 against (14 + 4)^3). It takes and returns the plant's
14-state quantities; the base rows of Q and of the bounds drop out.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

import nmpc

from .. import limits
from ..checks import nonnegative
from ..errors import ConfigError
from ..fileio import codegen_options
from ..robot.coordinates import NU, NX, REDUCED, reset_map, stance_functions
from ..robot.model import Walker

__all__ = [
    "StanceTrackingNMPC",
    "friction_cone",
    "touchdown_cone",
    "tracking_weights",
    "tracking_controller",
    "controller_for",
]


def _reduce(v):
    v = np.asarray(v, float)
    return v[REDUCED] if v.ndim == 1 else v[REDUCED, :]


def friction_cone(grf: ca.Function, mu: float, lam_min: float, torque_margin: float = 0.0):
    """Path rows keeping the predicted stance force in a friction cone with a margin:
    (casadi.Function (x, u) -> [lam_z, lam_x - mu lam_z, -lam_x - mu lam_z], lower
    bounds, upper bounds), for a ``grf`` (x, u) -> lam of any state size.

    ``torque_margin`` [N m]: the rows also hold for the inputs u + e with any torque
    error |e|_2 <= torque_margin (the plant's torque noise). The stance force is affine
    in u, so each row h_i moves by grad_u h_i . e, at most torque_margin |grad_u h_i|:
    each row is backed off by that much (on this walker, at a post-impact state, 119
    and 55 N per N m for the two friction rows, 123 N for the normal force)."""
    xs = ca.SX.sym("x", grf.numel_in(0))
    us = ca.SX.sym("u", grf.numel_in(1))
    h = _cone_rows(grf(xs, us), us, mu, torque_margin)
    return ca.Function("contact", [xs, us], [h]), *_cone_bounds(lam_min)


def touchdown_cone(walker: Walker, mu: float, lam_min: float, torque_margin=0.0):
    """Path rows keeping the new stance toe's force in the friction cone of
    :func:`friction_cone` should the swing toe touch down in the interval from x_r
    under u: the torque is held through the impact until the next control update, so
    right after it the same motors drive the relabelled legs (u[[2, 3, 0, 1]]) from the
    post-impact state. The rows take the impact of x_r itself, the interval's start:
    on a measured touchdown the held torque's ratio was 0.669 from the sample before
    it, 0.624 from the sample after and 0.644 on the plant, 2.8 ms in, so a period's
    drift (0.045) is within the 0.1 between the controller's cone (0.5) and the
    ground's (0.6); rows at the interval's end too (its Euler step) made the stage
    function six times the plain one's (77,000 SX instructions against 13,000; 24,000
    with these). Returns (casadi.Function (x_r, u) -> 3 rows, lower bounds, upper
    bounds)."""
    _, to_full, grf, _ = stance_functions(walker)
    xs, us = ca.SX.sym("x", REDUCED.size), ca.SX.sym("u", NU)
    x_plus = reset_map(walker, to_full(xs))[0]
    rows = _cone_rows(grf(x_plus[REDUCED], us[[2, 3, 0, 1]]), us, mu, torque_margin)
    return ca.Function("touchdown_contact", [xs, us], [rows]), *_cone_bounds(lam_min)


def _cone_rows(lam, us, mu: float, torque_margin: float):
    """[lam_z, lam_x - mu lam_z, -lam_x - mu lam_z] of a force lam affine in the
    inputs us, each backed off by torque_margin |grad_u| (see :func:`friction_cone`)."""
    h = ca.vertcat(lam[1], lam[0] - mu * lam[1], -lam[0] - mu * lam[1])
    margin = nonnegative(torque_margin, "torque_margin", "N m", ConfigError)
    if margin > 0:
        grad = ca.jacobian(h, us)  # independent of u: the force is affine in it
        backoff = margin * ca.sqrt(ca.sum2(grad * grad))
        h = h + ca.vertcat(-backoff[0], backoff[1], backoff[2])
    return h


def _stacked(*rows):
    """One path of (function (x, u) -> h, lower, upper) triples, rows in their order."""
    xs, us = ca.SX.sym("x", REDUCED.size), ca.SX.sym("u", NU)
    h = ca.vertcat(*(fun(xs, us) for fun, _, _ in rows))
    lo, hi = (np.concatenate([r[i] for r in rows]) for i in (1, 2))
    return ca.Function("contact", [xs, us], [h]), lo, hi


def _cone_bounds(lam_min: float):
    return np.array([lam_min, -np.inf, -np.inf]), np.array([np.inf, 0.0, 0.0])


def tracking_weights(position_weight: float, velocity_weight: float) -> np.ndarray:
    """Q (14, 14) = diag(position_weight I_7, velocity_weight I_7)."""
    return np.diag([float(position_weight)] * (NX // 2) + [float(velocity_weight)] * (NX // 2))


class StanceTrackingNMPC(nmpc.TrackingNMPC):
    """nmpc.TrackingNMPC on x_r; states, references and previews are the 14-state
    ones (they are reduced on the way in).

    Args: the walker, then as nmpc.TrackingNMPC with 14-state Q (its 10 x 10 block
    on x_r is used), x_ref (14, T+1), bounds x_min, x_max (14,). ``contact``: the
    friction-cone rows (mu, normal force min [N][, torque margin [N m]]) on the
    predicted stance force (:func:`friction_cone`), or None; ``held_torque``: with
    them, the same cone on the new stance toe's force after an impact at the stages
    that end at the reference's touchdown (:func:`touchdown_cone`, held only there:
    ``path_end_rows`` of :class:`nmpc.OCP`). ``swing_foot_weight``:
    weight of the swing toe's position relative to the stance toe, against the
    reference's; ``swing_foot_x_ratio`` times that along the ground.
    """

    def __init__(
        self,
        walker: Walker,
        dt: float,
        N: int,
        Q,
        R,
        x_ref,
        u_ref,
        x_min=None,
        x_max=None,
        contact=None,
        held_torque: bool = False,
        swing_foot_weight: float = 0.0,
        swing_foot_x_ratio: float = 1.0,
        **kwargs,
    ):
        f_r, self._to_full, grf, swing = stance_functions(walker)
        Q = np.asarray(Q, float)
        Q_r = Q[np.ix_(REDUCED, REDUCED)] if Q.ndim == 2 else Q
        Q_term = kwargs.pop("Q_term", None)
        if Q_term is not None:
            Q_term = np.asarray(Q_term, float)[np.ix_(REDUCED, REDUCED)]
        if held_torque and contact is None:
            raise ConfigError(
                "held_torque is True but contact is None: the rows after the impact are "
                "the contact cone's; give contact=(mu, lam_min[, margin]) or held_torque=False"
            )
        if contact is not None:
            path, lo, hi = friction_cone(grf, *contact)
            if held_torque:
                end = touchdown_cone(walker, *contact)
                path, lo, hi = _stacked((path, lo, hi), end)
                kwargs.update(path_end_rows=end[1].size)
            kwargs.update(path=path, path_min=lo, path_max=hi)
        ratio = nonnegative(swing_foot_x_ratio, "swing_foot_x_ratio", "1", ConfigError)
        if swing_foot_weight > 0:
            weight = swing_foot_weight * np.diag([ratio, 1.0])  # (along the ground, height)
            kwargs.update(output=swing, output_weight=weight)
        super().__init__(
            f_r,
            REDUCED.size,
            NU,
            dt,
            N,
            Q_r,
            R,
            x_ref,
            u_ref,
            x_min=None if x_min is None else _reduce(x_min),
            x_max=None if x_max is None else _reduce(x_max),
            Q_term=Q_term,
            **kwargs,
        )

    def set_reference(self, x_ref, u_ref) -> None:
        super().set_reference(_reduce(x_ref), u_ref)

    def set_preview(self, k_abs: int, w) -> None:
        super().set_preview(k_abs, _reduce(w))

    def set_disturbance(self, w) -> None:
        """As :meth:`nmpc.TrackingNMPC.set_disturbance`, w in the 14 full states (its
        stance coordinates are taken) or the 10 reduced ones."""
        if w is not None and np.asarray(w).size == NX:
            w = _reduce(w)
        super().set_disturbance(w)

    def controller_state(self, x) -> np.ndarray:
        """The controller's state x_r (10,) of a plant state x (14,) (x_r itself passes)."""
        x = np.asarray(x, float).reshape(-1)
        return _reduce(x) if x.size == NX else x

    def problem_data(self, x, k: int = 0, w_preview=None):
        if w_preview is not None:
            w_preview = _reduce(w_preview)
        return super().problem_data(self.controller_state(x), k, w_preview)

    def predict(self, x, u) -> np.ndarray:
        """x_r (10,) one sample after the plant state x (14,) or x_r (10,) under u."""
        return super().predict(self.controller_state(x), u)

    def step(self, x, k: int = 0, w_preview=None):
        """Solve at the plant's state x (14,) (or x_r (10,)); the result's X, U are
        the prediction in x_r."""
        if w_preview is not None:
            w_preview = _reduce(w_preview)
        return super().step(self.controller_state(x), k, w_preview)


def tracking_controller(
    walker: Walker,
    x_ref,
    u_ref,
    *,
    N: int,
    dt: float = limits.DT,
    position_weight: float = 1.0,
    velocity_weight: float = 1.0,
    u_max: float = limits.U_MAX,
    contact: bool = True,
    torque_margin: float = 0.0,
    swing_foot_weight: float = 0.0,
    swing_foot_x_ratio: float = 1.0,
    **options,
) -> StanceTrackingNMPC:
    """The package's tracking controller: stance coordinates, Q = Q_term =
    :func:`tracking_weights`, R = I, the state bounds of eq 14, |u| <= u_max [N m], the
    controller's friction cone (``contact``; holding under torque errors up to
    ``torque_margin`` [N m], see :func:`friction_cone`), generated C in the package's
    cache.
    ``options``: further :class:`nmpc.TrackingNMPC` options (backend, codegen,
    terminal_cost, soft_bounds, solver_options, ...)."""
    Q = tracking_weights(position_weight, velocity_weight)
    cone = (limits.MU_CONTROL, limits.NORMAL_FORCE_MIN_CONTROL, torque_margin) if contact else None
    options.setdefault("codegen_options", codegen_options())
    if options.get("backend") is None:
        options["backend"] = nmpc.DEFAULT_BACKEND
    return StanceTrackingNMPC(
        walker,
        dt,
        N,
        Q,
        np.eye(NU),
        x_ref,
        u_ref,
        x_min=-limits.X_MAX,
        x_max=limits.X_MAX,
        u_min=-u_max,
        u_max=u_max,
        Q_term=Q,
        contact=cone,
        swing_foot_weight=swing_foot_weight,
        swing_foot_x_ratio=swing_foot_x_ratio,
        **options,
    )


_SETTINGS = (
    "N",
    "dt",
    "position_weight",
    "velocity_weight",
    "swing_foot_weight",
    "backend",
    "codegen",
    "terminal_cost",
)


def controller_for(walker: Walker, x_ref, u_ref, settings, **options) -> StanceTrackingNMPC:
    """:func:`tracking_controller` with the settings of an experiment: ``settings`` has
    the attributes N, dt [s], position_weight, velocity_weight, swing_foot_weight,
    backend, codegen and terminal_cost; ``options`` the rest."""
    chosen = {name: getattr(settings, name) for name in _SETTINGS}
    return tracking_controller(walker, x_ref, u_ref, **chosen, **options)
