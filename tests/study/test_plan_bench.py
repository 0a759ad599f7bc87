"""The bench's plan rows: what they measure holds (timings are reported, never
asserted)."""

from __future__ import annotations

from fivelink.study.plan_bench import PLAN_KEYS, REVEAL_RISES, STEP_PAIRS, plan_rows


def test_plan_rows_measure_every_case_to_convergence():
    """One row per kind of plan, every case counted and solved (IPOPT iterations, no
    wall-time cap); the reveals started from the last one onto their stair take fewer
    iterations than those started from the blend guess (iteration counts are the
    machine-independent part of the figure)."""
    rows = {r["plan"]: r for r in plan_rows()}
    assert set(rows) == {
        "step",
        "reveal (first onto its stair)",
        "reveal (from the last onto its stair)",
    }
    assert rows["step"]["cases"] == len(STEP_PAIRS)
    for row in rows.values():
        assert set(PLAN_KEYS) <= set(row)
        assert row["iters_median"] > 0 and row["wall_ms_max"] >= row["wall_ms_median"] > 0
        assert 0 <= row["over_deadline"] <= row["cases"]
    first = rows["reveal (first onto its stair)"]
    warm = rows["reveal (from the last onto its stair)"]
    assert first["cases"] == warm["cases"] == len(REVEAL_RISES)
    assert warm["iters_median"] < first["iters_median"]
