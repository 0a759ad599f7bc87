"""CasADi -> C -> shared library -> ``casadi.external``, cached by content hash.

``compile_solver(fun)`` generates C for a casadi.Function (a whole ``nlpsol`` with
ipopt, fatrop or sqpmethod, a function holding an HPIPM ``conic``, or plain
expressions), compiles it with the system C compiler against the headers and libraries
inside the installed ``casadi`` wheel (with an rpath, so nothing needs
``LD_LIBRARY_PATH``) and loads it back.

Cache: one folder per user and application (:func:`cache_dir`: the application's
environment variable, else ``$XDG_CACHE_HOME/<app>``, else ``~/.cache/<app>``; the
caller names both), one entry per SHA-256 of (generated source, compiler version,
flags, casadi version, the folder of the casadi libraries it links to). The folder is
in the key because the library finds those libraries through its rpath: two
environments with the same casadi version get one entry each, and an entry whose
environment has been deleted is never handed to another one. Loading a library runs
its code, so the folder must be private (created with mode 0700; refused if group or
others can write it, or if another user owns it), and a library is loaded only when the
SHA-256 recorded beside it matches the file. An entry is built in a temporary folder
and renamed into place, so two processes building the same entry at once both end with
a complete one. A damaged entry (library truncated or changed, its record missing or
unreadable, or a library that passes its hash but does not load) is removed and built
again, with a :class:`~codegen.errors.CacheWarning`; a library that does not load even
when freshly built is removed and reported as a CodegenError, on which callers fall
back to the in-process function. Temporary folders that killed compiles left behind
(``.build-*``, ``.gen-*``, ``.trash-*``) are removed by the next compile once they are
older than :data:`STALE_AFTER_S`.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import stat
import subprocess
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

from .errors import CacheWarning, CodegenError, CompilerNotFound
from .ipopt_keep import keep_ipopt_problem
from .solver_stats import StatsReader, instrument
from .tables import pack_tables

__all__ = [
    "CompiledFunction",
    "compile_solver",
    "generate_source",
    "cache_dir",
    "find_compiler",
    "casadi_dirs",
    "remove_stale",
    "STALE_AFTER_S",
]

DEFAULT_APP = "casadi-codegen"
"""the cache folder's name when the caller does not name its application"""
DEFAULT_ENV = "CASADI_CODEGEN_CACHE"
_FORMAT = 2  # bump when the entry layout changes
STALE_AFTER_S = 3600.0
"""[s] age past which a temporary folder in the cache is a killed compile's leftover
(a compile in progress is younger: the compiler's timeout is 15 min by default)"""
_TEMPORARY_PREFIXES = (".build-", ".gen-", ".trash-", ".harness-")


@dataclass
class CompiledFunction:
    """A loaded library and what it cost. ``function`` is the casadi.external of the
    first function, ``functions`` those of all the functions generated into it."""

    function: ca.Function
    library: Path  # the shared library [file]
    source_bytes: int  # size of the generated C [bytes]
    compile_s: float  # compiler wall time [s] (0 on a cache hit)
    load_s: float  # time to find, verify and load the library [s]
    cache_hit: bool
    key: str  # SHA-256 of the entry
    functions: list = field(default_factory=list)
    solver: str | None = None  # the nlpsol plugin whose last solve ``solver_stats`` reads
    _stats: StatsReader | None = field(default=None, repr=False)

    def solver_stats(self) -> dict | None:
        """Iterations, status and timings of the last solve of a generated nlpsol in
        this library (see :mod:`codegen.solver_stats`); None when not recorded."""
        if self.solver is None:
            return None
        if self._stats is None:
            self._stats = StatsReader(self.library, self.function.name())
        return self._stats()


def casadi_dirs() -> tuple[Path, Path]:
    """(include folder, library folder) of the installed casadi wheel."""
    root = Path(ca.__file__).resolve().parent
    return root / "include", root


