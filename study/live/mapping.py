"""From raw input events to the signal of a control step: what each key or gesture means.

A live source and a replay source share this mapping, so a replay re-delivers the recorded
events of each step to the same :class:`Mapper` and obtains the same signals, exactly.

Key maps, by the condition's signal (:mod:`study.interfaces`):

- **correction** (COACH): the task's ``feedback_keys``, a + and a − key per action dimension.
  Keys of different dimensions may be pressed together. A task may instead give keys that mean
  directions of its effector (:class:`tasks.base.DirectionKey`, the pendulum's arrows: "move the
  pendulum right"); such a key's correction depends on the state, so it is the task's
  ``correction`` in the observation the step's action is taken in (its inverse kinematics). In the **dimension-select** mode (the
  3-D dribbling interface, thesis 3.3.3: "three keys are intended for selecting the action
  dimension, and two to advise the increase or decrease signals") the keys ``1``, ``2``, ``3`` (up
  to the action's dimensions) choose the dimension, and ``up`` / ``down`` give +1 / −1 on it. The
  chosen dimension is kept across episodes (it is part of the source's snapshot); it starts at
  the first dimension.
- **evaluation** (TAMER, ACTAMER): :data:`EVALUATION_KEYS`, ``w`` = good (+1) and ``a`` = bad
  (−1), as in the public TAMER code (benibienz/TAMER).
- **operation** (teleoperation): the task's ``operation_keys``; while a key is held it sets its
  action dimension to its value; of several held keys of one dimension the latest pressed
  counts; a dimension with none held gets 0.

Per step, with the condition's ``hold``:

- ``once``: every press (key-down event) counts once, at the step it is polled;
- ``repeat``: a key counts at every step during which it was down at some moment (held at the
  step's start, or pressed during it), so a tap shorter than a period still counts once.

Opposite keys of one dimension in the same step cancel (their signs are summed, then the sign
is taken). Unmapped keys are recorded and ignored. Only events of the condition's device count:
a keyboard press in a gesture condition is recorded, not applied. Keys held when an episode
starts do not count until pressed again: their key-down was before the episode, and is not in
its records.

**Gestures** carry the labels of :func:`study.participants.gesture.gesture_map` (``more:0``, ``less:0``, ...,
``good``, ``bad``) and count as :func:`study.participants.gesture.gesture_signal` counts them, as the
simulated gesture channel does: each gesture once, a later one overriding an earlier one on the
same dimension; labels outside the condition's map are recorded and ignored.

**Gamepad** (teleoperation): axis i drives action dimension i; a deflection v in [-1, 1] (0
within :data:`AXIS_DEAD_ZONE`) is scaled by the dimension's largest operation-key value on v's
side, so the full stick gives what the keys give.

Events that are not presses, releases, deflections or gestures, such as the teacher's placements
(``place``, :mod:`study.live.placing`), do not count here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from study.interfaces import InputEvent, SignalKind
from study.participants.gesture import Gesture, gesture_map, gesture_signal
from tasks.base import (
    DirectionKey,
    FeedbackKey,
    action_names,
    feedback_dim,
    feedback_names,
)

#: Evaluation keys: key name -> human reward.
EVALUATION_KEYS = {"w": +1, "a": -1}
#: Dimension-select mode: the keys choosing the dimension (in order) and the sign keys.
SELECT_KEYS = ("1", "2", "3", "4", "5", "6", "7", "8", "9")
SIGN_KEYS = {"up": +1, "down": -1}
KEY_MODES = ("simultaneous", "select-dimension")
AXIS_DEAD_ZONE = 0.1  # gamepad deflections smaller than this are 0


@dataclass(frozen=True)
class Binding:
    """What one key or gesture does: moves ``dimension`` by ``value`` (a sign for corrections and
    evaluations, the action for operation); ``dimension`` is None for an evaluation. A key with a
    ``direction`` (x right, y up in the task's view) instead asks for the task's correction
    toward it in the current state, and has neither dimension nor value."""

    dimension: int | None
    value: float
    meaning: str
    direction: tuple[float, float] | None = None


@dataclass(frozen=True)
class InputMap:
    """A condition's key map.

    Attributes
    ----------
    kind : str
        ``correction``, ``evaluation`` or ``operation``.
    action_dim : int
    bindings : dict
        Key (or gesture label) -> :class:`Binding`.
    hold : str
        ``once`` or ``repeat``.
    device : str
        The device whose events count: ``keyboard``, ``gesture`` or ``gamepad``.
    select : dict
        Dimension-select mode: key -> the dimension it selects; empty otherwise.
    names : tuple of str
        The action dimensions' names (the task's ``action_names``), for the legend.
    correction : callable or None
        The task's ``correction(obs (1, n), direction (2,)) -> h (1, D)``, for the bindings with a
        direction; None when there are none.
    """

    kind: SignalKind
    action_dim: int
    bindings: dict[str, Binding]
    hold: str = "once"
    device: str = "keyboard"
    select: dict[str, int] = field(default_factory=dict)
    names: tuple[str, ...] = ()
    correction: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    def name(self, d: int) -> str:
        """The name of action dimension ``d``."""
        return self.names[d] if d < len(self.names) else f"action {d + 1}"

    def legend(self) -> list[str]:
        """One line per key (gesture, stick), for the instructions screen."""
        if self.device == "gesture":
            return [f"gesture {label}: {b.meaning}" for label, b in self.bindings.items()]
        if self.device == "gamepad":
            return [f"stick axis {d} ({self.name(d)}): as the keys {', '.join(k.upper() for k, b in self.bindings.items() if b.dimension == d)}"
                    f" ({'; '.join(b.meaning for b in self.bindings.values() if b.dimension == d)})"
                    for d in range(self.action_dim)]
        lines = [f"{key.upper()}: choose {self.name(d)}" for key, d in self.select.items()]
        return lines + [f"{key.upper()}: {b.meaning}" for key, b in self.bindings.items()]


def input_map(kind: SignalKind, task, hold: str = "once", device: str = "keyboard",
              keys: str = "simultaneous") -> InputMap:
    """The key map of a condition on ``task``.

    Parameters
    ----------
    kind : str
        The condition's signal.
    task : Task
    hold : str
        The condition's ``hold``: ``once`` or ``repeat``.
    device : str
        The condition's interface: ``keyboard``, ``gesture`` or ``gamepad``.
    keys : str
        ``simultaneous`` (a key pair per dimension) or ``select-dimension``.
    """
    correcting = kind == "correction"  # a correction's channels may be task-space axes (TaskSpaceTask)
    dims = feedback_dim(task) if correcting else task.action_dim
    names = feedback_names(task) if correcting else action_names(task)
    if keys not in KEY_MODES:
        raise ValueError(f"unknown key mode {keys!r}; valid modes are {list(KEY_MODES)}")
    if device == "gamepad" and kind != "operation":
        raise ValueError(f"a gamepad operates the task (teleoperation); a {kind} condition takes interface "
                         "'keyboard' or 'gesture'")
    if device == "gesture":
        meanings = {(k.dimension, k.sign): k.meaning for k in task.feedback_keys if isinstance(k, FeedbackKey)}
        labels = gesture_map(kind, dims)
        bindings = {label: Binding(d, float(sign), meanings.get((d, sign), label) if kind == "correction" else label)
                    for label, (d, sign) in labels.items()}
        return InputMap(kind, dims, bindings, "once", device, names=names)
    correction = None
    if kind == "correction":
        if keys == "select-dimension":
            select = {SELECT_KEYS[d]: d for d in range(dims)}
            bindings = {k: Binding(None, s, "increase the chosen dimension" if s > 0 else "decrease the chosen dimension")
                        for k, s in SIGN_KEYS.items()}
            return InputMap(kind, dims, bindings, hold, device, select, names)
        bindings = {k.key: correction_binding(k) for k in task.feedback_keys}
        if any(b.direction is not None for b in bindings.values()):
            correction = task.correction
    elif kind == "evaluation":
        bindings = {k: Binding(None, float(v), "good" if v > 0 else "bad") for k, v in EVALUATION_KEYS.items()}
    elif kind == "operation":
        bindings = {k.key: Binding(k.dimension, float(k.value), k.meaning) for k in task.operation_keys}
        hold = "repeat"
    elif kind == "demonstration":
        bindings = {}  # the participant demonstrates with the mouse, on the drawing screen
    else:
        raise ValueError(f"no key map for a {kind!r} signal; valid signals are correction, evaluation, operation, "
                         "demonstration")
    return InputMap(kind, dims, bindings, hold, device, names=names, correction=correction)


def correction_binding(key: FeedbackKey | DirectionKey) -> Binding:
    """The binding of one of a task's feedback keys."""
    if isinstance(key, DirectionKey):
        return Binding(None, 0.0, key.meaning, tuple(key.direction))
    return Binding(key.dimension, float(key.sign), key.meaning)


