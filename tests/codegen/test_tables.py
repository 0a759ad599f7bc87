"""Packed integer tables: the tokens give back the table exactly, in Python and in the
compiled library, and periodic tables (an OCP's) pack to a size that does not grow with
the number of periods."""

from __future__ import annotations

import os

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import codegen
from codegen.compile import DEFAULT_ENV, compile_solver
from codegen.tables import pack, pack_tables, unpack

_INT = st.integers(min_value=-(2**40), max_value=2**40)


@settings(max_examples=200, deadline=None)
@given(st.lists(_INT, max_size=300))
def test_any_table_unpacks_to_itself(values):
    assert unpack(pack(values)) == values


@settings(max_examples=100, deadline=None)
@given(
    head=st.lists(_INT, max_size=20),
    period=st.lists(st.integers(0, 50), min_size=1, max_size=30),
    repeats=st.integers(0, 40),
    tail=st.lists(_INT, max_size=20),
)
def test_a_periodic_table_unpacks_to_itself(head, period, repeats, tail):
    """Stage-periodic differences (the shape of a sparsity pattern over stages), with
    ends of their own: the copies, which may overlap their source, reproduce it."""
    values, last = list(head), head[-1] if head else 0
    for _ in range(repeats):
        for step in period:
            last += step
            values.append(last)
    values += tail
    assert unpack(pack(values)) == values


def _banded(n_stages: int, block: int = 6) -> list[int]:
    """The compressed sparsity pattern (as CasADi's generated C writes it) of a
    block-bidiagonal matrix: the shape of an OCP's tables."""
    n = n_stages * block
    pattern = np.zeros((n, n))
    for k in range(n_stages):
        pattern[k * block : (k + 2) * block, k * block : (k + 1) * block] = 1.0
    return [int(v) for v in ca.sparsify(ca.DM(pattern)).sparsity().compress()]


def test_periodic_tables_pack_to_a_size_independent_of_the_periods():
    """Packed, 10 and 100 periods differ by the two ends' tokens only: within 64
    tokens, against 10x the values."""
    short, long = _banded(10), _banded(100)
    assert len(long) > 9 * len(short)
    assert abs(len(pack(long)) - len(pack(short))) <= 64, (len(pack(short)), len(pack(long)))


def _sparse_function(n_stages: int) -> ca.Function:
    """A function with a block-banded sparse output: its generated C holds the
    output's sparsity pattern as a large integer table."""
    x = ca.SX.sym("x", 6 * n_stages)
    rows = []
    for k in range(n_stages):
        blk = x[6 * k : 6 * k + 6]
        nxt = x[6 * k + 6 : 6 * k + 12] if k + 1 < n_stages else ca.SX.zeros(0)
        rows.append(ca.sin(blk) * ca.sum1(ca.vertcat(blk, nxt)))
    return ca.Function("banded_fn", [x], [ca.jacobian(ca.vertcat(*rows), x)])


def test_source_without_large_tables_is_unchanged():
    source = "static const casadi_int casadi_s0[5] = {1, 1, 0, 1, 0};\n"
    assert pack_tables(source) == source


@pytest.mark.skipif(
    os.environ.get("FIVELINK_NO_CC") == "1",
    reason="FIVELINK_NO_CC=1: no compiler wanted, so no library to load",
)
def test_compiled_library_unpacks_its_tables(tmp_path, monkeypatch):
    """The library's own sparsity pattern (read from the unpacked table through the
    loaded function) and values equal the in-process function's."""
    monkeypatch.setenv(DEFAULT_ENV, str(tmp_path / "cache"))
    fun = _sparse_function(40)
    source, _ = codegen.generate_source(fun)
    assert "_packed[" in source and "fl_unpack_tables" in source
    compiled = compile_solver(fun)
    loaded = compiled.function
    assert loaded.sparsity_out(0) == fun.sparsity_out(0)
    x = np.linspace(-1.0, 1.0, fun.size1_in(0))
    # the same operations in the same order: equal to the last bits
    np.testing.assert_array_equal(np.array(loaded(x)), np.array(fun(x)))
