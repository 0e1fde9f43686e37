"""Build a study's report from the study file alone: one HTML page, its figures beside it (SVG,
PNG and the CSV of their data, in ``figures/``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd

from reports import figures, stats
from reports.claims import METRICS, Measured, evaluate, summary_counts
from reports.format import setting
from reports.mixed import MixedModel, fit_learning_curves
from reports.pages import TEMPLATES, page_provenance, write_page_with_files
from reports.paired import teleoperation_vs_teaching
from reports.people import participant_tables, spread
from study.approximators import OnPhase, RBFGrid, TakagiSugeno, TimeBasis, task_features
from study.protocol.files import parse
from study.protocol.plan import AUTONOMOUS
from study.protocol.scale import scaled
from study.protocol.schema import ConditionBase, Protocol
from study.running.assembly import condition_features
from study.running.teacher_policy import LinearPolicy, best_run
from study.store import Store
from tasks.via_point.kinematics import joint_positions

ROWS_HIDDEN = {"protocol_text", "protocol_files"}
CONVERGED = 0.5  # a final gain over the baseline below this fraction of the best one is flagged
FIGURES = "figures"  # the folder of a page's figures, beside it
SIMULATED = " (simulated)"  # marks what a simulated participant did


def parameter_rows(protocol: Protocol) -> list[dict]:
    """The parameters of every condition, like the thesis's Table 3.1."""
    return [{"condition": c.label, "learner": c.learner, "interface": c.interface, "params": settings(c.params),
             "credit": c.credit_delay(), "participant": participant_model(c)} for c in protocol.conditions]


def participant_model(condition: ConditionBase) -> str:
    if condition.autonomous:
        return "none (autonomous)"
    model = getattr(condition, "teacher", None) or getattr(condition, "operator", None)
    if model is None:
        return "none"
    drawn = getattr(model, "population", None) or getattr(model, "profile", None)
    # a drawn model's fields are each participant's (listed below the table), not these defaults
    return f"each participant's own, from {drawn} (below)" if drawn else settings(model)


def settings(params: object) -> str:
    """``name = value`` for every field of a parameters dataclass."""
    return "; ".join(f"{f.name} = {setting(getattr(params, f.name))}" for f in dataclasses.fields(params))


def task_rows(protocol: Protocol) -> list[tuple[str, str]]:
    task = protocol.task.make()
    rows = [("task", task.name), ("control period", f"{task.dt:g} s simulated, shown at {task.speed:g}×"),
            ("episode limit", f"{task.max_steps} steps")]
    if protocol.features is not None:
        features = RBFGrid(tuple(protocol.features.centres))
    elif task.defaults.features is not None:
        features = task_features(task)
    else:
        return rows
    if isinstance(features, OnPhase):
        basis = ("a ProMP basis of the phase: normalised Gaussians centred evenly on [0, 1]"
                 if isinstance(features.basis, TimeBasis) else
                 "a DMP basis of the phase: normalised Gaussians at the phases of evenly spaced times, times the phase")
        return rows + [("features", f"{basis}, {features.n_features} functions")]
    shape = " × ".join(str(len(c)) for c in features.centres)
    ranges = "; ".join(f"[{min(c):g}, {max(c):g}]" for c in features.centres)
    kind = "Takagi-Sugeno rule base, sets" if isinstance(features, TakagiSugeno) else "Gaussian RBF grid"
    return rows + [("features", f"{kind} {shape}, {features.n_features} features; centres {ranges}")]


