"""``fivelink campaign``: a sweep of climbs on Dask, stored run by run, and its summary."""

from __future__ import annotations

import argparse
import sys
from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError
from ..fileio import write_result
from .common import positive_int

if TYPE_CHECKING:
    from ..campaign.sweep import Sweep

__all__ = ["register", "add_engine_options"]


def _sweep_options(args: argparse.Namespace) -> dict:
    """The sweep keys the sweep options give (values as lists: "0.9,1.0,1.1"; seeds
    "A:B"); None where an option is not given."""
    return {
        "seeds": args.seeds,
        "mass_scale": args.mass_scale,
        "torque_noise": args.torque_noise,
        "random": args.random,
        "rise_max": args.rise_max,
        "preview": args.preview,
    }


SUMMARY_PNG = "summary.png"
"""the heatmap's file in the store unless --png says otherwise"""


def sweep_from_args(args: argparse.Namespace) -> Sweep:
    """The sweep of --sweep FILE and the sweep options (which replace the file's keys
    of the same name); a random staircase without --rise-max takes climb's default."""
    from ..campaign.sweep import Sweep, normalize_keys, parse_assignments, read_sweep_file

    given = {k: v for k, v in _sweep_options(args).items() if v is not None}
    given.update(parse_assignments(args.set or []))
    data = read_sweep_file(args.sweep) if args.sweep else {}
    data.update(normalize_keys(given))
    if "random" in data and "rise_max" not in data:
        from .climb import DEFAULT_RISE_MAX

        data["rise_max"] = DEFAULT_RISE_MAX
    return Sweep.from_mapping(data)


def _outputs(args, store, records, planned: int, params: dict, extra: dict) -> dict:
    from ..campaign.summary import format_summary, plot_summary, run_row, summarize

    summary = summarize(records.values(), store.manifest["sweep"], planned)
    print(format_summary(summary))
    png = Path(store.path) / SUMMARY_PNG if args.png is None else args.png
    if png and records:
        print(f"heatmap: {plot_summary(png, summary, records.values())}")
    metrics = {**summary, **extra}
    if args.json:
        rows = [run_row(r) for r in records.values()]
        print(f"json: {write_result(args.json, 'campaign', params, metrics, rows)}")
    return metrics


def _params(store, sweep_spec: dict, args) -> dict:
    return {
        "sweep": sweep_spec,
        "store": str(store.path),
        "runs": len(store.manifest["tasks"]),
        "fivelink": store.manifest["fivelink"],
        "library": store.manifest["library"],
        "workers": getattr(args, "workers", None),
        "scheduler": getattr(args, "scheduler", None),
    }


def cmd_campaign(args: argparse.Namespace) -> int:
    if args.report is not None:
        return _report(args)
    if args.store is None:
        raise ConfigError("--store DIR is required (the folder that holds the runs)")
    from ..campaign.engine import dask_client, require_dask
    from ..campaign.run import run_campaign, tasks_of
    from ..campaign.store import Store

    require_dask()
    sweep = sweep_from_args(args)
    tasks = tasks_of(sweep)
    store = Store.open(args.store, sweep.spec(), tasks, extend=args.extend)
    print(f"campaign: {len(tasks)} runs ({sweep.describe()}), store '{store.path}'", flush=True)
    stream = None if args.quiet else sys.stderr
    finished = set(store.records())
    any_unfinished = any(t.key not in finished for t in tasks)
    engine = dask_client(args.workers, args.scheduler, args.connect_timeout)
    try:
        with engine if any_unfinished else nullcontext() as client:
            _warn_threads(client)
            run = run_campaign(client, store, tasks, progress=stream)
    except KeyboardInterrupt:
        print("campaign: interrupted; the runs finished so far are stored, the same command "
              "resumes", file=sys.stderr)  # fmt: skip
        return 130
    for key, why in run.lost.items():
        print(f"campaign: run {key[:12]} not recorded: {why}", file=sys.stderr)
    where = f"on {run.workers} workers" if run.workers else "(no cluster started)"
    print(
        f"wall {run.wall_s:.1f} s {where}: {run.ran} runs now, "
        f"{run.skipped} finished earlier, {len(run.lost)} not recorded"
    )
    extra = {"wall_s": run.wall_s, "ran": run.ran, "skipped": run.skipped,
             "not_recorded": len(run.lost), "workers": run.workers}  # fmt: skip
    _outputs(args, store, run.records, len(tasks), _params(store, sweep.spec(), args), extra)
    return 1 if run.lost else 0


