"""Generated IPOPT that keeps its problem from one call to the next.

CasADi's generated IPOPT creates its problem (``CreateIpoptProblem``: a new
IpoptApplication, which registers every one of IPOPT's options), sets the options and
frees it all again in every call. On the five-link at N = 10 that is a tenth to a fifth
of a 2 ms solve (a profile of the closed loop: malloc and free 20 % of the samples,
IPOPT's option registry 3-4 %). The problem holds the bounds it was created with
(the C interface copies them and offers no way to change them), so the patched code
keeps one problem per solver memory and creates it again only when the bounds of a
call differ from the kept one's (the shrinking horizon releases bounds; a controller
with fixed bounds keeps its problem for the whole run). IPOPT's C interface solves a
kept problem again from the new initial point and multipliers of each call
(``IpoptSolve``), with the options it was given when created.
"""

from __future__ import annotations

import re

__all__ = ["keep_ipopt_problem"]

_CREATE = re.compile(
    r"(void casadi_ipopt_presolve\(struct casadi_ipopt_data\* d\) \{\n(?:.*\n)*?)"
    r"(  d->ipopt = CreateIpoptProblem\((?:.*\n)*?.*\);\n)\}\n"
)
_FREE = "  FreeIpoptProblem(d->ipopt);\n"
_OPTIONS = re.compile(
    r"(  casadi_ipopt_presolve\(d\);\n)((?:.*\n)*?)(  casadi_ipopt_solve\(d\);\n)"
)

_KEPT = r"""#include <stdlib.h>
#include <string.h>
/* the IPOPT problem kept per solver memory, with the bounds it was created with */
#define FL_IPOPT_SLOTS 8
static struct {
  const void* d;
  IpoptProblem ipopt;
  double* bounds;
  casadi_int n;
} fl_ipopt_kept[FL_IPOPT_SLOTS];
static int fl_ipopt_reused = 0, fl_ipopt_owned = 0;
static int fl_ipopt_slot(const void* d) {
  int s, free_slot = -1;
  for (s = 0; s < FL_IPOPT_SLOTS; ++s) {
    if (fl_ipopt_kept[s].d == d) return s;
    if (!fl_ipopt_kept[s].d && free_slot < 0) free_slot = s;
  }
  return free_slot;
}
static int fl_ipopt_same_bounds(int s, casadi_int n, const double* lb, const double* ub) {
  return fl_ipopt_kept[s].d && fl_ipopt_kept[s].n == n
      && !memcmp(fl_ipopt_kept[s].bounds, lb, n * sizeof(double))
      && !memcmp(fl_ipopt_kept[s].bounds + n, ub, n * sizeof(double));
}
static void fl_ipopt_forget(int s) {
  if (!fl_ipopt_kept[s].d) return;
  FreeIpoptProblem(fl_ipopt_kept[s].ipopt);
  free(fl_ipopt_kept[s].bounds);
  fl_ipopt_kept[s].d = 0;
}
static void fl_ipopt_keep(int s, const void* d, IpoptProblem ipopt, casadi_int n,
    const double* lb, const double* ub) {
  double* bounds = (double*) malloc(2 * n * sizeof(double));
  if (!bounds) { fl_ipopt_owned = 1; return; }
  memcpy(bounds, lb, n * sizeof(double));
  memcpy(bounds + n, ub, n * sizeof(double));
  fl_ipopt_kept[s].d = d;
  fl_ipopt_kept[s].ipopt = ipopt;
  fl_ipopt_kept[s].bounds = bounds;
  fl_ipopt_kept[s].n = n;
}
"""

_PRESOLVE_HEAD = """  casadi_int fl_n = p_nlp->nx + p_nlp->ng;
  int fl_s = fl_ipopt_slot(d);
  fl_ipopt_reused = 0;
  fl_ipopt_owned = 0;
  if (fl_s >= 0 && fl_ipopt_same_bounds(fl_s, fl_n, d_nlp->lbz, d_nlp->ubz)) {
    d->ipopt = fl_ipopt_kept[fl_s].ipopt;
    fl_ipopt_reused = 1;
    return;
  }
  if (fl_s >= 0) fl_ipopt_forget(fl_s);
"""

_PRESOLVE_TAIL = """  if (fl_s < 0 || !d->ipopt) {
    fl_ipopt_owned = 1;
  } else {
    fl_ipopt_keep(fl_s, d, d->ipopt, fl_n, d_nlp->lbz, d_nlp->ubz);
  }
"""


def keep_ipopt_problem(source: str) -> str:
    """The generated source with its IPOPT problem kept between calls (see above);
    unchanged when it holds no generated IPOPT, or not in the form this expects."""
    if source.count(_FREE) != 1 or not _CREATE.search(source) or not _OPTIONS.search(source):
        return source
    out = _CREATE.sub(
        lambda m: m.group(1) + _PRESOLVE_HEAD + m.group(2) + _PRESOLVE_TAIL + "}\n",
        source,
        count=1,
    )
    out = out.replace(_FREE, "  if (fl_ipopt_owned) FreeIpoptProblem(d->ipopt);\n")
    # the options (and the iteration callback) stay with a kept problem
    out = _OPTIONS.sub(
        lambda m: m.group(1) + "  if (!fl_ipopt_reused) {\n" + m.group(2) + "  }\n" + m.group(3),
        out,
        count=1,
    )
    anchor = "void casadi_ipopt_presolve("
    return out.replace(anchor, _KEPT + anchor, 1)
