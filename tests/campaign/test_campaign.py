"""Campaigns on Dask (fivelink campaign): tiny sweeps of two-step climbs. Killing the
whole campaign loses no finished run and redoes none; killing a worker loses nothing;
bad input is a one-line error; the report reads a store as it is."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip(
    "distributed", reason="Dask distributed: pip install '.[campaign]'"
)

from fivelink.campaign import Store, Sweep, dask_client, run_campaign, tasks_of  # noqa: E402
from fivelink.cli import main  # noqa: E402
from fivelink.gaits.library import GaitLibrary  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--set", "rises=0.05 0.05"]  # two steps of 0.05 m: about 1 s a climb


def _runs(store: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((store / "runs").glob("[!.]*.json"))}


def _one_line_error(capsys, argv: list[str], *words: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for word in words:
        assert word in err, err
    return err


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished campaign of 4 runs (2 seeds x 2 mass scales) on 2 workers."""
    out = tmp_path_factory.mktemp("campaign")
    argv = ["campaign", "--seeds", "0:2", "--mass-scale", "1.0,1.1", "--torque-noise", "0.1"]
    argv += [*SHORT, "--preview", "none", "--workers", "2", "--store", str(out / "store")]
    argv += ["--json", str(out / "c.json"), "--png", str(out / "c.png"), "--quiet"]
    assert main(argv) == 0
    return out


def test_campaign_writes_one_record_and_row_per_run(finished):
    doc = json.loads((finished / "c.json").read_text())
    assert doc["command"] == "campaign" and doc["params"]["workers"] == 2
    rows = doc["rows"]
    assert len(rows) == 4 == len({r["key"] for r in rows}) == len(_runs(finished / "store"))
    assert {(r["seed"], r["mass_scale"]) for r in rows} == {(0, 1.0), (0, 1.1), (1, 1.0), (1, 1.1)}
    m = doc["metrics"]
    assert m["runs_recorded"] == 4 and m["ran"] == 4 and m["skipped"] == 0
    assert [g["runs"] for g in m["by_mass_scale_torque_noise"]] == [2, 2]
    assert m["landing_offset_m"]["n"] == sum(r["steps_completed"] for r in rows)
    assert (finished / "c.png").stat().st_size > 0
    record = json.loads(next(iter(_runs(finished / "store").values())))
    assert {"metrics", "rows", "failure", "wall_s", "worker", "config"} <= set(record)
    assert record["config"]["torque_noise"] == 0.1 and record["config"]["preview_s"] is None


def test_rerun_skips_and_report_reads_the_store(finished, capsys, tmp_path):
    before = _runs(finished / "store")
    argv = ["campaign", "--seeds", "0:2", "--mass-scale", "1.0,1.1", "--torque-noise", "0.1"]
    argv += [*SHORT, "--preview", "none", "--workers", "1", "--store", str(finished / "store")]
    assert main([*argv, "--png", ""]) == 0
    out = capsys.readouterr()
    assert "0 runs now, 4 finished earlier" in out.out and "4 finished earlier, 0 to run" in out.err
    assert _runs(finished / "store") == before
    report = ["campaign", "--report", str(finished / "store"), "--json", str(tmp_path / "r.json")]
    assert main([*report, "--png", str(tmp_path / "r.png")]) == 0
    out = capsys.readouterr().out
    assert "runs: 4/4 recorded" in out and "| mass scale \\ torque noise [N m] | 0.1 |" in out
    assert len(json.loads((tmp_path / "r.json").read_text())["rows"]) == 4
    assert (tmp_path / "r.png").is_file()
    _one_line_error(capsys, [*report, "--seeds", "0:2"], "--report reads a store", "--seeds")


