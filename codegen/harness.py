"""A standalone C harness that calls a generated function in a loop.

From Python every CasADi call costs tens of microseconds whatever it computes, so the
speed of generated code is measured from C: the harness loads the library with
``dlopen``, reads the inputs' nonzeros from a binary file, calls the function
``warmup + repeats`` times and prints the wall time of each call (CLOCK_MONOTONIC).

The harness is compiled once per source and compiler into the cache folder, as
``harness-<key>-<sha256>``: the SHA-256 of the executable, recorded in its name when
it is built (in a temporary folder, then renamed into place), is checked before each
run. A harness that does not match it (truncated, replaced) is removed and built again
with a :class:`~codegen.errors.CacheWarning`. The hash is in the name rather than in a
file beside it so that the harness stays one file, renamed into place at once and
listed, pruned and removed as one entry by the callers' cache tools. What the harness
prints is checked too (one time per repeat, finite, not negative).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import signal
import stat
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from .compile import (
    CompiledFunction,
    _compiler_version,
    _discard,
    _sha256_file,
    cache_dir,
    digest_fault,
    find_compiler,
    remove_stale,
)
from .errors import CacheWarning, CodegenError

__all__ = ["time_in_c", "harness_path"]

_SOURCE = r"""
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef long long int casadi_int;
typedef int (*eval_t)(const double**, double**, casadi_int*, double*, int);
typedef int (*work_t)(casadi_int*, casadi_int*, casadi_int*, casadi_int*);
typedef casadi_int (*count_t)(void);
typedef const casadi_int* (*sp_t)(casadi_int);
typedef int (*mem_t)(void);
typedef void (*void_t)(void);
typedef void (*release_t)(int);

static void* sym(void* lib, const char* name, const char* suffix, int required) {
  char buf[512];
  snprintf(buf, sizeof buf, "%s%s", name, suffix);
  void* f = dlsym(lib, buf);
  if (!f && required) { fprintf(stderr, "missing symbol %s\n", buf); exit(2); }
  return f;
}

/* CasADi's compact sparsity: [nrow, ncol, colind..., row...], or [nrow, ncol, 1]
   for a dense matrix (a real colind starts with 0, so 1 marks the dense form). */
