"""Live input: key maps step by step, the keyboard source on pygame's event queue, gestures,
the gamepad, mouse drawings and the webcam backend's postures."""

import builtins

import numpy as np
import pygame
import pytest

from study.interfaces import InputEvent
from study.live.camera import PostureFilter, _backend, classify
from study.live.inputs import (
    DrawingRecorder,
    InputUnavailable,
    LiveSource,
    PygameInput,
    SessionTime,
    open_gamepad,
)
from study.live.mapping import Mapper, input_map
from study.live.scripted import post_key, tap
from study.participants.gesture import Gesture, gesture_signal
from tasks import DirectionKey, make_task

CARTPOLE = make_task("cartpole")
BICYCLE = make_task("bicycle")
DRIBBLING = make_task("dribbling-3d")


def key(step, name, kind="down", device="keyboard"):
    return InputEvent(step, 0.0, device, name, kind)


def signals(mapper, steps):
    """The signal of each step, for steps given as lists of (name, kind)."""
    return [mapper.apply([key(t, n, k) for n, k in events]).tolist() for t, events in enumerate(steps)]


def test_once_a_press_counts_at_its_step_only_however_long_held():
    m = Mapper(input_map("correction", CARTPOLE, hold="once"))
    assert signals(m, [[("right", "down")], [], [], [("right", "up")], []]) == [[[1.0]], [[0.0]], [[0.0]], [[0.0]], [[0.0]]]


def test_repeat_a_held_key_counts_at_every_step_and_a_short_tap_once():
    m = Mapper(input_map("correction", CARTPOLE, hold="repeat"))
    got = signals(m, [[("right", "down")], [], [("right", "up")], [], [("left", "down"), ("left", "up")], []])
    assert got == [[[1.0]], [[1.0]], [[1.0]], [[0.0]], [[-1.0]], [[0.0]]]


def test_opposite_keys_in_one_step_cancel_and_dimensions_are_independent():
    m = Mapper(input_map("correction", BICYCLE, hold="once"))
    got = m.apply([key(0, "left"), key(0, "right"), key(0, "d"), key(0, "space")])
    assert got.tolist() == [[0.0, 1.0]]


def test_evaluation_keys_w_good_a_bad():
    m = Mapper(input_map("evaluation", CARTPOLE))
    assert m.apply([key(0, "w")]).tolist() == [1.0]
    assert m.apply([key(1, "a")]).tolist() == [-1.0]
    assert m.apply([key(2, "left")]).tolist() == [0.0]
    assert input_map("evaluation", CARTPOLE).legend() == ["W: good", "A: bad"]


def test_operation_held_keys_set_the_action_and_the_latest_pressed_wins():
    m = Mapper(input_map("operation", CARTPOLE, hold="once"))  # operation always follows the held keys
    got = signals(m, [[("left", "down")], [], [("right", "down")], [("right", "up")], [("left", "up")], []])
    assert got == [[[-1.0]], [[-1.0]], [[1.0]], [[1.0]], [[-1.0]], [[0.0]]]


def test_held_keys_are_forgotten_at_an_episode_start():
    m = Mapper(input_map("operation", CARTPOLE))
    m.apply([key(0, "right")])
    m.start_episode()
    assert m.apply([]).tolist() == [[0.0]]


def test_dimension_select_mode_chooses_with_digits_and_corrects_with_up_down():
    keymap = input_map("correction", DRIBBLING, keys="select-dimension")
    assert list(keymap.select) == ["1", "2", "3"]
    m = Mapper(keymap)
    assert m.apply([key(0, "up")]).tolist() == [[1.0, 0.0, 0.0]]  # the first dimension at first
    assert m.apply([key(1, "3"), key(1, "down")]).tolist() == [[0.0, 0.0, -1.0]]  # choose, then correct
    assert m.apply([key(2, "up")]).tolist() == [[0.0, 0.0, 1.0]]
    m.start_episode()
    other = Mapper(keymap)
    other.restore(m.snapshot())  # the choice carries over episodes and resumes
    assert other.apply([key(0, "up")]).tolist() == [[0.0, 0.0, 1.0]]
    with pytest.raises(ValueError, match="valid modes"):
        input_map("correction", DRIBBLING, keys="chord")


class Compass:
    """A stand-in for a task whose keys mean directions: one action that moves the effector along
    (cos s, sin s) in the view, s the observation's first column."""

    action_dim = 1
    action_names = ("drive",)
    feedback_keys = (DirectionKey("right", (1.0, 0.0), "move it right"), DirectionKey("up", (0.0, 1.0), "move it up"))

    def correction(self, obs, direction):
        return np.sign(np.cos(obs[:, :1]) * direction[0] + np.sin(obs[:, :1]) * direction[1])


