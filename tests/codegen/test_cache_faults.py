"""Faults of the compiled-code cache: every kind of damage is detected, the damaged
entry removed and built again with a warning (or, where it cannot be, a CodegenError
on which the controllers fall back to the in-process solver); a killed compile's
leftovers are removed; two environments share one cache.

A library this process has loaded must not be damaged in place (its mapped pages
would change under it), so each test damages a copy of a cache built once for the
module: its libraries have never been loaded from the copy's paths."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from pendulum import pendulum_regulator

from codegen import CodegenError
from codegen.compile import (
    STALE_AFTER_S,
    _entry_fault,
    casadi_dirs,
    compile_solver,
)
from codegen.errors import CacheWarning
from codegen.harness import harness_path, time_in_c

pytestmark = pytest.mark.skipif(
    os.environ.get("FIVELINK_NO_CC") == "1", reason="FIVELINK_NO_CC=1: no compiler wanted"
)

X = [0.1, 0.2, 0.3]


def _function(scale: float = 2.0) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function("fault_fn", [x], [scale * ca.sin(x) + ca.dot(x, x)])


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    """A cache holding the entry of _function() and the C harness."""
    root = tmp_path_factory.mktemp("template") / "cache"
    compiled = compile_solver(_function(), cache=root)
    time_in_c(compiled, [X], warmup=1, repeats=3)
    return root


@pytest.fixture
def cache(template, tmp_path) -> Path:
    root = tmp_path / "cache"
    shutil.copytree(template, root)
    return root


def _entries(root: Path) -> list[Path]:
    return sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))


def _hidden(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir() if p.name.startswith("."))


def _assert_rebuilt(root: Path, compiled) -> None:
    """A fresh build, sound, computing what the function computes, nothing left over."""
    assert not compiled.cache_hit and compiled.compile_s > 0
    (entry,) = _entries(root)
    assert compiled.library == entry / "lib.so" and _entry_fault(entry) is None
    np.testing.assert_allclose(np.array(compiled.function(X)), np.array(_function()(X)), atol=1e-14)
    assert _hidden(root) == []


def _record_hash(entry: Path) -> None:
    meta = json.loads((entry / "meta.json").read_text())
    meta["library_sha256"] = hashlib.sha256((entry / "lib.so").read_bytes()).hexdigest()
    (entry / "meta.json").write_text(json.dumps(meta))


# ----------------------------------------------------------------------- libraries
def _truncate(entry):
    lib = entry / "lib.so"
    lib.write_bytes(lib.read_bytes()[: lib.stat().st_size // 2])


def _empty(entry):
    (entry / "lib.so").write_bytes(b"")


def _flip_a_byte(entry):
    data = bytearray((entry / "lib.so").read_bytes())
    data[len(data) // 2] ^= 0xFF
    (entry / "lib.so").write_bytes(bytes(data))


DAMAGE = {
    "library truncated": (_truncate, "does not match the SHA-256"),
    "library empty": (_empty, "does not match the SHA-256"),
    "library one byte changed": (_flip_a_byte, "does not match the SHA-256"),
    "library missing": (lambda e: (e / "lib.so").unlink(), "has no lib.so"),
    "meta.json missing": (lambda e: (e / "meta.json").unlink(), "has no meta.json"),
    "meta.json garbage": (
        lambda e: (e / "meta.json").write_bytes(b"\x00{not json"),
        "damaged meta.json",
    ),
    "meta.json without the hash": (
        lambda e: (e / "meta.json").write_text('{"key": "abc"}'),
        "damaged meta.json",
    ),
    "meta.json a list": (lambda e: (e / "meta.json").write_text("[1, 2]"), "damaged meta.json"),
    "meta.json a folder": (
        lambda e: ((e / "meta.json").unlink(), (e / "meta.json").mkdir()),
        "meta.json that cannot be read",
    ),
}


@pytest.mark.parametrize("damage", list(DAMAGE), ids=list(DAMAGE))
def test_damaged_entry_is_removed_and_rebuilt_with_a_warning(cache, damage):
    hurt, message = DAMAGE[damage]
    (entry,) = _entries(cache)
    hurt(entry)
    with pytest.warns(
        CacheWarning, match=f"{re.escape(str(entry))}.*{message}.*removed and built again"
    ):
        again = compile_solver(_function(), cache=cache)
    _assert_rebuilt(cache, again)


def test_sound_entry_is_a_hit_without_warning(cache):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = compile_solver(_function(), cache=cache)
    assert again.cache_hit and again.compile_s == 0.0


@pytest.mark.parametrize("replacement", ["garbage", "another library"])
def test_library_replaced_with_its_hash_is_rebuilt(cache, tmp_path, replacement):
    """The recorded hash matches, the library does not load: the loader's message is
    in the warning, the entry is removed and built again, and this run uses it."""
    (entry,) = _entries(cache)
    if replacement == "garbage":
        (entry / "lib.so").write_bytes(b"\x7fELF" + b"\x00" * 60 + b"not a library" * 50)
        message = "invalid ELF header|file too short|wrong ELF class"
    else:  # a sound library of another function: casadi finds no fault_fn in it
        x = ca.SX.sym("x", 3)
        other = compile_solver(ca.Function("other_fn", [x], [ca.cos(x)]), cache=tmp_path / "o")
        shutil.copy(other.library, entry / "lib.so")
        message = "fault_fn"
    _record_hash(entry)
    with pytest.warns(
        CacheWarning, match=f"library {re.escape(str(entry))}/lib.so does not load: .*({message})"
    ):
        again = compile_solver(_function(), cache=cache)
    _assert_rebuilt(cache, again)


def _ghost_flags(tmp_path: Path) -> tuple[str, ...]:
    """Link flags that make a library depend on libghost.so, found when linking and
    not when loading (the loader does not search -L folders): a dependency that does
    not resolve, as that of a library whose environment has been deleted."""
    ghost = tmp_path / "ghost"
    ghost.mkdir()
    (ghost / "ghost.c").write_text("int ghost_symbol(void) { return 1; }\n")
    subprocess.run(
        ["cc", "-shared", "-fPIC", str(ghost / "ghost.c"), "-o", str(ghost / "libghost.so")],
        check=True,
    )
    return ("-Wl,--no-as-needed", f"-L{ghost}", "-lghost")


def test_fresh_library_that_does_not_load_is_a_codegen_error(tmp_path):
    root = tmp_path / "cache"
    with pytest.raises(CodegenError) as err:
        compile_solver(_function(), cache=root, extra_flags=_ghost_flags(tmp_path))
    text = str(err.value)
    assert re.search(r"library .*/fault_fn-\w+/lib\.so does not load", text)
    assert "libghost.so: cannot open shared object file" in text and "\n" not in text
    assert _entries(root) == [] and _hidden(root) == []  # removed: the next run builds it


def test_controller_falls_back_in_process_when_its_library_does_not_load(tmp_path):
    """The controllers catch the CodegenError: a warning naming the library and the
    loader's message, then the in-process solver, which solves."""
    root = tmp_path / "cache"
    options = {"cache": root, "extra_flags": _ghost_flags(tmp_path)}
    with pytest.warns(RuntimeWarning, match="does not load: libghost.so: cannot open") as rec:
        ctl = pendulum_regulator("rti", codegen=True, codegen_options=options)
    assert any("using the in-process solver" in str(w.message) for w in rec)
    assert not ctl.generated
    result = ctl.step(np.array([1.0, 0.0]), 0)
    assert result.success and np.isfinite(result.U).all()
    assert _entries(root) == []


