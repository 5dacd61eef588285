"""The dispersions' box, one range per column of a joint draw, in the two extents the designs use.

- ``support_box``: each column from its ``EDGE`` to its ``1 - EDGE`` quantile (the bounds,
  when truncated), the most any draw reaches: the spec loader checks every corner of it for a
  valid vehicle where a design cannot redraw (``checks.check_box``);
- ``search_box``: where a ``[worst_case]`` search looks: the bounds of a uniform or truncated
  normal, a normal's mean +- 3 sigma (``pipeline/expand/worst_case.py``).

``vertex_count`` is how many of the box's corners the search flies first.
"""

from __future__ import annotations

from pipeline.spec.dispersions import EDGE, Dispersion

MAX_VERTICES = 64  # a worst-case search flies the box's vertices first up to this many (d <= 6)
SEARCH_SIGMAS = 3.0  # a normal dispersion's half-width in the search box, in standard deviations


def support_box(dispersions: tuple[Dispersion, ...]) -> list[tuple[float, float]]:
    """Each column's range: its distribution's EDGE and 1 - EDGE quantiles (bounds when truncated)."""
    out = []
    for d in dispersions:
        lo, hi = (float(v) for v in d.ppf([EDGE, 1 - EDGE]))
        out += [(lo, hi)] * d.width
    return out


def search_box(dispersions: tuple[Dispersion, ...]) -> list[tuple[float, float]]:
    """The box a worst-case search spans: bounds of uniform and truncated dispersions, normal +- 3 sigma."""
    out = []
    for d in dispersions:
        a = dict(d.args)
        lo, hi = ((a["mean"] - SEARCH_SIGMAS * a["std"], a["mean"] + SEARCH_SIGMAS * a["std"]) if d.dist == "normal"
                  else (a["low"], a["high"]))
        out += [(lo, hi)] * d.width
    return out


def vertex_count(d: int) -> int:
    """The box vertices a worst-case search flies first: all 2^d when there are few enough, else none."""
    return 2 ** d if 2 ** d <= MAX_VERTICES else 0