class Mapper:
    """Turns the events of each control step into that step's signal, for one run (B = 1).

    It remembers which keys are held (and in what order they were pressed), the gamepad's axes,
    and in dimension-select mode which dimension is chosen.
    """

    def __init__(self, keymap: InputMap):
        self.keymap = keymap
        self.held: dict[str, int] = {}  # key -> rank of its press, for "latest pressed wins"
        self.presses = 0
        self.selected = 0
        self.axes: dict[int, float] = {}

    def start_episode(self) -> None:
        self.held.clear()
        self.axes.clear()

    def apply(self, events: list[InputEvent], obs: np.ndarray | None = None) -> np.ndarray:
        """The signal of a step: shape (1, D) for corrections and operation, (1,) for evaluations.

        ``obs`` (shape (1, n)) is the observation the step's action is taken in; only keys with a
        direction need it."""
        m = self.keymap
        if m.device == "gesture":
            gestures = [Gesture(e.name, 1.0, e.time) for e in events
                        if e.device == "gesture" and e.kind == "gesture" and e.name in m.bindings]
            return gesture_signal(gestures, m.kind, m.action_dim)
        down_at_start = dict(self.held)
        pressed: list[tuple[str, int]] = []
        for e in events:
            if e.device != m.device:
                continue
            if e.kind.startswith("axis="):
                self.axes[int(e.name.removeprefix("axis"))] = float(e.kind.removeprefix("axis="))
                continue
            if e.kind in ("down", "gesture"):
                if e.name in m.select:
                    self.selected = m.select[e.name]
                self.presses += 1
                pressed.append((e.name, self.presses))
                self.held[e.name] = self.presses
            if e.kind in ("up", "gesture"):
                self.held.pop(e.name, None)
        if m.kind == "operation":
            if m.device == "gamepad":
                return self._from_axes()
            return self._operation(down_at_start | dict(pressed))
        counts = [name for name, _ in pressed] if m.hold == "once" else list(down_at_start | dict(pressed))
        total = np.zeros(1 if m.kind == "evaluation" else m.action_dim)
        for name in counts:
            binding = m.bindings.get(name)
            if binding is not None and binding.direction is not None:
                if obs is None:
                    raise ValueError(f"the key {name!r} means a direction, so its correction needs the observation")
                total += m.correction(obs, np.asarray(binding.direction))[0]
            elif binding is not None:
                dimension = 0 if m.kind == "evaluation" else (self.selected if binding.dimension is None else binding.dimension)
                total[dimension] += binding.value
        signal = np.sign(total)
        return signal if m.kind == "evaluation" else signal[None, :]

    def _operation(self, active: dict[str, int]) -> np.ndarray:
        """Each dimension takes the value of its latest pressed key among those active."""
        action = np.zeros((1, self.keymap.action_dim))
        rank = np.full(self.keymap.action_dim, -1)
        for name, r in active.items():
            binding = self.keymap.bindings.get(name)
            if binding is not None and r > rank[binding.dimension]:
                action[0, binding.dimension], rank[binding.dimension] = binding.value, r
        return action

    def _from_axes(self) -> np.ndarray:
        """Gamepad axis i drives action dimension i: a deflection v in [-1, 1] (0 inside the dead
        zone) scaled by the dimension's largest operation-key value on v's side."""
        action = np.zeros((1, self.keymap.action_dim))
        values = [(b.dimension, b.value) for b in self.keymap.bindings.values()]
        for axis, v in self.axes.items():
            if axis < self.keymap.action_dim and abs(v) >= AXIS_DEAD_ZONE:
                side = [value for d, value in values if d == axis and value * v > 0]
                action[0, axis] = abs(v) * max(side, key=abs) if side else 0.0
        return action

    def snapshot(self) -> dict[str, np.ndarray]:
        return {"selected": np.array(self.selected)}

    def restore(self, snapshot: dict[str, np.ndarray]) -> None:
        if "selected" in snapshot:
            self.selected = int(snapshot["selected"])
