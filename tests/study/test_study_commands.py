"""The study's commands do what their options say: the flags that bring back the study's
failures, the torque limit relative to the gait's peak, the figures of --plot and
--filmstrip, the JSON params and metrics, and the report of ``fivelink study``."""

from __future__ import annotations

import json

import numpy as np
import pytest

import nmpc
from fivelink.cli import main
from fivelink.gaits.library import default_library
from fivelink.limits import DT
from fivelink.robot.model import default_walker
from fivelink.study.compare_io import io_torque_limit
from fivelink.study.report import trend
from fivelink.study.track import TrackConfig, _controller, reference

PNG = b"\x89PNG\r\n\x1a\n"
MIN_FIGURE_BYTES = 10_000  # an empty Agg canvas of these sizes is ~5 kB; a drawn one more


def _json(path) -> dict:
    return json.loads(path.read_text())


def _is_figure(path) -> bool:
    return (
        path.is_file() and path.read_bytes()[:8] == PNG and path.stat().st_size > MIN_FIGURE_BYTES
    )


def _run_with_plot(tmp_path, *argv: str) -> tuple[dict, object]:
    """``fivelink *argv --quiet --json J --plot P`` in tmp_path: (the JSON, P)."""
    out, png = tmp_path / "run.json", tmp_path / "plot.png"
    assert main([*argv, "--quiet", "--json", str(out), "--plot", str(png)]) == 0
    return _json(out), png


def test_table4_without_swing_foot_cost_runs_without_it(tmp_path):
    """table4 --swing-foot-weight 0: every row runs (and says it ran) without the cost,
    the params hold only what every row shares (no stair height: the rows set it)."""
    out = tmp_path / "t4.json"
    assert main(["table4", "--swing-foot-weight", "0", "--quiet", "--json", str(out)]) == 0
    doc = _json(out)
    assert [r["swing_foot_weight"] for r in doc["rows"]] == [0.0] * 4
    assert doc["params"]["swing_foot_weight"] == 0.0
    assert "height" not in doc["params"] and "preview_from" not in doc["params"]
    assert sorted({r["old_height"] for r in doc["rows"]}) == [0.04, 0.06, 0.2]


@pytest.mark.parametrize("weight, has_cost", [(0.0, False), (100.0, True)])
def test_swing_foot_weight_reaches_the_controller(weight, has_cost):
    cfg = TrackConfig(height=0.06, preview_from=0.04, swing_foot_weight=weight)
    x_ref, u_ref = reference(cfg)
    ctl = _controller(cfg, default_walker(), x_ref, u_ref)
    assert (ctl.ocp.output is not None) == has_cost


@pytest.mark.slow  # 10-25 s
def test_regulate_without_terminal_cost_builds_none(tmp_path, monkeypatch):
    """regulate --terminal-cost none: the R-NMPC is built with no terminal cost and the
    JSON params say so (with the study's no-slip ground and no friction rows)."""
    built = []
    original = nmpc.RegulatorNMPC

    def spy(*args, **kwargs):
        built.append(kwargs)
        return original(*args, **kwargs)

    monkeypatch.setattr(nmpc, "RegulatorNMPC", spy)
    out = tmp_path / "reg.json"
    argv = [
        "regulate",
        "--terminal-cost",
        "none",
        "--duration",
        "0.05",
        "--N",
        "10",
        "--no-contact-constraints",
        "--ground-friction",
        "1e6",
        "--quiet",
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    assert built[0]["terminal_cost"] is None and "path" not in built[0]
    doc = _json(out)
    params = doc["params"]
    assert params["terminal_cost"] == "none" and params["ground_friction"] == 1e6
    assert doc["metrics"]["generated"] is True  # the default back end, generated C
    assert params["contact_constraints"] is False


def test_torque_limit_fraction_is_of_the_reference_peak():
    u_ref = np.array([[0.1, -2.0], [0.5, 1.0]])
    assert io_torque_limit(u_ref, fraction=0.72) == pytest.approx((1.44, 2.0), rel=1e-15)
    assert io_torque_limit(u_ref, torque_limit=0.45) == (0.45, 2.0)


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--torque-limit", "0.4", "--torque-limit-fraction", "0.9"], "give one"),
        (["--torque-limit-fraction", "0"], "fraction is 0"),
        (["--torque-limit-fraction", "50"], "valid: (0, 10]"),
    ],
)
def test_compare_io_refuses_bad_limits(argv, fragment, capfd, tmp_path):
    assert main(["compare-io", *argv, "--json", str(tmp_path / "x.json")]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0] and "compare-io" in err[0]
    assert not (tmp_path / "x.json").exists()


