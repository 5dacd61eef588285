"""`pipeline compare`: the paired and unpaired changes against independent scipy computations on
the stored rows, pairing decided from the frozen specs, and the inputs it refuses.

Two-second flights with a dispersed divergence limit (tilt_limit_deg), so that some runs of a pair
diverge; the candidate retunes the vertical loop (kp_z, kd_z), so mse_z and P(fail) move.
"""

from __future__ import annotations

import math
import shutil
import tomllib

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from scipy import stats

from analysis.comparison import compare, pairing
from analysis.stats.differences import mcnemar_exact, newcombe_paired, newcombe_unpaired
from pipeline.vocabulary import METRICS
from pipeline.cli import main
from pipeline.commands.run import run_study
from pipeline.spec.load import load_spec

QUIET = {"quiet": True, "say": lambda s: None}
SPEC = """
[study]
name = "{name}"
seed = {seed}
replicates = {replicates}
[simulation]
duration_s = 2.0
{controller}
[sweep]
controller = {controllers}
[dispersions]
mass_scale = {{ dist = "uniform", low = 0.9, high = 1.1 }}
tilt_limit_deg = {{ dist = "uniform", low = 19.5, high = {tilt_high} }}
[requirements]
mse_z_max = 0.008
max_tilt_deg_max = 30.0
osc_tilt_deg_max = 20.0
"""
RETUNED = "[controller]\nkp_z = 1.0\nkd_z = 1.8"
PAIR = '["linear", "weighted_geometric"]'
MSE_Z_MAX = 0.008


def spec_text(name: str, seed: int = 11, controller: str = "", controllers: str = PAIR, replicates: int = 60,
              tilt_high: float = 28.0) -> str:
    return SPEC.format(name=name, seed=seed, controller=controller, controllers=controllers,
                       replicates=replicates, tilt_high=tilt_high)


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    """base: the paper's vertical gains; cand: retuned, same seed and dispersions (paired); other_seed:
    retuned, another seed, the linear and geometric controllers (unpaired, one case in common);
    elsewhere: only the geometric controller (no case in common with base)."""
    root = tmp_path_factory.mktemp("compare")
    made = {}
    for name, text in {"base": spec_text("base"), "cand": spec_text("cand", controller=RETUNED),
                       "other_seed": spec_text("other", 12, RETUNED, '["linear", "geometric"]'),
                       "elsewhere": spec_text("elsewhere", controllers='["geometric"]', replicates=5)}.items():
        (root / f"{name}.toml").write_text(text)
        run_study(root / f"{name}.toml", root / name, **QUIET)
        made[name] = root / name
    return made


def raw(store) -> pd.DataFrame:
    """The stored rows as any Parquet reader gives them (no project code)."""
    return pd.read_parquet(store / "runs")


def failed(rows: pd.DataFrame) -> pd.Series:
    """A run fails when it does not end ok or breaks a requirement of SPEC (only mse_z can here)."""
    return (rows["status"] != "ok") | (rows["mse_z"] > MSE_Z_MAX) | (rows["osc_tilt_deg"] > 20.0) | (
        rows["max_tilt_deg"] > 30.0)


def test_paired_changes_are_the_paired_t_interval_over_the_pairs_where_both_ran_ok(stores):
    result = compare(stores["base"], stores["cand"])
    assert result.paired and "same seed (11)" in result.why
    b, c = raw(stores["base"]), raw(stores["cand"])
    for controller in ("linear", "weighted_geometric"):
        ok_b = b[(b["controller"] == controller) & (b["status"] == "ok")].set_index("replicate")
        ok_c = c[(c["controller"] == controller) & (c["status"] == "ok")].set_index("replicate")
        both = ok_b.index.intersection(ok_c.index)
        assert 0 < len(both) < 60  # some pairs lose a run that diverged: they leave the means
        for metric in ("mse_z", "max_tilt_deg", "fuel_kg"):
            row = result.table[(result.table["controller"] == controller) & (result.table["metric"] == metric)].iloc[0]
            t = stats.ttest_rel(ok_c.loc[both, metric], ok_b.loc[both, metric])
            ci = t.confidence_interval(0.95)
            assert row["n_pairs"] == len(both) and bool(row["paired"])
            assert (row["diff_lo"], row["diff_hi"]) == pytest.approx((ci.low, ci.high), rel=1e-9)
            assert row["diff"] == pytest.approx(row["cand_mean"] - row["base_mean"], rel=1e-12)
            assert row["base_mean"] == pytest.approx(ok_b.loc[both, metric].mean(), rel=1e-12)
    z = result.table[(result.table["controller"] == "linear") & (result.table["metric"] == "mse_z")].iloc[0]
    assert z["diff_hi"] < 0  # the retuned vertical loop lowers MSE z, and the pairing shows it