def find_compiler() -> str:
    """Path of the C compiler: $CC when set (CompilerNotFound when it names none:
    another compiler would silently stand in for the one asked for), else gcc, else cc."""
    chosen = os.environ.get("CC")
    if chosen:
        path = shutil.which(chosen)
        if path is None:
            raise CompilerNotFound(
                f"$CC is {chosen!r}, which is not a program on PATH; set CC to a C compiler "
                f"or unset it (gcc, then cc, are used)"
            )
        return path
    for cand in ("gcc", "cc"):
        path = shutil.which(cand)
        if path:
            return path
    raise CompilerNotFound("no C compiler found (looked for $CC, gcc and cc on PATH)")


def _compiler_version(cc: str) -> str:
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as err:
        raise CompilerNotFound(f"C compiler {cc!r} does not run: {err}") from None
    return out.stdout.splitlines()[0] if out.stdout else cc


_NATIVE: dict[str, str] = {}


def _native_target(cc: str) -> str:
    """What ``-march=native`` means for ``cc`` on this machine: the compiler's list of
    the target options it enables (a library built for one CPU must not be loaded on
    another from a shared cache, so this goes into the cache key)."""
    if cc not in _NATIVE:
        try:
            out = subprocess.run(
                [cc, "-march=native", "-Q", "--help=target"],
                capture_output=True,
                text=True,
                timeout=30,
            )
            text = out.stdout if out.returncode == 0 else f"unknown {out.returncode}"
        except (OSError, subprocess.TimeoutExpired) as err:
            text = f"unknown {err}"
        _NATIVE[cc] = hashlib.sha256(text.encode()).hexdigest()
    return _NATIVE[cc]


def cache_dir(app: str = DEFAULT_APP, env: str | None = DEFAULT_ENV) -> Path:
    """The private cache folder of application ``app`` (created with mode 0700 if
    missing): ``$env`` when that variable is set, else ``$XDG_CACHE_HOME/app``, else
    ``~/.cache/app``."""
    override = os.environ.get(env) if env else None
    if override:
        path = Path(override)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or (Path.home() / ".cache")
        path = Path(base) / app
    _make_private(path, env)
    info = path.stat()
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        raise CodegenError(f"cache folder {path} belongs to another user (uid {info.st_uid})")
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise CodegenError(
            f"cache folder {path} is writable by others (mode {stat.S_IMODE(info.st_mode):o}); "
            f"it holds libraries that are loaded and run: chmod 700 it"
            + (f" or set ${env}" if env else "")
        )
    return path


def _make_private(path: Path, env: str | None) -> None:
    """mkdir -p with mode 0700 for every folder it creates (mkdir's parents=True would
    give the missing parents the umask's mode); CodegenError when a part of the path is
    a file or cannot be made."""
    missing = []
    node = path
    while not node.exists() and node != node.parent:
        missing.append(node)
        node = node.parent
    hint = f" (set ${env} to a folder)" if env else ""
    if not node.is_dir():
        raise CodegenError(f"cache folder {path}: {node} is not a folder{hint}")
    for folder in reversed(missing):
        try:
            folder.mkdir(mode=0o700)
        except FileExistsError:
            if not folder.is_dir():
                raise CodegenError(f"cache folder {path}: {folder} is not a folder{hint}") from None
        except OSError as err:
            raise CodegenError(f"cache folder {path} cannot be made: {err}{hint}") from None


# Fields of HPIPM's d_ocp_qp_ipm_arg that CasADi 3.7-3.8 does not write into generated
# code: they stay uninitialized on the stack and HPIPM fails at random (MIN_STEP,
# NaN). The values are what d_ocp_qp_ipm_arg_set_default gives for every mode in the
# HPIPM shipped with casadi (read from the library), i.e. what the in-process solver uses.
_HPIPM_MISSING_DEFAULTS = {
    "dual_gap_max": "1e15",
    "lam0_min": "1e-9",
    "t0_min": "1e-9",
    "t0_init": "2",
    "update_fact_exit": "1",
}
_HPIPM_MODE_LINE = re.compile(r"^(\s*)(\w+)\.hpipm_options\.mode = .*;$", re.MULTILINE)