def test_a_direction_key_corrects_by_the_tasks_correction_in_the_current_observation():
    held = Mapper(input_map("correction", Compass(), hold="repeat"))
    signs = [held.apply([key(0, "right")], np.array([[0.0]]))]  # pressed, then held while s turns
    signs += [held.apply([], np.array([[s]])) for s in (np.pi / 3, np.pi)]
    assert [h.tolist() for h in signs] == [[[1.0]], [[1.0]], [[-1.0]]]
    once = Mapper(input_map("correction", Compass()))
    assert once.apply([key(0, "up")], np.array([[np.pi / 2]])).tolist() == [[1.0]]
    assert once.apply([key(1, "up"), key(1, "right")], np.array([[3 * np.pi / 4]])).tolist() == [[0.0]]  # they cancel
    assert once.keymap.legend() == ["RIGHT: move it right", "UP: move it up"]
    with pytest.raises(ValueError, match="needs the observation"):
        once.apply([key(2, "up")])


def test_gestures_count_as_the_simulated_gesture_channel_counts_them():
    keymap = input_map("correction", BICYCLE, device="gesture")
    m = Mapper(keymap)
    events = [key(0, "more:0", "gesture", "gesture"), key(0, "less:0", "gesture", "gesture"),
              key(0, "more:1", "rejected", "gesture"), key(0, "good", "gesture", "gesture"), key(0, "right")]
    expected = gesture_signal([Gesture("more:0", 1, 0), Gesture("less:0", 1, 0)], "correction", 2)
    assert np.array_equal(m.apply(events), expected)  # later overrides; rejected, foreign and keys ignored
    assert Mapper(input_map("evaluation", CARTPOLE, device="gesture")).apply(
        [key(0, "bad", "gesture", "gesture")]).tolist() == [-1.0]


def test_gamepad_axes_drive_the_action_scaled_by_the_operation_keys():
    m = Mapper(input_map("operation", BICYCLE, device="gamepad"))
    got = m.apply([InputEvent(0, 0.0, "gamepad", "axis0", "axis=0.5000"),
                   InputEvent(0, 0.0, "gamepad", "axis1", "axis=-0.0500")])  # inside the dead zone
    assert got.tolist() == [[1.0, 0.0]]  # half of the ±2 N·m torque key
    assert m.apply([InputEvent(1, 0.0, "gamepad", "axis1", "axis=-1.0000")]).tolist() == [[1.0, -2.0]]
    with pytest.raises(ValueError, match="teleoperation"):
        input_map("correction", CARTPOLE, device="gamepad")


@pytest.fixture
def display():
    pygame.display.init()
    pygame.display.set_mode((320, 240))
    pygame.event.clear()
    yield
    pygame.display.quit()


def test_the_keyboard_source_polls_pygame_and_records_every_event_with_its_step(display):
    time = iter(np.arange(0, 100, 0.5))
    clock = SessionTime(lambda: float(next(time)))
    source = LiveSource(input_map("correction", CARTPOLE), PygameInput(clock))
    source.start_episode(0, np.random.default_rng(0), 0)
    obs, action = np.zeros((1, 4)), np.zeros((1, 1))
    for name, kind in tap("right"):
        post_key(name, kind)
    first = source.feedback(obs, action)
    post_key("p", "down")
    second = source.feedback(obs, action)
    assert first.tolist() == [[1.0]] and second.tolist() == [[0.0]]
    events = source.take_events()
    assert [(e.step, e.device, e.name, e.kind) for e in events] == [
        (0, "keyboard", "right", "down"), (0, "keyboard", "right", "up"), (1, "keyboard", "p", "down")]
    assert events[0].time == events[1].time < events[2].time  # stamped when polled
    assert source.input.take_controls() == ["pause"]


def test_a_mouse_drawing_is_recorded_with_times_and_pen_states(display):
    time = iter(np.arange(0, 100, 0.25))
    recorder = DrawingRecorder(SessionTime(lambda: float(next(time))))
    moves = [pygame.event.Event(pygame.MOUSEMOTION, pos=(1, 1), rel=(0, 0), buttons=(0, 0, 0)),
             pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=(10, 20), button=1),
             pygame.event.Event(pygame.MOUSEMOTION, pos=(12, 24), rel=(2, 4), buttons=(1, 0, 0)),
             pygame.event.Event(pygame.MOUSEBUTTONUP, pos=(14, 28), button=1),
             pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=(50, 50), button=1)]
    for event in moves:
        pygame.event.post(event)
    recorder.feed(pygame.event.get())
    strokes = recorder.drawing().strokes()
    assert [s[:, 1:].tolist() for s in strokes] == [[[10, 20], [12, 24], [14, 28]], [[50, 50]]]
    assert [e.kind for e in recorder.events] == ["down", "move", "up", "down"]