def test_mcnemar_is_the_exact_binomial_test_of_the_discordant_pairs(stores):
    result = compare(stores["base"], stores["cand"])
    b, c = raw(stores["base"]), raw(stores["cand"])
    discordant = 0
    for controller in ("linear", "weighted_geometric"):
        fb = failed(b[b["controller"] == controller].set_index("replicate").sort_index())
        fc = failed(c[c["controller"] == controller].set_index("replicate").sort_index())
        cand_only, base_only = int((fc & ~fb).sum()), int((fb & ~fc).sum())
        discordant += cand_only + base_only
        row = result.table[result.table["controller"] == controller].iloc[0]
        assert (row["fail_cand_only"], row["fail_base_only"]) == (cand_only, base_only)
        assert row["mcnemar_p"] == pytest.approx(stats.binomtest(cand_only, cand_only + base_only).pvalue, rel=1e-12)
        assert (row["p_fail_base"], row["p_fail_cand"]) == (pytest.approx(fb.mean()), pytest.approx(fc.mean()))
        assert row["p_fail_diff_lo"] <= row["p_fail_cand"] - row["p_fail_base"] <= row["p_fail_diff_hi"]
    assert discordant > 0


def test_unpaired_changes_are_welch_and_a_case_in_one_store_only_is_listed(stores, capsys):
    result = compare(stores["base"], stores["other_seed"])
    assert not result.paired and result.why == "unpaired: the specs differ in seed"
    b, c = raw(stores["base"]), raw(stores["other_seed"])
    ok_b = b[(b["controller"] == "linear") & (b["status"] == "ok")]
    ok_c = c[(c["controller"] == "linear") & (c["status"] == "ok")]
    t = result.table
    for metric in ("mse_x", "mse_z", "max_tilt_deg"):
        row = t[(t["controller"] == "linear") & (t["metric"] == metric)].iloc[0]
        ci = stats.ttest_ind(ok_c[metric], ok_b[metric], equal_var=False).confidence_interval(0.95)
        assert row["diff_lo"] == pytest.approx(ci.low, rel=1e-9) and row["diff_hi"] == pytest.approx(ci.high, rel=1e-9)
        assert (row["n_pairs"], row["n_base"], row["n_cand"], bool(row["paired"])) == (0, len(ok_b), len(ok_c), False)
    fb, fc = failed(b[b["controller"] == "linear"]), failed(c[c["controller"] == "linear"])
    row = t[t["controller"] == "linear"].iloc[0]
    expected = square_and_add_wilson(int(fb.sum()), len(fb), int(fc.sum()), len(fc))
    assert (row["p_fail_diff"], row["p_fail_diff_lo"], row["p_fail_diff_hi"]) == pytest.approx(expected, abs=1e-9)
    assert np.isnan(row["mcnemar_p"])
    assert set(t.loc[t["present"] != "both", "controller"] + " " + t.loc[t["present"] != "both", "present"]) == {
        "weighted_geometric base only", "geometric cand only"}

    assert main(["compare", str(stores["base"]), str(stores["other_seed"])]) == 0
    out = capsys.readouterr().out
    assert "unpaired: the specs differ in seed" in out and "in base only: controller=weighted_geometric" in out
    written = pd.read_csv(stores["other_seed"] / "analysis" / "compare.csv")
    contract = ["controller", "metric", "base_mean", "cand_mean", "diff", "diff_lo", "diff_hi", "paired", "n_pairs",
                "p_fail_base", "p_fail_cand", "p_fail_diff_lo", "p_fail_diff_hi"]
    assert list(written.columns[:len(contract)]) == contract and len(written) == len(t)
    assert (stores["other_seed"] / "analysis" / "compare.png").stat().st_size > 10_000


@pytest.mark.parametrize("change, differs", [
    ("seed = 12", "seed"),
    ('mass_scale = { dist = "uniform", low = 0.85, high = 1.1 }', "dispersions"),
    ('sampler = "lhs"', "sampler"),
])
def test_pairing_is_read_from_the_frozen_specs(tmp_path, change, differs):
    base = tmp_path / "base.toml"
    base.write_text(spec_text("base"))
    text = spec_text("cand")
    key = change.split(" = ")[0]
    lines = [change if line.startswith(f"{key} = ") else line for line in text.splitlines()]
    if key == "sampler":
        lines.insert(lines.index("seed = 11"), change)
    (tmp_path / "cand.toml").write_text("\n".join(lines))
    paired, why = pairing(load_spec(base), load_spec(tmp_path / "cand.toml"))
    assert not paired and differs in why
    assert pairing(load_spec(base), load_spec(base))[0]


def test_a_qmc_design_pairs_only_at_the_same_size(tmp_path):
    for name, reps in (("a", 64), ("b", 32)):
        (tmp_path / f"{name}.toml").write_text(spec_text(name, replicates=reps).replace(
            "seed = 11", 'seed = 11\nsampler = "sobol"'))
    paired, why = pairing(load_spec(tmp_path / "a.toml"), load_spec(tmp_path / "b.toml"))
    assert not paired and "replicates" in why


