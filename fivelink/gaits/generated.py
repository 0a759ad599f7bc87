"""A step NLP's functions as generated C, for IPOPT in this process.

IPOPT stays in process (a plan's deadline stops it from Python,
:class:`~fivelink.gaits.deadline.StopAtDeadline`); what it calls every iteration is
compiled instead of run by CasADi's SX virtual machine: the cost and rows, the cost's
gradient, the rows' Jacobian, the Hessian of the Lagrangian and the Lagrangian's
gradient that nlpsol evaluates at the solution. On the 11-node step plan the four
functions an iteration calls took 1.2 ms from C (-O1) against 3.7 ms in the SX virtual
machine (an iteration took 6.5-7 ms in all), and the plans 10-50 % less wall time
(the bench's plan rows in different hours), MUMPS's factorizations being then half of
it; their C (8.4 MB) took 66 s to compile.

The library is compiled once per NLP (its C holds the NLP's options as constants) and
kept in the package's cache, keyed by the hash of its source
(:func:`codegen.compile_solver`); a compile that fails leaves the NLP in process, with
a warning.
"""

from __future__ import annotations

import warnings

import casadi as ca

__all__ = ["generated_functions", "GENERATED_OPT_LEVEL"]

GENERATED_OPT_LEVEL = "-O1"
"""the compiler's optimization of the generated NLP: -O0 compiled the step plan's in 25
s and ran it at 58 % of the SX virtual machine's time; -O1 in 66 s at 27 %"""


def generated_functions(name: str, w, params, cost, g, hess_lag: ca.Function) -> tuple | None:
    """(nlp function, nlpsol options) that hand IPOPT the NLP {x: w, p: params, f:
    cost, g: g} (SX) and its derivatives from one compiled library, the Hessian of the
    Lagrangian being `hess_lag` (x, p, lam_f, lam_g -> its upper triangle); None, with a
    warning, when it cannot be compiled or loaded."""
    from codegen import CodegenError, compile_solver

    from ..fileio import cache_dir

    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    lagrangian = lam_f * cost + ca.dot(lam_g, g)
    wp, names = [w, params], ["x", "p"]
    nlp = ca.Function(f"{name}_nlp", wp, [cost, g], names, ["f", "g"])
    companions = [
        ca.Function("nlp_grad_f", wp, [cost, ca.gradient(cost, w)], names, ["f", "grad_f_x"]),
        ca.Function("nlp_jac_g", wp, [g, ca.jacobian(g, w)], names, ["g", "jac_g_x"]),
        hess_lag,
        ca.Function(
            "nlp_grad",
            [w, params, lam_f, lam_g],
            [cost, g, ca.gradient(lagrangian, w), ca.gradient(lagrangian, params)],
            ["x", "p", "lam_f", "lam_g"],
            ["f", "g", "grad_gamma_x", "grad_gamma_p"],
        ),
    ]
    try:
        compiled = compile_solver(nlp, GENERATED_OPT_LEVEL, cache=cache_dir, companions=companions)
    except CodegenError as err:
        warnings.warn(
            f"the {name} NLP runs in process: its generated C failed ({err})",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    loaded = dict(zip(["nlp", "grad_f", "jac_g", "hess_lag", "nlp_grad"], compiled.functions))
    options = {
        "grad_f": loaded["grad_f"],
        "jac_g": loaded["jac_g"],
        "hess_lag": loaded["hess_lag"],
        "cache": {"nlp_grad": loaded["nlp_grad"]},
    }
    return loaded["nlp"], options
