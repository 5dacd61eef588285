"""The cells of the report's markdown tables: numbers to 4 significant digits, values with their intervals."""

from __future__ import annotations

import math

import pandas as pd


def fmt(v: object) -> str:
    """A table cell: 4 significant digits for floats, empty for NaN, 'inf' or '-inf' for an infinity."""
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:.4g}"
    return str(v)


def md(df: pd.DataFrame) -> str:
    """A DataFrame as a markdown table (tabulate)."""
    return df.map(fmt).to_markdown(index=False) if not df.empty else "(none)"


def with_interval(df: pd.DataFrame, col: str, lo: str, hi: str, name: str,
                  random: pd.Series | None = None) -> pd.Series:
    """'mean [lo, hi]' strings; the value alone where there is no interval (one experiment), and
    'value [no interval]' where a random case (``random``) has a value without one (every value
    the same: no zero-width interval)."""
    sample = random.to_numpy(bool) if random is not None else [False] * len(df)

    def cell(m: object, a: object, b: object, drawn: bool) -> str:
        if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
            return f"{fmt(m)} [no interval]" if drawn and fmt(m) else fmt(m)
        return f"{fmt(m)} [{fmt(a)}, {fmt(b)}]"

    return pd.Series([cell(m, a, b, r) for m, a, b, r in zip(df[col], df[lo], df[hi], sample)], index=df.index,
                     name=name)