def complete_hpipm_options(source: str) -> str:
    """Initialize the HPIPM options generated code leaves out (see above)."""

    def add(match: re.Match) -> str:
        indent, var = match.group(1), match.group(2)
        lines = [match.group(0)]
        for name, value in _HPIPM_MISSING_DEFAULTS.items():
            if f"{var}.hpipm_options.{name} =" not in source:
                lines.append(f"{indent}{var}.hpipm_options.{name} = {value};")
        return "\n".join(lines)

    return _HPIPM_MODE_LINE.sub(add, source)


# CasADi 3.7-3.8 applies the FATROP options (tol, mu_init, max_iter, ...) only when its
# generated solve finds no FATROP solver yet. When the bounds change which rows are
# inequalities (a row released to (-inf, inf) is left out), casadi_fatrop_presolve
# destroys the solver and creates a new one, which then runs on FATROP's defaults. The
# patch marks that re-creation and applies the options to the new solver too.
_FATROP_DESTROY = "      fatrop_ocp_c_destroy(d->solver);\n      d->solver = 0;\n"
_FATROP_NEW = (
    "    int new_solver = (d->solver == 0);\n    casadi_fatrop_presolve(d);\n    if (new_solver) {"
)


def reapply_fatrop_options(source: str) -> str:
    """Apply the FATROP options also to a solver the presolve re-created (see above);
    the source unchanged when it has no such code."""
    if source.count(_FATROP_DESTROY) != 1 or _FATROP_NEW not in source:
        return source
    out = source.replace(_FATROP_DESTROY, _FATROP_DESTROY + "      fl_fatrop_recreated = 1;\n")
    out = out.replace(
        _FATROP_NEW,
        "    int new_solver = (d->solver == 0);\n    fl_fatrop_recreated = 0;\n"
        "    casadi_fatrop_presolve(d);\n    if (new_solver || fl_fatrop_recreated) {",
    )
    anchor = "void casadi_fatrop_presolve("
    return out.replace(anchor, "static int fl_fatrop_recreated = 0;\n" + anchor, 1)


def _libraries_for(source: str) -> list[str]:
    """Link flags for the solvers the generated source calls."""
    libs = []
    if "IpStdCInterface.h" in source:
        libs.append("-lipopt")
    if "fatrop/" in source:
        libs += ["-lfatrop", "-lblasfeo"]
    if "hpipm_" in source:
        libs += ["-lhpipm", "-lblasfeo"]
    return list(dict.fromkeys(libs))


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def digest_fault(path: Path, recorded: str, where: str) -> str | None:
    """Why the file at ``path`` is not the one whose SHA-256 was ``recorded`` (None when
    it is); ``where`` says where the digest was recorded."""
    try:
        actual = _sha256_file(path)
    except OSError as err:
        return f"cannot be read ({err.strerror})"
    if actual != recorded:
        return (
            f"does not match the SHA-256 recorded {where} ({path.stat().st_size} bytes; "
            f"truncated or changed)"
        )
    return None


def _entry_fault(entry: Path) -> str | None:
    """What is wrong with a cache entry (None when its library exists and matches the
    SHA-256 recorded in its meta.json)."""
    lib, meta = entry / "lib.so", entry / "meta.json"
    try:
        text = meta.read_text()
    except FileNotFoundError:
        return "has no meta.json"
    except OSError as err:
        return f"has a meta.json that cannot be read ({err.strerror})"
    try:
        recorded = json.loads(text)["library_sha256"]
    except (ValueError, KeyError, TypeError):
        return "has a damaged meta.json (no recorded SHA-256 of its library)"
    if not lib.is_file():
        return "has no lib.so"
    fault = digest_fault(lib, recorded, "at build time")
    return None if fault is None else f"has a lib.so that {fault}"


def _discard(entry: Path) -> None:
    """Move a bad entry out of the way (rename is atomic), then delete it."""
    trash = entry.with_name(f".trash-{entry.name}-{os.getpid()}-{time.time_ns()}")
    try:
        os.rename(entry, trash)
    except FileNotFoundError:
        return
    if trash.is_dir() and not trash.is_symlink():
        shutil.rmtree(trash, ignore_errors=True)
    else:
        trash.unlink(missing_ok=True)


