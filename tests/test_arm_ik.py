"""The 3-DoF arm's inverse kinematics (thesis 4.4.2): the URDF against its transcription, pybullet's
forward kinematics against rotation products, the exact inverse against both and against
pybullet's solver, the episode of held requests, its cost in cm, determinism and batches, the
keys and the simulated teacher, the Gymnasium adapter, a live session and the view."""

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import gymnasium as gym
import numpy as np
import pybullet as p
import pygame
import pytest
from gymnasium.utils.env_checker import check_env

import tasks.gym_adapter  # noqa: F401  (registers the environments)
from study.approximators import task_features
from study.interfaces import InputEvent
from study.live.mapping import Mapper, input_map
from study.live.replay import replay_study
from study.live.scripted import ScriptedParticipant, tap
from study.live.session import SessionOptions, run_session
from study.participants.teachers import CorrectiveTeacher, TeacherModel
from study.protocol.files import ProtocolFile
from study.running import simulate
from study.store import Store
from tasks import make_task
from tasks.arm_ik import view
from tasks.arm_ik.engine import (
    ANGLES,
    EFFECTOR,
    EFFECTOR_LINK,
    ELBOW,
    JOINTS,
    TARGET,
    URDF,
)
from tasks.arm_ik.kinematics import (
    forward_kinematics,
    inverse_kinematics,
    joint_positions,
)
from tasks.base import Task

TASK = make_task("arm-ik")
C = TASK.constants
ROOT = Path(__file__).parents[1]
#: pybullet keeps link frames in single precision: positions of 0.1-0.3 m agree with double
#: precision to about 1e-8 m (1.3e-8 at most over 2,000 random poses here), a millionth of a cm.
SINGLE = 1e-7  # m


def random_poses(n, seed=0):
    return np.random.default_rng(seed).uniform(C.low, C.high, size=(n, 3))


def box_grid(k=9):
    axes = [np.linspace(lo, hi, k) for lo, hi in zip(C.target_low, C.target_high)]
    return np.stack(np.meshgrid(*axes), axis=-1).reshape(-1, 3)


def place(body, client, q):
    for joint, angle in zip(JOINTS, q):
        p.resetJointState(body, joint, float(angle), physicsClientId=client)


def effector(body, client):
    return np.array(p.getLinkState(body, EFFECTOR_LINK, computeForwardKinematics=True, physicsClientId=client)[4])


@pytest.fixture
def arm():
    client = p.connect(p.DIRECT)
    yield p.loadURDF(str(URDF), useFixedBase=True, physicsClientId=client), client
    p.disconnect(physicsClientId=client)


def episode(world, policy):
    """Every run's rewards and observations over one episode; policy: obs (B, 3) -> actions."""
    rewards, observed = [], []
    for _ in range(TASK.max_steps):
        obs = world.observe()
        observed.append(obs)
        reward, terminal = world.step(policy(obs))
        assert not terminal.any()
        rewards.append(reward)
    return np.array(rewards), np.array(observed)


def test_declares_every_task_attribute():
    missing = [name for name in Task.__annotations__ if not hasattr(TASK, name)]
    assert missing == []
    assert (TASK.obs_dim, TASK.action_dim, TASK.state_dim) == (3, 3, 12)
    assert TASK.action_names == ("yaw", "shoulder", "elbow")
    assert TASK.discrete_actions.shape == (27, 3) and TASK.operation_keys == ()
    assert "average" in TASK.return_label and "cm" in TASK.return_label
    # One + and one - key per joint.
    assert sorted((k.dimension, k.sign) for k in TASK.feedback_keys) == [(d, s) for d in range(3) for s in (-1, 1)]


def test_the_learning_defaults_are_rbfs_of_the_target_and_chapter_4s_coach():
    centres = TASK.defaults.features.centres
    assert TASK.defaults.features.kind == "rbf" and task_features(TASK).n_features == 125
    assert [(c[0], c[-1], len(c)) for c in centres] == list(zip(C.target_low, C.target_high, [5, 5, 5]))
    assert TASK.defaults.params == {"coach": {"e": (np.pi / 2, np.pi / 2, np.pi / 2), "beta": 0.3}}
    np.testing.assert_allclose(TASK.defaults.params["coach"]["e"], (TASK.action_high - TASK.action_low) / 2)


