"""Markdown for the study's report: tables, numbers, trends, one section at a time."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Section",
    "md_table",
    "columns",
    "num",
    "mm",
    "trend",
    "trend_words",
    "span",
    "ratio_span",
]


@dataclass
class Section:
    """One experiment of the study in the report."""

    key: str
    """short name (the JSON key, the progress lines)"""
    title: str
    blocks: list[str] = field(default_factory=list)
    """markdown paragraphs and tables in order"""
    rows: list[dict] = field(default_factory=list)
    """one JSON object per table row (the numbers behind the tables)"""
    figures: list[str] = field(default_factory=list)
    """file names of the section's figures (PNG, in the report's folder)"""
    seconds: float = 0.0
    """[s] wall time of the section"""

    def add(self, text: str) -> None:
        self.blocks.append(text.strip("\n"))

    def table(self, head: Sequence[str], rows: Sequence[Sequence]) -> None:
        self.blocks.append(md_table(head, rows))

    def figure(self, name: str, caption: str, folder: str = "study_figures") -> None:
        """A figure written as ``folder/name`` beside the report."""
        self.figures.append(f"{folder}/{name}")
        self.blocks.append(f"![{caption}]({folder}/{name})\n\n*{caption}*")

    def markdown(self) -> str:
        return f"## {self.title}\n\n" + "\n\n".join(self.blocks) + "\n"


def md_table(head: Sequence[str], rows: Sequence[Sequence]) -> str:
    """A markdown table (cells already formatted)."""
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def columns(head: str) -> list[str]:
    """The column names of a table written as its markdown head: "a | b | c"."""
    return [name.strip() for name in head.split("|")]


def num(value, spec: str = ".4g") -> str:
    """A number for a table ('-' for None or nan)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)) and spec == ".4g":
        return str(int(value))
    return format(float(value), spec)


def mm(value_m, spec: str = ".2f") -> str:
    """A length [m] in mm for a table."""
    return "-" if value_m is None else format(1e3 * float(value_m), spec)


def trend(xs: Sequence[float], ys: Sequence[float]) -> int:
    """+1 when ys rise with xs (Spearman rank correlation > 0.5), -1 when they fall
    (< -0.5), 0 otherwise (or fewer than three finite points)."""
    pts = [(x, y) for x, y in zip(xs, ys) if y is not None and np.isfinite(y)]
    if len(pts) < 3:
        return 0
    from scipy.stats import spearmanr

    x, y = [p[0] for p in pts], [p[1] for p in pts]
    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return 0
    rho = float(spearmanr(x, y).statistic)  # ties get their mean rank
    return 1 if rho > 0.5 else (-1 if rho < -0.5 else 0)


def trend_words(xs, ys, spec: str = ".3g") -> str:
    """'rises (a -> b)', 'falls (a -> b)' or 'no clear trend (a -> b)', ends at the
    smallest and largest x."""
    order = np.argsort(xs)
    first, last = ys[order[0]], ys[order[-1]]
    word = {1: "rises", -1: "falls", 0: "no clear trend"}[trend(xs, ys)]
    return f"{word} ({num(first, spec)} -> {num(last, spec)})"


def span(values, spec: str = ".3g", scale: float = 1.0) -> str:
    """'a-b' (or 'a to b' when a < 0) of the finite values (scaled), '-' when there are
    none."""
    v = [scale * x for x in values if x is not None and np.isfinite(x)]
    if not v:
        return "-"
    lo, hi = min(v), max(v)
    if math.isclose(lo, hi, rel_tol=1e-3):
        return num(lo, spec)
    sep = " to " if lo < 0 else "-"  # "-2 to 11", not "-2-11"
    return f"{num(lo, spec)}{sep}{num(hi, spec)}"


def ratio_span(numerators, denominators, spec: str = ".2g") -> str:
    """'a-b' of the ratios numerator / denominator (finite, positive denominators)."""
    ratios = [n / d for n, d in zip(numerators, denominators) if d and np.isfinite(d) and d > 0]
    return span(ratios, spec)
