"""``study calibrate``: the estimators against hand-computed values and the teacher's own draws,
the live steps rebuilt by replay against the scripted teacher that made them, the refusals, the
files, and parameter recovery of three simulated teachers recorded through live sessions."""

import hashlib
import re
import tomllib

import numpy as np
import pytest

from study.calibration import estimators as est
from study.calibration import recovery
from study.calibration.files import MARKER
from study.calibration.fit import concatenate
from study.calibration.sessions import corrective_episodes
from study.cli import main
from study.credit import delay_steps
from study.participants.teachers import CorrectiveTeacher, TeacherModel
from study.protocol.files import parse
from study.store import Store
from tasks import control_period
from tasks.base import internal_model

# The recovery test's size: 3 sets × 8 episodes of at most 1,000 steps (about 400-1,100
# corrections per set), 20 bootstrap replicates.
EPISODES, MAX_STEPS = 8, 1000


def test_the_press_likelihood_is_the_hand_computed_one():
    # Two presses, three delays. Press 1 agrees with d = 0 and contradicts d = 1 (d = 2 is before
    # its episode); press 2 contradicts d = 0 and agrees with d = 1 and d = 2.
    signs = est.Signs(np.array([[1.0, 0, 0], [0, 1, 1]]), np.array([[0.0, 1, 0], [1, 0, 0]]))
    # Each is divided by the mass of the delays that could have given it.
    pmf, eta = np.array([0.5, 0.3, 0.2]), 0.1
    first = (0.5 * 0.9 + 0.3 * 0.1) / 0.8
    second = 0.5 * 0.1 + 0.3 * 0.9 + 0.2 * 0.9
    assert est.press_log_likelihood(signs, pmf, eta, np.ones(2)) == pytest.approx(np.log(first) + np.log(second))


def test_the_delay_mass_per_step_is_the_simulated_teachers_draw():
    # The teacher draws d = floor(x / T), x log-normal (study.credit.delay_steps).
    period, spec = 1 / 30, "lognormal(median=0.3, sigma=0.25)"
    drawn = delay_steps(spec, period, np.random.default_rng(0).random(200_000))
    pmf = est.delay_pmf(0.3, 0.25, period, 40)
    assert np.abs(np.bincount(drawn, minlength=40)[:40] / len(drawn) - pmf).max() < 0.005


