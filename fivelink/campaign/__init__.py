"""Campaigns: sweeps of climbs on Dask distributed, stored run by run, resumable, summarized."""

from .engine import dask_client, require_dask
from .run import CampaignRun, run_campaign, tasks_of
from .store import Store
from .summary import format_summary, plot_summary, run_row, summarize
from .sweep import Sweep, random_rises, valid_keys
from .task import Task, library_hash, make_task, package_version, run_task

__all__ = [
    "Sweep",
    "Task",
    "Store",
    "CampaignRun",
    "dask_client",
    "require_dask",
    "run_campaign",
    "tasks_of",
    "make_task",
    "run_task",
    "summarize",
    "format_summary",
    "plot_summary",
    "run_row",
    "random_rises",
    "valid_keys",
    "library_hash",
    "package_version",
]
