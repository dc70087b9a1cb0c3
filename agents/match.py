"""ThrowArmMatch-v0: a match of throws by one robot, each decided by a release correction.

A HuroCup robot throws several times in a match with the same joints, the same ball and the
same battery; a person who misses corrects the next throw. One episode of this env is such a
match: ``throws`` throws (default 5, the laws' five rounds) with **one perturbation draw for the
whole match** and a new target (or hoop distance, on the basket) for each throw. Each step is
one whole throw by the analytic baseline with a release correction, as in
``ThrowArmReleaseResidual-v0`` (``agents/residual.py``): a zero action throws exactly as the
static baseline does.

## Observation (``Box``, float64): ``4 + 1 + 8 * history`` entries (and those below)
| entries            | what                                                        | unit   |
|--------------------|-------------------------------------------------------------|--------|
| 0-1                | this throw's target ``(x, z)`` (the hoop's centre, basket)   | m      |
| 2-3                | this throw's start pose ``(q_shoulder, q_elbow)``           | rad    |
| 4                  | the throw's index in the match, 0 for the first             | 1      |
| 5 + 8 j + (0-1)    | throw ``k-1-j``'s target ``(x, z)``                          | m      |
| 5 + 8 j + (2-4)    | its applied correction (speed, angle, time), action units   | 1      |
| 5 + 8 j + (5-6)    | its signed landing offset, landing point minus target       | cm     |
| 5 + 8 j + 7        | 1 if it came down through the target's height (0: it fell short | 1 |
|                    | of it to the floor, its offset is the floor point's, or no release) |  |

``j = 0`` is the last throw; entries of throws not yet thrown are zeros. Offsets are in cm (so
that a network sees misses of a few millimetres as numbers near 1, like the other entries) and
clipped to +-:data:`OFFSET_BOUND`. ``MATCH_OBSERVATION_NAMES`` names every entry.

With ``release_state=True`` ``3 * history`` entries follow the history: each past throw's
release as the arm made it against the plan it tracked (:func:`release_errors`), last first,
``past{j}/release_speed_error_pct`` (the ball's release speed over the plan's, less 1, %),
``past{j}/release_late_ms`` (its release time less the plan's, ms) and
``past{j}/release_angle_error_deg`` (its direction less the plan's, deg); zeros for a throw
not yet thrown or never released, clipped to +-:data:`RELEASE_BOUNDS`. A robot's release
errors persist from throw to throw and explain nearly all of its miss (docs/results.md), so
they tell more about the robot than the landing offset alone:
``agents.empirical_bayes``'s release-aware update reads them.

With ``base="newton"`` three more entries follow: the classical update's action for this
throw (:class:`agents.adaptive.NewtonAdaptivePolicy` on the entries above), ``base_speed``,
``base_angle``, ``base_time``, in action units. With ``base="arc_hold"`` they are the classical
update's action with the arc hold's release delay added (``agents/adaptive.py``: the release
of a match whose arcs came out flatter than the plan's is held back until the hand has turned
that far up), and one more follows, ``release_lag_deg``: the mean lag of the match's arcs so
far (the hand velocity's direction at release less the plan's, deg, clipped to
+-:data:`LAG_BOUND`; 0 before the first throw).

## Action, reward, end
The release residual's: ``[-1, 1]^3``, scaled by ``max_speed_change``, ``max_angle_change`` and
``max_time_change`` (as applied, shrunk if it broke a limit: ``info["correction"]``). With
``base="newton"`` the action is a residual over the classical update's, ``clip(a_newton + s a,
-1, 1)`` with ``s = residual_scale`` (default 1; ``s a`` alone with ``base="static"``): a zero
action throws exactly as ``NewtonAdaptivePolicy`` would (residual policy learning one level
up: the learned policy adds only what the misses teach it); ``base="arc_hold"`` likewise over
the classical update with the arc hold. With ``residual_gate = g > 0`` (m)
the agent's part is also scaled by the evidence that the robot is not the model's,
``min(1, e_max / g)``, ``e_max`` the largest landing offset of the match's throws so far (0 on
the first throw; ``info["residual_gate"]``): on a robot that throws where the model says, the
learned part is off, and the match is the classical update's. The
reward is the throw's (ThrowArm-v0's, or the basket's, with the residual envs' weights: 1 per
cm of landing error, 1 for a hit). On the basket, ``reward="points"`` pays what the laws pay,
``info["points"]`` (2 for a basket anywhere the arm can throw from), with
``points_shaping`` points per cm of landing error as shaping (default
:data:`POINTS_SHAPING`; 0 for the points alone) and the throw env's penalty for no release:
``reward = points - points_shaping * landing_error_cm + reward_no_release``. Either reward
is less ``correction_cost * |a|^2`` (``a``: the agent's action, clipped to [-1, 1];
``info["reward_correction"]``): the speed and angle of release trade against each other
along a valley of throws that land alike, where a reward of the landing alone is flat and a
learned correction drifts to large, cancelling values that no robot needs; the cost makes
the smallest correction that lands the best one. The episode terminates after the last
throw.

## Rendering
``render_mode="rgb_array"`` (or ``"rgb_array_list"`` through ``gym.make``) renders the throw env
after each throw (its camera and size keywords go to it); other modes are refused at
construction: a match is one decision per throw, so there is no live view to show (record a
throw env's episodes for that, ``throw_env.recording``).

## Robots
``preset`` is one preset or several (a mixture: each match draws one uniformly, then its
perturbation from that preset's ranges, with ``perturbations=`` overrides on top). ``info``
holds ``match_preset`` and ``throw`` (the index) on every step, and the inner throw's final
``info``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents import MAX_THROWS
from agents.residual import make_basket_release_residual_env, make_release_residual_env
from baselines.planning import physics_of
from baselines.policy import Controller
from throw_env import perturbations as pert
from throw_env import validation
from throw_env.errors import ConfigError
from throw_env.throw_arm_basket_v0 import ThrowArmBasketEnv
from throw_env.throw_arm_v0 import ThrowArmEnv

TASKS = ("throw", "basket")
#: Offsets are clipped to this, cm (a miss by more is a miss).
OFFSET_BOUND = 100.0
#: The observation's offsets per m.
OFFSET_SCALE = 100.0
CONTEXT_NAMES = ("target_x", "target_z", "q_shoulder", "q_elbow", "throw")
#: What a match's action is added to: nothing (the static baseline's throw), the classical
#: update's action, or the classical update's with the arc hold (``agents/adaptive.py``).
BASES = ("static", "newton", "arc_hold")
#: The observation's entries after the history with ``base="newton"``: the base's action.
BASE_NAMES = ("base_speed", "base_angle", "base_time")
#: The entry after those with ``base="arc_hold"``: the mean lag of the match's arcs so far.
ARC_NAMES = ("release_lag_deg",)
#: The observation's bound on the mean arc lag, deg.
LAG_BOUND = 45.0
#: What a throw's reward pays: the residual env's own reward (1 per cm of landing error, 1 for
#: a hit), or, on the basket, the laws' points with the landing error as shaping.
REWARDS = ("landing", "points")
#: The shaping per cm of landing error, in points, that ``reward="points"`` uses by default:
#: a 2-point basket is worth 10 cm of it, so a miss by any margin never pays like a basket,
#: while a throw that scores anyway still learns to aim nearer the hoop's centre.
POINTS_SHAPING = 0.2
HISTORY_NAMES = (
    "target_x", "target_z", "speed", "angle", "time", "offset_x_cm", "offset_z_cm", "landed"
)  # fmt: skip
#: A past throw's release entries with ``release_state=True`` (:func:`release_errors`).
RELEASE_NAMES = ("release_speed_error_pct", "release_late_ms", "release_angle_error_deg")
#: Their bounds (%, ms, deg): a release off by more is off.
RELEASE_BOUNDS = (50.0, 200.0, 45.0)
#: Their units per the fraction, s and rad :func:`release_errors` gives.
RELEASE_SCALES = (100.0, 1000.0, 180.0 / math.pi)
#: A history entry's landing offset (cm).
OFFSET_ENTRIES = slice(HISTORY_NAMES.index("offset_x_cm"), HISTORY_NAMES.index("offset_z_cm") + 1)


def base_names(base: str) -> tuple[str, ...]:
    """The entries a match observation has after its history with ``base`` (of :data:`BASES`)."""
    return {"static": (), "newton": BASE_NAMES, "arc_hold": BASE_NAMES + ARC_NAMES}[base]


def observation_names(history: int, release_state: bool = False) -> tuple[str, ...]:
    """The names of a match observation's entries before the base's: context, then
    ``past{j}/{name}``, then (``release_state``) ``past{j}/{release name}``."""
    past = tuple(f"past{j}/{n}" for j in range(history) for n in HISTORY_NAMES)
    release = tuple(f"past{j}/{n}" for j in range(history) for n in RELEASE_NAMES)
    return CONTEXT_NAMES + past + (release if release_state else ())


def release_errors(plan: Any, info: Mapping[str, Any]) -> tuple[float, float, float] | None:
    """How a throw's release differed from the plan it tracked (a
    :class:`baselines.planning.ThrowPlan`), from the throw's final ``info``: ``(e, l, a)``,
    ``e = |v| / |v_plan| - 1`` the speed error (fraction), ``l = t - t_plan`` the lateness (s)
    and ``a = atan2(v_z, v_x) - atan2(v_plan_z, v_plan_x)`` the direction error (rad), ``v``
    the ball's velocity at release (m/s, ``info["release_velocity"]``); None if it was never
    released. The plan has the throw's correction in it, so these are the robot's, not the
    correction's."""
    if "release_velocity" not in info:
        return None
    v, planned = np.asarray(info["release_velocity"]), np.asarray(plan.release_velocity)
    return (
        float(np.linalg.norm(v) / np.linalg.norm(planned) - 1.0),
        float(info["release_time"]) - float(plan.release_time),
        math.atan2(v[1], v[0]) - math.atan2(planned[1], planned[0]),
    )


