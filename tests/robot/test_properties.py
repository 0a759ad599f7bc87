"""Properties of the walker's model over sampled states (hypothesis, derandomized so every
run draws the same examples): the relabel map is an involution, the mass matrix is
symmetric positive definite, the impact stops the new stance toe and takes energy out,
the frame maps invert each other.

Tolerances: D, J and the impact are O(1)-O(10) quantities computed by a few hundred
floating-point operations, so their round-off is ~1e-13; 1e-9 leaves four orders of
margin and still fails on any modelling error (those are O(1e-2) and up)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fivelink.robot.coordinates import (
    NQ,
    NU,
    physical_labels,
    rebase_reference,
    relabel_input,
    stance_frame,
)

PROPERTY = settings(max_examples=60, deadline=None, derandomize=True)
TOL = 1e-9


def _vector(lo, hi):
    return st.tuples(*[st.floats(a, b, allow_nan=False) for a, b in zip(lo, hi)]).map(np.array)


# base near the stairs, joints over their useful range (stance leg ahead of the hip, knees
# bent), rates of a brisk step
Q = _vector([-1.0, 0.3, -0.5, 1.8, 0.1, 2.6, 0.1], [1.0, 1.0, 0.5, 2.8, 1.5, 3.6, 1.5])
DQ = _vector([-3.0] * NQ, [3.0] * NQ)
U = _vector([-10.0] * NU, [10.0] * NU)


@PROPERTY
@given(q=Q, dq=DQ)
def test_relabel_is_an_involution(walker, q, dq):
    x = np.r_[q, dq]
    np.testing.assert_array_equal(walker.relabel(walker.relabel(x)), x)
    np.testing.assert_array_equal(physical_labels(physical_labels(q, False), False), q)


@PROPERTY
@given(u=U)
def test_relabel_input_is_an_involution(u):
    np.testing.assert_array_equal(relabel_input(relabel_input(u)), u)


@PROPERTY
@given(q=Q)
def test_mass_matrix_is_symmetric_positive_definite(walker, q):
    D = np.array(walker.D(q))
    np.testing.assert_allclose(D, D.T, atol=TOL)
    assert np.linalg.eigvalsh(D).min() > 0


@PROPERTY
@given(q=Q, dq=DQ)
def test_impact_stops_the_new_stance_toe_and_dissipates(walker, q, dq):
    x = np.r_[q, dq]
    x_plus, impulse, _ = (np.array(a).ravel() for a in walker.impact(x))
    q_plus, dq_plus = x_plus[:NQ], x_plus[NQ:]
    # after the relabel the new stance toe is the "right" one: J(q+) dq+ = 0
    v_toe = np.array(walker.J(q_plus)) @ dq_plus
    assert np.max(np.abs(v_toe)) < TOL * max(1.0, np.max(np.abs(dq)))
    # a plastic impact only takes kinetic energy out (the positions do not change)
    D_minus, D_plus = np.array(walker.D(q)), np.array(walker.D(q_plus))
    e_minus, e_plus = dq @ D_minus @ dq / 2, dq_plus @ D_plus @ dq_plus / 2
    assert e_plus <= e_minus * (1 + TOL) + TOL


@PROPERTY
@given(q=Q, dq=DQ, toe=_vector([-5.0, -2.0], [5.0, 2.0]))
def test_frame_maps_invert_each_other(q, dq, toe):
    x = np.r_[q, dq]
    np.testing.assert_allclose(stance_frame(rebase_reference(x, toe), toe), x, atol=TOL)


def test_a_violated_property_is_seen(walker):
    """The impact check above fails on a state whose toe still moves: it can fail."""
    q = np.array([0.0, 0.7, 0.1, 2.2, 0.5, 3.1, 0.7])
    dq = np.r_[np.zeros(3), 1.0, 0.0, 0.0, 0.0]
    v_toe = np.array(walker.J(q)) @ dq
    with pytest.raises(AssertionError):
        assert np.max(np.abs(v_toe)) < TOL
