"""The package's default controller against Crocoddyl and mim_solvers, side by side.

The same problem on both sides: track the 0.05 m up gait with N = 10, dt = 5 ms, a
shrinking horizon (stages past the reference end weighted ``DEAD_WEIGHT``), a cold start
from the reference window at the first sample and the shifted solution after; the
project's hybrid plant (RK4, touchdown located) closes every loop.

Peer model: the URDF's three base joints replaced by one composite root joint (PX, PZ,
RY), so that ``ActuationModelFloatingBase`` leaves the base unactuated; the rotors'
reflected inertia as armature; the peer's torque is the joint torque, gear x the
package's motor torque. Stance toe pinned by a rigid contact (Baumgarte gains 0):
``ContactModel2D`` for FDDP, ``ContactModel3D`` in the world-aligned frame for CSQP
(the friction cone needs the world-frame force). Cost: the package's, term by term
(running weights 2/dt Q and 2/dt R / gear^2, terminal 2 P; Q on the 14 states with the
base x, z and their rates at 0, i.e. the package's 10 stance coordinates). CSQP gets
the package's rows: |u| <= 10 N m, lambda_z >= 10 N, |lambda_x| <= 0.5 lambda_z.

Modes (interleaved per sample, the order of the controllers rotated every sample):
- ``closed``: every controller drives its own plant from the gait's first state to
  touchdown;
- ``same``: every controller is given the states of the package's closed loop, each
  warm-started from its own previous solution.
Reported per controller: the median step time [ms] (the whole ``step`` call), the
median over samples of its time over the package's time at the same sample, and in
closed loop the position rms against the reference and the touchdown's landing offset.

Run in its own environment (the Crocoddyl wheels need pin 4.0.0; see
``docs/benchmark.md``):

    OMP_NUM_THREADS=1 python benchmarks/peers/crocoddyl.py --repeats 5 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
# this file is named like the package it measures: import that package, not this file
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]

import crocoddyl  # noqa: E402
import mim_solvers  # noqa: E402  (after crocoddyl: it needs crocoddyl's bindings loaded)
import pinocchio as pin  # noqa: E402

from fivelink import limits  # noqa: E402
from fivelink.control.stance_nmpc import tracking_controller  # noqa: E402
from fivelink.gaits.library import default_library  # noqa: E402
from fivelink.plant.events import FailureLimits  # noqa: E402
from fivelink.plant.hybrid import HybridPlant  # noqa: E402
from fivelink.robot.model import default_walker, shipped_urdf  # noqa: E402
from fivelink.study.track import TrackConfig  # noqa: E402
from fivelink.world.staircase import Staircase  # noqa: E402

HEIGHT, N, DT = 0.05, 10, limits.DT
DEAD_WEIGHT = 1e-3  # the package's default (nmpc.TrackingNMPC)
BASE = ("base_x", "base_z", "base_pitch")
ACTUATED = ("q1_right", "q2_right", "q1_left", "q2_left")  # the package's input order


def peer_model(walker):
    """(pinocchio model with the composite root joint, the pinocchio v index of every
    package coordinate, gear ratios)."""
    tree = ET.parse(shipped_urdf("five_link_walker.urdf"))
    root = tree.getroot()
    for joint in list(root.findall("joint")):
        if joint.get("name") in BASE:
            root.remove(joint)
    base_links = {"world", "base_x_link", "base_z_link"}
    for link in list(root.findall("link")):
        if link.get("name") in base_links:
            root.remove(link)
    for tr in list(root.findall("transmission")):
        root.remove(tr)
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as fh:
        tree.write(fh, encoding="unicode")
        path = fh.name
    rootj = pin.JointModelComposite(pin.JointModelPX())
    rootj.addJoint(pin.JointModelPZ())
    rootj.addJoint(pin.JointModelRY())
    model = pin.buildModelFromUrdf(path, rootj, "root_joint")
    os.unlink(path)
    assert model.nq == 7 and model.nv == 7
    v_of = [0, 1, 2] + [int(model.joints[model.getJointId(j)].idx_v) for j in ACTUATED]
    arm = np.zeros(7)
    for a, _j in enumerate(ACTUATED):
        arm[v_of[3 + a]] = walker.gear_ratio[a] ** 2 * walker.rotor_inertia[a]
    model.armature = arm
    return model, np.array(v_of), np.asarray(walker.gear_ratio, float)


class PeerMPC:
    """Crocoddyl FDDP / mim_solvers SQP or CSQP on the package's tracking problem."""

    def __init__(self, walker, x_ref, u_ref, solver: str, constraints: bool = False):
        self.model, v_of, self.gear = peer_model(walker)
        self.xi = np.concatenate([v_of, 7 + v_of])  # peer index of package state entry
        self.ui = v_of[3:] - 3  # peer input index of package input a
        self.T = x_ref.shape[1] - 1
        self.xr = [self._x(x_ref[:, i]) for i in range(self.T + 1)]
        self.ur = [self._u(u_ref[:, i]) for i in range(self.T)]
        self.u_max = limits.U_MAX * self.gear
        self.state = crocoddyl.StateMultibody(self.model)
        self.act = crocoddyl.ActuationModelFloatingBase(self.state)
        self.fid = self.model.getFrameId(walker.stance_frame)
        self.constraints = constraints
        q = np.ones(14)
        q[[0, 1, 7, 8]] = 0.0  # the base position and rate: not in the stance coordinates
        self._qc = self._x(q)  # state weights in the peer's order
        self._rc = np.ones(4)[np.argsort(self.ui)]  # input weights in the peer's order
        self._keep, self.x_res, self.u_res, self.x_items, self.u_items, self.mgrs = (
            [],
            [],
            [],
            [],
            [],
            [],
        )
        running = []
        for _ in range(N):
            iam, costs, xres, ures, mgr = self._node(False)
            running.append(iam)
            self.x_res.append(xres)
            self.u_res.append(ures)
            self.x_items.append(costs.costs["x"])
            self.u_items.append(costs.costs["u"])
            self.mgrs.append(mgr)
        term, tcosts, self.term_res, _, _ = self._node(True)
        self.term_item = tcosts.costs["x"]
        self._keep += running + [term]
        self.problem = crocoddyl.ShootingProblem(self.xr[0].copy(), running, term)
        self.problem.nthreads = 1
        self.solver = self._solver(solver)
        self._live = None
        self._prev = None

    def _node(self, terminal: bool):
        """One node: (integrated action model, its cost sum, state residual, control
        residual, constraint manager)."""
        state, nu, fid = self.state, self.act.nu, self.fid
        qc, rc = self._qc, self._rc
        three_d = self.constraints
        contacts = crocoddyl.ContactModelMultiple(state, nu)
        if three_d:
            c = crocoddyl.ContactModel3D(
                state, fid, np.zeros(3), pin.LOCAL_WORLD_ALIGNED, nu, np.zeros(2)
            )
        else:
            c = crocoddyl.ContactModel2D(state, fid, np.zeros(2), nu, np.zeros(2))
        contacts.addContact("stance", c)
        costs = crocoddyl.CostModelSum(state, nu)
        wx = 2.0 * qc if terminal else 2.0 / DT * qc
        xres = crocoddyl.ResidualModelState(state, self.xr[0].copy(), nu)
        xcost = crocoddyl.CostModelResidual(state, crocoddyl.ActivationModelWeightedQuad(wx), xres)
        costs.addCost("x", xcost, 1.0)
        keep = [contacts, c, costs, xres, xcost]
        ures = None
        if not terminal:
            wu = 2.0 / DT * rc / self.gear[np.argsort(self.ui)] ** 2
            ures = crocoddyl.ResidualModelControl(state, self.ur[0].copy())
            ucost = crocoddyl.CostModelResidual(
                state, crocoddyl.ActivationModelWeightedQuad(wu), ures
            )
            costs.addCost("u", ucost, 1.0)
            keep += [ures, ucost]
        damping = 1e-12 if three_d else 0.0
        mgr = None
        if self.constraints and not terminal:
            mgr = crocoddyl.ConstraintModelManager(state, nu)
            ub = self.u_max[np.argsort(self.ui)]
            tau = crocoddyl.ResidualModelControl(state, nu)
            mgr.addConstraint("tau", crocoddyl.ConstraintModelResidual(state, tau, -ub, ub))
            cone = crocoddyl.FrictionCone(
                np.eye(3), limits.MU_CONTROL, 2, False, limits.NORMAL_FORCE_MIN_CONTROL
            )
            cres = crocoddyl.ResidualModelContactFrictionCone(state, fid, cone, nu, True)
            mgr.addConstraint(
                "cone", crocoddyl.ConstraintModelResidual(state, cres, cone.lb, cone.ub)
            )
            dam = crocoddyl.DifferentialActionModelContactFwdDynamics(
                state, self.act, contacts, costs, mgr, damping, True
            )
            keep += [tau, cone, cres, mgr]
        else:
            dam = crocoddyl.DifferentialActionModelContactFwdDynamics(
                state, self.act, contacts, costs, damping, False
            )
        iam = crocoddyl.IntegratedActionModelEuler(dam, 0.0 if terminal else DT)
        self._keep += [*keep, dam]
        return iam, costs, xres, ures, mgr

    def _solver(self, solver: str):
        if solver == "fddp":
            return crocoddyl.SolverFDDP(self.problem)
        if solver not in ("sqp", "csqp"):
            raise ValueError(f"solver {solver!r}: valid are fddp, sqp, csqp")
        out = (mim_solvers.SolverSQP if solver == "sqp" else mim_solvers.SolverCSQP)(self.problem)
        out.with_callbacks = False
        out.use_filter_line_search = False
        return out

    def _x(self, x):
        out = np.empty(14)
        out[self.xi] = x
        return out

    def _u(self, u):
        out = np.empty(4)
        out[self.ui] = self.gear * u
        return out

    def step(self, x, k):
        """The package's motor torques (4,) at the plant state x (14,), sample k."""
        T = self.T
        live = N if T - k >= N else max(T - k, 1)
        ix = np.minimum(k + np.arange(N + 1), T)
        iu = np.minimum(k + np.arange(N), T - 1)
        for j in range(N):
            self.x_res[j].reference = self.xr[ix[j]]
            self.u_res[j].reference = self.ur[iu[j]]
        self.term_res.reference = self.xr[ix[N]]
        if self._live != live:  # the package's shrinking horizon
            for j in range(N):
                c, t = (1.0 if j < live else DEAD_WEIGHT), (1.0 if j == live else 0.0)
                self.x_items[j].weight = c + t
                self.u_items[j].weight = c
                if self.mgrs[j] is not None:
                    for name in ("tau", "cone"):
                        self.mgrs[j].changeConstraintStatus(name, j < live)
            self.term_item.weight = 1.0 if live == N else 0.0
            self._live = live
        xc = self._x(x)
        self.problem.x0 = xc
        if self._prev is None:
            xs = [xc] + [self.xr[i] for i in ix[1:]]
            us = [np.clip(self.ur[i], -self.u_max[self.ui], self.u_max[self.ui]) for i in iu]
        else:
            pxs, pus = self._prev
            xs = [xc, *pxs[2:], pxs[-1]]
            us = [*pus[1:], pus[-1]]
        self.solver.solve(xs, us, 1, False)
        sxs, sus = list(self.solver.xs), list(self.solver.us)
        self._prev = ([np.array(v) for v in sxs], [np.array(v) for v in sus])
        return np.asarray(sus[0])[self.ui] / self.gear