def remove_stale(root: Path, now: float | None = None) -> list[Path]:
    """Remove the temporary folders of killed compiles in the cache folder ``root``
    (``.build-*``, ``.gen-*``, ``.trash-*``, ``.harness-*``) older than
    :data:`STALE_AFTER_S` (younger ones may belong to a compile in progress). Returns
    what was removed."""
    now = time.time() if now is None else now
    try:
        items = sorted(root.iterdir())
    except OSError:
        return []
    removed = []
    for item in items:
        if not item.name.startswith(_TEMPORARY_PREFIXES):
            continue
        try:
            age = now - item.lstat().st_mtime
        except OSError:  # removed meanwhile by another process
            continue
        if age <= STALE_AFTER_S:
            continue
        if item.is_dir() and not item.is_symlink():
            shutil.rmtree(item, ignore_errors=True)
        else:
            try:
                item.unlink()
            except OSError:
                continue
        removed.append(item)
    return removed


def _load_reason(lib: Path, err: RuntimeError) -> str:
    """The dynamic loader's own message for a library that casadi could not load (its
    RuntimeError lists every folder it tried); casadi's last line when the loader
    itself accepts the library."""
    import _ctypes

    try:
        handle = _ctypes.dlopen(str(lib), os.RTLD_NOW | os.RTLD_LOCAL)
    except OSError as loader:
        return str(loader)
    _ctypes.dlclose(handle)  # kept open, it would stand in for the library built again
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return lines[-1][:300] if lines else type(err).__name__


def _load(lib: Path, funs: Sequence[ca.Function]) -> list:
    """casadi.external of each function in ``lib``; CodegenError naming the library and
    the loader's message when it does not load."""
    try:
        return [ca.external(f.name(), str(lib)) for f in funs]
    except RuntimeError as err:
        raise CodegenError(f"library {lib} does not load: {_load_reason(lib, err)}") from None


def compile_solver(
    fun: ca.Function,
    opt_level: str = "-O2",
    extra_flags: tuple[str, ...] = (),
    timeout_s: float = 900.0,
    cache: Path | Callable[[], Path] | None = None,
    companions: Sequence[ca.Function] = (),
) -> CompiledFunction:
    """Generate, compile (or find in the cache), verify and load ``fun`` as C.

    ``companions``: more functions generated into the same library (functions they
    share with ``fun``, by identity, are generated once). A generated nlpsol gets a
    record of its last solve (``CompiledFunction.solver_stats``).

    A damaged cache entry is removed and built again with a CacheWarning. Raises
    CompilerNotFound when there is no compiler, and CodegenError when the compiler
    fails (with its message) or the library it built does not load (naming the library
    and the loader's message; the entry is removed); callers fall back to the
    in-process function.
    """
    cc = find_compiler()
    cc_version = _compiler_version(cc)
    # a callable is asked only now, so a cache folder that cannot be used is a compile
    # failure (the caller falls back to the in-process function), not a crash before it
    root = Path(cache() if callable(cache) else (cache or cache_dir()))
    _make_private(root, None)  # a folder named by the caller is made as cache_dir makes one
    remove_stale(root)
    include, libdir = casadi_dirs()
    funs = [fun, *companions]
    source, solver = generate_source(fun, companions)
    flags = [opt_level, "-fPIC", "-shared", *extra_flags]
    libs = _libraries_for(source)
    parts = [
        f"format {_FORMAT}",
        cc_version,
        " ".join(flags + libs),
        ca.__version__,
        f"casadi libraries {libdir}",  # the rpath: see the module's docstring
        source,
    ]
    if any(f.startswith("-march=native") for f in flags):
        parts.insert(2, _native_target(cc))
    key = hashlib.sha256("\n".join(parts).encode()).hexdigest()
    entry = root / f"{fun.name()}-{key[:32]}"

    def build() -> float:
        return _build_entry(
            cc, flags, libs, include, libdir, source, fun.name(), entry, key, timeout_s, root
        )

    t0 = time.perf_counter()
    fault = _entry_fault(entry) if entry.exists() else None
    if fault is not None:
        warnings.warn(
            f"cache entry {entry} {fault}; it is removed and built again",
            CacheWarning,
            stacklevel=2,
        )
        _discard(entry)
    hit = entry.exists()
    compile_s = 0.0 if hit else build()
    t1 = time.perf_counter()
    try:
        loaded = _load(entry / "lib.so", funs)
    except CodegenError as err:
        _discard(entry)
        if not hit:
            raise CodegenError(f"{err} (removed from the cache)") from None
        warnings.warn(f"{err}; it is removed and built again", CacheWarning, stacklevel=2)
        hit = False
        compile_s = build()
        t1 = time.perf_counter()
        try:
            loaded = _load(entry / "lib.so", funs)
        except CodegenError as again:
            _discard(entry)
            raise CodegenError(f"{again} (removed from the cache)") from None
    load_s = time.perf_counter() - t1 + (t1 - t0 if hit else 0.0)
    return CompiledFunction(
        function=loaded[0],
        functions=loaded,
        solver=solver,
        library=entry / "lib.so",
        source_bytes=len(source.encode()),
        compile_s=compile_s,
        load_s=load_s,
        cache_hit=hit,
        key=key,
    )


