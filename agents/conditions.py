"""The experiments' conditions: the named worlds every evaluation runs its policies in.

Two sets, one per kind of experiment: :data:`THROW_CONDITIONS` for per-throw policies (the
agents report, ``agents.agents_report``: the realistic preset, its swing's and its release's
perturbations apart, and the nominal arm) and :data:`MATCH_CONDITIONS` for matches (the
sweep, ``agents.sweep``: the presets, held-out widenings of the realistic ranges no
training used, :func:`throw_env.perturbations.widened`, and held-out single large biases on
the nominal robot).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from throw_env.perturbations import (
    RELEASE_PERTURBATIONS,
    SWING_PERTURBATIONS,
    Condition,
    only,
)

#: Per-throw evaluation conditions: name -> world.
THROW_CONDITIONS: dict[str, Condition] = {
    "realistic": Condition("realistic"),
    "realistic: only the swing's (friction, damping, rotor inertia, voltage)": Condition(
        "realistic", only(SWING_PERTURBATIONS)
    ),
    "realistic: only the release's and flight's (drag, delay, latency, ball mass, noise)": Condition(
        "realistic", only(RELEASE_PERTURBATIONS)
    ),
    "nominal": Condition("nominal"),
}


@dataclasses.dataclass(frozen=True)
class MatchCondition:
    """The robots of a match condition: ``preset``'s ranges, every realistic range widened
    ``factor`` times if given (:func:`throw_env.perturbations.widened`), then ``overrides``
    (``perturbations=`` values: name -> a number or ``(low, high)``) on top."""

    preset: str
    factor: float | None = None
    overrides: tuple[tuple[str, Any], ...] = ()

    def perturbations(self, task: str) -> dict[str, Any] | None:
        """The match env's ``perturbations=`` for ``task`` (None: the preset's own)."""
        from throw_env.perturbations import widened

        out: dict[str, Any] = {} if self.factor is None else widened(self.factor, task)
        out.update(self.overrides)
        return out or None


#: The training mixture's largest joint damping is the hard preset's, 0.10 N m s/rad (the
#: realistic 0.01-0.05 widened twice): held out at 3 times the realistic maximum.
HELD_OUT_DAMPING = 0.15
#: The bus delay every preset has is 1 control step; 3 is the most the env buffers.
HELD_OUT_DELAY_STEPS = 3

#: Match evaluation conditions: name -> its robots. The held-out ones lie beyond every
#: training range (the learned methods train on nominal, realistic and hard).
MATCH_CONDITIONS: dict[str, MatchCondition] = {
    "nominal": MatchCondition("nominal"),
    "realistic": MatchCondition("realistic"),
    "hard": MatchCondition("hard"),
    "held-out: realistic x1.5": MatchCondition("realistic", 1.5),
    "held-out: realistic x2.5": MatchCondition("realistic", 2.5),
    "held-out: joint damping 0.15 alone": MatchCondition(
        "nominal", overrides=(("damping", HELD_OUT_DAMPING),)
    ),
    "held-out: bus delay 3 steps alone": MatchCondition(
        "nominal", overrides=(("delay_steps", HELD_OUT_DELAY_STEPS),)
    ),
}