MATCH_OBSERVATION_NAMES = observation_names(4)


class ThrowArmMatchEnv(gym.Env):
    """A match of ``throws`` throws by one robot (module docstring).

    Args:
        task: ``"throw"`` (ThrowArm-v0's target point) or ``"basket"`` (ThrowArmBasket-v0).
        throws: throws per match, 1 to ``agents.MAX_THROWS`` (100: the registered time limit
            covers every match).
        history: past throws in the observation (default: all but the current one).
        preset: a preset name, or a sequence of them to draw one from per match.
        perturbations: range overrides, as the envs take them, over every preset drawn.
        max_speed_change, max_angle_change, max_time_change, controller: the release
            residual's (``agents.residual.ReleaseResidualWrapper``).
        base: ``"static"`` (an action is the correction itself), ``"newton"`` (a residual
            over the classical update's correction) or ``"arc_hold"`` (over the classical
            update's with the arc hold; module docstring).
        reward: ``"landing"`` (the residual env's reward) or ``"points"`` (the basket only:
            the laws' points, module docstring).
        points_shaping: with ``reward="points"``, points per cm of landing error (>= 0).
        correction_cost: the reward's cost per unit of the agent's squared action (>= 0;
            module docstring).
        residual_scale: what one unit of the agent's action is worth, in the correction's
            action units (> 0): ``a_base + residual_scale * a``, e.g. 0.1 for a residual that
            fine-tunes the classical update within a tenth of the correction's range.
        residual_gate: the landing offset, m, at which the agent's part is at its full scale
            (>= 0; 0: always at it; module docstring).
        release_state: whether the observation also holds each past throw's release errors
            (module docstring).
        render_mode: ``None`` or ``"rgb_array"`` (module docstring).
        **env_kwargs: the throw env's other keyword arguments (``rules`` on the basket,
            reward weights, ...).

    Raises:
        ConfigError: for a ``preset`` that is neither a preset name nor a sequence of them, or a
            render mode this env does not declare.
        ValueError: for an unknown task or preset, a number of throws outside [1,
            ``agents.MAX_THROWS``], a negative history, or a bad keyword of the throw env or the
            residual.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 1}  # a frame a throw

    def __init__(
        self,
        task: str = "throw",
        throws: int = 5,
        history: int | None = None,
        preset: str | Sequence[str] = "realistic",
        perturbations: dict[str, Any] | None = None,
        max_speed_change: float = 0.10,
        max_angle_change: float = 0.10,
        max_time_change: float = 0.016,
        controller: Controller = "joint",
        base: str = "static",
        reward: str = "landing",
        points_shaping: float = POINTS_SHAPING,
        correction_cost: float = 0.0,
        residual_scale: float = 1.0,
        residual_gate: float = 0.0,
        release_state: bool = False,
        render_mode: str | None = None,
        **env_kwargs: Any,
    ):
        self.task = validation.choice("task", task, TASKS)
        self.base = validation.choice("base", base, BASES)
        self.reward = validation.choice("reward", reward, REWARDS)
        if self.reward == "points" and self.task != "basket":
            raise ValueError(
                f"reward = 'points' with task = {task!r}: only the basket scores points; "
                "use reward = 'landing' for the point target"
            )
        self.points_shaping = validation.non_negative("points_shaping", points_shaping)
        self.correction_cost = validation.non_negative("correction_cost", correction_cost)
        self.residual_scale = validation.positive("residual_scale", residual_scale)
        self.residual_gate = validation.non_negative("residual_gate", residual_gate)
        self.throws = validation.integer("throws", throws, minimum=1, maximum=MAX_THROWS)
        self.history = validation.integer(
            "history", self.throws - 1 if history is None else history, minimum=0
        )
        if not isinstance(release_state, bool):
            raise ConfigError(f"release_state = {release_state!r}: give True or False")
        self.release_state = release_state
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"render_mode = {render_mode!r}: ThrowArmMatch-v0 renders "
                f"{self.metadata['render_modes']} (a frame after each throw) or None"
            )
        self.render_mode = render_mode
        names = _preset_names(preset)
        task_class = ThrowArmBasketEnv if task == "basket" else ThrowArmEnv
        self._ranges = {
            name: pert.resolve_ranges(name, perturbations, task_class._presets) for name in names
        }
        make = make_basket_release_residual_env if task == "basket" else make_release_residual_env
        #: The release residual's keyword arguments (its task's included), as this match
        #: makes it: a vector of matches makes its vector residual with the same.
        self.residual_kwargs: dict[str, Any] = dict(
            max_speed_change=max_speed_change,
            max_angle_change=max_angle_change,
            max_time_change=max_time_change,
            controller=controller,
            perturbation_ranges=_envelope(self._ranges.values()),
            **env_kwargs,
        )
        self._residual = make(render_mode=render_mode, **self.residual_kwargs)
        throw_env = cast(ThrowArmEnv, self._residual.unwrapped)
        self.presets = names
        density = float(physics_of(throw_env).nominal_model.opt.density)
        for ranges in self._ranges.values():
            pert.check_air_density(ranges, density)
        self.names = observation_names(self.history, release_state)
        context_space = cast(spaces.Box, self._residual.observation_space)
        context_low, context_high = context_space.low, context_space.high
        # (0 for the targets too: an entry of a throw not yet thrown is all zeros)
        entry_low = [0.0, 0.0, -1, -1, -1, -OFFSET_BOUND, -OFFSET_BOUND, 0]
        entry_high = [context_high[0], context_high[1], 1, 1, 1, OFFSET_BOUND, OFFSET_BOUND, 1]
        release = self.history if release_state else 0
        bound = list(RELEASE_BOUNDS)
        self._low = np.array(
            [*context_low, 0.0, *(entry_low * self.history), *([-b for b in bound] * release)],
            dtype=np.float64,
        )
        self._high = np.array(
            # (at least 1: a one-throw match's index is always 0, and a Box with low == high is
            # a degenerate bound)
            [
                *context_high,
                float(max(self.throws - 1, 1)),
                *(entry_high * self.history),
                *(bound * release),
            ],
            dtype=np.float64,
        )
        #: The entries of an observation before the base's (the context, history, release).
        self.match_size = len(self._low)
        self._newton: Any = None
        if self.base != "static":
            from agents.adaptive import NewtonAdaptivePolicy  # it reads this env's layout

            self._newton = NewtonAdaptivePolicy(self, _as_base=True)
            self.names = self.names + base_names(self.base)
            self._low = np.append(self._low, [-1.0, -1.0, -1.0])
            self._high = np.append(self._high, [1.0, 1.0, 1.0])
        if self.base == "arc_hold":
            self._low = np.append(self._low, -LAG_BOUND)
            self._high = np.append(self._high, LAG_BOUND)
        self.observation_space = spaces.Box(self._low, self._high, dtype=np.float64)
        self.action_space = self._residual.action_space
        self._context: np.ndarray | None = None
        self._past: list[np.ndarray] = []
        #: The match's past throws' release entries (``release_state``), last first.
        self._releases: list[np.ndarray] = []
        #: The ``(lag rad, turn rate rad/s)`` of the match's released throws (base="arc_hold").
        self._arcs: list[tuple[float, float]] = []
        self._throw = 0
        self._perturbation: pert.Perturbation | None = None
        self._preset = names[0]

    @property
    def residual(self) -> Any:
        """The per-throw release residual env the match throws with."""
        return self._residual

    @property
    def max_speed_change(self) -> float:
        return float(self._residual.max_speed_change)

    @property
    def robot(self) -> pert.Perturbation:
        """This match's perturbation (the same for all its throws)."""
        if self._perturbation is None:
            raise RuntimeError("no match yet: call reset() first")
        return self._perturbation

    @property
    def match_preset(self) -> str:
        """The preset this match's robot was drawn from."""
        return self._preset

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new match: a robot drawn (preset, then perturbation) and the first throw's target.

        ``options``: ``perturbation`` (a ``throw_env.perturbations.Perturbation``, or a dict
        like ``info["perturbation"]``) makes this match's robot that one, the same robot
        again, for every throw; the draw is still made, so the targets are those of the same
        seed without it, and ``match_preset`` is ``"given"``. The other options go to the throw
        env (``target`` or ``basket_distance``: the first throw's)."""
        super().reset(seed=seed)
        options = dict(options or {})
        given = options.pop("perturbation", None)
        self._preset, self._perturbation, inner_seed = self.draw_robot(self.np_random)
        context, info = self._residual.reset(
            seed=inner_seed,
            options={**options, "perturbation": self._perturbation if given is None else given},
        )
        if given is not None:  # as the throw env checked and holds it
            self._perturbation = cast(ThrowArmEnv, self._residual.unwrapped).perturbation
            self._preset = "given"
        self.start_match(context)
        info["match_preset"] = self._preset
        return self._observation(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._context is None or self._perturbation is None:
            raise RuntimeError("step() before reset(): call reset() first")
        if self._throw >= self.throws:
            raise RuntimeError("step() after the match ended; call reset() first")
        agent_action = action
        action, base_action = self.throw_action(action)
        _, reward, _, _, info = self._residual.step(action)
        if base_action is not None:
            info["base_action"] = base_action
        terminated = self.record_throw(info, self._residual.base_policy.plan)
        if not terminated:  # the next throw: same robot, a new target
            self._context, _ = self._residual.reset(options={"perturbation": self._perturbation})
        reward = self.throw_reward(float(reward), info, agent_action)
        return self._observation(), reward, terminated, False, info

    # --- A match's bookkeeping (also what agents.vector_residual's match vector env uses) ----

    def start_match(self, context: np.ndarray) -> None:
        """Begin a match's history at its first throw's ``context`` (the robot drawn)."""
        self._context, self._past, self._arcs, self._throw = context, [], [], 0
        self._releases = []

    def throw_action(self, action: Any) -> tuple[np.ndarray, np.ndarray | None]:
        """The residual env's action for the agent's ``action``, and the base's (None with
        ``base="static"``, where the action goes as it is, times ``residual_scale``):
        ``clip(a_base + residual_scale * gate * clip(a, -1, 1), -1, 1)``, ``gate`` from
        :meth:`gate` (1 without a ``residual_gate``).

        Raises:
            ValueError: for an action that is not 3 finite numbers.
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError(f"match action = {a.tolist()}: need 3 finite numbers in [-1, 1]")
        scale = self.residual_scale * self.gate()
        if self._newton is None:
            return (a if scale == 1.0 else scale * np.clip(a, -1, 1)), None
        base_action = self.base_action(self._match_observation())
        residual = scale * np.clip(a, -1.0, 1.0)
        return np.clip(base_action + residual, -1.0, 1.0), base_action

    def base_action(self, match_observation: np.ndarray) -> np.ndarray:
        """The base's action ``(3,)`` for this throw (``base`` "newton" or "arc_hold"): the
        classical update's on ``match_observation`` (the observation without the base's
        entries), with the arc hold's delay added to its time (clipped to 1) for "arc_hold"."""
        action = self._newton(match_observation).astype(np.float64)
        if self.base == "arc_hold":
            delay = self.arc_hold_delay()
            action[2] = min(1.0, action[2] + delay / max(self._residual.max_time_change, 1e-12))
        return action

    def arc_hold_delay(self) -> float:
        """The arc hold's release delay for this throw, s (:func:`agents.adaptive.arc_hold_delay`
        on the match's arcs so far)."""
        from agents.adaptive import arc_hold_delay

        return arc_hold_delay(self._arcs)

    def gate(self) -> float:
        """What the agent's part of this throw's action is scaled by: ``min(1, e_max /
        residual_gate)``, ``e_max`` (m) the largest landing offset of the match's throws so far
        (as the history holds them, so at most :data:`OFFSET_BOUND`); 1 without a
        ``residual_gate``, 0 on a match's first throw with one."""
        if self.residual_gate == 0.0:
            return 1.0
        offsets = [np.hypot(*entry[OFFSET_ENTRIES]) / OFFSET_SCALE for entry in self._past]
        return min(1.0, max(offsets, default=0.0) / self.residual_gate)

    def throw_reward(self, residual_reward: float, info: dict[str, Any], action: Any) -> float:
        """A throw's reward (module docstring), from the residual env's ``residual_reward``,
        the throw's final ``info`` and the agent's ``action`` (for the correction cost):
        ``reward="landing"``'s is the residual env's own, ``"points"``'s the laws' points
        with the shaping; both less ``correction_cost * |clip(action, -1, 1)|^2``."""
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        cost = self.correction_cost * float(a @ a)
        info["reward_correction"] = -cost
        if self.reward == "landing":
            return residual_reward - cost
        error = float(info["landing_error"])  # m; inf without a landing (no release)
        shaping = self.points_shaping * OFFSET_SCALE * error if math.isfinite(error) else 0.0
        return float(info["points"]) - shaping + float(info["reward_no_release"]) - cost

    def draw_robot(self, rng: np.random.Generator) -> tuple[str, pert.Perturbation, int]:
        """A new match's draws from its RNG, in order: the preset, the robot's perturbation,
        and the seed of the throw env's first reset."""
        preset = self.presets[int(rng.integers(len(self.presets)))]
        perturbation = pert.Perturbation.sample(self._ranges[preset], rng)
        return preset, perturbation, int(rng.integers(2**31 - 1))

    def record_throw(self, info: dict[str, Any], plan: Any) -> bool:
        """Enter the throw just made (its final ``info``, to which ``throw`` and
        ``match_preset`` are added, and the :class:`baselines.planning.ThrowPlan` it was
        thrown by) into the match's history; whether the match is over. With
        ``base="arc_hold"`` ``info`` also gets ``release_hold`` (the delay the arc hold asked
        for this throw, s, before the time action's bound of 1) and, once released,
        ``release_lag`` (its arc's lag, rad: ``agents/adaptive.py``)."""
        context = self._context
        assert context is not None
        if self.residual_gate > 0.0:
            info["residual_gate"] = self.gate()  # the throw's (before it enters the history)
        if self.base == "arc_hold":
            info["release_hold"] = self.arc_hold_delay()  # the throw's (before its own arc)
            if "hand_velocity_at_release" in info:
                from agents.adaptive import release_arc

                arc = release_arc(
                    plan,
                    info["hand_velocity_at_release"],
                    self._newton.planner.params,
                    self._newton.control_dt,
                )
                self._arcs.append(arc)
                info["release_lag"] = arc[0]
        correction = info["correction"]
        applied = (
            (correction.speed_scale - 1.0) / max(self._residual.max_speed_change, 1e-12),
            correction.angle_offset / max(self._residual.max_angle_change, 1e-12),
            correction.time_offset / max(self._residual.max_time_change, 1e-12),
        )
        # Both throw envs report a floor touch as the landing when the ball never came down
        # through the target's height: "landed" is the crossing of that height only.
        point = np.asarray(info["landing_point"]) if "landing_point" in info else None
        offset = np.zeros(2) if point is None else OFFSET_SCALE * (point - context[:2])
        landed = info.get("landed_at") == "target"
        entry = np.array(
            [context[0], context[1], *np.clip(applied, -1, 1),
             *np.clip(offset, -OFFSET_BOUND, OFFSET_BOUND), float(landed)]
        )  # fmt: skip
        self._past.insert(0, entry)
        if self.release_state:  # (clipped to RELEASE_BOUNDS with the rest of the observation)
            errors = release_errors(plan, info)
            zeros = np.zeros(len(RELEASE_NAMES))
            self._releases.insert(
                0, zeros if errors is None else np.multiply(errors, RELEASE_SCALES)
            )
        self._throw += 1
        info["throw"] = self._throw - 1
        info["match_preset"] = self._preset
        return self._throw >= self.throws

    def render(self) -> Any:
        """The throw env's frame after the last throw (``render_mode="rgb_array"``), or None
        without a render mode."""
        if self.render_mode is None:
            return None
        return self._residual.render()

    def _match_observation(self) -> np.ndarray:
        """The context, the history and its release entries (the observation without the base's
        entries)."""
        assert self._context is not None
        parts: list[np.ndarray] = [self._context, np.array([min(self._throw, self.throws - 1)])]
        for j in range(self.history):
            parts.append(self._past[j] if j < len(self._past) else np.zeros(len(HISTORY_NAMES)))
        for j in range(self.history if self.release_state else 0):
            missing = np.zeros(len(RELEASE_NAMES))
            parts.append(self._releases[j] if j < len(self._releases) else missing)
        obs = np.concatenate(parts).astype(np.float64)
        n = self.match_size
        return np.clip(obs, self._low[:n], self._high[:n])

    def _observation(self) -> np.ndarray:
        obs = self._match_observation()
        if self._newton is None:
            return obs
        parts = [obs, self.base_action(obs)]
        if self.base == "arc_hold":
            lags = [lag for lag, _ in self._arcs]
            lag = math.degrees(float(np.mean(lags))) if lags else 0.0
            parts.append(np.array([np.clip(lag, -LAG_BOUND, LAG_BOUND)]))
        return np.concatenate(parts)

    def close(self) -> None:
        self._residual.close()


def _preset_names(preset: Any) -> tuple[str, ...]:
    """``preset`` as a tuple of names: one name, or a non-empty sequence of them."""
    if isinstance(preset, str):
        return (preset,)
    if isinstance(preset, Sequence) and preset and all(isinstance(p, str) for p in preset):
        return tuple(preset)
    raise ConfigError(
        f"preset = {preset!r}: give a preset name ({list(pert.PRESETS)}) or a non-empty "
        "sequence of them (one is drawn per match)"
    )


def _envelope(ranges: Iterable[Mapping[str, pert.Range]]) -> dict[str, pert.Range]:
    """Per perturbation, the smallest range holding every one of ``ranges``: the robots a
    match may throw with, for the baseline's release margin."""
    out: dict[str, pert.Range] = {}
    for r in ranges:
        for name, (low, high) in r.items():
            lo, hi = out.get(name, (low, high))
            out[name] = (min(lo, low), max(hi, high))
    return out


def make_match_env(**kwargs: Any) -> ThrowArmMatchEnv:
    """``ThrowArmMatch-v0`` (:class:`ThrowArmMatchEnv`'s keyword arguments)."""
    return ThrowArmMatchEnv(**kwargs)


# gym.make reads the entry point's render modes ("rgb_array_list" then collects the frames).
make_match_env.metadata = {"render_modes": list(ThrowArmMatchEnv.metadata["render_modes"])}  # type: ignore[attr-defined]