# ------------------------------------------------------------------------ harness
def _harness(root: Path) -> Path:
    (exe,) = root.glob("harness-*")
    return exe


def _script(text: str) -> bytes:
    return ("#!/bin/sh\n" + textwrap.dedent(text)).encode()


HARNESS_DAMAGE = {
    "truncated": lambda exe: exe.write_bytes(exe.read_bytes()[:1000]),
    "empty": lambda exe: exe.write_bytes(b""),
    "replaced by a script": lambda exe: exe.write_bytes(
        _script("""echo '{"flag": 0, "times_s": [1.0, 1.0, 1.0, 1.0, 1.0]}'\n""")
    ),
    "not executable": lambda exe: exe.chmod(0o600),
    "a symlink to a shell": lambda exe: (exe.unlink(), exe.symlink_to(shutil.which("sh"))),
}


@pytest.mark.parametrize("damage", list(HARNESS_DAMAGE), ids=list(HARNESS_DAMAGE))
def test_damaged_harness_is_removed_and_rebuilt_with_a_warning(cache, damage):
    compiled = compile_solver(_function(), cache=cache)
    exe = _harness(cache)
    name = exe.name
    HARNESS_DAMAGE[damage](exe)
    with pytest.warns(
        CacheWarning, match=f"C harness {re.escape(str(exe))} .* removed and built again"
    ):
        timing = time_in_c(compiled, [X], warmup=1, repeats=5)
    assert timing["flag"] == 0 and timing["repeats"] == 5
    assert 0 <= timing["us_min"] <= timing["us_median"] < 1e5  # not the script's 1 s
    rebuilt = _harness(cache)
    assert rebuilt.name == name  # the same source and compiler: the same executable
    assert hashlib.sha256(rebuilt.read_bytes()).hexdigest() == name.rsplit("-", 1)[1]
    assert _hidden(cache) == []


