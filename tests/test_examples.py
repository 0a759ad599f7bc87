"""The examples: every script imports and has a main(argv); the model example runs end
to end and writes its picture."""

from __future__ import annotations

import importlib.util
import inspect
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(EXAMPLES.glob("[0-9][0-9]_*.py"))


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(f"example_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_example_is_listed_in_the_readme():
    readme = (EXAMPLES / "README.md").read_text()
    assert len(SCRIPTS) >= 10
    for path in SCRIPTS:
        assert path.name in readme, f"{path.name} is not in examples/README.md"


@pytest.mark.parametrize("path", SCRIPTS, ids=lambda p: p.stem)
def test_example_has_main(path):
    module = _load(path)
    assert callable(getattr(module, "main", None)), f"{path.name} has no main()"
    assert "argv" in inspect.signature(module.main).parameters
    assert 'if __name__ == "__main__":' in path.read_text()


def test_model_example_runs(tmp_path, capsys):
    module = _load(EXAMPLES / "01_model.py")
    assert module.main(["--out", str(tmp_path)]) == 0
    png = tmp_path / "01_model_pose.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert f"wrote {png}" in out and "D(q)" in out
