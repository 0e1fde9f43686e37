"""The via-point experiments: the planar arms' kinematics checked by hand and by finite
differences, their inverse kinematics, the costs (5.6) and (5.7) by hand, and the 1-DoF
movement against the spring's closed form, with PI² learning it in the roll-out loop."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from study.protocol.files import ProtocolFile, parse
from study.protocol.plan import build_plan
from study.running import simulate
from study.running.assembly import build_batch
from study.store import Store
from tasks.via_point.costs import arm_costs, one_dof_costs
from tasks.via_point.kinematics import (
    end_effector,
    goal_angles,
    inverse,
    jacobian,
    joint_positions,
)
from tasks.via_point.one_dof import ViaPoint1D

PROTOCOLS = Path(__file__).parents[1] / "protocols"


def test_the_forward_kinematics_by_hand():
    assert end_effector(np.zeros(4)) == pytest.approx([1, 0])  # straight along x, 1 long
    # two links of 0.5: the first up, the second turned back right
    positions = joint_positions(np.array([math.pi / 2, -math.pi / 2]))
    np.testing.assert_allclose(positions, [[0, 0], [0, 0.5], [0.5, 0.5]], atol=1e-15)


@pytest.mark.parametrize("dofs", [2, 10, 50])
def test_the_goal_is_a_half_polygon_with_the_end_effector_on_the_y_axis(dofs):
    tip = end_effector(goal_angles(dofs))
    assert tip[0] == pytest.approx(0, abs=1e-12)
    assert tip[1] == pytest.approx(1 / (dofs * math.sin(math.pi / (2 * dofs))))  # Σ sin((k - ½)π/D) / D


def test_the_jacobian_matches_finite_differences():
    angles = np.random.default_rng(0).uniform(-1, 1, (3, 10))
    step, j = 1e-7, jacobian(angles)
    for d in range(10):
        moved = angles.copy()
        moved[:, d] += step
        assert j[:, :, d] == pytest.approx((end_effector(moved) - end_effector(angles)) / step, abs=1e-6)


@pytest.mark.parametrize("dofs", [2, 10, 50])
def test_the_inverse_kinematics_reaches_the_via_point_near_the_start(dofs):
    start = goal_angles(dofs) / 2
    angles = inverse(np.array([0.5, 0.5]), start)
    assert end_effector(angles) == pytest.approx([0.5, 0.5], abs=1e-5)
    nearby = inverse(end_effector(start) + [0.01, 0.0], start)
    assert np.abs(nearby - start).max() < 0.1  # a small correction moves the joints a little


def test_the_inverse_kinematics_of_a_batch_is_each_arms():
    rng = np.random.default_rng(1)
    starts, targets = rng.uniform(0, 0.5, (4, 3)), rng.uniform(0.2, 0.6, (4, 2))
    batch = inverse(targets, starts)
    for b in range(4):
        assert np.array_equal(batch[b], inverse(targets[b], starts[b]))


def test_the_one_dof_cost_by_hand():
    y = np.linspace(0, 1, 51)  # 0.5 s at dt = 0.01: y = 0.6 at 300 ms
    costs = one_dof_costs(y, 0.01)
    assert costs[30] == pytest.approx(1e8 * (0.25 - 0.6) ** 2) and costs.sum() == costs[30]


def test_the_arm_cost_by_hand():
    effector = np.tile([0.5, 0.5], (51, 1))
    effector[30] = [0.6, 0.5]  # 0.1 off at 300 ms
    accelerations = np.zeros((51, 2))
    accelerations[10] = [1.0, 2.0]  # shoulder weighs 2, elbow 1: (2·1 + 1·4) / 3
    costs = arm_costs(effector, accelerations, 0.01)
    assert costs[10] == pytest.approx(2.0) and costs[30] == pytest.approx(1e8 * 0.01)
    assert costs.sum() == pytest.approx(2.0 + 1e6)


def test_the_one_dof_movement_without_forcing_is_the_critically_damped_spring():
    task = ViaPoint1D()
    state, positions = task.initial_state(None, 1), []
    for _ in range(task.max_steps):
        state = task.step(state, np.zeros((1, 1)))
        positions.append(state[0, 0])
    t = task.dt * np.arange(1, task.max_steps + 1)
    omega = 25.0  # √(αβ)/τ = 12.5 / 0.5, and the damping α/τ = 50 = 2ω
    # RK4 at ω·dt = 0.25: within 1e-4 of the closed form (measured 5e-5)
    np.testing.assert_allclose(positions, 1 - (1 + omega * t) * np.exp(-omega * t), atol=1e-4)


def test_the_one_dof_oracle_passes_the_via_point_and_the_reward_is_only_there():
    task = ViaPoint1D()
    state, rewards, positions = task.initial_state(None, 1), [], []
    for _ in range(task.max_steps):
        nxt = task.step(state, task.oracle(task.observe(state)))
        rewards.append(task.reward(state, None, nxt)[0])
        positions.append(nxt[0, 0])
        state = nxt
    assert positions[29] == pytest.approx(0.25, abs=1e-4) and positions[-1] == pytest.approx(1.0, abs=1e-3)
    assert [i for i, r in enumerate(rewards) if r != 0] == [29]  # the step that ends at 300 ms
    assert rewards[29] == pytest.approx(-1e8 * (0.25 - positions[29]) ** 2)


def test_pi2_learns_the_via_point_in_the_roll_out_loop_and_repeats_itself(tmp_path):
    text = (PROTOCOLS / "ch5-fig5-13-viapoint-1dof.toml").read_text().replace("runs = 20", "runs = 3") \
        .replace("episodes = 500", "episodes = 300")
    tables = []
    for out in ("a", "b"):
        store = Store.open(simulate(ProtocolFile(text, "p.toml"), tmp_path / out, progress=False))
        tables.append(store.episodes())
        store.close()
    pd.testing.assert_frame_equal(tables[0], tables[1])
    curve = tables[0].groupby("episode")["episode_return"].mean()
    # the cost falls by more than 99% in 300 roll-outs (measured: every one of 20 runs by more than 99.87%)
    assert curve.iloc[-10:].mean() > 1e-2 * curve.iloc[:10].mean()


def test_guided_pi2_keeps_the_weights_each_step_of_a_corrected_roll_out_acted_with():
    protocol = parse((PROTOCOLS / "ch5-fig5-13-viapoint-1dof.toml").read_text())
    jobs = [replace(j, episodes=1) for j in build_plan(protocol, 2) if j.condition == "guided"]
    batch = build_batch(protocol, jobs, list(range(len(jobs))))
    records = []
    batch.run(records.extend)
    batch.close()
    kept = batch.rollouts.steps[0]["params"][0]  # the first roll-out's [w]_t, shape (T, P)
    assert kept.shape == (50, 10) and np.array_equal(kept[0], np.zeros(10))  # it starts at θ_0 = 0
    assert records[0].corrections > 0 and len(np.unique(kept, axis=0)) > 1  # corrections changed w during it
    assert np.array_equal(batch.rollouts.params[0][0], batch.learner.coach.w[0].ravel())  # θ′, where it ended


@pytest.mark.parametrize("name", ["via-point-2dof", "via-point-10dof", "via-point-50dof"])
def test_an_arms_oracle_passes_the_via_point_and_ends_in_the_semicircle(name):
    from tasks import make_task

    task = make_task(name)
    state, total = task.initial_state(None, 1), 0.0
    for step in range(task.max_steps):
        nxt = task.step(state, task.oracle(task.observe(state)))
        total += task.reward(state, task.oracle(task.observe(state)), nxt)[0]
        state = nxt
        if step == 29:  # the step that ends at 300 ms
            assert end_effector(state[0, : task.dofs]) == pytest.approx([0.5, 0.5], abs=1e-3)
    assert end_effector(state[0, : task.dofs]) == pytest.approx(end_effector(goal_angles(task.dofs)), abs=1e-2)
    assert -total < 1e-2 * 2.6e7  # far below the movement without forcing (about 2.6·10⁷)


def test_an_arms_cost_is_57_by_hand():
    from tasks import make_task

    task = make_task("via-point-2dof")
    state = np.array([[0.1, 0.2, 0.0, 0.0, 29.0]])  # at rest, about to take the step that ends at 300 ms
    forcing = np.array([[10.0, -20.0]])
    nxt = task.step(state, forcing)
    accelerations = task.acceleration(state[:, :2], state[:, 2:4], forcing)[0]
    expected = (2 * accelerations[0] ** 2 + accelerations[1] ** 2) / 3 + 1e8 * (
        (end_effector(nxt[0, :2]) - [0.5, 0.5]) ** 2).sum()
    assert -task.reward(state, forcing, nxt)[0] == pytest.approx(expected)


def test_a_correction_of_the_end_effector_moves_the_joints_spring_equilibria_as_the_ik_says():
    """Algorithm 5.2's mapping by hand on the 2-DoF arm: at rest at a bent pose, held there by its
    forcing terms, a correction of +0.001 along x changes the forcing terms by αβ·(q̃ - q), q̃ the IK
    of the moved end effector; to first order that is αβ·J⁻¹·(0.001, 0); holding the new forcing
    terms, the arm settles with its end effector 0.001 further along x."""
    from tasks import make_task

    task = make_task("via-point-2dof")
    pose = np.array([[0.6, 1.2]])
    hold = -25.0 * 6.25 * (task.goal - pose)  # f = -αβ(g - q): the spring's equilibrium is the pose
    obs = task.observe(np.column_stack([pose, np.zeros((1, 2)), [[0.0]]]))
    change = task.action_error(obs, np.array([[0.001, 0.0]]))
    desired = inverse(end_effector(pose) + [0.001, 0.0], pose)
    np.testing.assert_allclose(change, 156.25 * (desired - pose), rtol=1e-12)
    np.testing.assert_allclose(change[0], 156.25 * np.linalg.solve(jacobian(pose)[0], [0.001, 0.0]), rtol=5e-3)
    state = np.column_stack([pose, np.zeros((1, 2)), [[0.0]]])
    for _ in range(200):  # 2 s: the critically damped spring has settled
        state = task.step(state, hold + change)
    np.testing.assert_allclose(end_effector(state[0, :2]), end_effector(pose[0]) + [0.001, 0.0], atol=1e-7)


def test_a_task_space_correction_moves_the_forcing_at_the_corrected_moment_by_the_mapped_error():
    """COACH in the joint space (Algorithm 5.2) by hand: from v = 0 a correction h = (+1, 0) makes
    H = β‖f‖² on x, α = H + bias, error_X = (α·e, 0) (5.5); with the per-state step the policy's
    action at the corrected state moves by the task's map of error_X, and H's y row is untouched."""
    from study.approximators import task_features
    from study.credit import credits
    from study.interfaces import Step
    from study.learners.coach import CoachParams, TaskSpaceCoach
    from tasks import make_task

    task = make_task("via-point-10dof")
    features = task_features(task)
    coach = TaskSpaceCoach(CoachParams(**task.defaults.params["coach"]), features, credits("none", task.dt), 1,
                           task.action_dim, task.action_error, task.obs_dim)
    obs = task.observe(np.column_stack([[task.goal / 3], np.zeros((1, 10)), [[12.0]]]))
    before = coach.act(obs)
    coach.learn(Step(obs, before, np.array([[1.0, 0.0]]), np.zeros(1), obs, np.zeros(1, bool), np.zeros(1, bool)))
    f = features(obs)[0]
    alpha = 0.3 * f @ f + 0.5
    expected = task.action_error(obs, np.array([[alpha * 0.01, 0.0]]))
    np.testing.assert_allclose(coach.w[0] @ f - before[0], expected[0], rtol=1e-9)
    assert coach.v.shape == (1, 2, features.n_features) and not coach.v[0, 1].any()


def test_the_effector_teacher_says_which_way_the_hand_is_off_the_reference():
    from study.participants import simulated_participants
    from study.participants.teachers import TeacherModel
    from tasks import make_task

    task = make_task("via-point-2dof")
    teacher = simulated_participants("correction", task, 1, teacher=TeacherModel(feedback_probability=1.0))
    teacher.start_episode(0, np.random.default_rng(0), 0)
    state = np.array([[0.0, 0.0, 0.0, 0.0, 10.0]])  # still straight at 100 ms: the reference has moved up and in
    h = teacher.feedback(task.observe(state), np.zeros((1, 2)))
    assert h.tolist() == [[-1.0, 1.0]]  # left and up: where the reference's hand is
    with pytest.raises(ValueError, match="watches its effector"):
        simulated_participants("correction", task, 1, teacher=TeacherModel(), oracle=task.oracle)


@pytest.mark.parametrize("dofs", [2, 10, 50])
def test_the_cartesian_tasks_ik_puts_the_tip_where_the_dmps_ask(dofs):
    """Along the oracle's movement every requested point is within reach, and the arm's end
    effector (FK of the IK's joints) is on it within 10⁻⁵ from the second step on (the first
    leaves the straight arm, a singular pose, measured 2·10⁻⁴ off)."""
    from tasks import make_task

    task = make_task(f"via-point-{dofs}dof-cartesian")
    state, misses = task.initial_state(None, 1), []
    for _ in range(task.max_steps):
        state = task.step(state, task.oracle(task.observe(state)))
        misses.append(np.linalg.norm(end_effector(task.joints(state)[0]) - state[0, :2]))
    assert max(misses[1:]) < 1e-5 and misses[0] < 1e-3
    assert task.observe(state)[0, 1:] == pytest.approx(task.goal, abs=1e-3)


def test_a_request_beyond_reach_leaves_the_arm_straight_toward_it():
    angles = inverse(np.array([2.0, 0.3]), np.array([0.05, 0.05, 0.05]))
    tip = end_effector(angles)
    assert np.linalg.norm(tip) == pytest.approx(1.0, abs=1e-3) and tip[1] / tip[0] == pytest.approx(0.15, abs=1e-2)


def test_the_cartesian_cost_takes_the_ik_joints_finite_difference_accelerations_by_hand():
    from tasks import make_task

    task = make_task("via-point-2dof-cartesian")
    before, now, after = np.array([0.1, 0.2]), np.array([0.12, 0.25]), np.array([0.15, 0.31])
    state = np.concatenate([[0.9, 0.3, 0.0, 0.0], now, before, [5.0]])[None]
    nxt = np.concatenate([[0.9, 0.3, 0.0, 0.0], after, now, [6.0]])[None]
    acc = (after - 2 * now + before) / 0.01**2  # (100, 100) rad/s²
    assert -task.reward(state, np.zeros((1, 2)), nxt)[0] == pytest.approx((2 * acc[0] ** 2 + acc[1] ** 2) / 3)


def test_the_correction_magnitude_counts_task_space_axes_on_a_joint_space_arm():
    text = (PROTOCOLS / "ch5-fig5-16-viapoint-10dof.toml").read_text().replace(
        'learner = "pi2-coach"', 'learner = "pi2-coach"\nparams = { e = [0.01, 0.01, 0.01] }')
    with pytest.raises(ValueError, match="3 values for 2 correction channels"):
        parse(text)


def small(name: str, runs: int, episodes: int) -> str:
    return (PROTOCOLS / f"{name}.toml").read_text().replace("runs = 20", f"runs = {runs}") \
        .replace("simulated = 20", f"simulated = {runs}").replace("episodes = 500", f"episodes = {episodes}")


def test_guided_pi2_cuts_the_10_dof_arms_cost_faster_than_pi2_in_the_joint_space(tmp_path):
    store = Store.open(simulate(ProtocolFile(small("ch5-fig5-16-viapoint-10dof", 3, 40), "p.toml"), tmp_path,
                                progress=False))
    curves = store.episodes().groupby(["condition", "episode"])["episode_return"].mean().unstack(0)
    store.close()
    # over roll-outs 11-40 the guided cost is a tenth of PI²'s at most (measured: 0.06 of it, and 0.08 of the
    # movement without forcing)
    assert -curves["guided"].iloc[10:].mean() < 0.1 * -curves["pi2"].iloc[10:].mean()
    assert -curves["guided"].iloc[10:].mean() < 0.1 * 26602861.0  # below a tenth of the movement without forcing


@pytest.mark.parametrize("name", ["ch5-fig5-16-viapoint-10dof", "ch5-fig5-16-viapoint-10dof-cartesian"])
def test_the_stroboscope_of_a_via_point_study_is_on_its_chapter_page(tmp_path, name):
    from reports.chapter import CHAPTER_5, build_chapter

    path = simulate(ProtocolFile(small(name, 2, 30), "p.toml"), tmp_path, progress=False)
    chapter = build_chapter(CHAPTER_5, [path], tmp_path / "pages")
    assert f"{name}/figures/stroboscope.svg" in chapter.page.read_text()
    drawn = pd.read_csv(tmp_path / "pages" / name / "figures" / "stroboscope.csv")
    tips = drawn[(drawn["step"] == 30) & (drawn["point"] == 10)].set_index("panel")[["x", "y"]]
    assert len(tips) == 2 and tips.index[1].startswith("b) PI² guided by COACH")
    miss = np.linalg.norm(tips.to_numpy() - [0.5, 0.5], axis=1)  # at 300 ms
    assert miss[1] < 0.5 * miss[0]  # the learned movement passes nearer the via-point


def test_the_end_effectors_motion_matches_finite_differences_of_its_path():
    from tasks.via_point.kinematics import effector_motion

    def path(s: float) -> np.ndarray:  # three joints moving smoothly
        return np.array([0.3, -0.2, 0.5]) * np.sin(3 * s) + np.array([0.1, 0.4, -0.3]) * s

    def tip(s: float) -> np.ndarray:
        return end_effector(path(s))

    t, step = 0.2, 1e-5
    angles = path(t)
    velocities = (path(t + step) - path(t - step)) / (2 * step)
    accelerations = (path(t + step) - 2 * angles + path(t - step)) / step**2
    x, v, a = effector_motion(angles, velocities, accelerations)
    assert x == pytest.approx(tip(t), abs=1e-12)
    assert v == pytest.approx((tip(t + step) - tip(t - step)) / (2 * step), abs=1e-6)
    assert a == pytest.approx((tip(t + step) - 2 * tip(t) + tip(t - step)) / step**2, abs=1e-3)
