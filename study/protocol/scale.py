"""Study scales: the protocol's own numbers (``full``), or a shrunk copy for tests and demos.

``quick`` keeps every condition, stage, parameter and claim and shrinks only how much is run:

- at most 3 simulated participants, 1 run per stage, at most 3 runs of an autonomous learner;
- a fifth of the episodes (at least 3, or all where there are fewer), of the advised ones
  too, and episodes of at most 1,000 steps;
- the best possible return of the analysis (``analysis.scale``, a return earned per step) in
  proportion to the shorter episodes: Cart-Pole's 5,000 becomes 1,000.

Its numbers show that the pipeline works and roughly how the conditions compare; the thesis's
claims are judged on ``full``.

``power`` is what ``study power`` simulates: only the two conditions of ``[analysis.power]``
(and the claims about them alone), each with the analysis's pool of simulated participants,
everything else as the protocol has it.

The scale is recorded in the study file, and a study at another scale than ``full`` has its own
file name (``<name>-quick.sqlite``, ``<name>-power.sqlite``), so they never mix.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names alone are read without the schema, by ``study --help``
    from study.protocol.schema import Protocol

#: The scales a user chooses with ``--scale``.
SCALES = ("full", "quick")
#: The scale of a power analysis's pool (``study power``).
POWER = "power"


def _fewer_episodes(episodes: int | None) -> int | None:
    return None if episodes is None else min(episodes, max(3, math.ceil(episodes / 5)))


def scaled(protocol: Protocol, scale: str) -> Protocol:
    """The protocol at ``scale`` (one of :data:`SCALES`, or :data:`POWER`)."""
    if scale not in (*SCALES, POWER):
        raise ValueError(f"unknown scale {scale!r}; valid scales are {', '.join((*SCALES, POWER))}")
    if scale == "full":
        return protocol
    if scale == POWER:
        return power_pool(protocol)
    task = protocol.task
    max_steps = min(task.max_steps or task.make().max_steps, 1000)
    conditions = [c.model_copy(update={"episodes": _fewer_episodes(c.episodes),
                                       "advised_episodes": _fewer_episodes(c.advised_episodes)}
                               | ({"runs": min(c.runs, 3)} if c.autonomous else {}))
                  for c in protocol.conditions]
    stages = [s.model_copy(update={"runs": 1, "episodes": _fewer_episodes(s.episodes)}) for s in protocol.stages]
    participants = protocol.participants.model_copy(update={"simulated": min(protocol.participants.simulated, 3)})
    analysis = protocol.analysis
    if analysis.scale is not None:
        analysis = analysis.model_copy(update={"scale": analysis.scale * max_steps / task.make().max_steps})
    return protocol.model_copy(update={
        "task": task.model_copy(update={"max_steps": max_steps}), "conditions": conditions, "stages": stages,
        "participants": participants, "analysis": analysis})


def power_pool(protocol: Protocol) -> Protocol:
    """The protocol that ``study power`` simulates: the two conditions of its ``[analysis.power]``,
    in the protocol's order, for its pool of simulated participants."""
    power = protocol.analysis.power
    if power is None:
        raise ValueError(f"{protocol.study.name} has no [analysis.power] table")
    kept = {power.condition, power.reference}
    analysis = protocol.analysis.model_copy(update={
        "reference": protocol.analysis.reference if protocol.analysis.reference in kept else None,
        "claims": [c for c in protocol.analysis.claims if {c.condition, c.reference or c.condition} <= kept]})
    return protocol.model_copy(update={
        "conditions": [c for c in protocol.conditions if c.id in kept], "analysis": analysis,
        "participants": protocol.participants.model_copy(update={"simulated": power.pool_size})})