def _forge_harness(root: Path, body: bytes) -> Path:
    """Replace the harness by ``body`` under a name that records its hash."""
    exe = _harness(root)
    prefix = exe.name.rsplit("-", 1)[0]
    exe.unlink()
    forged = root / f"{prefix}-{hashlib.sha256(body).hexdigest()}"
    forged.write_bytes(body)
    forged.chmod(0o700)
    return forged


def test_harness_replaced_with_its_hash_prints_no_timings(cache):
    """What passes the hash check but does not print the harness's output is refused,
    never reported as timings."""
    compiled = compile_solver(_function(), cache=cache)
    forged = _forge_harness(cache, _script("echo 'all good'\n"))
    with pytest.raises(
        CodegenError, match=f"C harness {re.escape(str(forged))} printed 'all good', not the 5"
    ):
        time_in_c(compiled, [X], warmup=1, repeats=5)
    _forge_harness(cache, _script("""echo '{"flag": 0, "times_s": [1e-6]}'\n"""))
    with pytest.raises(CodegenError, match="not the 5 call times"):
        time_in_c(compiled, [X], warmup=1, repeats=5)


def test_harness_killed_by_a_signal_says_so(cache):
    compiled = compile_solver(_function(), cache=cache)
    _forge_harness(cache, _script("kill -SEGV $$\n"))
    with pytest.raises(CodegenError, match="killed by SIGSEGV, no message"):
        time_in_c(compiled, [X], warmup=1, repeats=5)


def test_harness_is_built_in_place_once(tmp_path):
    root = tmp_path / "cache"
    root.mkdir(mode=0o700)
    first = harness_path(root)
    assert harness_path(root) == first and first.stat().st_mode & 0o100
    assert _hidden(root) == []


# ---------------------------------------------------------------------- leftovers
def _age(path: Path, seconds: float) -> None:
    then = time.time() - seconds
    os.utime(path, (then, then))


def test_stale_temporary_folders_removed_young_ones_kept(cache):
    old = [".build-abc", ".gen-def", ".trash-fault_fn-1-2", ".harness-xyz"]
    for name in old + [".build-young"]:
        (cache / name).mkdir()
        (cache / name / "partial.c").write_text("int x;")
    for name in old:
        _age(cache / name, STALE_AFTER_S + 60)
    _age(cache / ".build-young", STALE_AFTER_S - 600)
    (cache / ".build-file").write_text("a file")
    _age(cache / ".build-file", STALE_AFTER_S + 60)
    compile_solver(_function(), cache=cache)
    assert _hidden(cache) == [".build-young"]
    assert len(_entries(cache)) == 1 and len(list(cache.glob("harness-*"))) == 1


