"""Stage 2: expand a spec into seeded runs (cases.py: the cases and their runs; run.py: the Run a worker
gets; draws.py: the dispersion draws; stopping.py and adaptive.py: the designs that choose the runs)."""