def _warn_threads(client) -> None:
    from ..campaign.run import threaded_workers

    many = threaded_workers(client) if client is not None else []
    if many:
        print(f"campaign: warning: {len(many)} workers run several threads; a climb is "
              f"meant to have its process to itself (dask worker --nthreads 1)",
              file=sys.stderr)  # fmt: skip


def _report(args: argparse.Namespace) -> int:
    from ..campaign.store import Store

    given = _sweep_options(args).items()
    clash = [f"--{key.replace('_', '-')}" for key, value in given if value is not None]
    clash += ["--sweep"] * bool(args.sweep) + ["--set"] * bool(args.set)
    clash += ["--store"] * (args.store is not None) + ["--extend"] * args.extend
    if clash:
        raise ConfigError(f"--report reads a store as it is; drop {', '.join(clash)}")
    store = Store.existing(args.report)
    records = store.records()
    planned = len(store.manifest["tasks"])
    _outputs(args, store, records, planned, _params(store, store.manifest["sweep"], args), {})
    return 0


def add_engine_options(p: argparse.ArgumentParser, default_help: str) -> None:
    """--workers, --scheduler and --connect-timeout (the Dask engine)."""
    p.add_argument("--workers", type=positive_int, help=default_help)
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the existing Dask cluster of this scheduler (e.g. tcp://host:8786)",
    )
    p.add_argument(
        "--connect-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="[s] how long to wait for --scheduler to answer (10)",
    )


def register(sub) -> None:
    """Add ``campaign`` to the command parsers."""
    p = sub.add_parser(
        "campaign",
        help="a sweep of climbs on Dask (resumable), or the report of a stored one",
        description="One climb per point of the product of the sweep's values; each run "
        "is stored as it finishes, and the same command resumes a killed campaign.",
    )
    s = p.add_argument_group("the sweep (lists separated by commas)")
    s.add_argument("--sweep", metavar="FILE", help="TOML or JSON file of sweep keys")
    s.add_argument("--seeds", metavar="A:B", help="seeds A..B-1 (or a list), of rises and noise")
    s.add_argument("--mass-scale", metavar="LIST", help="plant mass-matrix scales")
    s.add_argument("--torque-noise", metavar="LIST", help="[N m] torque noise sigmas")
    s.add_argument("--random", metavar="LIST", help="steps of a random staircase")
    s.add_argument("--rise-max", metavar="LIST", help="[m] largest random rise (climb's default)")
    s.add_argument("--preview", metavar="LIST", help="[s] previews ('none': rises known)")
    s.add_argument(
        "--set",
        action="append",
        metavar="KEY=LIST",
        help="any other climb setting, e.g. --set replan=true,false (repeatable)",
    )
    e = p.add_argument_group("where it runs and what it writes")
    e.add_argument("--store", metavar="DIR", help="folder of the runs (required to run)")
    e.add_argument(
        "--extend",
        action="store_true",
        help="grow the store's campaign to this sweep, which holds all of its runs",
    )
    add_engine_options(e, "embedded cluster of N single-threaded worker processes (one per core)")
    e.add_argument("--report", metavar="DIR", help="summarize the store DIR; run nothing")
    e.add_argument("--json", metavar="PATH", help="write the summary and one row per run")
    e.add_argument("--png", metavar="PATH", help=f"heatmap (default: {SUMMARY_PNG} in the store)")
    e.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_campaign)
