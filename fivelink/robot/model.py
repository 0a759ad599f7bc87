"""The robots: ``Walker`` (RABBIT, the planar five-link walker) and ``CartPole``.

Each loads a URDF with Pinocchio, builds its dynamics with
:mod:`fivelink.robot.symbolic` and exposes them as ``casadi.Function`` objects in the
coordinate order of the study (not Pinocchio's own order, which puts the left leg
first for the shipped walker URDF; the mapping is by joint name).

Numeric calls of these functions are checked: a wrong-shaped input or a NaN raises a
:class:`~fivelink.errors.StateError` naming the entry. Symbolic calls (SX, MX) go
straight to CasADi.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from ..checks import positive
from ..errors import ModelError, StateError
from .linalg import ltdl, ltdl_solve, solve_spd
from .symbolic import SymbolicModel
from .urdf import load_urdf, shipped_urdf, transmissions

__all__ = ["CheckedFunction", "Walker", "CartPole", "load_urdf", "shipped_urdf", "default_walker"]


class CheckedFunction(ca.Function):
    """A ``casadi.Function`` whose numeric calls are checked for type, shape and
    finiteness (StateError naming the input and entry); symbolic calls (SX, MX) go
    straight to CasADi. ``entry_names[i]`` names the entries of input i."""

    def __init__(self, fun: ca.Function, entry_names: Sequence[Sequence[str] | None]):
        super().__init__(fun)
        self._entry_names = list(entry_names)

    def __call__(self, *args, **kwargs):
        args = [self._checked_arg(i, arg) for i, arg in enumerate(args)]
        kwargs = {name: self._checked_arg(self.index_in(name), a) for name, a in kwargs.items()}
        return super().__call__(*args, **kwargs)

    def _checked_arg(self, i: int, arg):
        """arg as CasADi takes it: a symbol unchanged, numbers as a float column."""
        if isinstance(arg, (ca.SX, ca.MX)):
            return arg
        if i >= self.n_in():
            raise StateError(f"{self.name()} takes {self.n_in()} inputs, got more")
        name = self.name_in(i)
        names = self._entry_names[i] if i < len(self._entry_names) else None
        listed = f" [{', '.join(names)}]" if names else ""
        n = self.size1_in(i) * self.size2_in(i)
        if arg is None:
            raise StateError(f"{self.name()}: input {name!r} is None; expected {n} numbers{listed}")
        try:
            arr = np.asarray(arg.full() if isinstance(arg, ca.DM) else arg, dtype=float)
        except (TypeError, ValueError):
            raise StateError(
                f"{self.name()}: input {name!r} is {arg!r}; expected {n} numbers{listed}"
            ) from None
        vector = arr.ndim <= 1 or (arr.ndim == 2 and 1 in arr.shape)
        if arr.size != n or not (vector or self.size2_in(i) > 1 and arr.ndim == 2):
            raise StateError(
                f"{self.name()}: input {name!r} has shape {arr.shape}; expected {n} entries{listed}"
            )
        bad = np.flatnonzero(~np.isfinite(arr.reshape(-1)))
        if bad.size:
            k = int(bad[0])
            label = f" ({names[k]})" if names and k < len(names) else ""
            raise StateError(
                f"{self.name()}: input {name!r} entry {k}{label} is "
                f"{arr.reshape(-1)[k]}; every entry must be finite"
            )
        if vector:
            return arr.reshape(self.size1_in(i), self.size2_in(i), order="F")
        return arr


def _checked(name, inputs, outputs, in_names, out_names, entry_names) -> CheckedFunction:
    """A checked Function; common subexpressions of its outputs merged (exact: a merged
    node computes the same operations on the same operands)."""
    fun = ca.Function(name, inputs, ca.cse(list(outputs)), in_names, out_names)
    return CheckedFunction(fun, entry_names)


class _Robot:
    """Shared loading: URDF -> Pinocchio model -> symbolic model in our coordinates."""

    coordinates: tuple[str, ...] = ()  # Pinocchio joint names, in our q order

    def __init__(self, urdf_path: str | Path):
        self.urdf_path = Path(urdf_path)
        self.pin_model, self._xml = load_urdf(self.urdf_path)
        self._map_coordinates()

    def _require(self, wanted, present, lacks: str, needs: str) -> None:
        """A ModelError naming what of ``wanted`` the URDF lacks (``lacks`` formats
        {missing}) and what is needed, unless all of it is ``present``."""
        missing = [name for name in wanted if name not in present]
        if missing:
            lacking = lacks.format(missing=", ".join(map(repr, missing)))
            raise ModelError(f"'{self.urdf_path}' has {lacking}; {needs}")

    def _map_coordinates(self) -> None:
        model = self.pin_model
        names = list(model.names)[1:]
        self._require(
            self.coordinates,
            names,
            "no joint(s) {missing}",
            f"{type(self).__name__} needs the joints {', '.join(self.coordinates)}; "
            f"the URDF has {', '.join(names)}",
        )
        if model.nq != model.nv or model.nv != len(self.coordinates):
            raise ModelError(
                f"'{self.urdf_path}' gives nq = {model.nq}, nv = {model.nv}; "
                f"{type(self).__name__} needs nq = nv = {len(self.coordinates)} "
                f"(joints {', '.join(self.coordinates)}): use 'revolute' joints with wide "
                f"limits, not 'continuous' (two configuration entries in Pinocchio), "
                f"and no extra joints"
            )
        # perm[k] = Pinocchio index of our coordinate k
        self.perm = [int(model.joints[model.getJointId(c)].idx_v) for c in self.coordinates]
        self.nq = self.nv = len(self.coordinates)

    def _to_pin(self, vec: ca.SX) -> ca.SX:
        """Our coordinate order -> Pinocchio's."""
        out = ca.SX.zeros(self.nv, 1)
        for k, p in enumerate(self.perm):
            out[p] = vec[k]
        return out

    def _from_pin_vec(self, vec: ca.SX) -> ca.SX:
        return vec[self.perm]

    def _from_pin_mat(self, mat: ca.SX) -> ca.SX:
        """Our order, dense (the symbolic layer leaves the tree's zeros structural)."""
        return ca.densify(mat[self.perm, self.perm])

    def _our_parents(self, sym: SymbolicModel) -> list[int]:
        """Tree of velocity indices in our order (for the L^T diag L solve)."""
        lam_pin = sym.dof_parents()
        inv = {p: k for k, p in enumerate(self.perm)}
        parents = [-1 if lam_pin[p] < 0 else inv[lam_pin[p]] for p in self.perm]
        if any(par >= k for k, par in enumerate(parents)):
            raise ModelError(
                f"the coordinate order {self.coordinates} does not list every parent "
                f"joint before its children"
            )
        return parents

    def check_state(self, x, name: str = "x") -> np.ndarray:
        """x as a float array (nx,); StateError for a wrong shape or a non-finite entry."""
        return _check_vector(x, self.state_names, name)

    def masses(self) -> dict[str, float]:
        """Link name -> mass [kg]."""
        return self._masses()

    @property
    def total_mass(self) -> float:
        """[kg] the sum of the link masses."""
        return float(sum(self._masses().values()))

    def _masses(self) -> dict[str, float]:
        model = self.pin_model
        out = {}
        for jid in range(1, model.njoints):
            body = [f.name for f in model.frames if f.parentJoint == jid and f.type == pin.BODY]
            if model.inertias[jid].mass > 0:
                out[body[0] if body else model.names[jid]] = float(model.inertias[jid].mass)
        return out


