"""Generated C: same answers as in process, a content-hash cache that is reused,
checked and rebuilt, a private cache folder, and a fallback without a compiler."""

from __future__ import annotations

import multiprocessing
import os
import re
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from pendulum import pendulum_regulator

import codegen
import nmpc
from codegen.compile import DEFAULT_ENV, cache_dir, compile_solver

pytestmark = pytest.mark.skipif(
    os.environ.get("FIVELINK_NO_CC") == "1", reason="FIVELINK_NO_CC=1: no compiler wanted"
)


def _controller(backend, codegen_flag, **kw):
    return pendulum_regulator(backend, codegen=codegen_flag, **kw)


@pytest.fixture
def private_cache(tmp_path, monkeypatch):
    path = tmp_path / "cache"
    monkeypatch.setenv(DEFAULT_ENV, str(path))
    return path


_GN = {"solver_options": {"hessian": "gauss-newton"}}


@pytest.mark.parametrize("backend", ["rti", "sqp", "sqp-gn", "ipopt", "fatrop", "fatrop-gn"])
def test_generated_solver_equals_in_process(backend, private_cache):
    """Same inputs, same solution: the generated code runs the same algorithm on the
    same functions; only the arithmetic's order may differ (compiled C against
    CasADi's virtual machine). The RTI is one QP, so its point agrees to 1e-8. A
    converged solver stops where its KKT error is below tol = 1e-8; a rounding
    difference can move that stop by an iteration, and two points that both meet the
    tolerance on this problem lie within 1e-6 of each other, the bound used. The
    generated solvers report their own iterations and status, as in process. -gn: the
    Gauss-Newton Hessian (sqp: HPIPM's QPs)."""
    kw = _GN if backend.endswith("-gn") else {}
    backend = backend.removesuffix("-gn")
    inproc = _controller(backend, False, **kw)
    gen = _controller(backend, True, **kw)
    assert gen.generated and not inproc.generated
    atol = 1e-8 if backend == "rti" else 1e-6
    x = np.array([1.0, 0.0])
    for k in range(5):  # warm starts too
        a, b = inproc.step(x, k), gen.step(x, k)
        assert a.success and b.success, (a.status, b.status)
        np.testing.assert_allclose(b.X, a.X, atol=atol)
        np.testing.assert_allclose(b.U, a.U, atol=atol)
        assert b.iterations >= 1 and b.status == a.status
        x = a.X[:, 1]


def test_generated_ipopt_keeps_its_problem_while_the_bounds_stay(private_cache):
    """The generated IPOPT keeps its problem from one call to the next and creates it
    again when the bounds change (codegen.ipopt_keep): calls alternating between two
    input bounds (|u| <= 4, active on this start, and |u| <= 1) each return what IPOPT
    in process returns for the same inputs (1e-6, as above), the bounds of the call
    honoured."""
    inproc, gen = _controller("ipopt", False), _controller("ipopt", True)
    data = inproc.problem_data(np.array([1.0, 0.0]), 0)
    u_entries = np.concatenate(inproc.ocp.u_index)
    lam_x, lam_g = np.zeros(inproc.ocp.n_w), np.zeros(inproc.ocp.n_g)
    for u_max in (4.0, 4.0, 1.0, 1.0, 4.0):
        lbx, ubx = data.lbx.copy(), data.ubx.copy()
        lbx[u_entries], ubx[u_entries] = -u_max, u_max
        args = [data.w0, data.p, lbx, ubx, data.lbg, data.ubg, lam_x, lam_g]
        a = [np.array(v, float).ravel() for v in inproc.backend.solver.call(args)]
        b = gen.backend._call(*args)
        np.testing.assert_allclose(b[0], a[0], atol=1e-6)
        assert np.max(np.abs(b[0][u_entries])) == pytest.approx(u_max, abs=1e-6)


def test_ipopt_keep_patch_touches_generated_ipopt_only():
    """The patch keeps the problem in the presolve, frees it only when not kept, and
    sets the options on a new problem only; other generated solvers are unchanged."""
    from codegen.ipopt_keep import keep_ipopt_problem

    ipopt, _ = codegen.generate_source(_controller("ipopt", False).backend.solver)
    assert ipopt.count("if (fl_ipopt_owned) FreeIpoptProblem(d->ipopt);") == 1
    assert ipopt.count("FreeIpoptProblem(") == 2  # the conditional free and the forget
    assert "  if (!fl_ipopt_reused) {\n  SetIntermediateCallback" in ipopt
    fatrop, _ = codegen.generate_source(_controller("fatrop", False).backend.solver)
    assert keep_ipopt_problem(fatrop) == fatrop and "fl_ipopt_kept" not in fatrop