def test_two_code_versions_compare_and_both_are_named(stores, tmp_path, capsys):
    other = tmp_path / "older"
    shutil.copytree(stores["cand"], other, ignore=shutil.ignore_patterns("analysis"))
    study = other / "study.toml"
    version = tomllib.loads(study.read_text())["provenance"]["code_version"]
    study.write_text(study.read_text().replace(version, "0123456789ab"))
    for part in (other / "runs").glob("*.parquet"):
        table = pq.read_table(part)
        column = pa.array(["0123456789ab"] * len(table), type=table.schema.field("code_version").type)
        pq.write_table(table.set_column(table.schema.get_field_index("code_version"), "code_version", column), part)
    assert main(["compare", str(stores["base"]), str(other), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert f"code version {version}" in out and "code version 0123456789ab" in out
    written = pd.read_csv(tmp_path / "out" / "compare.csv", dtype={"base_version": str, "cand_version": str})
    assert set(written["base_version"]) == {version} and set(written["cand_version"]) == {"0123456789ab"}
    assert written["paired"].all() and len(written) == 2 * len(METRICS)  # two cases, every metric


def test_stores_of_different_questions_or_a_missing_store_exit_2_and_write_nothing(stores, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["compare", str(stores["base"]), str(stores["elsewhere"]), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "shares no case with" in err and "controller=geometric" in err and "controller=linear" in err
    assert main(["compare", str(stores["base"]), str(tmp_path / "missing"), "--out", str(out)]) == 2
    assert "missing: is not a result store" in capsys.readouterr().err
    assert not out.exists() and not (stores["elsewhere"] / "analysis").exists()


def test_report_with_a_baseline_gains_the_comparison_and_the_verification(stores, tmp_path, capsys):
    store = tmp_path / "cand"
    shutil.copytree(stores["cand"], store, ignore=shutil.ignore_patterns("analysis"))
    assert main(["report", str(store), "--baseline", str(tmp_path / "nowhere"), "--jobs", "1"]) == 2
    assert not (store / "analysis").exists()
    assert main(["report", str(store), "--baseline", str(stores["base"]), "--jobs", "1"]) == 0
    report = (store / "analysis" / "report.md").read_text()
    assert "## Against the baseline `base`" in report and "## Verification" in report and "](compare.png)" in report
    for name in ("compare.csv", "verification.csv", "compare.png"):
        assert (store / "analysis" / name).exists()


def square_and_add_wilson(k_base: int, n_base: int, k_cand: int, n_cand: int) -> tuple[float, float, float]:
    """p_cand - p_base and Newcombe's hybrid score interval (1998, method 10), written here from
    scipy's Wilson intervals (binomtest(...).proportion_ci(method="wilson")) combined by square and add."""
    def wilson(k: int, n: int) -> tuple[float, float, float]:
        ci = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
        return k / n, ci.low, ci.high

    pc, lc, uc = wilson(k_cand, n_cand)
    pb, lb, ub = wilson(k_base, n_base)
    d = pc - pb
    return d, max(-1.0, d - math.hypot(pc - lc, ub - pb)), min(1.0, d + math.hypot(uc - pc, pb - lb))


def test_the_independent_square_and_add_gives_the_published_values():
    # Newcombe (1998), Table II, method 10: 56/70 - 48/80, 0.0524 to 0.3339; 9/10 - 3/10, 0.1705 to
    # 0.8090; and Fagerland et al.'s 7/34 - 1/34 (below), 0.0189 to 0.3404
    for (kb, nb, kc, nc), (lo, hi) in (((48, 80, 56, 70), (0.0524, 0.3339)), ((3, 10, 9, 10), (0.1705, 0.8090)),
                                       ((1, 34, 7, 34), (0.0189, 0.3404))):
        _, l, h = square_and_add_wilson(kb, nb, kc, nc)
        assert (round(l, 4), round(h, 4)) == (lo, hi)


def test_newcombe_intervals_and_mcnemar_give_the_published_values():
    """Fagerland, Lydersen and Laake (2017), Statistical Analysis of Contingency Tables: Perondi et al.
    (2004), 7/34 against 1/34, hybrid score 0.1765 (0.0189 to 0.3404); Cavo et al. (2012), the paired
    table 59, 6 / 16, 80, square-and-add -0.0621 (-0.1186 to -0.0046)."""
    d, lo, hi = newcombe_unpaired(1, 34, 7, 34)
    assert (round(d, 4), round(lo, 4), round(hi, 4)) == (0.1765, 0.0189, 0.3404)
    d, lo, hi = newcombe_paired(59, 6, 16, 80)
    assert (round(d, 4), round(lo, 4), round(hi, 4)) == (-0.0621, -0.1186, -0.0046)
    assert mcnemar_exact(6, 16) == pytest.approx(stats.binomtest(6, 22).pvalue) and mcnemar_exact(0, 0) == 1.0
    assert newcombe_paired(0, 0, 0, 40)[1:] == pytest.approx(newcombe_unpaired(0, 40, 0, 40)[1:])  # no correlation
