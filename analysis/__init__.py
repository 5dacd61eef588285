"""Statistics, stability margins, tables, figures and the report of a result store.

For notebooks: ``analysis.load(store)`` gives the runs as a DataFrame, and the
tables are functions over DataFrames (``analysis.summary``, ``analysis.paired``,
``analysis.margins_table``); ``analysis.analyze(store)`` computes them all.
"""

from analysis.margins.table import margins_table
from analysis.stats.paired import paired
from analysis.stats.summary import summary
from analysis.store import load
from analysis.tables import analyze

__all__ = ["analyze", "load", "margins_table", "paired", "summary"]