def test_compare_io_fraction_fills_metrics_and_plot(tmp_path):
    """--torque-limit-fraction 0.94: the limit is 0.94 of the sampled reference's peak,
    both controllers' figures are in the metrics, --plot writes its figure."""
    doc, png = _run_with_plot(
        tmp_path, "compare-io", "--torque-limit-fraction", "0.94", "--hard-state-bounds"
    )
    m, p = doc["metrics"], doc["params"]
    peak = float(np.max(np.abs(default_library().get(0.05, "up").sample(DT)[1])))
    assert m["reference_peak_torque"] == pytest.approx(peak, rel=1e-12)
    assert m["torque_limit"] == pytest.approx(0.94 * peak, rel=1e-12)
    assert p["torque_limit_fraction"] == 0.94 and p["slack"] is False
    for who in ("nmpc", "io"):
        for key in ("joint_err_rms", "state_bound_violation", "failed_solves", "failure"):
            assert f"{who}_{key}" in m
    assert [r["controller"] for r in doc["rows"]] == ["nmpc", "io"]
    assert _is_figure(png)


def test_noise_plot_and_params(tmp_path):
    """noise --plot writes Fig 12; --seed is the first seed and --grounds the grounds."""
    argv = ["noise", "--sigmas", "0.1", "--seeds", "1", "--seed", "3", "--grounds", "1e6"]
    doc, png = _run_with_plot(tmp_path, *argv)
    assert doc["params"]["seeds"] == [3] and doc["params"]["grounds"] == [1e6]
    assert doc["rows"][0]["ground_friction"] == 1e6 and doc["metrics"]["runs"] == 1
    assert _is_figure(png)


def test_robustness_plot_and_ratio(tmp_path, capsys):
    """robustness --plot writes Figs 9-11; a case that starts on the gait (model
    mismatch) has no error ratio, printed as such, not as 0.000."""
    doc, png = _run_with_plot(tmp_path, "robustness")
    text = capsys.readouterr().out
    mismatch = [r for r in doc["rows"] if r["case"].startswith(("D", "B"))]
    assert len(mismatch) == 4 and all(r["error_ratio"] is None for r in mismatch)
    assert "0.000 |" not in text and "- (no initial error)" in text
    assert "mass_scale" not in doc["params"]  # the cases set it: in the rows
    assert doc["metrics"]["cases"] == 8
    assert _is_figure(png)


def test_track_filmstrip_writes_fig_7(tmp_path):
    film = tmp_path / "fig7.png"
    assert main(["track", "--quiet", "--filmstrip", str(film)]) == 0
    assert _is_figure(film)


def test_track_filmstrip_bad_format_refused_before_work(tmp_path, capfd):
    assert main(["track", "--filmstrip", str(tmp_path / "fig7.xyz")]) == 2
    err = capfd.readouterr().err
    assert "--filmstrip" in err and "xyz" in err


def test_trend_words():
    """The report's trend call: Spearman's rank correlation beyond +-0.5."""
    assert trend([1, 2, 3, 4], [0.1, 0.2, 0.25, 0.4]) == 1
    assert trend([1, 2, 3, 4], [0.4, 0.2, 0.25, 0.1]) == -1
    assert trend([1, 2, 3, 4], [0.1, 0.4, 0.1, 0.4]) == 0
    assert trend([1, 2], [0.1, 0.2]) == 0  # too few points to call one


def test_study_report_of_one_section(tmp_path):
    """run_study on Table IV (quick plan, both setups): the report has the study's
    figures beside both setups' rows, a verdict sentence and its figure, and the JSON
    one row per setup and pair."""
    from fivelink.study.reproduce import run_study, write_study

    run = run_study(tmp_path, "both", quick=True, only=("table4",))
    md, js = write_study(run, tmp_path, "fivelink study --quick")
    text = md.read_text()
    assert "**the study**" in text and "+0.0518" in text  # the study's 0.04 -> 0.06 figure
    assert "| study |" in text and "| ours |" in text
    assert "misses the correct stair by" in text
    assert _is_figure(tmp_path / "study_figures" / "table4_preview.png")
    assert "](study_figures/table4_preview.png)" in text
    rows = _json(js)["rows"]
    assert {(r["setup"], r["swing_foot_weight"]) for r in rows} == {("study", 0.0), ("ours", 100.0)}


def test_study_refuses_a_file_as_folder(tmp_path, capfd):
    path = tmp_path / "file"
    path.write_text("x")
    assert main(["study", "--out", str(path), "--quick"]) == 2
    assert "--out" in capfd.readouterr().err


@pytest.mark.slow
def test_study_quick_writes_every_figure(tmp_path):
    """fivelink study --quick: every section, every figure of the study (Figs 2, 3, 7-8,
    10-14; Fig 9 is the 0.04 m start, not in the quick plan)."""
    assert main(["study", "--out", str(tmp_path), "--quick", "--quiet"]) == 0
    figures = tmp_path / "study_figures"
    names = [p.name for p in figures.glob("fig*.png")]
    for fig in (2, 3, 7, 8, 10, 11, 12, 13, 14):
        assert any(n.startswith(f"fig{fig:02d}") for n in names), fig
    assert all(_is_figure(figures / n) for n in names)
    text = (tmp_path / "study.md").read_text()
    for title in ("Table II", "Table III", "Table IV", "R-NMPC", "Section VII", "Natural swing"):
        assert title in text
