"""The tasks participants teach or operate: a lazy registry of one module per task, all batched.

Notation: ``state`` and ``obs`` have shape ``(B, n)``, one row per run; ``action`` has shape
``(B, action_dim)``. A task's module is imported only when the task is made, so a study of the
Cart-Pole never loads the physics engine of the arms. Importing :mod:`tasks.gym_adapter`
registers every task with Gymnasium under the ``coach_study`` namespace.

A new task is a module with its class, and one line here.
"""

from __future__ import annotations

import importlib
import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # the views import pygame: no banner in commands' output

from tasks.base import DirectionKey, FeedbackKey, OperationKey, Task, control_period

#: Task name -> (``module:class``, its Gymnasium id in the ``coach_study`` namespace).
REGISTRY = {
    "bicycle": ("tasks.bicycle:Bicycle", "Bicycle-v0"),
    "cartpole": ("tasks.cartpole:CartPole", "CartPole-v0"),
    "cartpole-centred": ("tasks.cartpole:CentredCartPole", "CartPoleCentred-v0"),
    "mountaincar": ("tasks.mountaincar:MountainCar", "MountainCar-v0"),
    "pendulum-swingup": ("tasks.pendulum:PendulumSwingUp", "PendulumSwingUp-v0"),
    "pendulum-swingup-real": ("tasks.pendulum:RealPendulumSwingUp", "PendulumSwingUpReal-v0"),
    "inverted-wedge": ("tasks.wedge:InvertedWedge", "InvertedWedge-v0"),
    "inverted-wedge-real": ("tasks.wedge:RealInvertedWedge", "InvertedWedgeReal-v0"),
    "dribbling-1d": ("tasks.dribbling.one_d:Dribbling1D", "Dribbling1D-v0"),
    "dribbling-3d": ("tasks.dribbling.three_d:Dribbling3D", "Dribbling3D-v0"),
    "planar-arm": ("tasks.planar_arm.task:PlanarArm", "PlanarArm-v0"),
    "arm-ik": ("tasks.arm_ik.task:ArmIK", "ArmIK-v0"),
    "letters-3dof": ("tasks.letters.task:Letters3DoF", "Letters3DoF-v0"),
    "letters-6dof": ("tasks.letters.task:Letters6DoF", "Letters6DoF-v0"),
    "via-point-1dof": ("tasks.via_point.one_dof:ViaPoint1D", "ViaPoint1D-v0"),
    "via-point-2dof": ("tasks.via_point.arm:ViaPoint2DoF", "ViaPoint2DoF-v0"),
    "via-point-10dof": ("tasks.via_point.arm:ViaPoint10DoF", "ViaPoint10DoF-v0"),
    "via-point-50dof": ("tasks.via_point.arm:ViaPoint50DoF", "ViaPoint50DoF-v0"),
    "via-point-2dof-cartesian": ("tasks.via_point.cartesian:ViaPoint2DoFCartesian", "ViaPoint2DoFCartesian-v0"),
    "via-point-10dof-cartesian": ("tasks.via_point.cartesian:ViaPoint10DoFCartesian", "ViaPoint10DoFCartesian-v0"),
    "via-point-50dof-cartesian": ("tasks.via_point.cartesian:ViaPoint50DoFCartesian", "ViaPoint50DoFCartesian-v0"),
    "ball-in-cup": ("tasks.ball_in_cup.task:BallInCup", "BallInCup-v0"),
    "ball-in-cup-small": ("tasks.ball_in_cup.task:SmallBallInCup", "BallInCupSmall-v0"),
}

#: The task names, in the registry's order.
TASKS = tuple(REGISTRY)


def task_class(name: str) -> type:
    """The class of a registered task, importing its module.

    >>> task_class("mountaincar").__name__
    'MountainCar'
    """
    if name not in REGISTRY:
        raise ValueError(f"unknown task {name!r}; valid tasks are {sorted(REGISTRY)}")
    module, cls = REGISTRY[name][0].split(":")
    return getattr(importlib.import_module(module), cls)


def make_task(name: str, **settings: float) -> Task:
    """Build a task by name with its protocol settings (``speed``, ``max_steps``).

    >>> make_task("cartpole", speed=5.0).speed
    5.0
    """
    return task_class(name)(**settings)


__all__ = ["REGISTRY", "TASKS", "DirectionKey", "FeedbackKey", "OperationKey", "Task", "control_period", "make_task", "task_class"]