def synthetic_presses(rng, episodes=200, length=60, period=1 / 30, median=0.45, sigma=0.35, eta=0.15):
    """Presses drawn from the teacher's model itself, in short episodes: every 4th step, about
    the pair d steps back (d from the log-normal, never before the episode's start), flipped with
    probability η; the judgement changes sign every 9 steps."""
    n = episodes * length
    g = np.where((np.arange(n) // 9) % 2 == 0, 1, -1)[:, None].astype(np.int8)
    step = np.tile(np.arange(length), episodes)
    signal = np.zeros((n, 1))
    pmf = est.delay_pmf(median, sigma, period, 46)
    for i in np.flatnonzero(step % 4 == 3):
        d = rng.choice(46, p=pmf)
        if d <= step[i]:
            signal[i, 0] = g[i - d, 0] * (-1 if rng.random() < eta else 1)
    steps = est.Steps(np.zeros((n, 1)), np.zeros((n, 1)), signal, np.repeat(np.arange(episodes), length), step,
                      np.zeros(episodes, dtype=int))
    return est.signs(steps, g, 46)


def test_the_delay_fit_recovers_a_delay_longer_than_the_early_presses_reach():
    # About 2,400 presses, a third of them within the delay's reach of their episode's start.
    # Tolerances: three SDs across 10 seeds (0.011 s for the median, 0.028 for sigma).
    signs = synthetic_presses(np.random.default_rng(11))
    fit = est.fit_delay(signs, 1 / 30, np.ones(len(signs.agree)))
    assert abs(fit.median_s - 0.45) <= 0.035 and abs(fit.sigma - 0.35) <= 0.085


def test_the_refractory_window_and_gaps():
    signal = np.zeros((12, 1))
    signal[[1, 4, 5, 10]] = 1
    steps = est.Steps(np.zeros((12, 1)), np.zeros((12, 1)), signal, np.repeat([0, 1], 6),
                      np.concatenate([np.arange(6)] * 2), np.array([0, 1]))
    gaps, episode = est.press_gaps(steps)
    assert gaps.tolist() == [3, 1] and episode.tolist() == [0, 0]  # 5 -> 10 crosses episodes
    # A press closes its channel for the next 2 steps (a gap of 3 is allowed), within its episode.
    open_ = est.eligible(steps, 3)[:, 0]
    assert np.flatnonzero(~open_).tolist() == [2, 3, 5, 11]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The three recovery sets' live sessions, at the test's size."""
    return recovery.record(tmp_path_factory.mktemp("recovery"), EPISODES, MAX_STEPS)


def test_replayed_steps_are_those_the_scripted_teacher_corrected(recorded):
    # A corrective teacher fed the replayed steps, with the scripted one's generator, gives the
    # corrections the keys gave, step for step.
    store = Store.open(recorded)
    protocol = parse(store.meta()["protocol_text"], "recovery")
    episodes = corrective_episodes(store, protocol, "sub-02")
    store.close()
    task = protocol.task.make()
    model = recovery.teacher(recovery.SETS["sub-02"])
    teacher = CorrectiveTeacher(model, task.oracle, task.obs_dim, task.action_dim, 1, control_period(task),
                                task.max_steps, forward=internal_model(task))
    rng = np.random.default_rng(np.random.SeedSequence(recovery.SEED, spawn_key=(1,)))
    assert len(episodes) == EPISODES
    for episode in episodes:
        teacher.start_episode(0, rng, episode.episode)
        given = np.array([teacher.feedback(o[None], a[None])[0] for o, a in zip(episode.obs, episode.action)])
        assert np.array_equal(given, episode.signal)
    assert concatenate(episodes).presses[0].size > 100


# Tolerances: three standard deviations of each estimate across 10 other seeds at this size,
# per set, plus a time's resolution (one control period, 1/30 s). Measured with
# `python benchmarks/recovery.py --sampling 10 --episodes 8`; every mean bias there is within
# one SD. Set sub-02's delay median and horizon vary most (0.13 and 0.15 s): they trade off,
# and their difference, the lead, varies by 0.027 s. The refractory time came out the same for
# every seed, so its tolerance is its resolution alone.
NAMES = ("feedback_probability", "feedback_decay", "mistake_probability", "delay_median_s", "delay_sigma",
         "min_interval_s", "anticipation_s", "lead_s")
SAMPLING_SD = {
    "sub-01": dict(zip(NAMES, (0.0224, 0.0165, 0.0085, 0.0153, 0.0568, 0.0, 0.0225, 0.0122))),
    "sub-02": dict(zip(NAMES, (0.0181, 0.0157, 0.0272, 0.1329, 0.1328, 0.0, 0.1517, 0.0272))),
    "sub-03": dict(zip(NAMES, (0.0137, 0.0063, 0.0041, 0.0052, 0.0259, 0.0, 0.0, 0.0052))),
}
PERIOD = 1 / 30  # Mountain Car's control period
DELAY = re.compile(r"lognormal\(median=([0-9.e-]+), sigma=([0-9.e-]+)\)")


def test_calibration_recovers_three_simulated_teachers(recorded, tmp_path):
    before = hashlib.sha256(recorded.read_bytes()).hexdigest()
    out = tmp_path / "profiles"
    assert main(["calibrate", str(recorded), "--out", str(out), "--bootstrap", "20"]) == 0
    assert hashlib.sha256(recorded.read_bytes()).hexdigest() == before  # the study file is only read
    for participant, true in recovery.SETS.items():
        text = (out / f"{participant}.toml").read_text()
        assert text.startswith(MARKER)
        profile = tomllib.loads(text)
        model = TeacherModel(**profile["teacher"])  # a protocol's [participants.teacher], as it is
        median, sigma = map(float, DELAY.fullmatch(model.delay).groups())
        fitted = {"feedback_probability": model.feedback_probability, "feedback_decay": model.feedback_decay,
                  "mistake_probability": model.mistake_probability, "delay_median_s": median, "delay_sigma": sigma,
                  "min_interval_s": model.min_interval_s, "anticipation_s": model.anticipation_s}
        assert set(profile["intervals"]) == set(fitted)
        for name, value in fitted.items():
            low, high = profile["intervals"][name]
            assert low <= value + 1e-6 and value - 1e-6 <= high
        fitted["lead_s"] = profile["fit"]["lead_s"]
        true = true | {"lead_s": true["delay_median_s"] - true["anticipation_s"]}
        for name, value in fitted.items():
            tolerance = 3 * SAMPLING_SD[participant][name] + (PERIOD if name.endswith("_s") else 0.0)
            assert abs(value - true[name]) <= tolerance, (participant, name, value, true[name])
    population = tomllib.loads((out / "population.toml").read_text())
    assert population["population"]["participants"] == list(recovery.SETS)
    assert set(population["parameters"]) == set(recovery.SETS["sub-01"])
    families = {spec["distribution"] for spec in population["parameters"].values()}
    assert families <= {"beta", "lognormal", "normal", "fixed"}
    assert (out / "calibration.html").read_text().startswith("<!-- made by")
    # Our own files are replaced; with one participant, the population is fixed at their estimates.
    assert main(["calibrate", str(recorded), "--out", str(out), "--bootstrap", "20", "--participant", "sub-01"]) == 0
    lone = tomllib.loads((out / "population.toml").read_text())["parameters"]
    assert {spec["distribution"] for spec in lone.values()} == {"fixed"}


def test_calibrate_refuses_what_it_cannot_fit(recorded, tmp_path, capsys):
    def refused(*argv) -> str:
        capsys.readouterr()
        assert main(["calibrate", *map(str, argv)]) == 1
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1
        return err

    text = tmp_path / "notes.txt"
    text.write_text("not a database")
    assert "not a study file" in refused(text)
    assert "has no session of sub-09" in refused(recorded, "--participant", "sub-09", "--out", tmp_path / "p")
    foreign = tmp_path / "taken"
    foreign.mkdir()
    (foreign / "population.toml").write_text("[population]\n")
    assert "was not made by `study calibrate`" in refused(recorded, "--out", foreign, "--bootstrap", "20")
    assert (foreign / "population.toml").read_text() == "[population]\n"

    empty = tmp_path / "empty.sqlite"
    store = Store.open(recorded)
    Store.create(empty, {k: v for k, v in store.meta().items() if k != "schema_version"}).close()
    store.close()
    assert "holds no live session" in refused(empty)

    short = recovery.record(tmp_path / "short", 1, 60)
    err = refused(short, "--participant", "sub-01")
    assert "in 1 episode of corrective conditions; a fit needs at least 50 corrections and 3 episodes" in err
