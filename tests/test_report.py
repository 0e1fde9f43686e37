"""Statistics checked by hand, and the report built from a recorded study."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from reports import levels, stats
from reports.build import build_report
from study.protocol.files import ProtocolFile
from study.protocol.schema import Analysis
from study.running import simulate


def frame(curves):
    """A long episode table from {condition: [[run 1 returns], [run 2 returns], ...]}."""
    rows = [{"participant": f"sub-{r}", "run": 0, "condition": c, "episode": e + 1, "episode_return": v}
            for c, runs in curves.items() for r, returns in enumerate(runs) for e, v in enumerate(returns)]
    return pd.DataFrame(rows)


def test_learning_curve_mean_and_interval():
    df = frame({"a": [[0, 10, 20], [10, 30, 20]]})
    curves = stats.learning_curves(df, n_boot=500)
    np.testing.assert_allclose(curves["mean"], [5, 20, 20])
    assert (curves["low"] <= curves["mean"]).all() and (curves["mean"] <= curves["high"]).all()
    # With two runs a resample is one of (0, 0), (0, 10), (10, 10): the interval spans [0, 10].
    assert curves["low"].iloc[0] == 0 and curves["high"].iloc[0] == 10
    assert curves["low"].iloc[2] == curves["high"].iloc[2] == 20


def test_episodes_to_criterion_by_hand():
    # Final value of "a" = mean of the last 2 episodes of its mean curve = 100; criterion 95.
    df = frame({"a": [[0, 50, 96, 100, 100], [0, 0, 0, 100, 100]], "b": [[0, 0, 0, 0, 100], [0, 0, 0, 0, 90]]})
    per_run = stats.episodes_to_criterion(df, 0.95, 2)
    a = per_run[per_run["condition"] == "a"]
    assert a["episode"].tolist() == [3, 4] and not a["censored"].any()
    b = per_run[per_run["condition"] == "b"]  # final 47.5, criterion 45.1: both reach it at episode 5
    assert b["episode"].tolist() == [5, 5]
    summary = stats.criterion_summary(df, 0.95, 2, reference="a", n_boot=200).set_index("condition")
    assert summary.loc["a", "episodes"] == 4  # the mean curve 0, 25, 48, 100, 100 reaches 95 at 4
    assert summary.loc["b", "ratio"] == pytest.approx(5 / 4)


def test_runs_that_never_reach_the_criterion_are_censored_not_dropped():
    df = frame({"a": [[0, 100, 100, 100], [0, 0, 0, 0], [0, 100, 100, 100]]})
    per_run = stats.episodes_to_criterion(df, 0.95, 2)
    assert per_run["censored"].tolist() == [False, True, False]
    assert per_run["episode"].tolist() == [2, 4, 2]  # censored at its last episode
    summary = stats.criterion_summary(df, 0.95, 2, reference=None, n_boot=100)
    assert summary["censored"].item() == 1 and summary["km_median"].item() == 2


def test_relative_difference_is_normalised_by_the_scale():
    curves = pd.DataFrame({"condition": ["a", "a", "b", "b"], "episode": [1, 2, 1, 2], "mean": [100, 5000, 600, 4000]})
    diff = stats.relative_difference(curves, "a", 5000)
    assert diff["condition"].unique().tolist() == ["b"]
    np.testing.assert_allclose(diff["difference"], [10.0, -20.0])


QUICK = (Path(__file__).parents[1] / "protocols" / "example-quick.toml").read_text()


@pytest.fixture(scope="module")
def report_page(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    text = QUICK.replace("episodes = 20", "episodes = 8").replace("simulated = 4", "simulated = 2")
    path = simulate(ProtocolFile(text, "example-quick.toml"), out, progress=False)
    return build_report(path)


@pytest.fixture(scope="module")
def report(report_page):
    return report_page.read_text()


def test_report_embeds_its_figures_saved_as_svg_png_and_csv(report_page, report):
    images = re.findall(r'<img alt="([^"]+)" src="figures/([a-z-]+)\.svg">', report)
    assert images == [("learning curves", "learning-curves"), ("episodes to criterion per run", "episodes-to-criterion"),
                      ("relative difference to the reference", "difference-to-reference")]
    folder = report_page.parent / "figures"
    for _, name in images:
        assert (folder / f"{name}.svg").read_text().lstrip().startswith("<?xml")
        with Image.open(folder / f"{name}.png") as png:
            assert png.format == "PNG" and round(png.info["dpi"][0]) == 200
        assert len(pd.read_csv(folder / f"{name}.csv")) > 0
        assert f'href="figures/{name}.csv"' in report
    curves = pd.read_csv(folder / "learning-curves.csv")
    assert set(curves.columns) >= {"condition", "episode", "mean", "low", "high", "runs"}
    assert "band is a 95% percentile bootstrap interval over runs" in report and "Scale: full" in report


def test_the_same_records_give_the_same_figure_files(report_page, tmp_path):
    again = build_report(report_page.parent.parent / "example-quick.sqlite", tmp_path)
    for name in ("learning-curves.svg", "learning-curves.csv", "learning-curves.png"):
        assert (again.parent / "figures" / name).read_bytes() == (report_page.parent / "figures" / name).read_bytes()


def test_report_has_the_claims_beside_our_numbers(report):
    claims = report[report.index("claims beside this study"):report.index("<h2>Parameters")]
    assert claims.count("<tr>") == 1 + 2
    assert "COACH without H takes 20% longer" in claims
    assert re.search(r"(agrees|disagrees|not measurable)", claims)


def test_report_has_parameters_and_provenance(report):
    assert "Gaussian RBF grid 4 × 4 × 4 × 4, 256 features" in report
    assert "protocol_sha256" in report and "numpy_version" in report and "git_commit" in report
    for condition in ("COACH without H", "COACH with averaged H"):
        assert f"<td>{condition}</td>" in report


def test_report_of_an_incomplete_study_says_so(tmp_path):
    text = QUICK.replace("simulated = 4", "simulated = 1").replace("episodes = 20", "episodes = 3")
    path = simulate(ProtocolFile(text, "q.toml"), tmp_path, progress=False)
    import sqlite3

    db = sqlite3.connect(path)
    db.execute("DELETE FROM episodes WHERE episode = 2")
    db.commit()
    db.close()
    page = build_report(path).read_text()
    assert "This study is incomplete" in page and "--resume" in page


def test_demo_prints_where_the_report_is(tmp_path):
    done = subprocess.run([sys.executable, "-m", "study.cli", "demo", "--out", str(tmp_path)], capture_output=True,
                          text=True, check=True, cwd=tmp_path,
                          env={"PYTHONPATH": str(Path(__file__).parents[1]), "PATH": "/usr/bin:/bin"})
    last = done.stdout.strip().splitlines()[-1]
    assert last.startswith("report: ") and Path(last.removeprefix("report: ")).is_file()


def test_criterion_of_negative_returns_is_measured_from_the_baseline():
    # Mountain Car: -1000 learned nothing, final -100; 95% of the way is -145.
    df = frame({"a": [[-1000, -300, -140, -100, -100]]})
    per_run = stats.episodes_to_criterion(df, 0.95, 2, baseline=-1000)
    assert per_run["episode"].tolist() == [3]
    assert stats.criterion_level(-100, 0.95, -1000) == pytest.approx(-145)


def test_evaluation_measures_are_averaged_over_finished_episodes_and_counted():
    # Three scenarios: episodes 0 and 3 are scenario 1, 1 and 4 scenario 2, 2 and 5 scenario 3.
    rows = [(0, 50.0, 1), (3, 70.0, 1), (1, 99.0, 0), (4, 30.0, 1), (2, 99.0, 0), (5, 99.0, 0)]
    metrics = pd.DataFrame([{"participant": "p", "condition": "a", "stage": "evaluation", "run": 0, "episode": e,
                             "name": n, "value": v} for e, t, done in rows for n, v in (("time", t), ("scored", done))])
    bars = stats.scenario_summary(metrics, 3, "scored").set_index(["measure", "scenario"])
    assert bars.loc[("time", 1), "mean"] == 60 and bars.loc[("time", 1), "finished"] == 2
    assert bars.loc[("time", 2), "mean"] == 30 and bars.loc[("time", 2), "finished"] == 1  # the capped 99 is left out
    assert np.isnan(bars.loc[("time", 3), "mean"]) and bars.loc[("time", 3), "episodes"] == 2
    assert bars.loc[("scored", 2), "mean"] == 0.5  # the share that finished, over every episode


def test_a_report_with_teleoperation_and_teaching_has_the_paired_table_and_the_mixed_model(tmp_path):
    protocol = Path(__file__).parents[1] / "protocols" / "ch3-fig3-4a-mountaincar-keyboard.toml"
    text = protocol.read_text().replace("episodes = 10\n", "episodes = 4\n")
    path = simulate(ProtocolFile(text, str(protocol)), tmp_path, participants=5, progress=False, scale="quick")
    page = build_report(path).read_text()
    paired = page[page.index("<h2>Teleoperation against teaching"):page.index("<h2>A mixed-effects model")]
    assert paired.count("<tr>") == 1 + 3  # COACH, TAMER and ACTAMER against teleoperation
    assert re.search(r'<td>COACH</td><td class="num">5</td>', paired)
    mixed = page[page.index("<h2>A mixed-effects model"):page.index("<h2>The thesis's claims")]
    assert "5 participants" in mixed and "(COACH, episode 1)" in mixed and "log(episode)" in mixed
    assert mixed.count("<tr>") == 1 + 8  # intercept, 3 conditions, log(episode), 3 interactions


def test_the_level_table_by_hand():
    # "a": mean curve 0, 50, 98, 100 (final of the last 2: 99; 95% of it, 94.05, first at episode 3);
    # the level 100 is first reached by the mean at episode 4; one run of two ends at >= 100.
    df = frame({"a": [[0, 100, 100, 100], [0, 0, 96, 100]], "b": [[0, 0, 0, 0], [0, 0, 0, 0]]})
    rows = levels.level_rows(df, {"a": "A", "b": "B"}, 100, Analysis(stage="teaching", criterion=0.95, final_window=2))
    assert [(r["condition"], r["final"], r["criterion"], r["level"], r["runs"], r["of"]) for r in rows[:1]] == \
        [("A", 99.0, 3.0, 4.0, 1, 2)]
    assert np.isnan(rows[1]["level"]) and rows[1]["runs"] == 0
    assert "| B | 0 | 1 | never | 0/2 |" in levels.markdown(rows, 100, 0.95)