@dataclasses.dataclass(frozen=True)
class Study:
    """Everything a report reads from one study file."""

    protocol: Protocol  # at the scale the study ran
    written: Protocol  # as its file has it
    meta: dict
    episodes: pd.DataFrame
    planned: int
    metrics: pd.DataFrame
    simulations: pd.DataFrame  # the log of the simulations that wrote it (Store.simulations)
    people: pd.DataFrame  # the simulated participants' own models, where drawn (Store.parameters)
    strokes: dict[str, list[np.ndarray]] = dataclasses.field(default_factory=dict)  # a writing task's (first_strokes)
    policies: dict[str, np.ndarray] | None = None  # a via-point arm's learned policies (final_policies)

    @property
    def live(self) -> bool:
        """Its participants are people (a study of live sessions)."""
        return self.meta.get("study_kind") == "live"

    def measured(self) -> Measured:
        """What the thesis's claims are checked against (:class:`reports.claims.Measured`)."""
        a, task = self.protocol.analysis, self.protocol.task.make()
        shortened = task.max_steps < self.written.task.make().max_steps
        return Measured(self.recorded(), a.final_window, a.criterion, a.baseline, self.metrics,
                        getattr(task, "finished_measure", None), self.meta["scale"] == "quick", shortened, self.live,
                        self.protocol.study.seed)

    @property
    def labels(self) -> dict[str, str]:
        """Condition labels; in a simulated study, teleoperation is marked as the simulated operator's
        (once: a protocol's label may say so itself)."""
        def marked(c: ConditionBase) -> bool:
            return not self.live and c.kind.signal == "operation" and not c.label.endswith(SIMULATED)

        return {c.id: c.label + (SIMULATED if marked(c) else "") for c in self.protocol.conditions}

    def recorded(self) -> pd.DataFrame:
        """The analysed stage's episodes, numbered from 1, with the analysed value as the return."""
        a = self.protocol.analysis
        recorded = self.episodes[self.episodes["stage"] == a.stage].assign(episode=lambda d: d["episode"] + 1)
        if a.value == "reward_per_step":
            recorded = recorded.assign(episode_return=recorded["episode_return"] / recorded["length"])
        return recorded


def load_study(study_file: str | Path) -> Study:
    store = Store.open(study_file)
    try:
        meta, episodes, planned, metrics = store.meta(), store.episodes(), store.episodes_planned(), store.metrics()
        simulations, people = store.simulations(), store.parameters()
        written = parse(meta["protocol_text"], meta["protocol_path"], METRICS)
        task = written.task.make()
        strokes = first_strokes(store, episodes) if hasattr(task, "symbol") else {}
        policies = final_policies(store, episodes) if hasattr(task, "joints") else None
    finally:
        store.close()
    return Study(scaled(written, meta["scale"]), written, meta, episodes, planned, metrics, simulations, people,
                 strokes, policies)


#: Where a policy search's snapshot holds its mean θ: alone, or as the search PI² guided by COACH runs.
MEAN_KEYS = ("learner.mean", "learner.search.mean")


def final_policies(store: Store, episodes: pd.DataFrame) -> dict[str, np.ndarray]:
    """The policies a via-point arm's runs learned, for Figure 5.14 b): per condition whose
    learner is a policy search, the mean θ of its first run's last snapshot in the study file."""
    ids, policies = store.run_ids(), {}
    for condition, rows in episodes.groupby("condition", sort=False):
        state = store.last_snapshot(ids[tuple(json.loads(rows["spawn_key"].iloc[0]))])[0]
        theta = next((state[k] for k in MEAN_KEYS if k in state), None)
        if theta is not None:
            policies[condition] = theta
    return policies


def arm_movements(study: Study) -> list[tuple[str, np.ndarray]]:
    """Figure 5.14's two movements of a via-point arm, each its joint positions (T + 1, D + 1, 2):
    a) the initial policy, no forcing (w = 0: straight to the goal); b) the final policy of the
    first run of the first condition with a teacher (else of the first with a recorded policy), or
    the task's reference movement when the study recorded none (the label says which)."""
    protocol, task = study.protocol, study.protocol.task.make()
    still = ("a) the initial policy, no forcing", lambda obs: np.zeros((len(obs), task.action_dim)))
    taught_first = sorted(protocol.conditions, key=lambda c: c.kind.signal is None)
    chosen = next((c for c in taught_first if c.id in (study.policies or {})), None)
    if chosen is None:
        learned = ("b) the reference movement (no learned policy recorded)", task.oracle)
    else:
        policy = LinearPolicy(study.policies[chosen.id], condition_features(protocol, chosen, task), task.action_dim)
        learned = (f"b) {study.labels[chosen.id]}: its first run's final policy", policy)
    return [(label, joint_positions(movement(task, policy, protocol.study.seed))) for label, policy in (still, learned)]


def movement(task, policy, seed: int) -> np.ndarray:
    """The joint angles (T + 1, D) of one movement of a via-point arm under ``policy``, observations
    (1, n) to actions (1, D); the arms start where they always do, drawing nothing from the generator."""
    state = task.initial_state(np.random.default_rng(seed), 1)
    joints = [task.joints(state)[0]]
    for _ in range(task.max_steps):
        state = task.step(state, policy(task.observe(state)))
        joints.append(task.joints(state)[0])
    return np.array(joints)


