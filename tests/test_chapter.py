"""The chapter pages: Table 3.1 and 4.4's settings from the protocols beside the thesis's, every
experiment present or missing, Table 4.2 beside our costs, P_pt in the figures; the whole-thesis
page; and the README's results tables, made from the same records. Chapter 4's page is built from
made-up records (:mod:`records`), cheap and worked out by hand."""

import re
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from markupsafe import escape
from records import write_study

from reports import figures, stats
from reports.build import advice_ends, load_study, teacher_levels
from reports.chapter import CHAPTER_3, CHAPTER_4, build_chapter, costs_row, table_3_1
from reports.format import duration
from reports.paired import teleoperation_vs_teaching
from reports.thesis import build_thesis, results_markdown
from study.cli import main
from study.protocol.files import load, parse
from study.running import simulate
from study.running.teacher_policy import best_run

PROTOCOLS = Path(__file__).parents[1] / "protocols"


def test_table_3_1_shows_every_setting_of_the_update_rules_beside_the_thesis():
    protocols = [load(PROTOCOLS / f"{name}.toml").protocol for _, name in CHAPTER_3.experiments]
    [table] = table_3_1(protocols)
    rows = {(r["task"], r["learner"], r["symbol"]): (r["ours"], r["thesis"], r["differs"]) for r in table.rows}
    assert rows[("mountaincar", "SARSA", "λ")] == ("0.9", "0.9", False)
    assert rows[("cartpole", "SARSA", "α_s")] == ("0.1", "0.1", False)
    assert rows[("dribbling-1d", "SARSA", "γ")] == ("0.997", "0.997", False)
    assert rows[("bicycle", "SARSA", "ε")] == ("0.01", "0.01", False)
    assert rows[("dribbling-3d", "COACH", "e")] == ("30, 20, 20", "30, 20, 20", False)
    assert rows[("bicycle", "COACH", "e")] == ("0.5, 0.8", "0.5, 0.8", False)
    assert rows[("cartpole", "COACH", "β")] == ("0.35", "0.35", False)
    # the settings the thesis's table does not list are shown too, and where ours differ, marked
    assert rows[("cartpole", "COACH", "per-state step")] == ("yes", "no", True)
    assert rows[("cartpole", "COACH", "bias (α where H = 0)")] == ("0.5", "not stated", False)
    assert rows[("cartpole", "SARSA", "initial Q")] == ("100", "not stated", False)
    assert rows[("dribbling-3d", "COACH", "bound on α")][0] == "1"


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    out = tmp_path_factory.mktemp("chapter")
    path = simulate(load(PROTOCOLS / "ch3-fig3-4a-mountaincar-keyboard.toml"), out, participants=1, progress=False,
                    scale="quick")
    chapter = build_chapter(CHAPTER_3, [path], out / "report")
    return chapter, build_thesis([chapter], out / "report")


def test_the_page_shows_a_recorded_study_and_names_the_missing_ones(pages):
    chapter, _ = pages
    page = chapter.page.read_text()
    assert page.count('<img alt="learning curves') == 1
    assert 'src="ch3-fig3-4a-mountaincar-keyboard/figures/learning-curves.svg"' in page
    assert "COACH has the fastest learning in the first episodes" in page
    for _, name in CHAPTER_3.experiments[1:]:
        assert f"study simulate protocols/{name}.toml" in page
    assert "<h2>Figure 3.4a: Mountain Car" in page and "Figure 3.4a: Figure" not in page
    assert "records made at commit" in page and "statsmodels" in page
    study_page = (chapter.page.parent / "ch3-fig3-4a-mountaincar-keyboard" / "report.html").read_text()
    assert "Teleoperation (simulated)" in study_page  # the operator is a model, and the report says so
    assert 'href="../chapter3.html"' in study_page


def test_the_thesis_page_sums_the_chapters_claims(pages):
    chapter, index = pages
    html = index.read_text()
    assert 'href="chapter3.html"' in html
    total = sum(chapter.counts.values())
    assert total == 6 and chapter.counts["not judged"] >= 4  # quick: claims about people, SARSA's 100 episodes
    assert re.search(r"Claims: (\d+) agrees", html).group(1) == str(chapter.counts["agrees"])