def _cart_pole() -> ca.Function:
    """A cart-pole (x = [cart, angle, rates], u = force): a stage with some work."""
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 1)
    s, c = ca.sin(x[1]), ca.cos(x[1])
    den = 1.0 + 0.1 * s**2
    acc = (u + 0.1 * s * (0.5 * x[3] ** 2 + 9.81 * c)) / den
    alpha = -(u * c + 0.05 * x[3] ** 2 * c * s + 1.1 * 9.81 * s) / (0.5 * den)
    return ca.Function("f", [x, u], [ca.vertcat(x[2], x[3], acc, alpha)])


def _integer_tables(source: str) -> int:
    """Bytes of the generated source's static integer tables (sparsity patterns and
    index maps, written out or packed: codegen/tables.py), which grow with N by their
    nature."""
    pattern = r"static (?:const )?casadi_int casadi_s\d+(?:_packed)?\[\d+\]( =\s*\{.*?\})?;"
    return sum(m.end() - m.start() for m in re.finditer(pattern, source, re.S))


def _cart_pole_source(backend: str, N: int, **options) -> tuple[str, str]:
    ctl = nmpc.RegulatorNMPC(
        _cart_pole(),
        4,
        1,
        0.02,
        N,
        Q=[10, 10, 1, 1],
        R=0.1,
        x_set=[0] * 4,
        u_set=[0],
        u_min=-20,
        u_max=20,
        x_min=[-2, -np.inf, -np.inf, -np.inf],
        x_max=[2, np.inf, np.inf, np.inf],
        integrator="rk4",
        backend=backend,
        codegen=False,
        **options,
    )
    return codegen.generate_source(ctl.backend.solver)


@pytest.mark.parametrize("backend", ["ipopt", "fatrop", "fatrop-gn", "sqp", "sqp-gn"])
def test_generated_code_size_does_not_grow_with_the_horizon(backend):
    """The NLP is made of stage functions mapped over the stages and the index tables
    that grow with N are stored packed: C at N = 100 is less than twice the C at
    N = 10, also for sqpmethod, whose QP solver (qrqp) keeps the fill pattern of its
    sparse QR of the whole KKT matrix. Generated, not compiled."""
    kw = _GN if backend.endswith("-gn") else {}
    plugin = backend.removesuffix("-gn")
    sizes = []
    for N in (10, 100):
        source, solver = _cart_pole_source(plugin, N, **kw)
        assert solver == {"sqp": "sqpmethod"}.get(plugin, plugin)
        sizes.append(len(source))
    assert sizes[1] < 2 * sizes[0], sizes


@pytest.mark.parametrize("backend", ["ipopt", "fatrop", "fatrop-gn", "sqp", "sqp-gn"])
def test_generated_code_apart_from_its_tables_is_the_same_at_every_horizon(backend):
    """Every line of generated code but the integer tables is written once, whatever N:
    the source without its tables at N = 100 is within 5 % of N = 10's (measured:
    0.2-1.3 %; what differs is the sizes printed in comments and declarations). -gn
    (Gauss-Newton Hessian; sqp: HPIPM's QPs) has a smaller fixed part than the exact
    Hessian's, so without packing its tables would weigh more in the whole (2.17x
    here with them written out)."""
    kw = _GN if backend.endswith("-gn") else {}
    code = []
    for N in (10, 100):
        source, _ = _cart_pole_source(backend.removesuffix("-gn"), N, **kw)
        code.append(len(source) - _integer_tables(source))
    assert code[1] < 1.05 * code[0], code


def _small_function(scale: float = 2.0) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function("small_fn", [x], [scale * ca.sin(x) + ca.dot(x, x)])


def test_second_build_is_a_cache_hit(private_cache):
    first = compile_solver(_small_function())
    second = compile_solver(_small_function())
    assert not first.cache_hit and first.compile_s > 0
    assert second.cache_hit and second.compile_s == 0.0
    assert second.library == first.library
    x = [0.1, 0.2, 0.3]
    np.testing.assert_allclose(
        np.array(second.function(x)), np.array(_small_function()(x)), atol=1e-14
    )
    other = compile_solver(_small_function(3.0))  # other source, other entry
    assert not other.cache_hit and other.library != first.library


def _build_small_in_child(cache: str, queue) -> None:
    os.environ[DEFAULT_ENV] = cache
    queue.put(str(compile_solver(_small_function()).library))


