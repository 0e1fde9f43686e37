"""Power analysis: the estimate against the noncentral t, the draws, the [analysis.power] table,
and ``study power`` on a tiny protocol."""

import re
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from reports.paired import paired_t, signed_rank
from reports.power import (
    draw_subsets,
    estimate_power,
    rejections,
    sign_flip_p,
    signed_rank_p,
    smallest_sufficient,
)
from study.cli import after_interrupt, main
from study.protocol.files import ProtocolError, load, parse
from study.protocol.plan import build_plan
from study.protocol.scale import POWER, scaled
from study.store import Store

FIG_3_5A = Path(__file__).parents[1] / "protocols" / "ch3-fig3-5a-cartpole-keyboard.toml"


def analytic_power(d, n, alpha):
    """Two-sided paired t-test with n pairs of standardised effect d: P(|T| > t_crit), T noncentral t
    with n - 1 degrees of freedom and noncentrality d sqrt(n)."""
    critical = stats.t.ppf(1 - alpha / 2, n - 1)
    t = stats.nct(n - 1, d * np.sqrt(n))
    return t.sf(critical) + t.cdf(-critical)


def test_the_estimate_matches_the_noncentral_t():
    pool = np.random.default_rng(5).normal(0.8, 1.0, 20_000)
    table = estimate_power(pool, [5, 10, 20], 0.05, 4000, np.random.default_rng(6))
    for row in table.itertuples():
        assert abs(row.power - analytic_power(0.8, row.participants, 0.05)) < 0.05, row
        assert row.power_se == pytest.approx(np.sqrt(row.power * (1 - row.power) / 4000))
    # The exact signed-rank test of 5 pairs cannot reject at 0.05: its smallest two-sided p is 2 / 2^5.
    assert table.loc[0, "wilcoxon_power"] == 0
    assert 0 < table.loc[2, "wilcoxon_power"] <= table.loc[2, "power"]  # normal data: the t-test is the stronger


