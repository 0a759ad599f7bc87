"""A plan against a deadline without virtual constraints: the NLP loses exactly their
rows and their coefficients, and the plan it returns still describes itself by
polynomials fitted to its joints."""

from dataclasses import replace

import numpy as np

from fivelink.gaits.bezier import bezier
from fivelink.gaits.library import default_library
from fivelink.gaits.problems import perturbed_step_plan, step_plan_options, transition_problem
from fivelink.robot.coordinates import ACTUATED
from fivelink.robot.model import default_walker


def _options(virtual_constraints: bool):
    gait = default_library().seed(0.10)
    return replace(step_plan_options(gait, fast=True), virtual_constraints=virtual_constraints)


def test_a_plan_without_virtual_constraints_drops_their_rows_and_coefficients():
    walker = default_walker()
    with_vc = transition_problem(walker, _options(True), 100.0, True, True)
    without = transition_problem(walker, _options(False), 100.0, True, True)
    nodes = with_vc.options.nodes
    # q[3:7] and dq[3:7] at every free node, ddq[3:7] at the first
    assert with_vc.n_constraints - without.n_constraints == 8 * nodes + 4
    start, rows, cols = without._blocks["bezier"]
    fixed = slice(start, start + rows * cols)
    assert np.all(without._lbw[fixed] == without._ubw[fixed])
    assert np.all(with_vc._lbw[fixed] < with_vc._ubw[fixed])


def test_a_plan_without_virtual_constraints_fits_its_polynomials_to_its_joints():
    gait = default_library().seed(0.10)
    plan = perturbed_step_plan(default_walker(), gait, gait, _options(False), gait)
    assert plan.meta["status"] == "Solve_Succeeded"
    s = plan.t / plan.duration
    fitted = np.column_stack([np.array(bezier(plan.bezier, si)).ravel() for si in s])
    # a least-squares fit of degree 7 to a smooth joint motion of one step: within
    # 10 mrad at the nodes (1.0 mrad on this plan; its joints carry no polynomial)
    assert np.abs(fitted - plan.x[ACTUATED]).max() < 1e-2
