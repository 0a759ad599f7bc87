"""The campaign store: a folder with the campaign's manifest and one record per run.

```
DIR/campaign.json        the sweep, its task keys, the version and library it ran with
DIR/runs/<key>.json      one finished run (fivelink.fileio: written atomically)
```
Every file is written under a temporary name and renamed, so a crash leaves either the
whole record or none (a leftover temporary file starts with '.' and is never read); a
run is finished when its record exists, and a record is one file named by its key, so
it cannot be duplicated. A store belongs to one campaign: another sweep is refused
unless it holds every run of the stored one and growing it is asked for (``extend``).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable
from datetime import datetime, timezone
from pathlib import Path

from ..errors import ConfigError
from ..fileio import json_default, write_text
from .task import Task

__all__ = ["Store", "FORMAT", "MANIFEST", "RUNS"]

FORMAT = "fivelink-campaign/1"
MANIFEST = "campaign.json"
RUNS = "runs"


class Store:
    """A campaign's folder: its manifest and its records."""

    def __init__(self, path: str | Path, manifest: dict):
        self.path = Path(path)
        self.manifest = manifest
        """format, fivelink, library, sweep, tasks (keys in sweep order), points"""

    # ------------------------------------------------------------ opening
    @classmethod
    def open(
        cls, path: str | Path, sweep_spec: dict, tasks: Iterable[Task], extend: bool = False
    ) -> Store:
        """The store at `path` for a campaign of these tasks: created when absent or
        empty; an existing one of the same tasks resumes; one whose tasks are all among
        these is grown with `extend`; anything else is refused (ConfigError)."""
        tasks = list(tasks)
        path = Path(path)
        manifest = _manifest(sweep_spec, tasks)
        if path.exists() and not path.is_dir():
            raise ConfigError(f"store '{path}' is a file, not a folder")
        old_path = path / MANIFEST
        if not old_path.is_file():
            if path.is_dir() and any(p for p in path.iterdir() if not p.name.startswith(".")):
                raise ConfigError(f"'{path}' is not a campaign store (no {MANIFEST}) and not empty")
        else:
            old = _read_manifest(old_path)
            _check_compatible(path, old, manifest, extend)
            if old["tasks"] == manifest["tasks"]:
                return cls(path, old)
            manifest["created_utc"] = old.get("created_utc", manifest["created_utc"])
        store = cls(path, manifest)
        (path / RUNS).mkdir(parents=True, exist_ok=True)
        store._write_manifest()
        return store

    @classmethod
    def existing(cls, path: str | Path) -> Store:
        """The store at `path` as it is (for a report); ConfigError when there is none."""
        path = Path(path)
        if not (path / MANIFEST).is_file():
            raise ConfigError(f"no campaign store at '{path}' ({MANIFEST} not found)")
        return cls(path, _read_manifest(path / MANIFEST))

    # ------------------------------------------------------------ records
    def record_path(self, key: str) -> Path:
        return self.path / RUNS / f"{key}.json"

    def write(self, record: dict) -> Path:
        """Store one finished run, atomically (the record names its key)."""
        text = json.dumps(record, indent=1, default=json_default, allow_nan=True) + "\n"
        return write_text(self.record_path(record["key"]), text)

    def records(self) -> dict[str, dict]:
        """The finished runs of this campaign by key, in sweep order. A record that
        cannot be read or does not hold its own key (damaged outside this package)
        is skipped with a note on stderr: that run counts as not finished."""
        out = {}
        for key in self.manifest["tasks"]:
            path = self.record_path(key)
            if not path.is_file():
                continue
            try:
                record = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                sys.stderr.write(f"campaign store: unreadable record '{path}' ({exc}): re-run\n")
                continue
            if not isinstance(record, dict) or record.get("key") != key:
                sys.stderr.write(f"campaign store: record '{path}' is not its key's: re-run\n")
                continue
            out[key] = record
        return out

    def _write_manifest(self) -> None:
        text = json.dumps(self.manifest, indent=1, default=json_default) + "\n"
        write_text(self.path / MANIFEST, text)


def _manifest(sweep_spec: dict, tasks: list[Task]) -> dict:
    first = tasks[0] if tasks else None
    manifest = {
        "format": FORMAT,
        "fivelink": first.version if first else None,
        "library": first.library if first else None,
        "sweep": sweep_spec,
        "tasks": [t.key for t in tasks],
        "points": [t.point for t in tasks],
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    return json.loads(json.dumps(manifest, default=json_default))  # as it reads back


def _read_manifest(path: Path) -> dict:
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"campaign store manifest '{path}' cannot be read: {exc}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        got = manifest.get("format") if isinstance(manifest, dict) else type(manifest).__name__
        raise ConfigError(f"'{path}' is not a campaign manifest ({got!r}; expected {FORMAT!r})")
    return manifest


def _check_compatible(path: Path, old: dict, new: dict, extend: bool) -> None:
    """ConfigError unless `new` is the campaign of `old` or, with extend, a superset."""
    old_keys, new_keys = set(old["tasks"]), set(new["tasks"])
    if old_keys == new_keys or (extend and old_keys < new_keys):
        return
    held = f"store '{path}' holds another campaign ({len(old_keys)} runs: {_axes(old['sweep'])}"
    if (old["fivelink"], old["library"]) != (new["fivelink"], new["library"]):
        held += (
            f"; fivelink {old['fivelink']}, gait library {str(old['library'])[:12]}, now "
            f"{new['fivelink']}, {str(new['library'])[:12]}"
        )
    if old_keys < new_keys:
        raise ConfigError(
            f"{held}) that this sweep of {len(new_keys)} runs contains: add --extend to grow it"
        )
    common = len(old_keys & new_keys)
    raise ConfigError(
        f"{held}; {common} of them in this sweep of {len(new_keys)}): use another --store "
        f"(or --extend with a sweep that holds all of its runs)"
    )


def _axes(spec: dict) -> str:
    return " x ".join(f"{k}[{len(v)}]" if len(v) > 1 else f"{k}={v[0]}" for k, v in spec.items())
