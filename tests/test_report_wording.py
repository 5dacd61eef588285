"""What the report prints beside its numbers (issue 29, items 3, 5 and 7): the failure drivers'
Holm-adjusted p-values, said to be adjusted."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from analysis.report import failure_section
from analysis.stats.failed_vs_passed import holm


def holm_by_hand(p: list[float]) -> list[float]:
    """Holm (1979) from its definition: the i-th smallest of m times (m - i + 1), running maximum, cap 1."""
    order = sorted(range(len(p)), key=lambda i: p[i])
    out, running = [0.0] * len(p), 0.0
    for rank, i in enumerate(order):
        running = max(running, (len(p) - rank) * p[i])
        out[i] = min(1.0, running)
    return out


def test_holm_is_holms_step_down():
    p = [0.01, 0.04, 0.03, 0.2]
    assert holm(np.array(p)) == pytest.approx(holm_by_hand(p))
    assert holm_by_hand([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])


def test_the_failure_drivers_show_the_holm_adjusted_p_values_and_say_so():
    p = [0.004, 0.03, 0.02]
    drivers = pd.DataFrame({"parameter": ["mass_scale", "wind", "cg"], "ks_stat": [0.6, 0.3, 0.4], "p_value": p,
                            "p_holm": holm_by_hand(p), "n_fail": 10, "n_pass": 90, "note": ""})
    text = "\n".join(failure_section(SimpleNamespace(failure_drivers=drivers, case_cols=[], quintiles=pd.DataFrame())))
    header = next(line for line in text.splitlines() if line.startswith("|") and "parameter" in line)
    assert "p_holm" in header and "p_value" not in header
    assert "Holm-adjusted" in text
    for adjusted in holm_by_hand(p):  # 0.012, 0.04, 0.04
        assert f"{adjusted:.4g}" in text