def test_corrupt_entry_is_rebuilt(private_cache):
    # built by another process: this one must not have the library mapped while it
    # is damaged (that would take this process down, whatever the cache does)
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    child = ctx.Process(target=_build_small_in_child, args=(str(private_cache), queue))
    child.start()
    child.join(120)
    library = Path(queue.get(timeout=5))
    good = library.read_bytes()
    library.write_bytes(good[: len(good) // 2])  # a truncated library
    with pytest.warns(codegen.errors.CacheWarning, match="removed and built again"):
        again = compile_solver(_small_function())
    assert not again.cache_hit and again.compile_s > 0
    assert len(again.library.read_bytes()) == len(good)
    np.testing.assert_allclose(
        np.array(again.function([0.1, 0.2, 0.3])),
        np.array(_small_function()([0.1, 0.2, 0.3])),
        atol=1e-14,
    )


def test_cache_folder_is_private(private_cache, tmp_path, monkeypatch):
    path = cache_dir()
    assert (path.stat().st_mode & 0o777) == 0o700
    shared = tmp_path / "shared_cache"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv(DEFAULT_ENV, str(shared))
    with pytest.raises(codegen.CodegenError, match="writable by others"):
        cache_dir()


def _build_in_child(cache: str, queue) -> None:
    os.environ[DEFAULT_ENV] = cache
    result = compile_solver(_small_function(5.0))
    queue.put((str(result.library), float(np.array(result.function([1.0, 2.0, 3.0]))[0, 0])))


def test_two_processes_building_one_entry(private_cache):
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_build_in_child, args=(str(private_cache), queue)) for _ in range(2)
    ]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    results = [queue.get(timeout=5) for _ in procs]
    assert all(p.exitcode == 0 for p in procs)
    assert results[0] == results[1]
    entries = [e for e in private_cache.iterdir() if not e.name.startswith(".")]
    assert len(entries) == 1 and not [
        e for e in private_cache.iterdir() if e.name.startswith(".build")
    ]


def test_no_compiler_warns_and_solves_in_process(private_cache, monkeypatch, tmp_path):
    empty = tmp_path / "empty_bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.delenv("CC", raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ctl = _controller("rti", True)
    assert not ctl.generated
    assert any("no C compiler found" in str(w.message) for w in caught)
    ref = _controller("rti", False)
    a, b = ctl.step([1.0, 0.0]), ref.step([1.0, 0.0])
    assert a.success
    np.testing.assert_allclose(a.U, b.U, atol=1e-12)


@pytest.mark.parametrize("backend", ["rti", "sqp"])
def test_c_harness_runs_the_generated_solver(backend, private_cache):
    """The benchmark's C harness calls the generated solver with the inputs the
    controller hands its back end (flag 0, a finite positive time per call). Its
    timing is reported by the benchmark, never asserted here."""
    from fivelink.study.bench import _harness_us

    gen = _controller(backend, True)
    x = np.array([1.0, 0.0])
    gen.step(x, 0)
    us = _harness_us(gen, x, 0)
    assert us is not None and np.isfinite(us) and us > 0


def test_cache_folder_is_named_by_its_caller(tmp_path, monkeypatch):
    """The caller names its application and its environment variable; neither is
    codegen's own."""
    monkeypatch.delenv("APP_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir("someapp", "APP_CACHE") == tmp_path / "xdg" / "someapp"
    monkeypatch.setenv("APP_CACHE", str(tmp_path / "mine"))
    assert cache_dir("someapp", "APP_CACHE") == tmp_path / "mine"
    assert cache_dir("someapp", None) == tmp_path / "xdg" / "someapp"


def test_generated_fatrop_keeps_its_options_when_its_structure_changes(private_cache):
    """Bounds that change which entries are inequalities make the generated FATROP
    create its solver again inside the call; the options (here max_iter = 2, fewer
    than the cold start needs) hold for the new solver too (CasADi 3.8 leaves it at
    FATROP's defaults: 200 iterations, and the solve converges)."""
    ctl = pendulum_regulator("fatrop", codegen=True, solver_options={"max_iter": 2})
    assert ctl.generated
    data = ctl.problem_data(np.array([1.0, 0.0]), 0)
    zeros = np.zeros(ctl.ocp.n_w), np.zeros(ctl.ocp.n_g)
    stats = ctl.backend.compile_info[0].solver_stats
    lbx, ubx = data.lbx.copy(), data.ubx.copy()
    rate = ctl.ocp.x_index[3][1]
    for lo, hi in ((lbx[rate], ubx[rate]), (-np.inf, np.inf), (lbx[rate], ubx[rate])):
        lbx[rate], ubx[rate] = lo, hi
        ctl.backend._call(data.w0, data.p, lbx, ubx, data.lbg, data.ubg, *zeros)
        last = stats()  # FATROP counts its start as an iteration: 3 for max_iter = 2
        assert last["return_status"] == 1 and last["iterations"] == 3, last  # the cap