static casadi_int nnz(const casadi_int* sp) {
  return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]];
}

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(int argc, char** argv) {
  if (argc != 6) { fprintf(stderr, "usage: lib name inputs.bin warmup repeats\n"); return 2; }
  void* lib = dlopen(argv[1], RTLD_NOW);
  if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
  const char* name = argv[2];
  int warmup = atoi(argv[4]), repeats = atoi(argv[5]);
  eval_t f = (eval_t) sym(lib, name, "", 1);
  work_t work = (work_t) sym(lib, name, "_work", 1);
  count_t n_in = (count_t) sym(lib, name, "_n_in", 1);
  count_t n_out = (count_t) sym(lib, name, "_n_out", 1);
  sp_t sp_in = (sp_t) sym(lib, name, "_sparsity_in", 1);
  sp_t sp_out = (sp_t) sym(lib, name, "_sparsity_out", 1);
  void_t incref = (void_t) sym(lib, name, "_incref", 0);
  mem_t checkout = (mem_t) sym(lib, name, "_checkout", 0);
  release_t release = (release_t) sym(lib, name, "_release", 0);
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  const double** arg = calloc(sz_arg > 0 ? sz_arg : 1, sizeof(double*));
  double** res = calloc(sz_res > 0 ? sz_res : 1, sizeof(double*));
  casadi_int* iw = calloc(sz_iw > 0 ? sz_iw : 1, sizeof(casadi_int));
  double* w = calloc(sz_w > 0 ? sz_w : 1, sizeof(double));
  FILE* in = fopen(argv[3], "rb");
  if (!in) { fprintf(stderr, "cannot open %s\n", argv[3]); return 2; }
  for (casadi_int i = 0; i < n_in(); ++i) {
    casadi_int n = nnz(sp_in(i));
    double* buf = malloc((n > 0 ? n : 1) * sizeof(double));
    if (n > 0 && fread(buf, sizeof(double), n, in) != (size_t) n) {
      fprintf(stderr, "short input file\n"); return 2;
    }
    arg[i] = buf;
  }
  fclose(in);
  for (casadi_int i = 0; i < n_out(); ++i) {
    casadi_int n = nnz(sp_out(i));
    res[i] = malloc((n > 0 ? n : 1) * sizeof(double));
  }
  if (incref) incref();
  int mem = checkout ? checkout() : 0;
  double* times = malloc((repeats > 0 ? repeats : 1) * sizeof(double));
  int flag = 0;
  for (int k = 0; k < warmup + repeats; ++k) {
    double t0 = now();
    flag |= f(arg, res, iw, w, mem);
    double t1 = now();
    if (k >= warmup) times[k - warmup] = t1 - t0;
  }
  if (release) release(mem);
  printf("{\"flag\": %d, \"times_s\": [", flag);
  for (int k = 0; k < repeats; ++k) printf(k ? ", %.9e" : "%.9e", times[k]);
  printf("]}\n");
  return 0;
}
"""


def harness_path(cache: Path | None = None) -> Path:
    """The compiled harness (built once per source and compiler) in the cache folder
    ``cache`` (None: :func:`~codegen.compile.cache_dir`'s default), verified against the
    SHA-256 in its name; a damaged one is removed and built again with a warning."""
    cc = find_compiler()
    key = hashlib.sha256("\n".join([_SOURCE, cc, _compiler_version(cc)]).encode()).hexdigest()
    root = cache or cache_dir()
    prefix = f"harness-{key[:16]}-"
    for exe in sorted(root.glob(prefix + "*")):
        fault = _harness_fault(exe, exe.name[len(prefix) :])
        if fault is None:
            return exe
        warnings.warn(
            f"C harness {exe} {fault}; it is removed and built again", CacheWarning, stacklevel=2
        )
        _discard(exe)
    remove_stale(root)
    return _build_harness(cc, root, prefix)


def _harness_fault(exe: Path, recorded: str) -> str | None:
    """What is wrong with a harness file (None when it is a regular executable file
    whose SHA-256 is ``recorded``)."""
    try:
        info = exe.lstat()
    except OSError as err:
        return f"cannot be read ({err.strerror})"
    if not stat.S_ISREG(info.st_mode):
        return "is not a regular file"
    if not info.st_mode & stat.S_IXUSR:
        return "is not executable"
    return digest_fault(exe, recorded, "in its name at build time")


def _build_harness(cc: str, root: Path, prefix: str) -> Path:
    """Compile the harness in a temporary folder of ``root`` and rename it into place
    as ``<prefix><its SHA-256>``."""
    build = Path(tempfile.mkdtemp(dir=root, prefix=".build-"))
    try:
        (build / "harness.c").write_text(_SOURCE)
        try:  # relative names: the same source and compiler give the same executable
            res = subprocess.run(
                [cc, "-O2", "harness.c", "-o", "harness", "-ldl"],
                cwd=build,
                capture_output=True,
                text=True,
                timeout=300,
            )
        except (OSError, subprocess.TimeoutExpired) as err:
            raise CodegenError(f"the C harness did not compile: {err}") from None
        if res.returncode != 0:
            raise CodegenError(f"the C harness did not compile: {res.stderr.strip()[-300:]}")
        built = build / "harness"
        exe = root / f"{prefix}{_sha256_file(built)}"
        os.replace(built, exe)  # atomic; the same name holds the same bytes
        return exe
    finally:
        shutil.rmtree(build, ignore_errors=True)


def _failure(returncode: int, stderr: str) -> str:
    """Why the harness failed: its message, else its exit code or signal."""
    text = stderr.strip()[-300:]
    if text:
        return text
    if returncode < 0:
        try:
            return f"killed by {signal.Signals(-returncode).name}, no message"
        except ValueError:
            return f"killed by signal {-returncode}, no message"
    return f"exit code {returncode}, no message"


def _timings(stdout: str, repeats: int, exe: Path) -> tuple[int, list]:
    """(flag, times [s]) from the harness's output; CodegenError when it is not what
    the harness prints."""
    try:
        doc = json.loads(stdout)
        flag, times = doc["flag"], doc["times_s"]
        ok = (
            isinstance(flag, int)
            and isinstance(times, list)
            and len(times) == repeats
            and all(isinstance(t, float) and math.isfinite(t) and t >= 0 for t in times)
        )
    except (ValueError, KeyError, TypeError):
        ok = False
    if not ok:
        shown = stdout.strip()[:120] or "nothing"
        raise CodegenError(
            f"the C harness {exe} printed {shown!r}, not the {repeats} call times it prints"
        )
    return flag, times


def time_in_c(compiled: CompiledFunction, inputs, warmup: int = 20, repeats: int = 500) -> dict:
    """Wall time of one call of the generated function, measured from C.

    inputs: one array per input of the function (its nonzeros, column-major, are
    written in order). Returns median, p95, min [us] and the call's return flag.
    """
    fun = compiled.function
    chunks = []
    for i, value in enumerate(inputs):
        sp = fun.sparsity_in(i)
        arr = np.asarray(value, float)
        if arr.size != sp.numel():
            raise CodegenError(
                f"input {i} of {fun.name()} has {arr.size} entries, expected {sp.numel()}"
            )
        dense = ca.DM(arr.reshape(sp.shape, order="F"))
        chunks.append(np.array(ca.project(dense, sp).nonzeros(), float))
    with tempfile.NamedTemporaryFile(suffix=".bin", delete=False) as fh:
        fh.write(np.concatenate(chunks).astype("<f8").tobytes() if chunks else b"")
        path = fh.name
    try:
        exe = harness_path(compiled.library.parent.parent)
        cmd = [str(exe), str(compiled.library), fun.name(), path, str(warmup), str(repeats)]
        try:
            # one BLAS thread, as fivelink runs IPOPT (fivelink.gaits.ipopt_settings):
            # its MUMPS calls casadi's OpenBLAS, whose idle threads spin beside it
            env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
        except (OSError, subprocess.TimeoutExpired) as err:
            raise CodegenError(f"the C harness {exe} does not run: {err}") from None
    finally:
        os.unlink(path)
    if out.returncode != 0:
        raise CodegenError(
            f"the C harness failed on {compiled.library}: {_failure(out.returncode, out.stderr)}"
        )
    flag, times = _timings(out.stdout, repeats, exe)
    t = np.array(times) * 1e6
    return {
        "us_median": float(np.median(t)),
        "us_p95": float(np.percentile(t, 95)),
        "us_min": float(np.min(t)),
        "flag": int(flag),
        "repeats": repeats,
    }
