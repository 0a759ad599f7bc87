"""The layout's rules, read from the source: imports run one way down the floors of
docs/architecture.md, and the physical bounds and margins have one home, limits.py."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "fivelink"
ROOT_MODULES = {"errors", "limits", "fileio", "checks", "cache"}
# floor -> the floors it may import from (besides the root modules and itself)
ALLOWED = {
    "robot": set(),
    "world": set(),
    "plant": {"robot", "world"},
    "gaits": {"robot", "world"},
    "control": {"robot", "gaits"},
    "climb": {"robot", "world", "plant", "gaits", "control"},
    "study": {"robot", "world", "plant", "gaits", "control", "viz"},
    "campaign": {"robot", "world", "plant", "gaits", "control", "climb", "viz"},
    "viz": {"robot"},
    "quadruped": {"robot"},
    "cli": {
        "robot",
        "world",
        "plant",
        "gaits",
        "control",
        "climb",
        "study",
        "campaign",
        "viz",
        "quadruped",
    },
}


def _fivelink_imports(path: Path) -> set[str]:
    """The first component below ``fivelink`` of every fivelink module path imports."""
    tree = ast.parse(path.read_text())
    parts = path.relative_to(ROOT).with_suffix("").parts  # ("fivelink", floor, module)
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(parts[: len(parts) - node.level])
                target = base + (node.module.split(".") if node.module else [])
                names = [] if node.module else [a.name for a in node.names]
                out.update(target[1:2] or names)
            elif node.module and node.module.split(".")[0] == "fivelink":
                out.update(node.module.split(".")[1:2])
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "fivelink":
                    out.update(alias.name.split(".")[1:2])
    return out


def _modules(floor: str) -> list[Path]:
    return sorted((PACKAGE / floor).rglob("*.py"))


@pytest.mark.parametrize("floor", sorted(ALLOWED))
def test_imports_run_down_the_floors(floor):
    allowed = ALLOWED[floor] | ROOT_MODULES | {floor}
    for path in _modules(floor):
        bad = _fivelink_imports(path) - allowed
        assert not bad, f"{path.relative_to(ROOT)} imports fivelink.{sorted(bad)}"


def test_root_modules_import_no_floor():
    for name in ROOT_MODULES:
        bad = _fivelink_imports(PACKAGE / f"{name}.py") - ROOT_MODULES
        assert not bad, f"fivelink/{name}.py imports fivelink.{sorted(bad)}"


@pytest.mark.parametrize(
    ("package", "forbidden"), [("nmpc", {"fivelink"}), ("codegen", {"fivelink", "nmpc"})]
)
def test_lower_packages_know_nothing_above(package, forbidden):
    for path in sorted((ROOT / package).rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names = [node.module]
            bad = {n.split(".")[0] for n in names} & forbidden
            assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


# Literals of the known bounds and margins, as they were written before limits.py held
# them: a friction coefficient or normal-force minimum assigned a number, the eq 14
# bounds, the control period, the library's rise bound, the step length as a tread.
KNOWN_LITERALS = [
    r"(friction|mu\w*)\s*[:=][^\n]*\b0\.[3-6]\d*\b",
    r"normal_force\w*\s*[:=][^\n]*\b\d+\.?\d*\b",
    r"\bU_MAX\s*=\s*\d",
    r"\bX_MAX\s*=\s*np\.",
    r"\bdt\w*\s*[:=][^\n]*\b0\.005\b",
    r"\b0\.2\s*\+\s*1e-9",
    r"(tread|step_length|TREAD)\w*\s*[:=][^\n]*\b0\.75\b",
]


def test_bounds_and_margins_live_in_limits():
    homes = {PACKAGE / "limits.py", PACKAGE / "world" / "staircase.py"}
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path in homes:
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#")[0]
            if code.strip().startswith(('"', "'")):  # a docstring line
                continue
            if any(re.search(p, code) for p in KNOWN_LITERALS):
                found.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not found, "literal bounds outside limits.py:\n" + "\n".join(found)


def test_the_literal_check_finds_a_planted_one(tmp_path):
    """The patterns above do match the literals they are meant for."""
    planted = ["friction: float = 0.6", "normal_force_min = 20.0", "U_MAX = 10.0", "dt=0.005"]
    for line in planted:
        assert any(re.search(p, line) for p in KNOWN_LITERALS), line