def test_no_gamepad_gives_a_clear_message(display):
    if pygame.joystick.get_count() if pygame.joystick.get_init() else False:
        pytest.skip("a gamepad is connected")
    with pytest.raises(InputUnavailable, match="finds none.*interface = 'keyboard'"):
        open_gamepad()


def test_the_webcam_backend_names_the_extra_when_it_is_missing(monkeypatch):
    real_import = builtins.__import__

    def without_mediapipe(name, *args, **kwargs):
        if name in ("cv2", "mediapipe"):
            raise ImportError(f"No module named {name!r}", name=name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without_mediapipe)
    with pytest.raises(InputUnavailable, match=r"pip install 'coach-study\[gestures\]'"):
        _backend()


def hand(index=False, thumb=False, turn=0.0):
    """Landmarks of a hand in image coordinates (y down): the wrist at the origin, the fingers up
    (the middle knuckle at (0, -1)), folded unless extended, then the whole hand turned clockwise
    on the screen by ``turn`` degrees."""
    h = np.zeros((21, 2))
    h[9] = (0.0, -1.0)
    for pip, tip in ((6, 8), (10, 12), (14, 16), (18, 20)):
        h[pip], h[tip] = (0.1, -0.9), (0.05, -0.5)
    h[5], h[2], h[3], h[4] = (-0.3, -0.9), (-0.35, -0.4), (-0.4, -0.55), (-0.3, -0.7)
    if index:
        h[6], h[8] = (-0.3, -1.3), (-0.3, -1.8)
    if thumb:  # out to the side of the index finger
        h[3], h[4] = (-0.6, -0.5), (-0.95, -0.55)
    a = np.radians(turn)
    rotate = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])  # clockwise on screen (y down)
    return h @ rotate.T


@pytest.mark.parametrize("turn, label", [(90, "more:0"), (-90, "less:0"), (0, "more:1"), (180, "less:1")])
def test_postures_from_hand_landmarks(turn, label):
    assert classify(hand(index=True, turn=turn)) == label


def test_thumbs_up_and_down_are_good_and_bad_and_a_fist_is_nothing():
    assert classify(hand(thumb=True, turn=90)) == "good"  # knuckles to the right, the thumb up
    assert classify(hand(thumb=True, turn=-90)) == "bad"
    assert classify(hand(turn=90)) is None


def test_a_posture_is_reported_once_after_it_holds():
    f = PostureFilter(stable_frames=3)
    seen = [f.see(p, 0.9, t) for t, p in enumerate(["good", "good", "good", "good", None, "good", "good", "good"])]
    assert [g.label if g else None for g in seen] == [None, None, "good", None, None, None, None, "good"]


def test_a_demonstration_is_drawn_until_enter(display):
    from study.live.inputs import record_drawing
    from study.live.window import ParticipantWindow

    window = ParticipantWindow((320, 240))
    frames = iter([
        [pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=(10, 10), button=1)],
        [pygame.event.Event(pygame.MOUSEMOTION, pos=(20, 15), rel=(10, 5), buttons=(1, 0, 0)),
         pygame.event.Event(pygame.MOUSEBUTTONUP, pos=(30, 20), button=1)],
        [pygame.event.Event(pygame.KEYDOWN, key=pygame.K_RETURN, mod=0, unicode="\r", scancode=0)],
    ])

    def driver():
        for event in next(frames):
            pygame.event.post(event)

    time = iter(np.arange(0, 100, 0.1))
    drawing = record_drawing(window, SessionTime(lambda: float(next(time))), "# Draw the letter a",
                             reference=np.array([[0, 0], [50, 50]]), driver=driver, sleep=lambda s: None)
    (stroke,) = drawing.strokes()
    assert stroke[:, 1:].tolist() == [[10, 10], [20, 15], [30, 20]]
    assert np.all(np.diff(stroke[:, 0]) >= 0)


def test_a_joint_space_arms_keys_correct_its_hand_per_cartesian_axis_not_its_joints():
    arm = make_task("via-point-10dof")
    m = Mapper(input_map("correction", arm, hold="once"))
    assert signals(m, [[("right", "down"), ("up", "down")], [("down", "down")]]) == [[[1.0, 1.0]], [[0.0, -1.0]]]