def generate_source(fun: ca.Function, companions: Sequence[ca.Function] = ()) -> tuple:
    """(C source, nlpsol plugin or None): what :func:`compile_solver` compiles for
    ``fun`` and ``companions`` (HPIPM options completed, a generated nlpsol's last
    solve recorded, a generated IPOPT's problem kept between calls, its large integer
    tables packed: :mod:`codegen.tables`), without compiling it. Its length is the
    ``source_bytes``."""
    with tempfile.TemporaryDirectory(prefix="casadi-codegen-") as tmp:
        name = f"{fun.name()}.c"
        cwd = os.getcwd()
        try:  # generate() writes into the working folder
            os.chdir(tmp)
            # no comments: they list every index of every gather (tens of kB at N = 100)
            gen = ca.CodeGenerator(name, {"with_header": False, "verbose": False})
            for f in [fun, *companions]:
                gen.add(f)
            gen.generate()
        finally:
            os.chdir(cwd)
        source = reapply_fatrop_options(complete_hpipm_options((Path(tmp) / name).read_text()))
    source, solver = instrument(source, fun.name())
    return pack_tables(keep_ipopt_problem(source)), solver


def _build_entry(
    cc, flags, libs, include, libdir, source, name, entry, key, timeout_s, root
) -> float:
    """Compile into a fresh temporary folder, record the library's SHA-256, then rename
    the folder to ``entry``. Returns the compiler's wall time [s]."""
    build = Path(tempfile.mkdtemp(dir=root, prefix=".build-"))
    try:
        src_path, lib = build / f"{name}.c", build / "lib.so"
        src_path.write_text(source)
        cmd = [
            cc,
            *flags,
            str(src_path),
            "-o",
            str(lib),
            f"-I{include}",
            f"-L{libdir}",
            *libs,
            f"-Wl,-rpath,{libdir}",
            "-lm",
        ]
        t0 = time.perf_counter()
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise CodegenError(f"{Path(cc).name} did not finish in {timeout_s:.0f} s") from None
        compile_s = time.perf_counter() - t0
        if out.returncode != 0:
            msg = (out.stderr or out.stdout).strip().splitlines()[-5:]
            raise CodegenError(
                f"{Path(cc).name} failed (exit {out.returncode}): " + " | ".join(msg)
            )
        src_path.unlink()  # the entry keeps the library, not its (large) source
        meta = {
            "format": _FORMAT,
            "key": key,
            "library_sha256": _sha256_file(lib),
            "command": cmd,
            "compile_s": compile_s,
            "casadi": ca.__version__,
            "casadi_libraries": str(libdir),
        }
        (build / "meta.json").write_text(json.dumps(meta, indent=1))
        try:
            os.rename(build, entry)  # atomic; fails if another process got there first
        except OSError:
            if _entry_fault(entry) is not None:
                _discard(entry)
                try:
                    os.rename(build, entry)
                except OSError as err:
                    raise CodegenError(f"cache entry {entry} cannot be written: {err}") from None
        return compile_s
    finally:
        if build.exists():
            shutil.rmtree(build, ignore_errors=True)
