"""A chapter page: every study of a thesis chapter on one page, with its tables built from the
protocols beside the thesis's own values (Table 3.1, chapter 4's settings of 4.4), chapter 4's
Table 4.2 beside what its studies measured, and every claim of the chapter beside our number.

Each study keeps its own full report (:mod:`reports.build`) in a folder beside the page; the page
shows that report's figures, links to it, and the report links back.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import pandas as pd

from reports import figures, stats
from reports.build import Study, load_study, value_label, write_report
from reports.claims import summary_counts
from reports.companion import Companion, companion_claims
from reports.experiments import EXPERIMENTS, TABLE_4_2_STUDIES, letters_study
from reports.format import given, number, pvalue, setting, shown
from reports.pages import TEMPLATES, page_provenance, write_page
from study.learners.policy_search.linear import initial_spread
from study.protocol.schema import ConditionBase, Protocol


@dataclasses.dataclass(frozen=True)
class Chapter:
    """A chapter of the thesis as the platform reproduces it.

    Attributes
    ----------
    number : int
    title : str
    experiments : list of (figure, study name)
        In the thesis's order (the chapter's :data:`reports.experiments.EXPERIMENTS`); each study
        name is a protocol file's (``protocols/<name>.toml``).
    tables : callable
        ``tables(protocols)`` -> the chapter's parameter tables (:class:`ParameterTable`).
    comparison : callable, optional
        ``comparison(sections)`` -> the rows of the chapter's table of the thesis's results beside
        ours (Table 4.2: :func:`table_4_2`; Tables 5.1 and 5.2: :func:`tables_5_1_5_2`), from the
        page's sections; None for a chapter without one.
    comparison_page : str, optional
        The template that shows those rows on the page.
    comparison_markdown : callable, optional
        ``comparison_markdown(rows)`` -> the lines of the same table in the README's results.
    overlays : tuple of Overlay
        The chapter's figures across studies.
    companion : Companion, optional
        Studies that rerun some experiments' participant conditions with other simulated
        participants; their numbers stand beside each claim (:mod:`reports.companion`).
    """

    number: int
    title: str
    experiments: list[tuple[str, str]]
    tables: Callable[[list[Protocol]], list[ParameterTable]]
    comparison: Callable[[list[dict]], list[dict]] | None = None
    comparison_page: str | None = None
    comparison_markdown: Callable[[list[dict]], list[str]] | None = None
    overlays: tuple[Overlay, ...] = ()
    companion: Companion | None = None

    @property
    def page(self) -> str:
        return f"chapter{self.number}.html"

    def studies(self) -> list[tuple[str, str]]:
        """(label, study name) of every study the chapter runs, in order: its experiments, then
        their companions (which set the experiments' claims beside their own)."""
        companions = [(f"{figure}, {self.companion.label}", self.companion.studies[name])
                      for figure, name in self.experiments if self.companion and name in self.companion.studies]
        return [*self.experiments, *companions]


@dataclasses.dataclass(frozen=True)
class Overlay:
    """A figure of the chapter that sets conditions of several studies on one axis, as the thesis's
    Figure 5.21 sets the small cup's curves beside the big cup's.

    Attributes
    ----------
    figure : str
        The thesis's figure number.
    title : str
    lines : tuple of (study name, condition id, label)
        One curve each: the mean over the condition's runs with its 95% bootstrap band.
    note : str
        What the figure compares, under it.
    """

    figure: str
    title: str
    lines: tuple[tuple[str, str, str], ...]
    note: str

    @property
    def name(self) -> str:
        return f"figure-{self.figure.replace('.', '-')}"


def overlay_figure(overlay: Overlay, studies: dict[str, Study], out_dir: Path) -> dict:
    """Draw an overlay from the studies given (a line whose study is missing is left out, and
    named); its figure's files go into ``out_dir/overlays``."""
    present = [line for line in overlay.lines if line[0] in studies]
    shown = {"overlay": overlay, "missing": sorted({name for name, _, _ in overlay.lines} - set(studies)), "plot": None}
    if not present:
        return shown
    curves, labels = [], {}
    for name, condition, label in present:
        recorded = studies[name].recorded()
        runs = recorded[recorded["condition"] == condition]
        if len(runs):
            key = f"{name}:{condition}"
            curves.append(stats.learning_curves(runs.assign(condition=key), seed=studies[name].protocol.study.seed))
            labels[key] = label
    if curves:
        first = studies[present[0][0]]
        plot = figures.learning_curves(pd.concat(curves, ignore_index=True), labels, value_label(first.protocol),
                                       f"Figure {overlay.figure}: {overlay.title}", first.meta["scale"])
        shown["plot"] = figures.save(dataclasses.replace(plot, name=overlay.name), out_dir / "overlays", "overlays/")
    return shown


@dataclasses.dataclass(frozen=True)
class ParameterTable:
    """A table of the learners' settings: per task and learner, each setting that changes the
    update rule, in the thesis's symbol, our value and the thesis's."""

    title: str
    rows: list[dict]  # task, learner, symbol, ours, thesis, differs
    note: str


#: Symbols of the settings, as the thesis writes them; settings without one keep their name.
SYMBOLS = {"trace_decay": "λ", "alpha": "α_s", "epsilon": "ε", "gamma": "γ", "e": "e", "beta": "β",
           "bias": "bias (α where H = 0)", "alpha_max": "α_max", "alpha_clip": "bound on α",
           "human_model": "H model", "per_state_step": "per-state step", "credit": "credit delay density",
           "traces": "eligibility traces", "initial_value": "initial Q", "rollouts": "M", "elites": "M_e",
           "temperature": "λ", "decay": "decay of σ per update", "sigma": "σ_0"}
#: The learners as the tables name them.
LEARNERS = {"sarsa": "SARSA", "coach": "COACH", "cem": "CEM", "pibb": "PI^BB", "pibb-cma": "PI^BB-CMA",
            "seq-coach-ps": "SeqCOACH+PS", "simu-coach-ps": "SimuCOACH+PS", "pi2": "PI²"}
NOT_STATED = "not stated"
#: The policy searches of chapter 4, and its hybrids of COACH and PI^BB-CMA.
POLICY_SEARCH = ("cem", "pibb", "pibb-cma")
HYBRIDS = ("seq-coach-ps", "simu-coach-ps")


def half_range(protocol: Protocol) -> tuple[float, ...]:
    """Half of each action dimension's range on the protocol's task, as the policy searches take σ_0
    (:func:`study.learners.policy_search.linear.initial_spread`) and 4.4 starts COACH's e."""
    task = protocol.task.make()
    return tuple(initial_spread(None, task.action_low, task.action_high, 1).tolist())


def resolved_settings(protocol: Protocol, condition: ConditionBase) -> dict:
    """A condition's settings; a policy search's σ_0, where the protocol leaves it out, as the
    learner takes it (:func:`half_range`)."""
    settings = dataclasses.asdict(condition.params)
    if condition.learner in (*POLICY_SEARCH, *HYBRIDS) and settings["sigma"] is None:
        settings["sigma"] = half_range(protocol)
    return settings


def parameter_rows(protocols: list[Protocol], learner_of: Callable[[str], str | None],
                   thesis: Callable[[Protocol, str], dict]) -> list[dict]:
    """Every setting of each learner's update rule beside the thesis's, for the first condition of
    each learner on each task.

    Parameters
    ----------
    protocols : list of Protocol
    learner_of : callable
        A condition's learner -> the learner it counts as in the table (a key of :data:`LEARNERS`),
        or None for one the table leaves out.
    thesis : callable
        ``thesis(protocol, learner)`` -> the thesis's settings by name; a setting it does not
        state is absent.

    Returns
    -------
    list of dict
        Rows with task, learner, symbol, ours, thesis and differs (ours is not the thesis's).
    """
    rows, seen = [], set()
    for protocol in protocols:
        for c in protocol.conditions:
            learner = learner_of(c.learner)
            key = (protocol.task.name, learner)
            if learner is None or key in seen:
                continue
            seen.add(key)
            stated = thesis(protocol, learner)
            for name, value in resolved_settings(protocol, c).items():
                theirs = stated.get(name)
                rows.append({"task": protocol.task.name, "learner": LEARNERS[learner], "symbol": SYMBOLS.get(name, name),
                             "ours": setting(value), "thesis": NOT_STATED if theirs is None else setting(theirs),
                             "differs": theirs is not None and setting(theirs) != setting(value)})
    return rows


#: Table 3.1 as the thesis gives it, per (task, learner); a setting it does not state is absent.
THESIS_TABLE_3_1 = {
    ("mountaincar", "sarsa"): {"trace_decay": 0.9, "alpha": 0.15, "epsilon": 0.01, "gamma": 0.98},
    ("mountaincar", "coach"): {"e": 0.5, "beta": 0.35},
    ("cartpole", "sarsa"): {"trace_decay": 0.95, "alpha": 0.1, "epsilon": 0.02, "gamma": 0.99},
    ("cartpole", "coach"): {"e": 0.5, "beta": 0.35},
    ("dribbling-1d", "sarsa"): {"trace_decay": 0.85, "alpha": 0.2, "epsilon": 0.05, "gamma": 0.997},
    ("dribbling-1d", "coach"): {"e": 30.0, "beta": 0.35},
    ("dribbling-3d", "coach"): {"e": (30.0, 20.0, 20.0), "beta": 0.35},
    ("bicycle", "sarsa"): {"trace_decay": 0.95, "alpha": 0.5, "epsilon": 0.01, "gamma": 0.99},
    ("bicycle", "coach"): {"e": (0.5, 0.8), "beta": 0.35},
}
#: What the thesis's algorithms fix that Table 3.1 does not list: Algorithm 3.2's plain step and
#: H built per state; the settings of neither are "not stated".
THESIS_RULES = {"coach": {"per_state_step": False, "human_model": "state"}}


def table_3_1(protocols: list[Protocol]) -> list[ParameterTable]:
    """Table 3.1 as our protocols set it: every setting of SARSA's and COACH's update rules, per
    task, the first condition of each learner per task."""
    def learner_of(learner: str) -> str | None:
        return "sarsa" if learner.startswith("sarsa") else learner if learner == "coach" else None

    def thesis(protocol: Protocol, learner: str) -> dict:
        return THESIS_TABLE_3_1.get((protocol.task.name, learner), {}) | THESIS_RULES.get(learner, {})

    note = ("Every setting of each learner's update rule, for the first condition of each learner on each task; "
            "“not stated” where the thesis gives none (the README says where ours come from). TAMER and ACTAMER "
            "reuse SARSA's α_s, as the thesis did.")
    return [ParameterTable("Table 3.1: learning parameters", parameter_rows(protocols, learner_of, thesis), note)]


def thesis_4_4(protocol: Protocol, learner: str) -> dict:
    """The settings 4.4 fixes for every chapter-4 experiment: M = 10 roll-outs per update, CEM's
    M_e = 5, COACH's β = 0.3 and e starting at half the action range; and Algorithm 3.2's rules
    for COACH within the hybrids."""
    stated = {"rollouts": 10}
    if learner == "cem":
        stated["elites"] = 5
    if learner == "coach" or learner in HYBRIDS:
        stated |= {"beta": 0.3, "e": half_range(protocol)} | THESIS_RULES["coach"]
    return stated


def table_4_4(protocols: list[Protocol]) -> list[ParameterTable]:
    """Chapter 4's learning parameters as our protocols set them, beside 4.4's: every setting of the
    update rules of CEM, PI^BB, PI^BB-CMA, COACH and the hybrids, per task, the first condition
    of each learner per task."""
    def learner_of(learner: str) -> str | None:
        return learner if learner in (*POLICY_SEARCH, "coach", *HYBRIDS) else None

    note = ("Every setting of each learner's update rule, for the first condition of each learner on each task. 4.4 "
            "fixes M = 10, CEM's M_e = 5, β = 0.3, and e “fine tuned for every problem with an initial magnitude that "
            "is half of the action range”: the thesis column shows that half range. It states no λ, no decay of "
            "PI^BB's exploration and no σ_0 (ours: dmpbbo's eliteness h = 1/λ = 10, its demos' decay 0.9, and σ_0 half "
            "of each action's range, 4.4's rule for e; the README says more).")
    rows = parameter_rows(protocols, learner_of, thesis_4_4)
    return [ParameterTable("Section 4.4: learning parameters", rows, note)]


class ThesisCosts(NamedTuple):
    """One row of the thesis's Table 4.2: a task and its two costs (lower is better)."""

    task: str
    teleoperation: float  # the participants' best execution of the task, operating it themselves
    teaching: float  # the agent they taught with COACH


#: Table 4.2 as the thesis gives it, by the row's label on the chapter page ("T4.2, <label>").
THESIS_TABLE_4_2 = {
    "Cart-Pole": ThesisCosts("Cart-Pole", -249.13, -4576.43),
    "pendulum": ThesisCosts("simulated pendulum swing-up", -81.79, -360.52),
    "real pendulum": ThesisCosts("real pendulum swing-up", -68.44, -390.55),
    "wedge": ThesisCosts("simulated inverted wedge", 0.2276, 0.07024),
    "real wedge": ThesisCosts("real inverted wedge", 0.2718, 0.0838),
}


def cost(value: float) -> float:
    """The thesis's cost of one of our returns, on every Table 4.2 task: minus it (the Cart-Pole's
    return is Σ(1 - |x|) = -C, the pendulum's Σ(ϑ/π)⁴ = -C, the wedge's -mean |α| = -C; the README
    gives each task's)."""
    return -value


def costs_row(paired: dict) -> dict:
    """Our side of a Table 4.2 row, in the thesis's costs, from the report's paired row of COACH
    against teleoperation (:func:`reports.paired.teleoperation_vs_teaching`): teleoperation is the
    mean over participants of each one's best try, teaching the mean of their runs. Costs are
    minus returns, so the difference (teaching - teleoperation), t and d_z change sign, and d_z's
    interval its ends; W and the p-values do not change."""
    return {"participants": paired["participants"], "teleoperation": cost(paired["teleoperation_mean"]),
            "teaching": cost(paired["teaching_mean"]), "difference": cost(paired["mean_difference"]),
            "wilcoxon_w": paired["wilcoxon_w"], "wilcoxon_p": paired["wilcoxon_p"], "t": cost(paired["t"]),
            "t_p": paired["t_p"],
            "d_z": cost(paired["d_z"]), "d_z_low": cost(paired["d_z_high"]), "d_z_high": cost(paired["d_z_low"])}


def who(pairs: int, section: dict) -> str:
    """The participants of a Table 4.2 row as the tables show them: ``5 (simulated)``; with the
    scale where it is not full, ``3 (simulated, quick)``."""
    said = ["live" if section["live"] else "simulated"] + ([section["scale"]] if section["scale"] != "full" else [])
    return f"{pairs} ({', '.join(said)})"


def table_4_2(sections: list[dict]) -> list[dict]:
    """Table 4.2 beside ours: per row of the thesis's, its two costs and, where the chapter has the
    row's study recorded, ours (:func:`costs_row` of its COACH condition) and who they come from
    (:func:`who`). A row whose study is not run, or has no pairs of COACH and teleoperation, has
    ``measured`` None."""
    recorded = {s["name"]: s for s in sections if not s["missing"] and s["results"] and s["results"]["paired"]}
    rows = []
    for label, thesis in THESIS_TABLE_4_2.items():
        section = recorded.get(TABLE_4_2_STUDIES.get(label))
        row = {"thesis": thesis, "measured": None}
        if section is not None:
            coach = {c.id for c in section["protocol"].conditions if c.learner == "coach"}
            paired = next((p for p in section["results"]["paired"] if p["condition"] in coach), None)
            if paired is not None:
                row |= {"measured": costs_row(paired), "participants": who(paired["participants"], section)}
        rows.append(row)
    return rows


def table_4_2_markdown(rows: list[dict]) -> list[str]:
    """Table 4.2 beside ours (:func:`table_4_2`), as the chapter page shows it."""
    lines = ["", "| Table 4.2: cost | teleoperation, thesis | ours | teaching with COACH, thesis | ours | participants | "
             "Wilcoxon W, p | paired t, p |", "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        thesis, m = row["thesis"], row["measured"]
        if m is None:
            lines.append(f"| {thesis.task} | {given(thesis.teleoperation)} | not run | {given(thesis.teaching)} | not run | | | |")
            continue
        lines.append(f"| {thesis.task} | {given(thesis.teleoperation)} | {number(m['teleoperation'])} | "
                     f"{given(thesis.teaching)} | {number(m['teaching'])} | {row['participants']} | "
                     f"{number(m['wilcoxon_w'])}, {pvalue(m['wilcoxon_p'])} | {number(m['t'], 2)}, {pvalue(m['t_p'])} |")
    return lines


def table_5(protocols: list[Protocol]) -> list[ParameterTable]:
    """Chapter 5's learning parameters as our protocols set them: COACH's on the writing arms
    (Algorithm 5.1 fixes e and β as constants, and gives neither)."""
    def learner_of(learner: str) -> str | None:
        return learner if learner in ("coach", "pi2") else None

    note = ("The settings of COACH and PI², for the first condition of each on each task. Algorithm 5.1 sets e and β "
            "as constants without giving them; ours are the platform's (e = 0.05 symbol units, β = 0.3 as in chapter "
            "4; the README says more). The thesis gives none of PI²'s (ours: h = 1/λ = 10, Theodorou's and dmpbbo's; "
            "the decay 0.9, dmpbbo's; σ_0 half the forcing term's range). The imitation learner has no settings: its "
            "ridge is the ProMP's.")
    return [ParameterTable("Section 5.5: learning parameters", parameter_rows(protocols, learner_of,
                                                                              lambda p, learner: THESIS_RULES.get(learner, {})),
                           note)]


class ThesisErrors(NamedTuple):
    """One row of the thesis's Tables 5.1 and 5.2: a symbol's errors (× 10⁻²) and reductions."""

    demos: float  # the policy of the first five demonstrations
    coach: float  # after five episodes of COACH
    coach_reduction: float
    more: float  # after five more demonstrations
    more_reduction: float


#: Tables 5.1 (the simulated 3-DoF arm) and 5.2 (the real UR5), by symbol, and their averages (5.5.1).
THESIS_TABLES_5 = {
    "5.1": {"a": ThesisErrors(1.322, 0.115, 0.9127, 0.638, 0.5175), "c": ThesisErrors(0.709, 0.085, 0.8805, 0.338, 0.5229),
            "l": ThesisErrors(0.125, 0.033, 0.7350, 0.041, 0.6693), "m": ThesisErrors(0.878, 0.088, 0.8993, 0.458, 0.4785),
            "p": ThesisErrors(0.182, 0.089, 0.5105, 0.187, -0.0241), "s": ThesisErrors(0.432, 0.064, 0.8517, 0.300, 0.3048)},
    "5.2": {"a": ThesisErrors(1.483, 0.158, 0.8935, 1.151, 0.2245), "c": ThesisErrors(0.842, 0.115, 0.8634, 0.401, 0.5238),
            "l": ThesisErrors(0.284, 0.096, 0.6620, 0.182, 0.3662), "m": ThesisErrors(1.287, 0.127, 0.9013, 0.967, 0.2486),
            "p": ThesisErrors(0.174, 0.109, 0.3736, 0.159, 0.0862), "s": ThesisErrors(1.206, 0.216, 0.8209, 0.796, 0.3400)},
}
#: Each table's averages: COACH's reduction after five episodes, five more demonstrations', and
#: COACH's after its first episode ("decreased 73%", "53.8%").
THESIS_AVERAGES_5 = {"5.1": (0.7983, 0.40, 0.73), "5.2": (0.844, 0.307, 0.538)}


def errors_row(section: dict) -> dict | None:
    """Our side of a row: the mean over participants of the demonstrations' policy's error (the
    more-demonstrations condition's first stroke), COACH's at its fifth stroke and at its first,
    and the ten demonstrations' (that condition's sixth), each minus the return; the reductions
    against the first. None where the runs are shorter (the quick scale's)."""
    curves = section["results"]["mean_curves"] if section["results"] else None
    if not curves or len(curves.get("demos", ())) < 6 or len(curves.get("coach", ())) < 5:
        return None
    demos, coach, first, more = -curves["demos"][0], -curves["coach"][4], -curves["coach"][0], -curves["demos"][5]
    return {"demos": demos, "coach": coach, "coach_reduction": 1 - coach / demos, "more": more,
            "more_reduction": 1 - more / demos, "first_reduction": 1 - first / demos}


def tables_5_1_5_2(sections: list[dict]) -> list[dict]:
    """Tables 5.1 and 5.2 beside ours: per symbol and table, the thesis's errors and reductions and,
    where the chapter has the symbol's study recorded, ours (:func:`errors_row`); then each
    table's averages of the reductions."""
    recorded = {s["name"]: s for s in sections if not s["missing"]}
    rows = []
    for table, symbols in THESIS_TABLES_5.items():
        measured = []
        for symbol, thesis in symbols.items():
            section = recorded.get(letters_study(table, symbol))
            ours = None if section is None else errors_row(section)
            measured.append(ours)
            absent = "not run" if section is None else f"too few episodes at --scale {section['scale']}"
            rows.append({"table": table, "symbol": symbol, "thesis": thesis, "measured": ours, "absent": absent,
                         "participants": None if ours is None else who(section["results"]["participants"], section)})
        given_rows = [m for m in measured if m is not None]
        average = None if not given_rows else {key: sum(m[key] for m in given_rows) / len(given_rows)
                                               for key in ("coach_reduction", "more_reduction", "first_reduction")}
        rows.append({"table": table, "symbol": "average", "thesis": THESIS_AVERAGES_5[table], "measured": average,
                     "absent": "no symbol measured", "participants": f"{len(given_rows)} of {len(symbols)} symbols"})
    return rows


def tables_5_markdown(rows: list[dict]) -> list[str]:
    """Tables 5.1 and 5.2 beside ours (:func:`tables_5_1_5_2`), as the chapter page shows them."""
    lines = ["", "| Tables 5.1, 5.2: symbol | COACH: error decreased, thesis | ours | more demonstrations: decreased, "
             "thesis | ours | COACH, first episode: thesis | ours | participants |", "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        thesis, m = row["thesis"], row["measured"]
        theirs = thesis if row["symbol"] == "average" else (thesis.coach_reduction, thesis.more_reduction, None)
        keys = ("coach_reduction", "more_reduction", "first_reduction")
        ours = (row["absent"],) * 3 if m is None else tuple(shown(m[key], True) for key in keys)
        first = "" if theirs[2] is None else shown(theirs[2], True)
        lines.append(f"| {row['table']}, {row['symbol']} | {shown(theirs[0], True)} | {ours[0]} | "
                     f"{shown(theirs[1], True)} | {ours[1]} | {first} | {ours[2]} | {row['participants'] or ''} |")
    return lines


#: Figure 5.21: the interactive methods from scratch with the small cup, beside the big cup's (Figure 5.20).
CUPS = Overlay("5.21", "ball in a cup from scratch, the big cup and the small cup", tuple(
    (study, condition, f"{label}, {cup} cup")
    for study, cup in (("ch5-fig5-20-ball-in-cup-scratch", "big"), ("ch5-fig5-21-ball-in-cup-small", "small"))
    for condition, label in (("coach", "COACH"), ("guided", "interactive PI²"))),
    "The thesis sets the means of its users' learning curves with the small cup beside those with the big cup "
    "(Figure 5.20's): with the small cup the cost fell faster, and the users stayed engaged about 5 roll-outs "
    "longer. Here both are the simulated teacher's, who is satisfied only once the ball comes down within the "
    "cup's opening (a smaller opening with the small cup); the cost (5.8)-(5.9) is the same for both cups.")

#: The human-like teachers and operators, calibrated on 3.5a, predicting 3.4a, 3.5b, 3.5c and 3.11.
HUMAN_LIKE = Companion("human-like teachers and operators (calibrated on 3.5a only)", {
    name: f"ch3-human-like-fig{figure.replace('.', '-')}" for figure, name in EXPERIMENTS[3]
    if figure in ("3.4a", "3.5a", "3.5b", "3.5c", "3.11")}, calibrated_on="ch3-fig3-5a-cartpole-keyboard")
CHAPTER_3 = Chapter(3, "COACH against TAMER, ACTAMER, SARSA(λ) and teleoperation", EXPERIMENTS[3], table_3_1,
                    companion=HUMAN_LIKE)
CHAPTER_4 = Chapter(4, "COACH with policy search: the hybrids SeqCOACH+PS and SimuCOACH+PS", EXPERIMENTS[4],
                    table_4_4, table_4_2, "table-4-2.html.j2", table_4_2_markdown)
CHAPTER_5 = Chapter(5, "COACH for movement primitives: writing symbols, PI² on the via-point movements, and ball in a cup",
                    EXPERIMENTS[5], table_5, tables_5_1_5_2, "tables-5-1-5-2.html.j2", tables_5_markdown, (CUPS,))
#: The chapters that exist, by number.
CHAPTERS = {3: CHAPTER_3, 4: CHAPTER_4, 5: CHAPTER_5}


@dataclasses.dataclass(frozen=True)
class ChapterPage:
    """A written chapter page and what it shows: per experiment, its study and results."""

    chapter: Chapter
    page: Path
    sections: list[dict]
    comparison: list[dict] | None = None  # the rows of Chapter.comparison, if the chapter has one

    @property
    def counts(self) -> dict[str, int]:
        """The claims summary of the chapter: how many claims of each class."""
        return summary_counts([c for s in self.sections if s.get("results") for c in s["results"]["claims"]])


def simulated_seconds(study: Study) -> float | None:
    """The wall time of the simulations that recorded the study, summed over its resumes; None
    unless the log accounts for every recorded episode (a file begun before the log, or by live
    sessions)."""
    log = study.simulations
    return float(log["seconds"].sum()) if int(log["episodes"].sum()) == len(study.episodes) > 0 else None


def heading(figure: str) -> str:
    """What the page calls an experiment: ``Figure 4.3``; ``Table 4.2, Cart-Pole`` for ``T4.2, Cart-Pole``."""
    return f"Table {figure[1:]}" if figure.startswith("T") else f"Figure {figure}"


def add_companions(chapter: Chapter, sections: list[dict], studies: dict[str, tuple[Path, Study]],
                   out_dir: Path) -> None:
    """Give each section whose companion study is there its claims judged on the companion, and
    write the companion's own report beside the figure's."""
    companion = chapter.companion
    if companion is None:
        return
    for section in sections:
        name = companion.studies.get(section["name"])
        if section["missing"] or not section["results"] or name not in studies:
            continue
        path, study = studies[name]
        write_report(path, out_dir / name, chapter=f"../{chapter.page}")
        judged = companion_claims(studies[section["name"]][1], study, section["name"] == companion.calibrated_on)
        section["companion"] = list(zip(section["results"]["claims"], judged))
        section["companion_report"] = f"{name}/report.html"
        section["companion_meta"] = study.meta


def build_chapter(chapter: Chapter, study_files: list[Path], out_dir: Path) -> ChapterPage:
    """Write the chapter's page in ``out_dir``, each study's report in ``out_dir/<study>``."""
    studies: dict[str, tuple[Path, Study]] = {}
    for path in study_files:
        study = load_study(path)
        studies[study.protocol.study.name] = (path, study)
    sections = []
    for figure, name in chapter.experiments:
        if name not in studies:
            sections.append({"figure": figure, "heading": heading(figure), "name": name, "missing": True})
            continue
        path, study = studies[name]
        report = write_report(path, out_dir / name, chapter=f"../{chapter.page}")
        sections.append({"figure": figure, "heading": heading(figure), "name": name, "missing": False,
                         "protocol": study.protocol, "report": f"{name}/report.html", "figures": f"{name}/",
                         "recorded": len(study.episodes),
                         "planned": study.planned, "scale": study.meta["scale"], "results": report.results,
                         "labels": study.labels, "study_meta": study.meta, "live": study.live,
                         "size": path.stat().st_size, "seconds": simulated_seconds(study)})
    add_companions(chapter, sections, studies, out_dir)
    figures_run = {name for _, name in chapter.experiments}
    protocols = [study.protocol for name, (_, study) in studies.items() if name in figures_run]
    provenance = page_provenance([study.meta for _, study in studies.values()])
    counts = summary_counts([c for s in sections if s.get("results") for c in s["results"]["claims"]])
    comparison = chapter.comparison(sections) if chapter.comparison else None
    loaded = {name: study for name, (_, study) in studies.items()}
    overlays = [overlay_figure(overlay, loaded, out_dir) for overlay in chapter.overlays]
    html = TEMPLATES.get_template("chapter.html.j2").render(
        chapter=chapter, sections=sections, tables=chapter.tables(protocols), comparison=comparison, counts=counts,
        provenance=provenance, overlays=overlays)
    return ChapterPage(chapter, write_page(out_dir, chapter.page, html), sections, comparison)