@pytest.mark.parametrize("n", [7, 20])  # sign flips; exact and normal approximation
def test_the_vectorised_tests_agree_with_one_test_per_subset(n):
    # small integers (zeros and ties), an all-zero and a constant row, and rows without ties, in one array
    rng = np.random.default_rng(2)
    samples = np.vstack([rng.integers(-1, 4, size=(15, n)), rng.normal(0.5, 1.0, size=(100, n))])
    samples[0], samples[1] = 0.0, 2.0
    t_rejects, w_rejects = rejections(samples, 0.05)
    assert t_rejects.tolist() == [paired_t(row, np.zeros_like(row))[1] < 0.05 for row in samples]
    assert w_rejects.tolist() == [signed_rank(row)[1] < 0.05 for row in samples]
    assert not t_rejects[0] and not w_rejects[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        one_by_one = [stats.wilcoxon(row).pvalue for row in samples[1:]]
    assert signed_rank_p(samples[1:]) == pytest.approx(one_by_one, rel=1e-9)


def test_the_sign_flips_of_darwins_plants():
    # 676 of the 2^15 sign patterns give W- <= 24 (tests/test_paired.py counts them)
    differences = np.array([[49, -67, 8, 16, 6, 23, 28, 41, 14, 29, 56, 24, 75, 60, -48]], dtype=float)
    assert sign_flip_p(differences) == pytest.approx([2 * 676 / 2**15])


def test_subsets_are_drawn_without_replacement_and_reproducibly():
    subsets = draw_subsets(30, 10, 500, np.random.default_rng(3))
    assert subsets.shape == (500, 10) and all(len(set(row)) == 10 for row in subsets)
    assert np.array_equal(subsets, draw_subsets(30, 10, 500, np.random.default_rng(3)))
    assert np.bincount(subsets.ravel(), minlength=30).min() > 0  # every pool participant is drawn


def test_subsets_larger_than_the_pool_are_refused():
    with pytest.raises(ValueError, match="subsets of 6 participants from a pool of 5"):
        estimate_power(np.ones(5), [2, 6], 0.05, 100, np.random.default_rng(0))


def test_the_smallest_n_that_reaches_the_target():
    table = pd.DataFrame({"participants": [5, 10, 15], "power": [0.4, 0.81, 0.95]})
    assert smallest_sufficient(table, 0.8) == 10
    assert smallest_sufficient(table, 0.99) is None


# --- the [analysis.power] table -------------------------------------------------------------


#: Figure 3.5a's protocol without its power table.
WITHOUT_POWER = re.sub(r"# `study power`.*?(?=\[\[analysis\.claims\]\])", "", FIG_3_5A.read_text(), flags=re.S)


def with_power(table):
    return WITHOUT_POWER + "\n[analysis.power]\n" + table


def problem(table):
    with pytest.raises(ProtocolError) as caught:
        parse(with_power(table), "p.toml")
    lines = str(caught.value).splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize("table, message", [
    ('condition = "coah"\nreference = "teleoperation"',
     "p.toml: analysis.power.condition: 'coah' is not a condition (did you mean 'coach'?)"),
    ('condition = "sarsa"\nreference = "teleoperation"',
     "p.toml: analysis.power.condition: 'sarsa' is autonomous (no participant takes part)"),
    ('condition = "coach"\nreference = "coach"', "p.toml: analysis.power: condition and reference are both 'coach'"),
    ('condition = "coach"\nreference = "teleoperation"\nparticipants = [10, 5]',
     "p.toml: analysis.power.participants: the numbers of participants must increase, got [10, 5]"),
    ('condition = "coach"\nreference = "teleoperation"\nparticipants = [1, 5]',
     "p.toml: analysis.power.participants[0]: expected greater than or equal to 2"),
    ('condition = "coach"\nreference = "teleoperation"\npool = 30',
     "p.toml: analysis.power: pool = 30 must be at least twice the largest number of participants (20)"),
    ('condition = "coach"\nreference = "teleoperation"\nparticipants = [300]',
     "p.toml: analysis.power: the default pool, 4 × 300 = 1,200 simulated participants, exceeds 1,000"),
    ('condition = "coach"\nreference = "teleoperation"\nsubsets = 2000.0', "p.toml: analysis.power.subsets: expected a valid integer"),
    ('condition = "coach"\nreference = "teleoperation"\nalpha = 1.5', "p.toml: analysis.power.alpha: expected less than 1"),
    ('condition = "coach"', "p.toml: analysis.power.reference: required key is missing"),
])
def test_a_bad_power_table_gets_one_line_naming_the_key(table, message):
    assert problem(table).startswith(message)


def test_the_pool_is_the_two_conditions_for_four_times_the_largest_n():
    protocol = parse(with_power('condition = "coach"\nreference = "teleoperation"'))
    pool = scaled(protocol, POWER)
    assert [c.id for c in pool.conditions] == ["coach", "teleoperation"]
    assert pool.participants.simulated == 80 and pool.stages == protocol.stages
    assert {(c.condition, c.reference) for c in pool.analysis.claims} == {("coach", None), ("coach", "teleoperation")}


def test_the_shipped_power_table_changes_no_run_of_simulate():
    assert build_plan(load(FIG_3_5A).protocol) == build_plan(parse(WITHOUT_POWER))


# --- study power ------------------------------------------------------------------------------

TINY = """
[study]
name = "tiny"
title = "COACH against teleoperation, tiny"
seed = 7
[task]
name = "cartpole"
max_steps = 300
[[conditions]]
id = "coach"
label = "COACH"
learner = "coach"
params = { per_state_step = true }
[[conditions]]
id = "sarsa"
label = "SARSA"
learner = "sarsa"
runs = 2
[[conditions]]
id = "teleoperation"
label = "Teleoperation"
learner = "teleoperation"
[[stages]]
kind = "teaching"
runs = 2
episodes = 3
[participants]
simulated = 2
[participants.teacher]
delay = "none"
[analysis]
final_window = 2
[analysis.power]
condition = "coach"
reference = "teleoperation"
participants = [2, 4]
pool = 8
subsets = 200
"""


def run_power(tmp_path, out, capsys):
    protocol = tmp_path / "tiny.toml"
    protocol.write_text(TINY)
    assert main(["power", str(protocol), "--out", str(tmp_path / out), "--no-progress"]) == 0
    return capsys.readouterr().out


def test_study_power_prints_the_table_and_writes_the_files_the_same_each_time(tmp_path, capsys):
    out = run_power(tmp_path, "a", capsys)
    assert "     N   paired t    ± se   Wilcoxon    ± se" in out and "pool: 8 simulated participants" in out
    assert "smallest N with paired-t power ≥ 80%" in out or "none of the N tried (2 to 4)" in out
    for suffix in ("csv", "svg", "png"):
        assert (tmp_path / "a" / f"tiny-power.{suffix}").stat().st_size > 0
    table = pd.read_csv(tmp_path / "a" / "tiny-power.csv")
    assert table["participants"].tolist() == [2, 4] and table["power"].between(0, 1).all()
    store = Store.open(tmp_path / "a" / "tiny-power.sqlite")
    try:
        episodes = store.episodes()
    finally:
        store.close()
    assert set(episodes["condition"]) == {"coach", "teleoperation"} and episodes["participant"].nunique() == 8
    again = run_power(tmp_path, "b", capsys)
    assert again.replace(str(tmp_path / "b"), "") == out.replace(str(tmp_path / "a"), "")
    assert (tmp_path / "b" / "tiny-power.csv").read_text() == (tmp_path / "a" / "tiny-power.csv").read_text()
    assert run_power(tmp_path, "a", capsys) == out  # the pool is reused


def test_study_power_without_a_power_table_says_what_to_add(tmp_path, capsys):
    protocol = tmp_path / "tiny.toml"
    protocol.write_text(TINY.split("[analysis.power]")[0])
    assert main(["power", str(protocol), "--out", str(tmp_path), "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {protocol}: no [analysis.power] table; name the effect there, e.g. condition = \"coach\" "
                   'and reference = "teleoperation" (see study power --help)']
    assert not list(tmp_path.glob("*.sqlite"))


def test_an_interrupted_power_run_continues_with_the_same_command():
    assert after_interrupt(["power", "p.toml", "--overwrite", "--out", "o"]).endswith(
        "continue with: study power p.toml --out o")