class Walker(_Robot):
    """RABBIT, the planar five-link walker, stance leg = "right" in coordinates.

    q = [x, z, pitch, q1R, q2R, q1L, q2L] (base at the hip [m], pitch and joint angles
    [rad]), x = [q, dq] (14,), u = motor-side torques [N m] of the four joints (4,).

    casadi.Functions (numeric calls checked):
      D(q) (7, 7) mass matrix with reflected rotor inertia; C(q, dq) (7, 7) Coriolis
      matrix (Christoffel); G(q) (7,); h(q, dq) = C dq + G (7,);
      J(q) (2, 7) x, z rows of the stance (right) toe Jacobian; dJdq(q, dq) (2,) its drift;
      J_swing, dJdq_swing likewise for the left toe; p_stance(q), p_swing(q) (2,) toe
      positions [m]; f(x, u) (14,) stance-constrained dynamics dx/dt;
      grf(x, u) (2,) [N] ground force on the stance toe (x, z);
      residual(x, u, ddq, lam) (9,) implicit form of the same dynamics;
      impact(x) -> (x_plus (14,), impulse (2,) [N s], v_trailing (2,) [m/s]):
      rigid swing-toe impact, then relabel; guard(x, h) swing toe z minus h [m];
      energy(x) [J]; com(q) (2,) [m].
    """

    coordinates = (
        "base_x",
        "base_z",
        "base_pitch",
        "q1_right",
        "q2_right",
        "q1_left",
        "q2_left",
    )
    q_names = ("x", "z", "pitch", "q1_right", "q2_right", "q1_left", "q2_left")
    input_names = ("u_q1_right", "u_q2_right", "u_q1_left", "u_q2_left")
    actuated = ("q1_right", "q2_right", "q1_left", "q2_left")
    nu = 4

    def __init__(
        self,
        urdf_path: str | Path | None = None,
        stance_frame: str = "right_toe",
        swing_frame: str = "left_toe",
    ):
        super().__init__(shipped_urdf("five_link_walker.urdf") if urdf_path is None else urdf_path)
        self.nx = 2 * self.nv
        self.state_names = self.q_names + tuple("d" + n for n in self.q_names)
        self._setup_actuation()
        self.symbolic = SymbolicModel(self.pin_model)
        self.stance_frame = stance_frame
        self.swing_frame = swing_frame
        for frame in (stance_frame, swing_frame):
            self.symbolic.frame_id(frame)  # raises with the list of frames
        self.relabel_matrix = self._relabel()
        self._build()

    @classmethod
    def from_urdf(cls, path: str | Path, **kwargs) -> Walker:
        """A walker from any URDF with the joints of :attr:`coordinates`."""
        return cls(path, **kwargs)

    # ---------------------------------------------------------------- construction
    def _setup_actuation(self) -> None:
        trans = transmissions(self._xml)
        self._require(
            self.actuated,
            trans,
            "no <transmission> for {missing}",
            f"each actuated joint ({', '.join(self.actuated)}) needs one with "
            f"<mechanicalReduction> (and optionally <rotorInertia> [kg m^2])",
        )
        self.gear_ratio = np.array([trans[j][0] for j in self.actuated])
        self.rotor_inertia = np.array([trans[j][1] for j in self.actuated])  # [kg m^2]
        # Reflected rotor inertia: a rotor turning n times faster than the joint adds
        # n^2 I_rotor to the joint's diagonal of D (Pinocchio's armature).
        armature = np.zeros(self.nv)
        B = np.zeros((self.nv, self.nu))
        for a, joint in enumerate(self.actuated):
            k = self.coordinates.index(joint)
            armature[k] = self.gear_ratio[a] ** 2 * self.rotor_inertia[a]
            B[k, a] = self.gear_ratio[a]
        self.armature = armature  # (7,) [kg m^2], our order
        self.B = B  # (7, 4): generalized force = B u
        arm_pin = np.zeros(self.nv)
        arm_pin[self.perm] = armature
        self.pin_model.armature = arm_pin

    def _relabel(self) -> np.ndarray:
        """Eq 9: swap the legs, keep the base (it sits at the hip, shared by both)."""
        R = np.zeros((self.nv, self.nv))
        swap = {3: 5, 4: 6, 5: 3, 6: 4}
        for k in range(self.nv):
            R[k, swap.get(k, k)] = 1.0
        return R

    def _build(self) -> None:
        sym = self.symbolic
        nv = self.nv
        q, dq = ca.SX.sym("q", nv), ca.SX.sym("dq", nv)
        u, ddq, lam = ca.SX.sym("u", self.nu), ca.SX.sym("ddq", nv), ca.SX.sym("lam", 2)
        qp, dqp = self._to_pin(q), self._to_pin(dq)
        kin = sym.kinematics(qp, dqp)  # a = 0: accelerations are the drift
        D = self._from_pin_mat(sym.mass_matrix(kin))
        h = self._from_pin_vec(sym.rnea(kin))
        p_st, J_st, drift_st = self._toe(kin, self.stance_frame)
        p_sw, J_sw, drift_sw = self._toe(kin, self.swing_frame)
        parents = self._our_parents(sym)
        tau = ca.mtimes(ca.DM(self.B), u) - h
        ddq_sol, lam_sol, factor = _constrained_dynamics(D, parents, tau, J_st, drift_st)
        kin_a = sym.kinematics(qp, dqp, self._to_pin(ddq))
        r_dyn = self._from_pin_vec(sym.rnea(kin_a)) - ca.mtimes(ca.DM(self.B), u)
        r_dyn = r_dyn - ca.mtimes(J_st.T, lam)
        r_con = ca.mtimes(J_st, ddq) + drift_st
        impact = _rigid_impact(factor, parents, J_sw, J_st, q, dq, self.relabel_matrix)
        com = self._from_pin_com(sym, kin)
        g = float(-self.pin_model.gravity.linear[2])
        energy = 0.5 * ca.mtimes([dq.T, D, dq]) + self.total_mass * g * com[1]
        expr = dict(
            D=D,
            C=self._from_pin_mat(sym.coriolis_matrix(kin)),
            G=self._from_pin_vec(sym.gravity_vector(qp)),
            h=h,
            J=J_st,
            dJdq=drift_st,
            J_swing=J_sw,
            dJdq_swing=drift_sw,
            p_stance=p_st,
            p_swing=p_sw,
            dx=ca.vertcat(dq, ddq_sol),
            lam=lam_sol,
            residual=ca.vertcat(r_dyn, r_con),
            impact=impact,
            energy=energy,
            com=com,
        )
        self._register(q, dq, u, ddq, lam, expr)

    def _toe(self, kin, frame: str):
        """(position (2,), Jacobian (2, 7), drift (2,)) of a toe frame: x, z rows."""
        sym = self.symbolic
        _, p = sym.frame_placement(kin, frame)
        J6 = sym.frame_jacobian(kin, frame)
        drift = sym.frame_classical_acceleration(kin, frame)
        return p[[0, 2]], ca.densify(J6[[0, 2], :][:, self.perm]), drift[[0, 2]]

    def _register(self, q, dq, u, ddq, lam, e: dict) -> None:
        """The checked casadi.Functions of the expressions ``e``."""
        x, h_stair = ca.vertcat(q, dq), ca.SX.sym("h")
        qn, xn, un = self.q_names, self.state_names, self.input_names
        self.D = _checked("D", [q], [e["D"]], ["q"], ["D"], [qn])
        self.C = _checked("C", [q, dq], [e["C"]], ["q", "dq"], ["C"], [qn, qn])
        self.G = _checked("G", [q], [e["G"]], ["q"], ["G"], [qn])
        self.h = _checked("h", [q, dq], [e["h"]], ["q", "dq"], ["h"], [qn, qn])
        self.J = _checked("J", [q], [e["J"]], ["q"], ["J"], [qn])
        self.dJdq = _checked("dJdq", [q, dq], [e["dJdq"]], ["q", "dq"], ["dJdq"], [qn, qn])
        self.J_swing = _checked("J_swing", [q], [e["J_swing"]], ["q"], ["J_swing"], [qn])
        self.dJdq_swing = _checked(
            "dJdq_swing", [q, dq], [e["dJdq_swing"]], ["q", "dq"], ["dJdq_swing"], [qn, qn]
        )
        self.p_stance = _checked("p_stance", [q], [e["p_stance"]], ["q"], ["p"], [qn])
        self.p_swing = _checked("p_swing", [q], [e["p_swing"]], ["q"], ["p"], [qn])
        self.f = _checked("f", [x, u], [e["dx"]], ["x", "u"], ["dx"], [xn, un])
        self.grf = _checked("grf", [x, u], [e["lam"]], ["x", "u"], ["lam"], [xn, un])
        self.residual = _checked(
            "residual",
            [x, u, ddq, lam],
            [e["residual"]],
            ["x", "u", "ddq", "lam"],
            ["r"],
            [xn, un, qn, ("lam_x", "lam_z")],
        )
        self.impact = _impact_function("impact", x, e["impact"], xn)
        guard = e["p_swing"][1] - h_stair
        self.guard = _checked("guard", [x, h_stair], [guard], ["x", "h"], ["g"], [xn, ("h",)])
        self.energy = _checked("energy", [x], [e["energy"]], ["x"], ["E"], [xn])
        self.com = _checked("com", [q], [e["com"]], ["q"], ["com"], [qn])

    def _from_pin_com(self, sym: SymbolicModel, kin) -> ca.SX:
        c = sym.center_of_mass(kin)
        return ca.vertcat(c[0], c[2])

    # ------------------------------------------------------------------- helpers
    def scaled_dynamics(self, mass_scale: float = 1.0, input_scale: float = 1.0):
        """(f, grf, impact) of a walker whose mass matrix is ``mass_scale`` D(q) and whose
        input matrix is ``input_scale`` B, C and G nominal: the study's model mismatch
        (Section VI-B) for a plant that differs from the controller's model. The
        nominal scales return the walker's own functions."""
        mass_scale = positive(mass_scale, "mass_scale", "1", ModelError)
        input_scale = positive(input_scale, "input_scale", "1", ModelError)
        if mass_scale == 1.0 and input_scale == 1.0:
            return self.f, self.grf, self.impact
        key = (float(mass_scale), float(input_scale))
        cache = self.__dict__.setdefault("_scaled", {})
        if key not in cache:
            cache[key] = self._scaled_functions(*key)
        return cache[key]

    def _scaled_functions(self, mass_scale: float, input_scale: float):
        nv = self.nv
        q, dq, u = ca.SX.sym("q", nv), ca.SX.sym("dq", nv), ca.SX.sym("u", self.nu)
        x = ca.vertcat(q, dq)
        D = mass_scale * self.D(q)
        J, drift = self.J(q), self.dJdq(q, dq)
        parents = self._our_parents(self.symbolic)
        tau = input_scale * ca.mtimes(ca.DM(self.B), u) - self.h(q, dq)
        ddq, lam, factor = _constrained_dynamics(D, parents, tau, J, drift)
        impact = _rigid_impact(factor, parents, self.J_swing(q), J, q, dq, self.relabel_matrix)
        xn, un = self.state_names, self.input_names
        tag = f"_m{mass_scale:g}_b{input_scale:g}".replace(".", "p")
        f = _checked("f" + tag, [x, u], [ca.vertcat(dq, ddq)], ["x", "u"], ["dx"], [xn, un])
        grf = _checked("grf" + tag, [x, u], [lam], ["x", "u"], ["lam"], [xn, un])
        return f, grf, _impact_function("impact" + tag, x, impact, xn)

    def mass_scaled(self) -> tuple[ca.Function, ca.Function]:
        """(stance (x, u, s) -> (dx/dt (14,), lam (2,) [N]), residual (x, u, ddq, lam, s)
        -> r (9,)) of the walker whose mass matrix is s D(q), C and G nominal, as in
        :meth:`scaled_dynamics` but with the scale s an input: the model of a plan made
        on an estimate of the plant's mass scale. At s = 1 they are f, grf and residual."""
        if "_mass_scaled" not in self.__dict__:
            self._mass_scaled = self._mass_scaled_functions()
        return self._mass_scaled

    def _mass_scaled_functions(self) -> tuple[ca.Function, ca.Function]:
        nv = self.nv
        q, dq, u = ca.SX.sym("q", nv), ca.SX.sym("dq", nv), ca.SX.sym("u", self.nu)
        ddq, lam, s = ca.SX.sym("ddq", nv), ca.SX.sym("lam", 2), ca.SX.sym("s")
        x, D = ca.vertcat(q, dq), self.D(q)
        tau = ca.mtimes(ca.DM(self.B), u) - self.h(q, dq)
        parents = self._our_parents(self.symbolic)
        ddq_s, lam_s, _ = _constrained_dynamics(s * D, parents, tau, self.J(q), self.dJdq(q, dq))
        r = self.residual(x, u, ddq, lam)
        # s D ddq + h - B u - J^T lam is the nominal residual plus (s - 1) D ddq
        r = r + ca.vertcat((s - 1) * ca.mtimes(D, ddq), ca.DM.zeros(r.numel() - nv, 1))
        stance = ca.Function(
            "stance_scaled",
            [x, u, s],
            [ca.vertcat(dq, ddq_s), lam_s],
            ["x", "u", "s"],
            ["dx", "lam"],
        )
        residual = ca.Function(
            "residual_scaled", [x, u, ddq, lam, s], [r], ["x", "u", "ddq", "lam", "s"], ["r"]
        )
        return stance, residual

    def relabel(self, x: np.ndarray) -> np.ndarray:
        """Eq 9 on a state (14,): swap the legs."""
        x = self.check_state(x)
        R = self.relabel_matrix
        return np.concatenate([R @ x[: self.nv], R @ x[self.nv :]])

    def node_counts(self) -> dict[str, int]:
        """SX instruction counts of the main expression graphs."""
        q = ca.SX.sym("q", self.nv)
        dq = ca.SX.sym("dq", self.nv)
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        out = {}
        for name, fun, args in [
            ("D", self.D, [q]),
            ("h", self.h, [q, dq]),
            ("C", self.C, [q, dq]),
            ("f", self.f, [x, u]),
        ]:
            out[name] = ca.Function(name, args, [fun(*args)]).n_instructions()
        return out