def plant(walker):
    stairs = Staircase.from_rises([HEIGHT])
    return HybridPlant.perturbed(
        walker, stairs, TrackConfig(), limits.U_MAX, FailureLimits(friction=limits.GROUND_FRICTION)
    )


def run(repeats: int, modes=("closed", "same")) -> dict:
    walker = default_walker()
    gait = default_library().get(HEIGHT, "up")
    x_ref, u_ref = gait.sample(DT)
    T = u_ref.shape[1]
    make = {
        "package default (RTI, generated C)": lambda: tracking_controller(
            walker, x_ref, u_ref, N=N
        ),
        "Crocoddyl FDDP, 1 iteration": lambda: PeerMPC(walker, x_ref, u_ref, "fddp"),
        "mim_solvers SQP, 1 iteration": lambda: PeerMPC(walker, x_ref, u_ref, "sqp"),
        "mim_solvers CSQP, 1 iteration, same rows": lambda: PeerMPC(
            walker, x_ref, u_ref, "csqp", constraints=True
        ),
    }
    names = list(make)
    ours = names[0]
    ctls = {n: f() for n, f in make.items()}
    out = {"repeats": repeats, "N": N, "modes": {}}
    states = None
    for mode in modes:
        times = {n: [] for n in names}  # per repeat, per sample [s]
        quality = {n: [] for n in names}
        for _rep in range(repeats):
            for c in ctls.values():  # a cold start for everyone
                if hasattr(c, "reset"):
                    # the reference set anew: every sample's problem data is built
                    # again, as in a loop that meets each sample once
                    c.set_reference(x_ref, u_ref)
                    c.reset()
                else:
                    c._prev = None
            plants = {n: plant(walker) for n in names}
            xs = {n: x_ref[:, 0].copy() for n in names}
            done = {n: False for n in names}
            traj = {n: [x_ref[:, 0].copy()] for n in names}
            rep_t = {n: [] for n in names}
            steps = T + 20 if mode == "closed" else len(states) - 1
            for k in range(steps):
                order = names[k % len(names) :] + names[: k % len(names)]
                for n in order:
                    if done[n]:
                        continue
                    x = xs[n] if mode == "closed" else states[k]
                    t0 = time.perf_counter()
                    res = ctls[n].step(x, k)
                    rep_t[n].append(time.perf_counter() - t0)
                    u = res.u0 if hasattr(res, "u0") else res
                    if mode == "closed":
                        p = plants[n]
                        xs[n] = p.step(x, p.applied_input(u))
                        traj[n].append(xs[n].copy())
                        if p.last_event is not None or p.stop_on_failure(xs[n], k):
                            done[n] = True
                    else:  # the plant step still runs: the same cache conditions
                        plants[n].step(x, plants[n].applied_input(u))
                if mode == "closed" and all(done.values()):
                    break
            if mode == "closed" and states is None:
                states = traj[ours]
            for n in names:
                times[n].append(np.array(rep_t[n]))
                if mode == "closed":
                    quality[n].append(_quality(traj[n], plants[n], x_ref))
        out["modes"][mode] = _summary(names, ours, times, quality)
    return out