def test_the_results_tables_are_the_pages_numbers(pages, tmp_path, capsys):
    chapter, _ = pages
    markdown = results_markdown([chapter])
    page = chapter.page.read_text()
    section = chapter.sections[0]
    claims = [line for line in markdown.splitlines() if line.startswith("| 3.4a |")]
    assert len(claims) == len(section["results"]["claims"]) == 6
    for line, claim in zip(claims, section["results"]["claims"]):
        _, text, thesis, ours, verdict = (cell.strip() for cell in line.strip("|").split("|"))
        assert text == claim["text"] and verdict == claim["verdict"]
        # the page shows the very same strings
        assert f'<td class="num">{thesis}</td>' in page and f'<td class="num">{ours}</td>' in page
    assert f"commit {section['study_meta']['git_commit'][:12]}" in markdown and "scale quick" in markdown
    # each study's row: the wall time its file logged and the file's size
    row = next(line for line in markdown.splitlines() if line.startswith(f"| 3.4a {section['name']} |"))
    _, _, seconds, size, *_ = (cell.strip() for cell in row.split("|"))
    assert seconds == duration(section["seconds"]) and section["seconds"] > 0 and size.endswith("B")


def test_reproduce_markdown_prints_the_tables_it_writes(tmp_path, capsys, monkeypatch):
    from reports import chapter as chapters

    one = chapters.Chapter(3, "test", [("3.4a", "ch3-fig3-4a-mountaincar-keyboard")], chapters.table_3_1)
    monkeypatch.setattr(chapters, "CHAPTERS", {3: one})
    assert main(["reproduce", "--scale", "quick", "--out", str(tmp_path), "--markdown", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert printed == (tmp_path / "report" / "results.md").read_text() + "\n"
    assert (tmp_path / "report" / "index.html").exists() and (tmp_path / "report" / "chapter3.html").exists()


def test_no_page_prints_nan_or_none(pages):
    chapter, index = pages
    for page in (index, chapter.page, chapter.page.parent / "ch3-fig3-4a-mountaincar-keyboard" / "report.html"):
        shown = re.sub(r"<details>.*?</details>|<[^>]+>", " ", page.read_text(), flags=re.S)  # the text, not the protocol
        assert not re.findall(r".{0,40}\b(?:nan|NaN|None|inf)\b.{0,40}", shown), page.name


# --- chapter 4 -------------------------------------------------------------------------------

def test_chapter_4s_parameters_are_4_4s_with_what_the_thesis_does_not_state_marked_so():
    protocols = [load(PROTOCOLS / f"{name}.toml").protocol for _, name in CHAPTER_4.experiments]
    [table] = CHAPTER_4.tables(protocols)
    rows = {(r["task"], r["learner"], r["symbol"]): (r["ours"], r["thesis"], r["differs"]) for r in table.rows}
    assert rows[("cartpole-centred", "CEM", "M")] == ("10", "10", False)
    assert rows[("cartpole-centred", "CEM", "M_e")] == ("5", "5", False)
    assert rows[("cartpole-centred", "PI^BB", "λ")] == ("0.1", "not stated", False)
    assert rows[("cartpole-centred", "PI^BB", "decay of σ per update")] == ("0.9", "not stated", False)
    assert rows[("cartpole-centred", "PI^BB-CMA", "σ_0")] == ("1", "not stated", False)  # half the force range
    assert rows[("cartpole-centred", "COACH", "β")] == ("0.3", "0.3", False)
    assert rows[("cartpole-centred", "SimuCOACH+PS", "M")] == ("10", "10", False)
    # e starts at half the action range (4.4): 2 V of ±2 V, π/2 of each servo's π
    assert rows[("pendulum-swingup", "SeqCOACH+PS", "e")] == ("2", "2", False)
    assert rows[("pendulum-swingup-real", "COACH", "e")] == ("2", "2", False)
    assert rows[("arm-ik", "COACH", "e")] == ("1.5708, 1.5708, 1.5708",) * 2 + (False,)
    assert rows[("arm-ik", "SeqCOACH+PS", "per-state step")] == ("no", "no", False)
    assert {r["learner"] for r in table.rows} == {"CEM", "PI^BB", "PI^BB-CMA", "COACH", "SeqCOACH+PS", "SimuCOACH+PS"}
    text = (PROTOCOLS / "ch4-fig4-4-hybrids-eta0.toml").read_text()
    changed = text.replace('learner = "coach"\n', 'learner = "coach"\nparams = { beta = 0.35 }\n')
    [table] = CHAPTER_4.tables([parse(changed, "changed.toml")])
    assert [r["differs"] for r in table.rows if r["learner"] == "COACH" and r["symbol"] == "β"] == [True]


def test_table_4_2s_costs_are_minus_our_returns_best_teleoperation_try_against_mean_teaching():
    # Three participants, two runs of three episodes, final window 2 (the first episode does not count).
    runs = {("teleoperation", "a"): [[0, 10, 20], [90, 5, 5]], ("teleoperation", "b"): [[0, 30, 30], [0, 40, 60]],
            ("teleoperation", "c"): [[0, 0, 0], [10, 10, 10]],
            ("coach", "a"): [[0, 100, 100], [0, 200, 200]], ("coach", "b"): [[0, 300, 300], [0, 100, 100]],
            ("coach", "c"): [[0, 50, 50], [0, 70, 70]]}
    frame = pd.DataFrame([{"condition": c, "participant": p, "run": r, "episode": e + 1, "episode_return": v}
                          for (c, p), rs in runs.items() for r, values in enumerate(rs) for e, v in enumerate(values)])
    [paired] = teleoperation_vs_teaching(frame, "teleoperation", ["coach"], 2, seed=0).to_dict("records")
    row = costs_row(paired)
    # best tries 15 (not a's 90, outside the final window), 50, 10; teaching means 150, 200, 60
    assert row["teleoperation"] == pytest.approx(-(15 + 50 + 10) / 3)
    assert row["teaching"] == pytest.approx(-(150 + 200 + 60) / 3)
    taught_better = np.array([150 - 15, 200 - 50, 60 - 10])  # in returns; in costs, minus these
    assert row["difference"] == pytest.approx(-taught_better.mean())
    assert row["d_z"] == pytest.approx(-taught_better.mean() / taught_better.std(ddof=1))
    assert row["d_z_low"] <= row["d_z"] <= row["d_z_high"] < 0
    assert row["t"] == pytest.approx(-paired["t"]) and row["t_p"] == paired["t_p"]
    assert (row["wilcoxon_w"], row["wilcoxon_p"]) == (paired["wilcoxon_w"], paired["wilcoxon_p"])
    assert row["participants"] == 3


# Made-up records. The Table 4.2 studies run at full scale with 2 participants and 2 runs per
# condition; a run's final value (its last 3 episodes) by (participant, run):
TELEOPERATED = {(0, 0): 100, (0, 1): 150, (1, 0): 130, (1, 1): 110}  # best: 150 and 130, mean 140
TAUGHT = {(0, 0): 4000, (0, 1): 4200, (1, 0): 4400, (1, 1): 4600}  # means 4100 and 4500, mean 4300
# The PI^BB-CMA ("ps") runs of every figure study (quick: 3 runs): run 0 at 50 throughout, run 1
# climbing 0, 1, 2, ..., run 2 at 10 after a first roll-out of 1,000.
PS = [lambda e: 50, lambda e: e, lambda e: 1000 if e == 0 else 10]


def made_up(job, episode):
    if job.condition in ("teleoperation", "coach") and job.episodes in (10, 30):  # a Table 4.2 study
        final = (TELEOPERATED if job.condition == "teleoperation" else TAUGHT)[job.participant_index, job.run]
        return final if episode >= job.episodes - 3 else 10_000 * (episode == 0)  # a first try that does not count
    if job.condition == "ps":
        return PS[job.run](episode)
    return 10 * job.condition_index + episode + job.participant_index


def synthetic_experiment(figure, name, args, client=None):
    """``study reproduce``'s run_experiment, writing made-up records instead of simulating."""
    return write_study(name, args.out, made_up, scale="full" if name.startswith("ch4-table4-2") else "quick")


@pytest.fixture(scope="module")
def chapter_4(tmp_path_factory):
    """``study reproduce --chapter 4 --markdown`` on made-up records of every chapter-4 study."""
    out = tmp_path_factory.mktemp("chapter4")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("study.cli.reproduce.run_experiment", synthetic_experiment)
        assert main(["reproduce", "--chapter", "4", "--out", str(out), "--markdown", "--no-progress"]) == 0
    return out / "report"


def test_the_chapter_4_page_shows_every_figure_and_claim(chapter_4):
    page = (chapter_4 / "chapter4.html").read_text()
    assert page.count('<img alt="learning curves') == len(CHAPTER_4.experiments) == 13
    for figure, name in CHAPTER_4.experiments:
        assert f'src="{name}/figures/learning-curves.svg"' in page
        for claim in load(PROTOCOLS / f"{name}.toml").protocol.analysis.claims:
            assert f"<td>{escape(claim.text)}</td>" in page  # as the page escapes it
    assert "No study file" not in page
    assert "<h2>Section 4.4: learning parameters</h2>" in page
    assert 'href="chapter4.html"' in (chapter_4 / "index.html").read_text()


def test_the_chapter_4_page_has_table_4_2_beside_the_thesis(chapter_4):
    page = (chapter_4 / "chapter4.html").read_text()
    table = page[page.index("<h2>Table 4.2"):page.index("</table>", page.index("<h2>Table 4.2"))]
    rows = re.findall(r"<tr><td>(.*?)</tr>", table, flags=re.S)
    cells = [re.findall(r"<td[^>]*>(.*?)</td>", row, flags=re.S) for row in ["<td>" + r for r in rows]]
    assert [c[:5] for c in cells] == [
        ["Cart-Pole", "−249.13", "−140", "−4,576.43", "−4,300"],
        ["simulated pendulum swing-up", "−81.79", "−140", "−360.52", "−4,300"],
        ["real pendulum swing-up", "−68.44", "−140", "−390.55", "−4,300"],
        ["simulated inverted wedge", "0.2276", "−140", "0.07024", "−4,300"],
        ["real inverted wedge", "0.2718", "−140", "0.0838", "−4,300"]]
    assert cells[0][5:7] == ["2 (simulated)", "−4,160"]  # (4100 - 150 + 4500 - 130) / 2 better in cost
    markdown = (chapter_4 / "results.md").read_text()
    assert "| Cart-Pole | −249.13 | −140 | −4,576.43 | −4,300 | 2 (simulated) |" in markdown
    assert "| real inverted wedge | 0.2718 | −140 | 0.0838 | −4,300 | 2 (simulated) |" in markdown


def test_p_pt_is_drawn_at_the_final_value_of_the_run_the_teacher_follows(chapter_4):
    study = load_study(chapter_4.parent / "ch4-fig4-4-hybrids-eta0-quick.sqlite")
    # run 1's last 50 of 100 roll-outs average 74.5; run 0 ends at 50, run 2 at 10 (its 1,000 came first)
    assert best_run(study.episodes, "ps", 50) == (1, 74.5)
    assert teacher_levels(study) == {"ps": 74.5}
    curves = stats.learning_curves(study.recorded(), n_boot=10)
    plot = figures.learning_curves(curves, study.labels, "return", "t", "quick", teacher_levels(study),
                                   advice_ends(study.protocol))
    lines = {line.get_label(): line for line in plot.figure.axes[0].lines}
    assert list(lines[figures.P_PT].get_ydata()) == [74.5, 74.5]
    assert list(lines["end of SeqCOACH+PS's advice"].get_xdata()) == [10, 10]  # 50 advised roll-outs, a fifth
    page = (chapter_4 / "chapter4.html").read_text()
    assert "Dashed: P_pt (teacher&#39;s policy), the final value of the PI^BB-CMA run it is taken from, 74.5." in page
    assert page.count("Dashed: P_pt") == 3  # Figures 4.4-4.6; the people's figures have no P_pt
    assert page.count("Dotted: the last episode SeqCOACH+PS is advised") == 7


def test_a_table_4_2_study_not_given_shows_the_thesis_and_not_run(chapter_4, tmp_path):
    given = [chapter_4.parent / "ch4-table4-2-cartpole.sqlite"]
    chapter = build_chapter(CHAPTER_4, given, tmp_path)
    assert [row["measured"] is None for row in chapter.comparison] == [False, True, True, True, True]
    page = chapter.page.read_text()
    assert "<h2>Table 4.2, pendulum</h2>" in page and "<h2>Figure 4.3</h2>" in page
    assert '<td>simulated pendulum swing-up</td><td class="num">−81.79</td>\n<td class="not">not run</td>' in page


def test_the_chapters_run_the_experiments_the_command_lists_and_tables_5_name_their_symbols():
    from reports.chapter import CHAPTERS, THESIS_TABLES_5
    from reports.experiments import EXPERIMENTS, TABLES_5_SYMBOLS

    assert {number: chapter.experiments for number, chapter in CHAPTERS.items()} == EXPERIMENTS
    assert all(chapter.number == number for number, chapter in CHAPTERS.items())
    assert all(tuple(symbols) == TABLES_5_SYMBOLS for symbols in THESIS_TABLES_5.values())


def test_tables_5_1_and_5_2_put_our_reductions_beside_the_thesis_and_average_the_symbols_measured():
    from reports.chapter import THESIS_TABLES_5, tables_5_1_5_2
    from reports.experiments import letters_study

    def section(name, demos, coach, scale="full"):
        return {"name": name, "missing": False, "scale": scale, "live": False,
                "results": {"mean_curves": {"demos": demos, "coach": coach}, "participants": 5}}

    a = section(letters_study("5.1", "a"), [-1.0, -0.9, -0.8, -0.7, -0.6, -0.5], [-0.5, -0.4, -0.3, -0.2, -0.1])
    c = section(letters_study("5.1", "c"), [-2.0] * 6, [-1.0] * 5)
    short = section(letters_study("5.2", "a"), [-1.0], [-0.5], scale="quick")
    rows = tables_5_1_5_2([a, c, short])
    by = {(r["table"], r["symbol"]): r for r in rows}
    assert by[("5.1", "a")]["measured"] == pytest.approx(
        {"demos": 1.0, "coach": 0.1, "coach_reduction": 0.9, "more": 0.5, "more_reduction": 0.5, "first_reduction": 0.5})
    assert by[("5.1", "a")]["thesis"] == THESIS_TABLES_5["5.1"]["a"]
    assert by[("5.1", "average")]["measured"] == pytest.approx({"coach_reduction": (0.9 + 0.5) / 2,
                                                               "more_reduction": (0.5 + 0.0) / 2,
                                                               "first_reduction": (0.5 + 0.5) / 2})
    assert by[("5.1", "average")]["participants"] == "2 of 6 symbols"
    assert by[("5.1", "m")]["measured"] is None and by[("5.1", "m")]["absent"] == "not run"
    assert by[("5.2", "a")]["absent"] == "too few episodes at --scale quick"
    assert by[("5.2", "average")]["measured"] is None


def test_figure_5_21_sets_the_small_cups_curves_beside_the_big_cups_and_names_a_missing_study(tmp_path):
    from reports.chapter import CHAPTER_5

    big = write_study("ch5-fig5-20-ball-in-cup-scratch", tmp_path / "big", lambda j, e: e / 100)
    small = write_study("ch5-fig5-21-ball-in-cup-small", tmp_path / "small", lambda j, e: 1 + e / 100)
    both = build_chapter(CHAPTER_5, [big, small], tmp_path / "both")
    drawn = pd.read_csv(tmp_path / "both" / "overlays" / "figure-5-21.csv")
    means = drawn.groupby("condition")["mean"].first()
    assert set(means.index) == {f"{study}:{c}" for study in ("ch5-fig5-20-ball-in-cup-scratch", "ch5-fig5-21-ball-in-cup-small")
                                for c in ("coach", "guided")}
    assert means["ch5-fig5-21-ball-in-cup-small:coach"] == pytest.approx(1.0)
    assert means["ch5-fig5-20-ball-in-cup-scratch:guided"] == pytest.approx(0.0)
    page = both.page.read_text()
    assert "Figure 5.21: ball in a cup from scratch" in page and "overlays/figure-5-21.svg" in page
    alone = build_chapter(CHAPTER_5, [big], tmp_path / "alone").page.read_text()
    assert "Not recorded: <code>ch5-fig5-21-ball-in-cup-small</code>" in alone


def test_the_human_like_column_judges_the_figures_claims_on_its_companion_with_the_autonomous_runs_borrowed(tmp_path):
    # The figure's COACH returns 10·e, the companion's 20·e; SARSA's 30 everywhere in the figure.
    # "COACH 4× SARSA at episode 150" on the companion: its COACH at episode 150 is 20·149 = 2,980
    # against the figure's SARSA, 30: a ratio of 99.3, an error of 95.3 beside the thesis's 4.
    def figure(job, e):
        return 30.0 if job.condition == "sarsa" else 10.0 * e

    fig = write_study("ch3-fig3-5a-cartpole-keyboard", tmp_path / "fig", figure, scale="full")
    # The companion's operators balance 100 steps an episode, so its COACH (20·e) passes them at
    # episode 6 (e = 5): a claim about people, judged on the companion's stand-ins for them.
    human = write_study("ch3-human-like-fig3-5a", tmp_path / "human",
                        lambda j, e: 100.0 if j.condition == "teleoperation" else 20.0 * e, scale="full")
    page = build_chapter(CHAPTER_3, [fig, human], tmp_path / "out")
    [section] = [s for s in page.sections if s["name"] == "ch3-fig3-5a-cartpole-keyboard"]
    judged = {c["text"]: h for c, h in section["companion"]}
    ratio = judged["COACH achieved a performance four times higher than that of SARSA (at episode 150) (3.3.2)"]
    assert ratio["ours"] == pytest.approx(2980 / 30) and ratio["error"] == pytest.approx(2980 / 30 - 4)
    assert ratio["calibration"]  # 3.5a is the calibration's figure
    teleoperation = judged["Teleoperation had the best performance until episode 8, when COACH passed it (3.3.2)"]
    assert teleoperation["ours"] == 6 and teleoperation["error"] == -2 and teleoperation["about"] == "people"
    assert teleoperation["verdict"] != "needs live participants"
    # The figure's own simulated participants do not judge it.
    assert [c["verdict"] for c, _ in section["companion"] if c["text"] == teleoperation["text"]] == \
        ["needs live participants"]
    html = page.page.read_text()
    assert "human-like teachers and operators (calibrated on 3.5a only)" in html and "a fit, not a" in html
    assert (tmp_path / "out" / "ch3-human-like-fig3-5a" / "report.html").exists()
    # The companion adds no rows of its own to Table 3.1.
    assert html.count("ch3-human-like-fig3-5a") == html.count("ch3-human-like-fig3-5a/")
    markdown = results_markdown([page])
    assert "| 3.5a (calibration) | COACH achieved a performance four times higher than that of SARSA" in markdown
    assert "| 95.3 |" in markdown


def test_each_human_like_companion_reruns_its_figures_participant_conditions_unchanged_with_both_populations():
    from reports.chapter import HUMAN_LIKE

    for figure_name, companion_name in HUMAN_LIKE.studies.items():
        figure, companion = (load(Path("protocols") / f"{n}.toml") for n in (figure_name, companion_name))
        written = {n: tomllib.loads(f.text)["conditions"] for n, f in ((figure_name, figure), (companion_name, companion))}
        with_people = [c for c, parsed in zip(written[figure_name], figure.protocol.conditions) if not parsed.autonomous]
        assert written[companion_name] == with_people, companion_name
        figure, companion = figure.protocol, companion.protocol
        assert companion.study.seed == figure.study.seed and companion.stages == figure.stages
        assert companion.participants.simulated == figure.participants.simulated
        assert companion.participants.teacher.population == "profiles/human-like/population.toml"
        assert companion.participants.operator.population == "profiles/human-like/operators.toml"