class CartPole(_Robot):
    """The cart-pole of the study (Section III, Table I).

    q = [x, theta] (cart position [m], pole angle [rad], theta = pi upright),
    x = [q, dq] (4,), u = force on the cart [N] (1,).
    casadi.Functions: D(q), C(q, dq), G(q), h(q, dq), f(x, u).
    """

    coordinates = ("cart", "pole")
    q_names = ("x", "theta")
    input_names = ("force",)
    nu = 1

    def __init__(self, urdf_path: str | Path | None = None):
        super().__init__(shipped_urdf("cartpole.urdf") if urdf_path is None else urdf_path)
        self.nx = 2 * self.nv
        self.state_names = self.q_names + tuple("d" + n for n in self.q_names)
        self.B = np.array([[1.0], [0.0]])  # the force pushes the cart along x
        self.symbolic = SymbolicModel(self.pin_model)
        self._build()

    @classmethod
    def from_urdf(cls, path: str | Path) -> CartPole:
        return cls(path)

    def _build(self) -> None:
        sym = self.symbolic
        q = ca.SX.sym("q", self.nv)
        dq = ca.SX.sym("dq", self.nv)
        u = ca.SX.sym("u", self.nu)
        x = ca.vertcat(q, dq)
        kin = sym.kinematics(self._to_pin(q), self._to_pin(dq))
        D = self._from_pin_mat(sym.mass_matrix(kin))
        C = self._from_pin_mat(sym.coriolis_matrix(kin))
        h = self._from_pin_vec(sym.rnea(kin))
        G = self._from_pin_vec(sym.gravity_vector(self._to_pin(q)))
        parents = self._our_parents(sym)
        L, d = ltdl(D, parents)
        ddq = ltdl_solve(L, d, parents, ca.mtimes(ca.DM(self.B), u) - h)
        qn, xn = self.q_names, self.state_names
        self.D = _checked("D", [q], [D], ["q"], ["D"], [qn])
        self.C = _checked("C", [q, dq], [C], ["q", "dq"], ["C"], [qn, qn])
        self.G = _checked("G", [q], [G], ["q"], ["G"], [qn])
        self.h = _checked("h", [q, dq], [h], ["q", "dq"], ["h"], [qn, qn])
        self.f = _checked(
            "f", [x, u], [ca.vertcat(dq, ddq)], ["x", "u"], ["dx"], [xn, self.input_names]
        )

    @property
    def pole_length(self) -> float:
        """Distance [m] from the pole joint to the pole's point mass."""
        jid = self.pin_model.getJointId("pole")
        return float(np.linalg.norm(self.pin_model.inertias[jid].lever))


