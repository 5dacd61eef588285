"""Statistics, stability margins, tables, figures and the report of a result store.

For notebooks: ``analysis.load(store)`` gives the runs as a DataFrame, and the
tables are functions over DataFrames (``analysis.summary``, ``analysis.paired``,
``analysis.margins``); ``analysis.analyze(store)`` computes them all.
"""

from analysis.margins.table import margins
from analysis.stats.paired import paired
from analysis.stats.summary import summary
from analysis.store import load
from analysis.tables import analyze

__all__ = ["analyze", "load", "margins", "paired", "summary"]
