"""The teacher moves the ball in a live 3-D dribbling session (thesis 3.3.3): clicks on the field
and the B key, as posted pygame events through a whole session; their records and their replay.
Also the action dimensions' names in the window's legends and status bar."""

import sqlite3

import numpy as np
import pygame
import pytest

from study.live.mapping import input_map
from study.live.placing import PLACE, decode
from study.live.replay import replay_study
from study.live.scripted import ScriptedParticipant, post_click, tap
from study.live.session import SessionOptions, run_session
from study.live.window import STATUS_HEIGHT, FeedbackDisplay, ParticipantWindow, Status
from study.store import Store
from tasks import TASKS, make_task
from tasks.base import can_place
from tasks.dribbling.three_d import (
    BALL,
    BALL_VELOCITY,
    Dribbling3D,
    Dribbling3DConstants,
    field_to_pixels,
    pixels_to_field,
    view_scale,
)

SIZE = (800, 600)
VIEW = (SIZE[0], SIZE[1] - STATUS_HEIGHT)
C = Dribbling3DConstants()
METRES_PER_PIXEL = 1 / view_scale(C, VIEW)[0]
ORANGE = (255, 140, 0)  # the ball as drawn
ROSTER = "participant_id\tage\toccupation\tgroup\nsub-01\t30\tstudent\tA\n"
PROTOCOL = """[study]
name = "d3"
title = "placing the ball"
seed = 4

[task]
name = "dribbling-3d"
max_steps = 40

[[conditions]]
id = "coach-3d"
label = "COACH 3-D"
learner = "coach"
keys = "select-dimension"

[[stages]]
kind = "instructions"
text = "# Teach the robot to dribble"

[[stages]]
kind = "teaching"
episodes = 2

[participants]
simulated = 1
"""
START_POINT = (-1.0, 1.5)  # clicked on the screen that starts the first episode


def pixel_of(xy):
    return tuple(int(v) for v in np.rint(field_to_pixels(C, VIEW, xy)))


def ball_pixel(state):
    """Where the task draws the ball of ``state``: the centre of the orange pixels."""
    surface = pygame.Surface(VIEW)
    Dribbling3D().draw(surface, state)
    columns, rows = np.nonzero(np.all(pygame.surfarray.array3d(surface) == ORANGE, axis=-1))
    return columns.mean(), rows.mean()


