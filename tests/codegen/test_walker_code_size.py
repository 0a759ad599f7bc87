"""The benchmark's problems: the five-link converged solvers' generated C does not grow
with the horizon (sizes, never times; the benchmark reports the times)."""

from __future__ import annotations

import pytest

import codegen
from fivelink.robot.model import default_walker
from fivelink.study.bench import BACKEND_CASES
from fivelink.study.track import TrackConfig, _controller, reference


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ipopt", "fatrop", "fatrop-gn", "sqp", "sqp-gn"])
def test_five_link_generated_code_size_does_not_grow_with_the_horizon(name):
    """The study's TT-NMPC (stance coordinates, 10 states): generated C at N = 100 is
    less than twice the C at N = 10, qrqp's KKT and QR fill patterns and HPIPM's block
    maps included (stored packed: codegen/tables.py). Generated, not compiled."""
    backend, options = BACKEND_CASES[name]
    sizes = []
    for N in (10, 100):
        cfg = TrackConfig(
            N=N, backend=backend, codegen=False, contact_constraints=False, solver_options=options
        )
        x_ref, u_ref = reference(cfg)
        ctl = _controller(cfg, default_walker(), x_ref, u_ref)
        source, _ = codegen.generate_source(ctl.backend.solver)
        sizes.append(len(source))
    assert sizes[1] < 2 * sizes[0], sizes