def _quality(traj, plant, x_ref) -> dict:
    X = np.array(traj).T
    pre = X.shape[1] - (1 if plant.events else 0)
    ref = np.hstack([x_ref, np.repeat(x_ref[:, -1:], max(0, pre - x_ref.shape[1]), axis=1)])
    err = np.linalg.norm(X[:7, :pre] - ref[:7, :pre], axis=0)
    event = plant.events[0] if plant.events else None
    return {
        "pos_err_rms": float(np.sqrt(np.mean(err**2))),
        "landing_offset_mm": None if event is None else 1e3 * float(event.landing_offset_m),
        "touchdown": event is not None,
    }


def _summary(names, ours, times, quality) -> dict:
    rows = {}
    for n in names:
        ratios = []
        for rep_ours, rep_n in zip(times[ours], times[n]):
            m = min(len(rep_ours), len(rep_n))
            ratios.append(rep_n[:m] / rep_ours[:m])
        every = np.concatenate(times[n])
        row = {
            "step_ms_median": 1e3 * float(np.median(every)),
            "step_ms_mean": 1e3 * float(np.mean(every)),
            "step_ms_p95": 1e3 * float(np.percentile(every, 95)),
            "ratio_to_package_median": float(np.median(np.concatenate(ratios))),
            # total time over the package's total: what the medians leave out
            "ratio_of_means": float(np.mean(every) / np.mean(np.concatenate(times[ours]))),
        }
        if quality[n]:
            row["pos_err_rms"] = float(np.median([q["pos_err_rms"] for q in quality[n]]))
            offs = [
                q["landing_offset_mm"] for q in quality[n] if q["landing_offset_mm"] is not None
            ]
            row["landing_offset_mm"] = float(np.median(offs)) if offs else None
        rows[n] = row
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    out = run(args.repeats)
    for mode, rows in out["modes"].items():
        print(
            f"\n{mode}: {'closed loop' if mode == 'closed' else 'same states'}, "
            f"{args.repeats} repeats"
        )
        print(
            "| controller | step ms median / mean / p95 | ratio to the package: median "
            "/ of means | pos rms | landing mm |"
        )
        print("|---|---|---|---|---|")
        for n, r in rows.items():
            pos = r.get("pos_err_rms")
            land = r.get("landing_offset_mm")
            print(
                f"| {n} | {r['step_ms_median']:.4g} / {r['step_ms_mean']:.4g} / "
                f"{r['step_ms_p95']:.4g} | {r['ratio_to_package_median']:.3g} / "
                f"{r['ratio_of_means']:.3g} | "
                f"{'-' if pos is None else f'{pos:.5f}'} | "
                f"{'-' if land is None else f'{land:.2f}'} |"
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
