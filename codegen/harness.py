"""A standalone C harness that calls a generated function in a loop.

From Python every CasADi call costs tens of microseconds whatever it computes, so the
speed of generated code is measured from C: the harness loads the library with
``dlopen``, reads the inputs' nonzeros from a binary file, calls the function
``warmup + repeats`` times and prints the wall time of each call (CLOCK_MONOTONIC).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from .compile import CompiledFunction, cache_dir, find_compiler
from .errors import CodegenError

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
    ``cache`` (None: :func:`~codegen.compile.cache_dir`'s default)."""
    cc = find_compiler()
    key = hashlib.sha256((_SOURCE + cc).encode()).hexdigest()[:16]
    root = cache or cache_dir()
    exe = root / f"harness-{key}"
    if exe.is_file():
        return exe
    with tempfile.TemporaryDirectory(dir=root, prefix=".harness-") as tmp:
        src = Path(tmp) / "harness.c"
        src.write_text(_SOURCE)
        out = Path(tmp) / "harness"
        res = subprocess.run(
            [cc, "-O2", str(src), "-o", str(out), "-ldl"], capture_output=True, text=True
        )
        if res.returncode != 0:
            raise CodegenError(f"the C harness did not compile: {res.stderr.strip()[-300:]}")
        os.replace(out, exe)
    return exe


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
        out = subprocess.run(
            [
                str(harness_path(compiled.library.parent.parent)),
                str(compiled.library),
                fun.name(),
                path,
                str(warmup),
                str(repeats),
            ],
            capture_output=True,
            text=True,
            timeout=600,
        )
    finally:
        os.unlink(path)
    if out.returncode != 0:
        raise CodegenError(f"the C harness failed: {out.stderr.strip()[-300:]}")
    doc = json.loads(out.stdout)
    t = np.array(doc["times_s"]) * 1e6
    return {
        "us_median": float(np.median(t)),
        "us_p95": float(np.percentile(t, 95)),
        "us_min": float(np.min(t)),
        "flag": int(doc["flag"]),
        "repeats": repeats,
    }
