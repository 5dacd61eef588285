"""Stage 4: the Parquet result store (store.py), its schema (columns.py), the row of one run
(row.py, light enough for worker processes) and which rows belong to a study (inventory.py)."""