@pytest.mark.slow  # 10-25 s
def test_killed_campaign_resumes_without_losing_or_redoing(tmp_path):
    store = tmp_path / "store"
    argv = [sys.executable, "-m", "fivelink.cli", "campaign", "--seeds", "0:4", *SHORT]
    argv += ["--workers", "1", "--store", str(store), "--png", ""]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(argv, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 120
    while not _runs(store) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the client, its scheduler and its worker
    proc.wait()
    before = _runs(store)
    assert 1 <= len(before) < 4, "the campaign was not killed while it ran"
    stamps = {n: (store / "runs" / n).stat().st_mtime_ns for n in before}
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    assert f"{4 - len(before)} runs now, {len(before)} finished earlier" in done.stdout
    after = _runs(store)
    assert len(after) == 4 and all(after[n] == before[n] for n in before)
    assert stamps == {n: (store / "runs" / n).stat().st_mtime_ns for n in before}


@pytest.mark.slow  # 10-25 s
def test_killing_a_worker_loses_no_run(tmp_path):
    sweep = Sweep.from_mapping({"seeds": "0:4", "rises": [0.05, 0.05]})
    tasks = tasks_of(sweep)
    store = Store.open(tmp_path / "store", sweep.spec(), tasks)
    killed = []
    with dask_client(workers=2) as client:

        def kill_a_busy_worker() -> None:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and not killed:
                busy = [w for w, keys in client.processing().items() if keys]
                if _runs(store.path) and busy:
                    pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                    os.kill(pid, signal.SIGKILL)
                    killed.append(busy[0])
                time.sleep(0.05)

        killer = threading.Thread(target=kill_a_busy_worker)
        killer.start()
        run = run_campaign(client, store, tasks, progress=None)
        killer.join()
    assert killed, "no worker was killed while it ran a task"
    assert run.lost == {} and run.ran == 4
    assert sorted(_runs(store.path)) == sorted(f"{t.key}.json" for t in tasks)


def test_bad_inputs_are_one_line_errors(finished, capsys, tmp_path):
    sweep = ["campaign", "--seeds", "0:2", *SHORT, "--store", str(tmp_path / "s")]
    _one_line_error(
        capsys,
        [*sweep, "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"],
        "cannot reach the Dask scheduler at 'tcp://127.0.0.1:9' within 1 s",
    )
    _one_line_error(capsys, [*sweep, "--set", "mass_scal=1"], "unknown sweep key 'mass_scal'")
    _one_line_error(capsys, [*sweep, "--seeds", "2:2"], "empty sweep: seed has no values")
    theirs = ["campaign", "--seeds", "5:6", *SHORT, "--store", str(finished / "store")]
    _one_line_error(capsys, theirs, "holds another campaign (4 runs", "use another --store")
    _one_line_error(capsys, ["campaign", "--seeds", "0:2"], "--store DIR is required")
    _one_line_error(
        capsys, [*sweep, "--workers", "1", "--scheduler", "tcp://x:1"], "with --scheduler"
    )
    _one_line_error(capsys, [*sweep, "--set", "replan"], "--set 'replan': expected KEY=VALUES")


@pytest.mark.slow  # 10-25 s
def test_extend_grows_a_finished_campaign(finished, capsys, tmp_path):
    store = tmp_path / "grown"
    base = ["campaign", *SHORT, "--workers", "1", "--store", str(store), "--png", "", "--quiet"]
    assert main([*base, "--seeds", "0:1"]) == 0
    _one_line_error(capsys, [*base, "--seeds", "0:2"], "add --extend to grow it")
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text('seeds = "0:2"\nrises = [0.05, 0.05]\n')
    argv = ["campaign", "--sweep", str(sweep_file), "--workers", "1", "--store", str(store)]
    assert main([*argv, "--extend", "--png", "", "--quiet"]) == 0
    assert "1 runs now, 1 finished earlier" in capsys.readouterr().out
    assert len(_runs(store)) == 2


def test_without_dask_the_commands_name_the_extra(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    argv = ["campaign", "--seeds", "0:2", *SHORT, "--store", str(tmp_path / "s")]
    _one_line_error(capsys, argv, "Dask distributed is not installed", "'fivelink[campaign]'")
    argv = ["gaits", "build", "--heights", "0.05", "--out", str(tmp_path / "g"), "--workers", "2"]
    _one_line_error(capsys, argv, "install the 'campaign' extra")


@pytest.mark.slow  # 10-25 s
def test_an_existing_cluster_by_address(capsys, tmp_path):
    """--scheduler: the campaign and the library build run on a cluster started
    elsewhere (here a LocalCluster of one worker), which they leave running."""
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, dashboard_address=None, silence_logs=40
    ) as cluster:
        address = cluster.scheduler_address
        argv = ["campaign", "--seeds", "0:1", "--random", "2", "--rise-max", "0.05"]
        argv += ["--scheduler", address, "--store", str(tmp_path / "s"), "--png", "", "--quiet"]
        assert main([*argv, "--json", str(tmp_path / "c.json")]) == 0
        (row,) = json.loads((tmp_path / "c.json").read_text())["rows"]
        assert (row["random"], row["rise_max"], row["steps_planned"]) == (2, 0.05, 2)
        assert json.loads((tmp_path / "c.json").read_text())["params"]["scheduler"] == address
        argv = ["gaits", "build", "--heights", "0.05", "--no-transitions", "--scheduler", address]
        assert main([*argv, "--out", str(tmp_path / "lib")]) == 0
        assert "library built on Dask" in capsys.readouterr().out
        assert len(GaitLibrary.load(tmp_path / "lib")) == 3
        assert len(cluster.scheduler_info["workers"]) == 1
