"""Stage 4: the Parquet result store."""

from pipeline.store.store import Store, StoreBusy

__all__ = ["Store", "StoreBusy"]