def test_the_best_policy_on_the_features_is_below_a_millimetre():
    """The documented floor: least squares on the oracle's angles over the box, then the cm error."""
    rng = np.random.default_rng(0)
    train, test = (rng.uniform(TASK.obs_low, TASK.obs_high, size=(5000, 3)) for _ in range(2))
    features = task_features(TASK)
    w = np.linalg.lstsq(features(train), TASK.oracle(train), rcond=None)[0]
    error = 100 * np.linalg.norm(forward_kinematics(C, features(test) @ w) - test, axis=1)
    assert 0.02 < error.mean() < 0.05 and error.max() < 0.2  # cm


def test_pybullet_reads_the_urdf_as_the_constants_transcribe_it(arm):
    body, client = arm
    info = [p.getJointInfo(body, j, physicsClientId=client) for j in range(p.getNumJoints(body, physicsClientId=client))]
    assert [(i[1].decode(), i[2]) for i in info] == [("base_yaw", p.JOINT_REVOLUTE), ("shoulder", p.JOINT_REVOLUTE),
                                                      ("elbow", p.JOINT_REVOLUTE), ("effector_mount", p.JOINT_FIXED)]
    assert [i[13] for i in info[:3]] == [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
    assert [i[14] for i in info] == [(0, 0, 0), (0, 0, C.shoulder_height), (0, 0, C.upper_arm), (0, 0, C.forearm)]
    assert [i[8] for i in info[:3]] == list(C.lower_limits) and [i[9] for i in info[:3]] == list(C.upper_limits)
    assert info[EFFECTOR_LINK][12].decode() == "effector"
    # Kinematic only: no collision shape anywhere, so no contact could ever form.
    assert not ET.parse(URDF).getroot().findall(".//collision")


def test_the_urdf_ships_with_the_package():
    assert '"arm_ik/*.urdf"' in (ROOT / "pyproject.toml").read_text()


def test_the_rotation_products_at_poses_worked_by_hand():
    q = np.array([[0, 0, 0], [0, np.pi / 2, 0], [np.pi / 2, np.pi / 2, 0], [0, 0, np.pi / 2], [-np.pi / 2, np.pi / 2, np.pi]])
    expected = [(0, 0, 0.26), (0.2, 0, 0.06), (0, 0.2, 0.06), (0.1, 0, 0.16), (0, 0, 0.06)]
    np.testing.assert_allclose(forward_kinematics(C, q), expected, atol=1e-15)
    np.testing.assert_allclose(joint_positions(C, q)[:, 1], [(0, 0, 0.16), (0.1, 0, 0.06), (0, 0.1, 0.06),
                                                             (0, 0, 0.16), (0, -0.1, 0.06)], atol=1e-15)


def test_pybullets_forward_kinematics_is_the_rotation_products(arm):
    body, client = arm
    poses = np.concatenate((random_poses(300), random_poses(20, 1) * 3))  # beyond the limits too
    engine = []
    for q in poses:
        place(body, client, q)
        engine.append(effector(body, client))
    gap = np.abs(np.array(engine) - forward_kinematics(C, poses))
    assert gap.max() < SINGLE
    assert np.linalg.norm(forward_kinematics(C, poses) - forward_kinematics(C, poses[::-1]), axis=1).mean() > 0.1


def test_the_oracle_is_the_exact_inverse_within_the_limits_over_the_whole_box(arm):
    targets = box_grid()
    q = TASK.oracle(targets)
    assert np.all(q >= C.low) and np.all(q <= C.high)
    np.testing.assert_allclose(forward_kinematics(C, q), targets, atol=1e-15)
    body, client = arm
    for target, angles in zip(targets[::37], q[::37]):
        place(body, client, angles)
        assert np.abs(effector(body, client) - target).max() < SINGLE
    # Of the two solutions the oracle's is elbow up: in the arm's plane (distance from the yaw
    # axis, height above the shoulder) the elbow lies above the line from the shoulder to the target.
    shoulder, elbow, _ = np.moveaxis(joint_positions(C, q), 1, 0)

    def in_plane(point):
        return np.stack((np.hypot(point[:, 0], point[:, 1]), point[:, 2] - shoulder[:, 2]), axis=1)

    (r_t, v_t), (r_e, v_e) = in_plane(targets).T, in_plane(elbow).T
    assert np.all(r_t * v_e - v_t * r_e > 0)
    with pytest.raises(ValueError, match="out of the arm's reach"):
        inverse_kinematics(C, np.array([[0.25, 0.0, 0.06]]))


def test_pybullets_inverse_kinematics_solver_finds_the_oracles_angles(arm):
    """pybullet's damped least squares, started from the upright arm and restarted from its own
    answer, converges to the oracle's solution to round-off: same branch, same angles."""
    body, client = arm
    targets = np.random.default_rng(2).uniform(TASK.obs_low, TASK.obs_high, size=(20, 3))
    for target in targets:
        place(body, client, np.zeros(3))
        for _ in range(20):
            solution = p.calculateInverseKinematics(body, EFFECTOR_LINK, target.tolist(), maxNumIterations=1000,
                                                    residualThreshold=1e-12, physicsClientId=client)
            place(body, client, solution)
        np.testing.assert_allclose(solution, TASK.oracle(target[None])[0], atol=1e-8)


def test_an_episode_holds_each_request_for_its_steps_and_the_reward_is_the_average_cost_in_cm():
    with TASK.world(2) as world:
        for run in range(2):
            world.reset(run, np.random.default_rng(run))
        targets = world.targets.copy()
        zero = np.zeros((2, 3))
        rewards, observed = episode(world, lambda obs: zero)
    assert TASK.requests == 20 and targets.shape == (2, 20, 3)
    np.testing.assert_array_equal(observed, np.repeat(targets, TASK.hold, axis=1).transpose(1, 0, 2))
    assert np.all(targets >= TASK.obs_low) and np.all(targets < TASK.obs_high)
    upright = forward_kinematics(C, zero[:1])
    cost = 100 * np.linalg.norm(targets - upright, axis=2).mean(axis=1)  # cm, the average over requests
    np.testing.assert_allclose(-rewards.sum(axis=0), cost, atol=1e-5)
    assert np.all((cost > 18) & (cost < 30))


def test_the_oracle_costs_nothing_and_an_error_costs_its_distance():
    with TASK.world(3) as world:
        for run in range(3):
            world.reset(run, np.random.default_rng(10 + run))
        rewards, _ = episode(world, TASK.oracle)
        assert -rewards.sum(axis=0).max() < 1e-5  # cm
        world.reset(0, np.random.default_rng(0))
        target = world.observe()[0]
        q = TASK.oracle(target[None])[0] + np.array([0.0, 0.0, 0.1])
        reward, _ = world.step(np.tile(q, (3, 1)))
        expected = 100 * np.linalg.norm(forward_kinematics(C, q[None])[0] - target) / TASK.max_steps
        assert reward[0] == pytest.approx(-expected, abs=1e-6)


def test_actions_are_clipped_to_the_joints_limits():
    with TASK.world(1) as world:
        world.reset(0, np.random.default_rng(0))
        world.step(np.array([[3.0, -2.0, -0.5]]))
        state = world.states[0]
    np.testing.assert_allclose(state[ANGLES], (np.pi / 2, -np.pi / 2, 0.0))
    np.testing.assert_allclose(state[EFFECTOR], forward_kinematics(C, state[None, ANGLES])[0], atol=SINGLE)
    np.testing.assert_allclose(state[ELBOW], joint_positions(C, state[None, ANGLES])[0, 1], atol=SINGLE)


def test_reset_draws_the_requests_from_the_given_generator_only():
    with TASK.world(2) as world:
        np.random.seed(1)
        world.reset(0, np.random.default_rng(42))
        np.random.seed(2)
        world.reset(1, np.random.default_rng(42))
        assert np.array_equal(world.targets[0], world.targets[1])
        world.step(np.ones((2, 3)))
        world.reset(1, np.random.default_rng(43))
        assert not np.array_equal(world.targets[0], world.targets[1])
        assert np.array_equal(world.states[1, ANGLES], np.zeros(3))  # each episode starts upright
        used, fresh = np.random.default_rng(5), np.random.default_rng(5)
        world.reset(0, used)
        fresh.uniform(size=(TASK.requests, 3))
        assert used.random() == fresh.random()  # one draw of 20 × 3 uniforms, nothing else
    with pytest.raises(ValueError, match="no evaluation scenarios"), TASK.world(1) as world:
        world.reset(0, np.random.default_rng(0), scenario=1)


def test_a_shorter_episode_has_fewer_requests_and_keeps_the_return_an_average():
    task = make_task("arm-ik", max_steps=20)
    assert task.requests == 3  # 8 + 8 + 4 steps
    with task.world(1) as world:
        world.reset(0, np.random.default_rng(0))
        rewards = [world.step(np.zeros((1, 3)))[0][0] for _ in range(20)]
        cost = 100 * np.linalg.norm(world.targets[0] - forward_kinematics(C, np.zeros((1, 3))), axis=1)
    assert sum(rewards) == pytest.approx(-(8 * cost[0] + 8 * cost[1] + 4 * cost[2]) / 20, abs=1e-5)


def test_save_and_restore_continue_exactly_and_a_run_alone_equals_it_in_a_batch():
    actions = np.random.default_rng(3).uniform(C.low, C.high, size=(30, 4, 3))
    with TASK.world(4) as world:
        for run in range(4):
            world.reset(run, np.random.default_rng(run))
        for action in actions[:10]:
            world.step(action)
        saved = world.save(2)
        first = [(world.step(a)[0], world.states) for a in actions[10:]]
        world.restore(2, saved)
        again = [(world.step(a)[0], world.states) for a in actions[10:]]
    assert all(np.array_equal(f[0][2], a[0][2]) and np.array_equal(f[1][2], a[1][2]) for f, a in zip(first, again))
    assert not np.array_equal(first[0][1][0], again[0][1][0])  # the others ran on
    with TASK.world(1) as alone:
        alone.reset(0, np.random.default_rng(2))
        for action in actions[:10]:
            alone.step(action[2:3])
        solo = [(alone.step(a[2:3])[0], alone.states) for a in actions[10:]]
    assert all(np.array_equal(f[0][2], s[0][0]) and np.array_equal(f[1][2], s[1][0]) for f, s in zip(first, solo))


def test_the_world_is_one_direct_client_and_closes():
    world = TASK.world(3)
    client = world.client
    assert p.getConnectionInfo(physicsClientId=client) == {"isConnected": 1, "connectionMethod": p.DIRECT}
    assert len(set(world.bodies)) == 3
    states = world.states  # before any reset: upright, asked for the box's centre
    assert not states[:, ANGLES].any()
    np.testing.assert_allclose(states[:, TARGET], np.tile((0.12, 0.0, 0.06), (3, 1)))
    world.close()
    world.close()
    assert not p.getConnectionInfo(physicsClientId=client)["isConnected"]


def test_the_keys_and_the_simulated_teacher_correct_in_joint_space():
    mapper = Mapper(input_map("correction", TASK))
    pressed = [InputEvent(0, 0.0, "keyboard", key, "down") for key in ("left", "up", "s")]
    assert mapper.apply(pressed, np.zeros((1, 3))).tolist() == [[1.0, -1.0, 1.0]]
    assert len(mapper.keymap.legend()) == 6
    teacher = CorrectiveTeacher(TeacherModel(feedback_probability=1.0), TASK.oracle, 3, 3, 1, TASK.dt, TASK.max_steps)
    teacher.start_episode(0, np.random.default_rng(0), 0)
    target = np.array([[0.12, 0.05, 0.04]])  # to the left: positive yaw
    right = TASK.oracle(target)
    off = right + np.array([[-0.2, 0.1, -0.3]])
    assert teacher.feedback(target, off).tolist() == [[1.0, -1.0, 1.0]]
    # Each key's correction, applied to the joint it names, brings the effector nearer.
    for key in TASK.feedback_keys:
        wrong = right.copy()
        wrong[0, key.dimension] -= 0.2 * key.sign
        assert teacher.feedback(target, wrong)[0, key.dimension] == key.sign
        nearer = wrong.copy()
        nearer[0, key.dimension] += 0.1 * key.sign
        assert (np.linalg.norm(forward_kinematics(C, nearer) - target) < np.linalg.norm(forward_kinematics(C, wrong) - target))


def test_the_arm_passes_gymnasiums_checker_and_renders():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("coach_study/ArmIK-v0", render_mode="rgb_array").unwrapped
        check_env(env)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(env.step((TASK.oracle(obs[None])[0] - env.action_centre) / env.action_half)[1], 0.0,
                               atol=1e-6)
    assert env.render().shape == (400, 600, 3)
    env.close()


PROTOCOL = (ROOT / "protocols" / "example-arm-ik.toml").read_text()


def test_the_example_teaches_the_arm_within_its_five_episodes(tmp_path):
    """The simulated teacher of 4.7, at the example's own scale (5 participants, 5 episodes)."""
    store = Store.open(simulate(ProtocolFile(PROTOCOL, "arm-ik.toml"), tmp_path, progress=False))
    episodes = store.episodes()
    store.close()
    cost = -episodes.pivot(index="participant", columns="episode", values="episode_return").to_numpy()
    assert cost.shape == (5, 5)
    assert np.all(cost[:, 0] > 10) and np.all(cost[:, -1] < 0.2 * cost[:, 0])


def test_a_live_session_on_the_arm_replays_exactly(tmp_path):
    (tmp_path / "roster").mkdir()
    (tmp_path / "roster" / "participants.tsv").write_text("participant_id\tage\toccupation\tgroup\nsub-01\t30\tstudent\tA\n")
    protocol = tmp_path / "arm-ik.toml"
    protocol.write_text(PROTOCOL.replace("episodes = 5", "episodes = 2").replace('name = "arm-ik"', 'name = "arm-ik"\nmax_steps = 24'))
    keys = ["down", "s", "left", "right", "up", "w"]
    driver = ScriptedParticipant(lambda place: tap(keys[place.step % 6]) if place.step % 3 == 1 else [])
    result = run_session(protocol, "sub-01", tmp_path / "out", tmp_path / "roster",
                         SessionOptions(driver=driver, pace=False, log=lambda message: None))
    assert result.status == "finished"
    store = Store.open(result.path)
    episodes = store.episodes()
    run_id = store.db.execute("SELECT run_id FROM episodes").fetchone()[0]
    trace = store.trace(run_id, 0)
    store.close()
    assert len(episodes) == 2 and np.abs(trace["feedback"]).sum() == 8  # one tap every 3 steps
    replayed = replay_study(result.path, report=lambda line: None)
    assert len(replayed) == 2 and all(r.matches for r in replayed)


def test_the_view_draws_the_target_and_the_effector_where_pybullet_puts_them():
    size = (800, 556)
    surface = pygame.Surface(size)
    with TASK.world(1) as world:
        world.reset(0, np.random.default_rng(1))
        target = world.observe()[0]
        world.step(TASK.oracle(world.observe()) + np.array([[0.3, 0.0, 0.0]]))  # yawed 0.3 rad to the left
        state = world.states[0]
    TASK.draw(surface, state)
    top = view.Panel(surface.subsurface((0, 0, 400, 556)), view.ABOVE)
    side = view.Panel(surface.subsurface((400, 0, 400, 556)), view.SIDE)

    def colour_centre(colour, left):
        pixels = pygame.surfarray.array3d(surface)[left : left + 400]
        return np.argwhere(np.all(pixels == colour, axis=-1)).mean(axis=0)

    effector_at = state[EFFECTOR]
    np.testing.assert_allclose(colour_centre(view.EFFECTOR_COLOUR, 0), top.pixel(view.above(effector_at)), atol=1.5)
    # From the side the effector sits at the target's distance and height: only the yaw is off.
    on_target = (np.hypot(*target[:2]), target[2])
    np.testing.assert_allclose(colour_centre(view.EFFECTOR_COLOUR, 400), side.pixel(on_target), atol=1.5)
    np.testing.assert_allclose(colour_centre(view.TARGET_COLOUR, 0), top.pixel(view.above(state[TARGET])), atol=1.5)
    ring = top.pixel(view.above(target))
    assert tuple(surface.get_at(ring))[:3] == view.BACKGROUND  # a ring with a clear centre
    # More yaw turns the arm to the left of the view.
    assert top.pixel(view.above(effector_at))[0] < ring[0]
