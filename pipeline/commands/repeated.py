"""What a [rare_event] interval promises, checked over repeated studies: the same spec under seeds
1..n, each an ordinary study in a store of its own (run, then analysed), its rare_event.csv row
kept. tests/test_rare_coverage.py checks a closed form this way, benchmarks/rare_event_coverage.py
the lander case of issue 18. It runs the stages and reads the analysis, so it sits above both.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pandas as pd
from joblib import Parallel, delayed

from analysis.stored import load
from analysis.design_tables import adaptive_tables
from pipeline.commands.run import run_study
from pipeline.spec.load import load_spec


def with_seed(text: str, seed: int) -> str:
    """A spec text with its [study] seed set to ``seed`` (the text must give one)."""
    out, n = re.subn(r"(?m)^seed\s*=.*$", f"seed = {seed}", text, count=1)
    if not n:
        raise ValueError("the spec text gives no seed = line to set")
    return out


def study_row(text: str, seed: int, folder: Path) -> dict:
    """The rare_event.csv row of one study of the spec text under ``seed``, run on one core in a
    store under ``folder`` that is removed afterwards."""
    spec, store = folder / f"seed{seed}.toml", folder / f"seed{seed}"
    spec.write_text(with_seed(text, seed))
    run_study(spec, store, jobs=1, quiet=True, say=lambda s: None)
    row = adaptive_tables(load_spec(store / "study.toml"), load(store))["rare_event"].iloc[0].to_dict()
    shutil.rmtree(store)
    return {"seed": seed, **row}


def repeated(text: str, seeds: range, folder: Path, workers: int = 2) -> pd.DataFrame:
    """rare_event.csv's row of a study per seed, ``workers`` studies at a time (loky processes)."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = Parallel(n_jobs=workers, backend="loky")(delayed(study_row)(text, s, folder) for s in seeds)
    return pd.DataFrame(rows)


def figures(rows: pd.DataFrame, truth: float) -> dict[str, float]:
    """How the repeated estimates did against the truth: the share of 95% intervals that hold it
    (a study with no interval holds nothing), the estimates' mean over the truth, their empirical
    coefficient of variation beside the mean reported one, and the runs per study."""
    p = rows["p_fail"]
    holds = (rows["ci_lo"] <= truth) & (truth <= rows["ci_hi"])
    return {"studies": len(rows), "estimates": int(p.notna().sum()), "coverage": float(holds.mean()),
            "mean_over_truth": float(p.mean() / truth), "empirical_cov": float(p.std(ddof=1) / p.mean()),
            "reported_cov": float(rows["cov"].mean()), "runs": float(rows["n_runs"].mean())}