def first_strokes(store: Store, episodes: pd.DataFrame) -> dict[str, list[np.ndarray]]:
    """A writing task's paths, as its figures show them: the first participant's demonstrations
    (the same in every condition) and, per condition, its teaching strokes, each episode's points
    (its trace's actions: the demonstrated points, or the policy's), in order; episodes without a
    whole trace (a ``trace_stride`` other than 1) are left out."""
    mine = episodes[(episodes["participant"] == episodes["participant"].iloc[0]) & (episodes["run"] == 0)]
    demonstrated = mine[mine["stage"] == "demonstration"]
    first = demonstrated[demonstrated["condition"] == demonstrated["condition"].iloc[0]] if len(demonstrated) else []
    shown = [("demonstration", first)] if len(first) else []
    shown += list(mine[mine["stage"] == "teaching"].groupby("condition", sort=False))
    ids, strokes = store.run_ids(), {}
    for key, rows in shown:
        for row in rows.sort_values("episode").itertuples():
            trace = store.trace(ids[tuple(json.loads(row.spawn_key))], row.episode)
            if len(trace.get("action", ())) == row.length:
                strokes.setdefault(key, []).append(trace["action"].astype(float))
    return strokes


@dataclasses.dataclass(frozen=True)
class Report:
    """A written report: its page, the study, and what the page shows (:func:`results`)."""

    page: Path
    study: Study
    results: dict | None


def build_report(study_file: str | Path, out_dir: str | Path | None = None) -> Path:
    """Write ``report.html`` and its figures for a study file; returns the page's path."""
    return write_report(study_file, out_dir).page


def write_report(study_file: str | Path, out_dir: str | Path | None = None, chapter: str | None = None) -> Report:
    """Write a study's report into ``out_dir`` (default: beside the study file); ``chapter`` is
    the relative link of the chapter page it belongs to, if any."""
    study = load_study(study_file)
    out = Path(out_dir) if out_dir else Path(study_file).with_name(f"{study.protocol.study.name}-report")
    shown = None

    def make(staging: Path) -> str:
        nonlocal shown
        shown = results(study, staging / FIGURES) if not study.recorded().empty else None
        return render(study, study_file, shown, chapter)

    return Report(write_page_with_files(out, "report.html", make), study, shown)


def render(study: Study, study_file: str | Path, shown: dict | None, chapter: str | None) -> str:
    protocol, meta = study.protocol, study.meta
    context = {"protocol": protocol, "meta": meta, "study_file": str(study_file), "labels": study.labels,
               "parameters": parameter_rows(protocol), "task_rows": task_rows(protocol),
               "people": participant_tables(study.people),
               "provenance": [(k, v) for k, v in sorted(meta.items()) if k not in ROWS_HIDDEN],
               "page_provenance": page_provenance([meta]), "chapter": chapter, "live": study.live,
               "recorded": len(study.episodes), "planned": study.planned, "results": shown}
    return TEMPLATES.get_template("report.html.j2").render(**context)


def value_label(protocol: Protocol) -> str:
    """What the curves' y-axis shows, with its unit."""
    if protocol.analysis.value == "reward_per_step":
        return "average reward per step"
    return protocol.task.make().return_label


