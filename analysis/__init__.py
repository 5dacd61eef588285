"""Statistics, stability margins, tables, figures and the report of a result store.

For notebooks: ``analysis.load(store)`` gives the runs as a DataFrame, and the
tables are functions over DataFrames (``analysis.summary``, ``analysis.paired``,
``analysis.margins_table``); ``analysis.analyze(store)`` computes them all;
``analysis.compare(base, cand)`` and ``analysis.verification(store)`` give the
tables of `pipeline compare` and `pipeline verify`.
They are imported when first asked for: ``import analysis`` loads none of them.
"""

from importlib import import_module

API = {"analyze": "analysis.tables", "load": "analysis.stored", "margins_table": "analysis.margins.table",
       "paired": "analysis.stats.paired", "summary": "analysis.stats.summary", "compare": "analysis.comparison",
       "verification": "analysis.verification"}
__all__ = list(API)


def __getattr__(name: str):
    """The notebook API, from the module that defines each name."""
    if name in API:
        return getattr(import_module(API[name]), name)
    raise AttributeError(f"module 'analysis' has no attribute {name!r}")
