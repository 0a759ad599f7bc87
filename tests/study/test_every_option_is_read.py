"""No option of any subcommand is parsed and then never read by its command.

A static check: for every leaf command of ``fivelink.cli.build_parser()`` (its parser's
``func`` default), the attributes its function reads from the parsed namespace
(``args.X`` and ``getattr(args, "X", ...)``), following the namespace into every
function of the package it is passed to (by position or keyword), must cover every
option of that parser. Reads in ``fivelink.cli.main`` itself (the output paths it
checks before any work) do not count: checking a path is not writing the file.
It proves an option is read, not that it does what it says; the tests of each
command check that (e.g. ``table4 --swing-foot-weight 0``, the ``--plot`` files).
"""

from __future__ import annotations

import argparse
import ast
import inspect
import textwrap

import pytest

from fivelink.cli import build_parser


def _leaf_parsers(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """(command words, parser) of every parser with a ``func`` default."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _leaf_parsers(sub, (*prefix, name))
    if parser.get_default("func") is not None:
        yield prefix, parser


def _options(parser: argparse.ArgumentParser) -> dict[str, str]:
    """dest -> the option's first spelling, for every option of the parser (not help,
    not the subcommand choosers)."""
    out = {}
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        out[action.dest] = (action.option_strings or [action.dest])[0]
    return out


def _function_tree(func) -> tuple[ast.FunctionDef, dict]:
    source = textwrap.dedent(inspect.getsource(func))
    tree = ast.parse(source)
    node = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef))
    return node, func.__globals__


def _callee(call: ast.Call, namespace: dict):
    """The package function a call names (a module-level name or module.attribute)."""
    target = None
    if isinstance(call.func, ast.Name):
        target = namespace.get(call.func.id)
    elif isinstance(call.func, ast.Attribute) and isinstance(call.func.value, ast.Name):
        owner = namespace.get(call.func.value.id)
        target = getattr(owner, call.func.attr, None) if owner is not None else None
    if inspect.isfunction(target) and target.__module__.startswith("fivelink"):
        return target
    return None


def reads(func, name: str | None = None, seen: set | None = None) -> set[str]:
    """Every attribute of the namespace parameter ``name`` (default: the first) that
    ``func`` reads, itself or in the package functions it hands the namespace to."""
    seen = set() if seen is None else seen
    if (func, name) in seen:
        return set()
    seen.add((func, name))
    node, namespace = _function_tree(func)
    params = [a.arg for a in node.args.args + node.args.kwonlyargs]
    name = name or params[0]
    found: set[str] = set()
    for sub in ast.walk(node):
        if (
            isinstance(sub, ast.Attribute)
            and isinstance(sub.value, ast.Name)
            and sub.value.id == name
        ):
            found.add(sub.attr)
        if not isinstance(sub, ast.Call):
            continue
        if (
            isinstance(sub.func, ast.Name)
            and sub.func.id == "getattr"
            and len(sub.args) >= 2
            and isinstance(sub.args[0], ast.Name)
            and sub.args[0].id == name
            and isinstance(sub.args[1], ast.Constant)
        ):
            found.add(sub.args[1].value)
        callee = _callee(sub, namespace)
        if callee is None:
            continue
        callee_params = list(inspect.signature(callee).parameters)
        for i, arg in enumerate(sub.args):
            if isinstance(arg, ast.Name) and arg.id == name and i < len(callee_params):
                found |= reads(callee, callee_params[i], seen)
        for kw in sub.keywords:
            if isinstance(kw.value, ast.Name) and kw.value.id == name and kw.arg:
                found |= reads(callee, kw.arg, seen)
    return found


COMMANDS = list(_leaf_parsers(build_parser()))


def test_the_walk_finds_every_command():
    names = {" ".join(words) for words, _ in COMMANDS}
    for expected in ("study", "track", "table4", "compare-io", "noise", "robustness", "climb"):
        assert expected in names
    assert len(COMMANDS) >= 18


@pytest.mark.parametrize("words, parser", COMMANDS, ids=[" ".join(w) for w, _ in COMMANDS])
def test_every_option_is_read_by_its_command(words, parser):
    func = parser.get_default("func")
    unread = {dest: spelling for dest, spelling in _options(parser).items()}
    for dest in reads(func):
        unread.pop(dest, None)
    assert not unread, (
        f"fivelink {' '.join(words)}: {', '.join(sorted(unread.values()))} parsed but never "
        f"read by {func.__module__}.{func.__name__}"
    )


def test_the_check_finds_an_unread_option():
    """A planted option that the command never reads is reported."""

    def cmd(args):
        return args.used

    parser = argparse.ArgumentParser()
    parser.add_argument("--used")
    parser.add_argument("--ignored")
    parser.set_defaults(func=cmd)
    unread = set(_options(parser)) - reads(cmd)
    assert unread == {"ignored"}
