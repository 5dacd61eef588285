"""Stage 2: expand a spec into seeded runs (runs.py; the Run a worker gets is in run.py)."""