def results(study: Study, folder: Path) -> dict:
    """The figures (written into ``folder``) and tables computed from the analysis stage's episodes."""
    protocol, recorded, labels = study.protocol, study.recorded(), study.labels
    a, seed, title, scale = protocol.analysis, protocol.study.seed, protocol.study.title, study.meta["scale"]
    order = [c for c in labels if c in set(recorded["condition"])]
    recorded = recorded.assign(condition=pd.Categorical(recorded["condition"], order)).sort_values("condition")
    curves = stats.learning_curves(recorded, seed=seed)
    per_run = stats.episodes_to_criterion(recorded, a.criterion, a.final_window, a.baseline)
    reference = a.reference if a.reference in order else None
    summary = stats.criterion_summary(recorded, a.criterion, a.final_window, reference, a.baseline, seed=seed)
    corrections = recorded.groupby("condition", observed=True)["corrections"].mean()
    summary["corrections"] = summary["condition"].map(corrections)
    # The criterion is relative to each condition's own final return, which says little about a
    # condition that never learned; such rows are flagged.
    gain = summary["final"] - a.baseline
    summary["converged"] = gain >= CONVERGED * gain.max()
    measured = study.measured()
    claims = [evaluate(c, measured) for c in a.claims]
    plots = [figures.learning_curves(curves, labels, value_label(protocol), title, scale, teacher_levels(study),
                                     advice_ends(protocol)),
             figures.criterion(per_run, summary, labels, a.criterion, scale)]
    if reference is not None and a.scale is not None and len(order) > 1:
        diff = stats.relative_difference(curves, reference, a.scale)
        plots.append(figures.relative_difference(diff, labels, reference, a.scale, title, scale))
    plots += evaluation_figures(study, title, scale)
    if study.strokes:
        plots.append(figures.strokes(study.strokes, protocol.task.make().reference, labels, title, scale))
    if study.policies is not None:
        plots.append(figures.stroboscope(arm_movements(study), protocol.task.make().via_point, title, scale))
    if not spread(study.people).empty:
        plots.append(figures.participant_spread(spread(study.people), scale))
    saved = {plot.name: figures.save(plot, folder, f"{FIGURES}/") for plot in plots}
    return {"summary": summary.to_dict("records"), "reference": reference, "claims": claims,
            "claims_counts": summary_counts(claims), "figures": saved,
            "mixed": mixed_model(study, recorded), "paired": paired_table(study, recorded),
            "mean_curves": {c: run.mean(axis=0).tolist() for c, run in measured.runs.items()},
            "participants": recorded.loc[recorded["participant"] != AUTONOMOUS, "participant"].nunique()}


def teacher_levels(study: Study) -> dict[str, float]:
    """The level of each learned policy a simulated teacher follows (``teacher.policy``, P_pt), by
    the condition that learned it: the final value, in the curves' value, of the run P_pt is taken
    from, chosen by the rule the teacher's is (:func:`study.running.teacher_policy.best_run`)."""
    sources = {c.teacher.policy for c in study.protocol.conditions if getattr(c, "teacher", None) and c.teacher.policy}
    recorded, window = study.recorded(), study.protocol.analysis.final_window
    levels = {}
    for source in sorted(sources & set(study.episodes["condition"])):
        run, _ = best_run(study.episodes, source, window)
        chosen = recorded[(recorded["condition"] == source) & (recorded["run"] == run)]
        levels[source] = float(chosen.sort_values("episode")["episode_return"].to_numpy()[-window:].mean())
    return levels


def advice_ends(protocol: Protocol) -> dict[str, int]:
    """SeqCOACH+PS's last advised episode (its ``advised_episodes``), by condition: where its
    policy search takes over."""
    return {c.id: c.advised_episodes for c in protocol.conditions
            if c.learner == "seq-coach-ps" and c.advised_episodes is not None}


def evaluation_figures(study: Study, title: str, scale: str) -> list[figures.Plot]:
    """Bar charts of each evaluation measure by scenario and condition (Figure 3.8)."""
    metrics = study.metrics
    if metrics is None or metrics.empty:
        return []
    task = study.protocol.task.make()
    bars = stats.scenario_summary(metrics, task.scenarios, task.finished_measure)
    return [figures.scenario_bars(bars, study.labels, task.metric_labels, task.finished_measure, title, scale)]


def paired_table(study: Study, recorded: pd.DataFrame) -> list[dict] | None:
    """Each teaching condition against teleoperation, participant by participant
    (:func:`reports.paired.teleoperation_vs_teaching`); None without both kinds of condition."""
    present = [c for c in study.protocol.conditions if not c.autonomous and c.id in set(recorded["condition"])]
    operated = [c.id for c in present if c.kind.signal == "operation"]
    teaching = [c.id for c in present if c.kind.signal != "operation"]
    if not operated or not teaching:
        return None
    table = teleoperation_vs_teaching(recorded, operated[0], teaching, study.protocol.analysis.final_window,
                                      study.protocol.study.seed)
    return table.to_dict("records")


def mixed_model(study: Study, recorded: pd.DataFrame) -> MixedModel | None:
    """The mixed model of the participant conditions' curves, against the analysis's reference
    (or the first participant condition); None for a study with one participant condition."""
    conditions = [c.id for c in study.protocol.conditions if not c.autonomous and c.id in set(recorded["condition"])]
    if len(conditions) < 2:
        return None
    reference = study.protocol.analysis.reference
    return fit_learning_curves(recorded, conditions, reference if reference in conditions else conditions[0],
                               study.labels)
