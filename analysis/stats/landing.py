"""The landing footprint of a descent study (analysis/landing.csv, docs/spec.md, "Landings"): per case, where the
runs touched down (mean, covariance and the 99% prediction ellipse of the next touchdown, Hotelling's),
the share within the landing radius and the 99th percentile miss, and P(safe landing), each with its
interval (docs/model.md, "Descent and touchdown")."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from scipy import stats

from analysis.stats.summary import is_random, order_percentile
from pipeline.inference.intervals import proportion_interval, tolerance_bound
from pipeline.inference.requirements import fails_requirements

LEVEL = 0.99  # of the prediction ellipse and of the miss percentile
COLUMNS = ("n", "n_touched", "td_x_mean", "td_y_mean", "cov_xx", "cov_xy", "cov_yy", "ellipse_a_m", "ellipse_b_m",
           "ellipse_angle_deg", "ellipse_inside", "landing_radius_m", "p_within", "p_within_lo", "p_within_hi",
           "miss_p99", "miss_p99_hi", "p_safe", "p_safe_lo", "p_safe_hi")


class Ellipse(NamedTuple):
    """A prediction ellipse: the points whose Mahalanobis distance d^2 from ``mean`` is at most ``r2``."""

    mean: np.ndarray  # (2,)
    cov: np.ndarray  # (2, 2) sample covariance
    r2: float

    def d2(self, points: np.ndarray) -> np.ndarray:
        """Each point's squared Mahalanobis distance from the mean (pseudo-inverse of a singular covariance)."""
        e = np.asarray(points, dtype=float) - self.mean
        return np.einsum("ni,ij,nj->n", e, np.linalg.pinv(self.cov), e)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """True for each point within the ellipse."""
        return self.d2(points) <= self.r2

    def axes(self) -> tuple[float, float, float]:
        """(a, b, angle): the semi-axes, major first, and the major axis' angle from +x (deg, CCW, in [0, 180));
        a circle (a == b, every point the same among them) has no major axis: angle 0."""
        values, vectors = np.linalg.eigh(self.cov)
        major = vectors[:, 1]
        angle = math.degrees(math.atan2(major[1], major[0])) % 180.0
        if math.isclose(values[0], values[1], rel_tol=1e-12) or angle >= 180.0:
            angle = 0.0
        return math.sqrt(self.r2 * max(values[1], 0.0)), math.sqrt(self.r2 * max(values[0], 0.0)), angle


def hotelling_r2(n: int, level: float = LEVEL) -> float:
    """The d^2 bound of a ``level`` prediction region for the next of n bivariate normal points with
    their mean and covariance estimated: 2 (n + 1)(n - 1) / (n (n - 2)) F(level; 2, n - 2)."""
    return 2.0 * (n + 1) * (n - 1) / (n * (n - 2)) * float(stats.f.ppf(level, 2, n - 2))


def chi2_r2(level: float = LEVEL) -> float:
    """The chi-square bound, right only when the mean and covariance are known (it covers less at small n)."""
    return float(stats.chi2.ppf(level, 2))


def prediction_ellipse(points: np.ndarray, r2: float | None = None) -> Ellipse:
    """The sample mean and covariance of n >= 3 points and the Hotelling bound (or ``r2``)."""
    points = np.asarray(points, dtype=float)
    n = len(points)
    return Ellipse(points.mean(axis=0), np.cov(points, rowvar=False, ddof=1), hotelling_r2(n) if r2 is None else r2)


def case_landing(runs: pd.DataFrame, requirements: dict[str, float]) -> dict[str, Any]:
    """One case's row of landing.csv: the footprint of its runs that touched down, and the shares of
    every run that landed within the landing radius and that landed safely (ok, every requirement met);
    a case with no random input gets no intervals."""
    n = len(runs)
    touched = runs[(runs["status"] == "ok") & runs[["td_x_m", "td_y_m", "td_miss_m"]].notna().all(axis=1)]
    points = touched[["td_x_m", "td_y_m"]].to_numpy(float)
    row: dict[str, Any] = dict.fromkeys(COLUMNS, math.nan)
    row.update(n=n, n_touched=len(touched))
    if len(touched):
        row["td_x_mean"], row["td_y_mean"] = points.mean(axis=0)
    if len(touched) >= 3:
        e = prediction_ellipse(points)
        row.update(cov_xx=e.cov[0, 0], cov_xy=e.cov[0, 1], cov_yy=e.cov[1, 1],
                   ellipse_inside=float(e.inside(points).mean()))
        row["ellipse_a_m"], row["ellipse_b_m"], row["ellipse_angle_deg"] = e.axes()
    radius = runs["landing_radius_m"].astype(float)
    row["landing_radius_m"] = float(radius.iloc[0]) if radius.nunique() == 1 else math.nan
    within = int((touched["td_miss_m"] <= radius[touched.index]).sum())  # no touchdown: outside
    row["p_within"], row["p_within_lo"], row["p_within_hi"] = proportion_interval(within, n)
    miss = np.concatenate([touched["td_miss_m"].to_numpy(float), np.full(n - len(touched), np.inf)])
    row["miss_p99"] = order_percentile(miss, 100 * LEVEL) if n else math.nan
    row["miss_p99_hi"] = tolerance_bound(miss, coverage=LEVEL, confidence=0.95)
    safe = n - int(fails_requirements(runs, requirements).sum())
    row["p_safe"], row["p_safe_lo"], row["p_safe_hi"] = proportion_interval(safe, n)
    if not is_random(runs):  # one experiment: its shares are facts, not estimates (as in summary.csv)
        row.update({k: math.nan for k in row if k.endswith(("_lo", "_hi"))})
    return row


def landing_table(runs: pd.DataFrame, case_cols: list[str], requirements: dict[str, float]) -> pd.DataFrame:
    """landing.csv: a row per case that flies a descent (empty for a study with none)."""
    if "trajectory" not in runs or not (runs["trajectory"] == "descent").any():
        return pd.DataFrame()
    descents = runs[runs["trajectory"] == "descent"]
    keys = case_cols or ["case_id"]
    rows = [{**dict(zip(keys, key if isinstance(key, tuple) else (key,))), **case_landing(g, requirements)}
            for key, g in descents.groupby(keys, sort=False, dropna=False)]
    return pd.DataFrame(rows)