def test_killed_compile_leaves_a_folder_the_next_compile_removes(tmp_path):
    """A compile killed (SIGKILL) while its compiler runs leaves its .build- folder;
    a compile an hour later removes it."""
    root = tmp_path / "cache"
    root.mkdir(mode=0o700)
    slow_cc = tmp_path / "slow-cc"
    slow_cc.write_bytes(
        _script("""case "$1" in --version) echo slow-cc 1.0; exit 0;; esac\nexec sleep 120\n""")
    )
    slow_cc.chmod(0o700)
    code = (
        "import sys; from pathlib import Path; import casadi as ca;"
        "from codegen.compile import compile_solver; x = ca.SX.sym('x', 3);"
        "compile_solver(ca.Function('fault_fn', [x], [ca.sin(x)]), cache=Path(sys.argv[1]))"
    )
    env = dict(os.environ, CC=str(slow_cc))
    child = subprocess.Popen(
        [sys.executable, "-c", code, str(root)],
        env=env,
        start_new_session=True,  # its own group: the compiler dies with it
    )
    try:
        deadline = time.time() + 60
        while not list(root.glob(".build-*")) and time.time() < deadline:
            assert child.poll() is None, "the compile ended before it was killed"
            time.sleep(0.05)
    finally:
        os.killpg(child.pid, signal.SIGKILL)
        child.wait(30)
    (left,) = root.glob(".build-*")
    assert (left / "fault_fn.c").is_file()
    compile_solver(_function(), cache=root)  # young: possibly a compile in progress
    assert left.exists()
    _age(left, STALE_AFTER_S + 1)
    compile_solver(_function(), cache=root)
    assert not left.exists() and _hidden(root) == []


# ----------------------------------------------------------- two environments
TWO_ENV_SCRIPT = """
import json, sys
from pathlib import Path
import casadi as ca
from codegen.compile import casadi_dirs, compile_solver
from codegen.harness import time_in_c

x = ca.SX.sym("x", 2)
nlp = {"x": x, "f": (x[0] - 1) ** 2 + (x[1] - 2) ** 2, "g": x[0] + x[1]}
opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
compiled = compile_solver(ca.nlpsol("two_env_nlp", "ipopt", nlp, opts), cache=Path(sys.argv[1]))
sol = compiled.function(x0=[0, 0], lbg=-10, ubg=1)
timing = time_in_c(compiled, [[0, 0], [], [-10, -10], [10, 10], [-10], [1], [0, 0], [0]], 1, 3)
print(json.dumps({
    "libraries": str(casadi_dirs()[1]), "library": str(compiled.library),
    "hit": compiled.cache_hit, "x": sol["x"].full().ravel().tolist(), "flag": timing["flag"],
}))
"""


def _second_environment(folder: Path) -> Path:
    """A casadi package at another place, as in a second virtual environment: its
    Python files copied (so that casadi's own location is this folder), its libraries
    and headers linked, not copied (277 MB)."""
    real = Path(ca.__file__).resolve().parent
    package = folder / "casadi"
    package.mkdir(parents=True)
    for item in real.iterdir():
        if item.suffix == ".py":
            shutil.copy(item, package / item.name)
        elif item.name != "__pycache__":
            (package / item.name).symlink_to(item)
    return folder


def _run_in(env_path: Path | None, root: Path) -> dict:
    env = dict(os.environ)
    if env_path is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(env_path), env.get("PYTHONPATH", "")])
    out = subprocess.run(
        [sys.executable, "-c", TWO_ENV_SCRIPT, str(root)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_two_environments_share_one_cache(tmp_path):
    """Environment B builds and runs the generated solver and the C harness; so does
    environment A, from its own entry (linked to its own casadi libraries); B is
    deleted; A still runs both (an entry shared with B would now miss libipopt)."""
    root = tmp_path / "cache"
    env_b = _second_environment(tmp_path / "env_b")
    b = _run_in(env_b, root)
    a = _run_in(None, root)
    assert b["libraries"] == str(env_b / "casadi")
    assert a["libraries"] == str(casadi_dirs()[1])
    assert not a["hit"] and not b["hit"] and a["library"] != b["library"]
    for run in (a, b):
        assert run["flag"] == 0
        np.testing.assert_allclose(run["x"], [0.0, 1.0], atol=1e-6)
    recorded = {
        json.loads((Path(r["library"]).parent / "meta.json").read_text())["casadi_libraries"]
        for r in (a, b)
    }
    assert recorded == {a["libraries"], b["libraries"]}
    shutil.rmtree(env_b)
    again = _run_in(None, root)
    assert again["hit"] and again["library"] == a["library"] and again["flag"] == 0