class Teacher(ScriptedParticipant):
    """Clicks on the start screen, on the field at step 5 (and on the status bar, and with the
    right button, which place nothing), presses B at step 12, corrects with UP; notes what it sees."""

    def __init__(self):
        super().__init__(self.keys)
        self.seen = {}

    def keys(self, place):
        return {3: tap("up"), 12: tap("b"), 15: tap("2") + tap("down")}.get(place.step, []) if place.episode == 0 else []

    def __call__(self, place):
        state = place.batch.world.states[0].copy() if place.batch is not None else None
        if place.screen == "start-episode" and place.episode == 0:
            post_click(pixel_of(START_POINT))
        if place.screen == "episode" and place.episode == 0:
            self.seen[place.step] = state
            if place.step == 5:
                far = np.linalg.norm(state[:2] - (3.0, 2.0)) > 1.5
                self.target = (3.0, 2.0) if far else (-3.0, -2.0)
                post_click(pixel_of(self.target))
                post_click((SIZE[0] // 2, SIZE[1] - STATUS_HEIGHT // 2))  # the status bar
                post_click(pixel_of((0.0, 0.0)), button=3)
        super().__call__(place)


@pytest.fixture
def placed(tmp_path, monkeypatch):
    """A finished session of the Teacher, with the texts of its screens."""
    (tmp_path / "roster").mkdir()
    (tmp_path / "roster" / "participants.tsv").write_text(ROSTER)
    protocol = tmp_path / "d.toml"
    protocol.write_text(PROTOCOL)
    screens = []
    show_text = ParticipantWindow.show_text
    monkeypatch.setattr(ParticipantWindow, "show_text", lambda self, text, footer="": (screens.append(text),
                                                                                         show_text(self, text, footer)))
    teacher = Teacher()
    result = run_session(protocol, "sub-01", tmp_path / "out", tmp_path / "roster",
                         SessionOptions(size=SIZE, pace=False, driver=teacher, log=lambda message: None))
    assert result.status == "finished"
    return result, teacher, screens


def test_a_click_puts_the_ball_at_rest_under_the_pointer_before_the_next_step(placed):
    result, teacher, _ = placed
    store = Store.open(result.path)
    events = store.events()
    store.close()
    place = events[events.kind == PLACE]
    assert list(zip(place.episode, place.step, place.device)) == [(0, 0, "mouse"), (0, 6, "mouse"), (0, 13, "keyboard")]
    clicked = place[place.step == 6].iloc[0]
    x, y = decode(clicked["name"])
    assert np.hypot(x - teacher.target[0], y - teacher.target[1]) <= METRES_PER_PIXEL  # within a pixel's size
    assert clicked["name"] == f"{x:.3f},{y:.3f}"  # mm precision
    before, after = teacher.seen[6], teacher.seen[7]
    assert not np.allclose(before[BALL], (x, y))
    assert after[BALL].tolist() == [x, y] and after[BALL_VELOCITY].tolist() == [0.0, 0.0]
    drawn = ball_pixel(after)  # the task draws the ball under the pixel clicked
    assert np.abs(np.subtract(drawn, pixel_of(teacher.target))).max() <= 1
    assert teacher.seen[0][BALL].tolist() == list(decode(place[place.step == 0].iloc[0]["name"]))
    assert np.hypot(*np.subtract(decode(place[place.step == 0].iloc[0]["name"]), START_POINT)) <= METRES_PER_PIXEL


def test_the_b_key_puts_the_ball_just_in_front_of_the_robot_and_is_recorded_as_a_key_too(placed):
    result, teacher, _ = placed
    store = Store.open(result.path)
    events = store.events()
    store.close()
    robot = teacher.seen[13]  # the state the placement was applied to
    ahead = robot[:2] + C.placement_ahead * np.array([np.cos(robot[2]), np.sin(robot[2])])
    (name,) = events[(events.kind == PLACE) & (events.device == "keyboard")].name
    assert np.allclose(decode(name), ahead, atol=5e-4)
    keys = events[events.name == "b"]
    assert list(zip(keys.step, keys.kind)) == [(12, "down"), (12, "up")]
    assert events.time.is_monotonic_increasing


def test_a_session_with_placements_replays_exactly_and_a_moved_placement_shows(placed, tmp_path):
    result, _, _ = placed
    replayed = replay_study(result.path, report=lambda line: None)
    assert len(replayed) == 2 and all(r.matches for r in replayed)
    tampered = tmp_path / "tampered.sqlite"
    source = sqlite3.connect(result.path)
    target = sqlite3.connect(tampered)
    source.backup(target)
    source.close()
    target.execute("UPDATE events SET name = '0.000,-2.500' WHERE kind = 'place' AND step = 6")
    target.commit()
    target.close()
    assert not replayed_alike(tampered)


def replayed_alike(path):
    return all(r.matches for r in replay_study(path, report=lambda line: None))


def test_the_instructions_name_the_dimensions_and_the_placements(placed):
    _, _, screens = placed
    instructions = next(text for text in screens if text.startswith("# Teach the robot"))
    for line in ("1: choose v_x", "2: choose v_y", "3: choose v_θ", "Click on the field: put the ball there",
                 "B: put the ball just in front of the robot"):
        assert f"- {line}" in instructions


def test_placing_the_ball_clips_it_into_the_field_at_rest_and_changes_nothing_else():
    task = Dribbling3D()
    state = task.initial_state(np.random.default_rng(2), 3)
    state[:, BALL_VELOCITY] = 0.7
    moved = task.place(state, 10.0, -1.25)
    assert moved[:, BALL].tolist() == [[C.field_length / 2, -1.25]] * 3 and (moved[:, BALL_VELOCITY] == 0).all()
    others = np.r_[0:6, 10:12]
    assert np.array_equal(moved[:, others], state[:, others]) and (state[:, BALL_VELOCITY] == 0.7).all()
    assert not task.terminated(task.place(state, -20.0, 9.0)).any()  # on the corner's lines, still in


@pytest.mark.parametrize("size", [(800, 556), (1280, 720), (321, 500)])
def test_pixels_and_field_points_are_inverse_and_the_carpet_fills_the_view(size):
    points = np.array([[0.0, 0.0], [4.5, -3.0], [-1.3, 2.2]])
    assert np.allclose(pixels_to_field(C, size, field_to_pixels(C, size, points)), points)
    corners = field_to_pixels(C, size, [[-5.2, 3.7], [5.2, -3.7]])  # the carpet's corners
    fits = np.isclose(corners[1] - corners[0], size)
    assert fits.any() and (corners[1] - corners[0] <= np.array(size) + 1e-9).all()
    assert Dribbling3D().field_point(size, field_to_pixels(C, size, (1.0, -2.0))) == pytest.approx((1.0, -2.0))


def test_every_task_names_its_action_dimensions_and_only_the_3d_dribbling_places_a_ball():
    expected = {"cartpole": ("force",), "cartpole-centred": ("force",), "mountaincar": ("force",),
                "bicycle": ("torque", "lean"), "dribbling-1d": ("v_x",), "dribbling-3d": ("v_x", "v_y", "v_θ"),
                "planar-arm": ("shoulder", "elbow"), "pendulum-swingup": ("voltage",),
                "pendulum-swingup-real": ("voltage",), "inverted-wedge": ("force",),
                "inverted-wedge-real": ("force",), "arm-ik": ("yaw", "shoulder", "elbow"),
                "letters-3dof": ("x", "y"), "letters-6dof": ("x", "y"),
                "via-point-1dof": ("forcing",), "via-point-2dof": ("joint 1", "joint 2"),
                "via-point-10dof": tuple(f"joint {d}" for d in range(1, 11)),
                "via-point-50dof": tuple(f"joint {d}" for d in range(1, 51)),
                **{f"via-point-{d}dof-cartesian": ("x forcing", "y forcing") for d in (2, 10, 50)},
                "ball-in-cup": ("forward", "left", "up"), "ball-in-cup-small": ("forward", "left", "up")}
    assert {name: make_task(name).action_names for name in TASKS} == expected
    assert [name for name in TASKS if can_place(make_task(name))] == ["dribbling-3d"]
    gamepad = input_map("operation", make_task("bicycle"), device="gamepad").legend()
    assert [line.split(":")[0] for line in gamepad] == ["stick axis 0 (torque)", "stick axis 1 (lean)"]


def white_runs(row):
    """(start, end) of each run of white pixels in a row of pixels."""
    white = np.r_[False, np.all(row == 255, axis=-1), False].astype(int)
    edges = np.flatnonzero(np.diff(white))
    return list(zip(edges[::2], edges[1::2]))


def test_the_status_bar_heads_each_feedback_box_with_its_dimension_name():
    window = ParticipantWindow((640, 480))
    bicycle = make_task("bicycle")
    state = bicycle.initial_state(np.random.default_rng(0), 1)[0]
    try:
        for names in ((), bicycle.action_names):
            window.show_task(bicycle, state, Status("teaching"), FeedbackDisplay("correction", 2, names), now=0.0)
            bar = pygame.surfarray.array3d(window.surface)[:, 480 - STATUS_HEIGHT:]
            boxes = white_runs(bar[:, STATUS_HEIGHT - 8])  # a row low in the boxes, below any name
            assert len(boxes) == 2
            tops = [bar[a:b, 7:18] for a, b in boxes]  # where a name goes
            assert [bool((top != 255).any()) for top in tops] == [bool(names)] * 2
    finally:
        window.close()