def _constrained_dynamics(D, parents: list[int], tau, J, drift):
    """(ddq, lam, (L, d)) of D ddq = tau + J^T lam with J ddq + drift = 0, by the
    tree-sparse L^T diag L factor of D (never an inverse)."""
    L, d = ltdl(D, parents)
    Y = ltdl_solve(L, d, parents, ca.horzcat(tau, J.T))
    Dinv_tau, Dinv_Jt = Y[:, 0], Y[:, 1:]
    lam = solve_spd(ca.mtimes(J, Dinv_Jt), -drift - ca.mtimes(J, Dinv_tau))
    return Dinv_tau + ca.mtimes(Dinv_Jt, lam), lam, (L, d)


def _rigid_impact(factor, parents: list[int], J_sw, J_st, q, dq, relabel: np.ndarray):
    """Rigid impact of the swing toe, then the leg relabel (eqs 9-11):
    D (dq+ - dq-) = J_sw^T Lambda, J_sw dq+ = 0, the stance toe free to leave the ground.
    Returns (x_plus, impulse Lambda [N s], velocity of the old stance toe [m/s])."""
    L, d = factor
    Z = ltdl_solve(L, d, parents, J_sw.T)
    impulse = solve_spd(ca.mtimes(J_sw, Z), -ca.mtimes(J_sw, dq))
    dq_plus = dq + ca.mtimes(Z, impulse)
    v_trailing = ca.mtimes(J_st, dq_plus)
    Rm = ca.DM(relabel)
    x_plus = ca.vertcat(ca.mtimes(Rm, q), ca.mtimes(Rm, dq_plus))
    return x_plus, impulse, v_trailing


def _impact_function(name: str, x, outputs, state_names) -> CheckedFunction:
    return _checked(
        name, [x], list(outputs), ["x"], ["x_plus", "impulse", "v_trailing"], [state_names]
    )


def _check_vector(x, names: Sequence[str], label: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise StateError(f"{label} must be numeric, got {type(x).__name__}") from None
    if arr.size != len(names) or (arr.ndim > 1 and max(arr.shape) != arr.size):
        raise StateError(
            f"{label} has shape {arr.shape}; expected ({len(names)},) = [{', '.join(names)}]"
        )
    arr = arr.reshape(-1)
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        k = int(bad[0])
        raise StateError(f"{label}[{k}] ({names[k]}) is {arr[k]}; every entry must be finite")
    return arr


@functools.cache
def default_walker() -> Walker:
    """The shipped walker, built once per process (the NLPs and controllers built for
    it are kept per walker, so they are built once too)."""
    return Walker()
