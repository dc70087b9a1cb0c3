"""ThrowArm-v0: a 2-link arm in a vertical plane throws a ball at a target."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import math
import sys
import warnings
from types import FrameType
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv

from throw_env import perturbations as pert
from throw_env import validation
from throw_env.assets import MODEL_PATH
from throw_env.physics import Landing, Release, ThrowArmPhysics

# Ball-park figures for the defaults below; every one is also a constructor argument.
_FRAME_SKIP = 4  # physics steps per control step: 1 ms physics, 4 ms (250 Hz) control
_MAX_SWING_TIME = 0.8  # (seconds) without a release the episode is truncated: 200 steps
_FLIGHT_TIMEOUT = 3.0  # (seconds) after release, a flight this long ends the episode
_SUCCESS_RADIUS = 0.05  # (m)
_TARGET_DISTANCE_RANGE = (0.30, 0.45)  # (m) target x, from the shoulder axis (12 V reach)
_TARGET_HEIGHT_RANGE = (0.05, 0.30)  # (m) target z (ball-centre height) above the floor
_RESET_NOISE_SCALE = 0.02  # (rad) uniform noise on the home pose
_DEFAULT_CAMERA = "side"  # the MJCF camera that frames the arm, the flight and the targets
_DEFAULT_CAMERA_CONFIG: dict[
    str, Any
] = {  # the free camera (human viewer), looking at the same scene
    "distance": 1.9,
    "lookat": np.array([0.45, 0.0, 0.35]),
    "azimuth": 90.0,
    "elevation": -5.0,
}

#: Where a target can be, m: in front of the shoulder axis, its ball-centre height between the
#: floor (a ball resting on it) and 2 m. Where the arm can actually throw is the planner's
#: business (the map is docs/results/throwability.md).
TARGET_X_BOUNDS = (0.0, 2.0)
TARGET_Z_MAX = 2.0

#: Names of the observation entries, in order (see the class docstring for units).
OBSERVATION_NAMES: tuple[str, ...] = (
    "q_shoulder",
    "q_elbow",
    "qd_shoulder",
    "qd_elbow",
    "hand_x",
    "hand_z",
    "hand_vx",
    "hand_vz",
    "target_x",
    "target_z",
    "time",
    "released",
)
#: Names of the action entries, in order.
ACTION_NAMES: tuple[str, ...] = ("tau_shoulder", "tau_elbow", "release")

_OBS = {name: i for i, name in enumerate(OBSERVATION_NAMES)}
# ThrowArmPhysics.arm_state fills the first eight entries, in this order.
assert OBSERVATION_NAMES[:8] == (
    "q_shoulder", "q_elbow", "qd_shoulder", "qd_elbow", "hand_x", "hand_z", "hand_vx", "hand_vz"
)  # fmt: skip
_TARGET_X, _TARGET_Z = _OBS["target_x"], _OBS["target_z"]
_TIME, _RELEASED = _OBS["time"], _OBS["released"]
_QD_BOUND = 40.0  # (rad/s) observation bound on joint speed
_HAND_V_BOUND = 20.0  # (m/s) observation bound on hand speed


@dataclasses.dataclass
class Episode:
    """Everything one episode accumulates (copied whole by ``deepcopy``/``pickle``)."""

    target: np.ndarray
    release: Release | None = None
    target_xz: tuple[float, float] = (0.0, 0.0)  # the target as floats, for the observation
    landing: Landing | None = None
    min_elbow_angle: float = math.inf  # rad, over the steps that ended with the ball held
    unstable: bool = False
    done: bool = False
    peak_torque: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])

    def note_held_step(self, applied: tuple[float, float], elbow_angle: float | None) -> None:
        """A step that began with the ball held: its torques (N m) raise the peaks; if it also
        ended held, its elbow angle (rad) may lower the episode's smallest."""
        peak = self.peak_torque
        t1, t2 = abs(applied[0]), abs(applied[1])
        if t1 > peak[0]:
            peak[0] = t1
        if t2 > peak[1]:
            peak[1] = t2
        if elbow_angle is not None and elbow_angle < self.min_elbow_angle:
            self.min_elbow_angle = elbow_angle


class ThrowArmEnv(MujocoEnv, utils.EzPickle):
    r"""
    ## Description
    A planar 2-link arm (ROBOTIS OP3 proportions, ROBOTIS XW540-T140 servos) stands at the
    origin with its shoulder axis 0.40 m above the floor and holds a tennis ball in its hand.
    It must swing and let go so that the ball passes through a target point in the vertical
    plane in front of it, as in the FIRA HuroCup throwing events. MuJoCo is the ground truth:
    with the `"realistic"` or `"hard"` preset each episode draws friction, damping, rotor
    inertia, mass and centre-of-mass errors, ball mass, torque noise, a bus delay, the battery's
    voltage and the gripper's latency that the nominal (analytic) model does not know
    (`throw_env/perturbations.py`); drag on the ball is always there in those presets.

    World frame: x forward, z up, joint axes along y. Joint angles: `q_shoulder` from the
    forward horizontal to the upper arm, `q_elbow` of the forearm relative to the upper arm,
    positive counter-clockwise seen from -y (positive lifts the hand). The simulation itself
    (names, queries, the servo bus and the flight) is :class:`throw_env.physics.ThrowArmPhysics`,
    reachable as `env.unwrapped.physics`.

    ## Action Space
    `Box(-1, 1, (3,), float32)`. A finite action outside the box is clipped to it; a NaN or
    infinite entry raises `ValueError`.

    | Num | Action                                                   | Min | Max | Unit |
    |-----|----------------------------------------------------------|-----|-----|------|
    | 0   | shoulder torque, as a fraction of the stall torque 6.9 N m | -1  | 1   | 1    |
    | 1   | elbow torque, as a fraction of the stall torque 6.9 N m    | -1  | 1   | 1    |
    | 2   | release command: the gripper opens when it is > 0         | -1  | 1   | 1    |

    The stall torque is the XW540-T140's at the model's 12 V supply. Commands go through the
    servo bus before they reach the joint (`throw_env/servo.py`): a delay of `delay_steps`
    control steps for the torques and the release alike, Gaussian torque noise, then the
    torque-speed limit of a DC servo: the torque available in the direction of motion falls
    linearly from the stall torque at rest to zero at the no-load speed (7.54 rad/s at 12 V),
    and braking torque is limited to the stall torque; both follow the episode's supply
    voltage. A release command that has arrived opens the gripper `release_latency` (plus
    jitter) later, at the nearest 1 ms physics step, and cannot be undone.

    ## Observation Space
    `Box((12,), float64)` with finite bounds; values are clipped to them.

    | Num | Observation                                  | Min   | Max  | Name (XML)        | Unit  |
    |-----|----------------------------------------------|-------|------|-------------------|-------|
    | 0   | shoulder angle                               | -pi   | pi   | shoulder (hinge)  | rad   |
    | 1   | elbow angle                                  | -pi   | pi   | elbow (hinge)     | rad   |
    | 2   | shoulder angular velocity                    | -40   | 40   | shoulder (hinge)  | rad/s |
    | 3   | elbow angular velocity                       | -40   | 40   | elbow (hinge)     | rad/s |
    | 4   | hand x                                       | -1    | 1    | hand (site)       | m     |
    | 5   | hand z                                       | -1    | 2    | hand (site)       | m     |
    | 6   | hand x velocity                              | -20   | 20   | hand (site)       | m/s   |
    | 7   | hand z velocity                              | -20   | 20   | hand (site)       | m/s   |
    | 8   | target x                                     | 0     | 2    | target (site)     | m     |
    | 9   | target z                                     | 0     | 2    | target (site)     | m     |
    | 10  | time since the episode started               | 0     | T    | -                 | s     |
    | 11  | whether the ball has been released (0 or 1)  | 0     | 1    | grip (weld)       | 1     |

    `T` is `max_swing_time + flight_timeout`. The perturbations drawn for the episode are not
    observed; they are in `info["perturbation"]`. `OBSERVATION_NAMES` and `ACTION_NAMES` in
    this module name the entries.

    ## Rewards
    `reward = reward_ctrl + reward_landing + reward_success + reward_no_release`, each in
    `info`:
    - `reward_ctrl = -ctrl_cost_weight * (a_0^2 + a_1^2)`, every step.
    - `reward_landing = -landing_error_weight * landing_error`, on the final step, where
      `landing_error` (m) is the distance from the target to where the ball crosses the
      target's height descending (or touches the floor first).
    - `reward_success = success_bonus` on the final step if `landing_error <= success_radius`.
    - `reward_no_release = -no_release_penalty` if the swing time runs out without a release,
      or the flight times out without landing.

    ## Starting State
    The `home` keyframe (upper arm 69 deg below the horizontal, elbow flexed 80 deg) plus
    uniform noise of `reset_noise_scale` rad on each joint, at rest, the ball welded to the
    hand. The target is drawn uniformly from `target_distance_range` x `target_height_range`,
    or given with `reset(options={"target": (x, z)})`. The perturbation is drawn from the
    preset's ranges, or given with `reset(options={"perturbation": p})` (a
    `throw_env.perturbations.Perturbation`, or a dict like `info["perturbation"]`: the same
    robot again, as in a match). All randomness comes from the env's RNG
    (`reset(seed=...)`). Reset `info` holds `target`, `perturbation` and `preset`.

    ## Episode End
    - Termination: the ball crosses the target's height descending, or touches the floor.
      With `flight_in_one_step=True` (default) the flight is simulated inside the step that
      releases, so the agent's horizon is the swing; the arm brakes during the flight.
      Otherwise the episode goes on after release with the agent's torques.
    - Truncation: `max_swing_time` passes without a release (200 steps by default); a flight
      longer than `flight_timeout`; or the simulation going unstable (a MuJoCo warning or a
      non-finite state), flagged by `info["unstable"] = True`.
    - `gym.make("ThrowArm-v0")` adds a `TimeLimit` of 200 steps, the default swing
      (`env.unwrapped.horizon` is the most steps an episode can take). For a longer swing, or
      `flight_in_one_step=False`, pass `max_episode_steps=env.unwrapped.horizon` to `gym.make`;
      the env warns at its first reset through a `TimeLimit` shorter than that (the limit
      actually applied: `max_episode_steps` if given, else the registered one).

    Every step's `info` holds the reward terms, `released` and `sim_time` (s). The final step's
    `info` adds `target`, `landing_error` (m; `inf` without a landing), `is_success`,
    `peak_torque` (N m per joint, before release), `saturated_steps` (control steps in which
    the servo clipped the torque), `unstable`, `perturbation`, `min_elbow_angle` (rad, the
    smallest elbow angle at the end of a step with the ball held: how close the swing came to
    the straight-arm singularity at q_elbow = 0); once the ball was released,
    `release_time` (s), `release_position`, `release_velocity`, `hand_velocity_at_release`;
    and once it landed, `landing_point` and `landed_at` (`"target"`: it came down through the
    target's height; `"floor"`: it never did, and came to rest on the floor). Keys that do not apply are left out (no NaN
    placeholders, so two identical episodes compare equal). The step in which the ball lands
    also holds `flight`: the ball's simulated path from release to the landing point
    (:class:`throw_env.physics.Flight`, sampled every control step).

    ## Arguments
    | Parameter              | Type        | Default            | Description                          |
    |------------------------|-------------|--------------------|--------------------------------------|
    | `xml_file`             | str         | bundled MJCF       | path to the MJCF                     |
    | `preset`               | str         | `"nominal"`        | `"nominal"`, `"realistic"`, `"hard"` |
    | `perturbations`        | dict / None | `None`             | name -> (low, high), over the preset |
    | `frame_skip`           | int         | `4`                | 1 ms physics steps per control step  |
    | `max_swing_time`       | float       | `0.8`              | s before truncation without release  |
    | `flight_timeout`       | float       | `3.0`              | s of flight before truncation        |
    | `flight_in_one_step`   | bool        | `True`             | simulate the flight in one step      |
    | `target_distance_range`| (float, float) | `(0.30, 0.45)`  | m, from the shoulder axis            |
    | `target_height_range`  | (float, float) | `(0.05, 0.30)`  | m, ball-centre height                |
    | `success_radius`       | float       | `0.05`             | m                                    |
    | `reset_noise_scale`    | float       | `0.02`             | rad                                  |
    | `ctrl_cost_weight`     | float       | `0.001`            | per normalised torque squared        |
    | `landing_error_weight` | float       | `10.0`             | per m of landing error               |
    | `success_bonus`        | float       | `1.0`              |                                      |
    | `no_release_penalty`   | float       | `10.0`             |                                      |

    Rendering takes Gymnasium's MuJoCo keywords: `render_mode` (`"human"`, `"rgb_array"`,
    `"depth_array"`, `"rgbd_tuple"`), `width`, `height`, `camera_id`, `camera_name` (default
    `None`: the MJCF's `side` camera unless `camera_id` is given), `default_camera_config`,
    `max_geom` and `visual_options`.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"]}
    #: The perturbation presets and the physics of this task (a subclass may bring its own).
    _presets: dict[str, dict[str, pert.Range]] = pert.PRESETS
    _physics_class: type[ThrowArmPhysics] = ThrowArmPhysics

    def __init__(
        self,
        xml_file: str = str(MODEL_PATH),
        preset: str = "nominal",
        perturbations: dict[str, Any] | None = None,
        frame_skip: int = _FRAME_SKIP,
        max_swing_time: float = _MAX_SWING_TIME,
        flight_timeout: float = _FLIGHT_TIMEOUT,
        flight_in_one_step: bool = True,
        target_distance_range: tuple[float, float] = _TARGET_DISTANCE_RANGE,
        target_height_range: tuple[float, float] = _TARGET_HEIGHT_RANGE,
        success_radius: float = _SUCCESS_RADIUS,
        reset_noise_scale: float = _RESET_NOISE_SCALE,
        ctrl_cost_weight: float = 1e-3,
        landing_error_weight: float = 10.0,
        success_bonus: float = 1.0,
        no_release_penalty: float = 10.0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_id: int | None = None,
        camera_name: str | None = None,
        default_camera_config: dict[str, Any] | None = None,
        max_geom: int = 1000,
        visual_options: dict[int, bool] | None = None,
        **kwargs: Any,
    ):
        if kwargs:
            raise ValueError(
                f"unknown keyword argument(s) {sorted(kwargs)}; valid: {sorted(_VALID_KWARGS)}"
            )
        arguments = {name: value for name, value in locals().items() if name in _VALID_KWARGS}
        utils.EzPickle.__init__(self, **arguments)
        self._ranges = pert.resolve_ranges(preset, perturbations, self._presets)
        self._preset = preset
        frame_skip = validation.integer("frame_skip", frame_skip, minimum=1)
        self._max_swing_time = validation.positive("max_swing_time", max_swing_time)
        self._flight_timeout = validation.positive("flight_timeout", flight_timeout)
        self._flight_in_one_step = validation.boolean("flight_in_one_step", flight_in_one_step)
        self._success_radius = validation.positive("success_radius", success_radius)
        self._reset_noise_scale = validation.non_negative("reset_noise_scale", reset_noise_scale)
        self._ctrl_cost_weight = validation.non_negative("ctrl_cost_weight", ctrl_cost_weight)
        self._landing_error_weight = validation.non_negative(
            "landing_error_weight", landing_error_weight
        )
        self._success_bonus = validation.non_negative("success_bonus", success_bonus)
        self._no_release_penalty = validation.non_negative("no_release_penalty", no_release_penalty)
        if render_mode is not None:
            validation.choice("render_mode", render_mode, self.metadata["render_modes"])
        if camera_id is None and camera_name is None:
            camera_name = _DEFAULT_CAMERA

        MujocoEnv.__init__(
            self,
            xml_file,
            frame_skip,
            observation_space=None,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_id=camera_id,
            camera_name=camera_name,
            default_camera_config=default_camera_config or _DEFAULT_CAMERA_CONFIG,
            max_geom=max_geom,
            visual_options=visual_options,
        )
        self.metadata = {**self.metadata, "render_fps": int(np.round(1.0 / self.dt))}
        self.physics = self._physics_class(self.model, self.data, frame_skip)
        pert.check_air_density(self._ranges, float(self.physics.nominal_model.opt.density))
        self.target_bounds = (TARGET_X_BOUNDS, (self.physics.ball_radius, TARGET_Z_MAX))
        self._target_distance_range = _check_target_range(
            "target_distance_range", target_distance_range, self.target_bounds[0]
        )
        self._target_height_range = _check_target_range(
            "target_height_range", target_height_range, self.target_bounds[1]
        )
        self._check_reset_noise()
        low, high = self._ranges["supply_voltage_offset"]
        try:
            self.physics.limits_at(low), self.physics.limits_at(high)
        except ValueError as exc:
            raise ValueError(
                f"perturbation 'supply_voltage_offset' = ({low}, {high}) V: {exc} (the model's "
                f"supply is {self.physics.supply_voltage} V)"
            ) from exc

        self.action_space = spaces.Box(-1.0, 1.0, shape=(len(ACTION_NAMES),), dtype=np.float32)
        lo, hi = self._observation_bounds(self._max_swing_time + self._flight_timeout)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float64)
        self._obs_low, self._obs_high = lo, hi
        self._last_obs = np.zeros(len(OBSERVATION_NAMES))
        self._obs_buffer = np.zeros(len(OBSERVATION_NAMES))
        self._torque_limit = (
            float(self.physics.torque_limit[0]),
            float(self.physics.torque_limit[1]),
        )
        self._reset_target: np.ndarray | None = None  # a target given to reset(options=...)
        self._reset_perturbation: pert.Perturbation | None = None  # likewise a perturbation
        self.perturbation = pert.Perturbation.sample(self._ranges, np.random.default_rng(0))
        self._episode: Episode | None = None
        #: The per-step torque noise's generator (seeded at each reset from the env's).
        self._step_rng = np.random.default_rng(0)
        self._warned_time_limit = False

    # --- Gymnasium API ----------------------------------------------------------------------

    def step(  # type: ignore[override]  # Gymnasium's annotation wants float64 info values
        self, action: Any
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        episode = self._current_episode()
        a1, a2, release = self._check_action(action)
        physics = self.physics
        held = not physics.released
        time_before = physics.time
        limit = self._torque_limit
        applied = physics.actuate((a1 * limit[0], a2 * limit[1]), release > 0.0, self._step_rng)
        return self._finish_step(episode, (a1, a2, release), applied, held, time_before)

    def _finish_step(
        self,
        episode: Episode,
        action: tuple[float, float, float],
        applied: tuple[float, float],
        held: bool,
        time_before: float,
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The rest of :meth:`step` once the physics has been actuated: the episode's
        bookkeeping, the flight, its end, the reward, the ``info`` and the observation.
        ``action`` is the clipped action, ``applied`` the torque the joints got (N m), ``held``
        whether the ball was in the hand before the step and ``time_before`` the time then (s).
        (:class:`throw_env.vector.ThrowArmVectorEnv` calls it for the steps it does not
        batch.)"""
        physics = self.physics
        released_now = held and physics.released
        if held:
            episode.note_held_step(applied, None if released_now else physics.elbow_angle)
        if released_now:
            episode.release = physics.release_state
        if physics.released and not self._flight_over(episode):
            self._follow_flight(episode, released_now)
        # MuJoCo resets the state (time included) when it meets a NaN, infinite or huge
        # position, velocity or acceleration, with a warning: time going back means a blow-up.
        if physics.was_reset(time_before) or not physics.state_is_finite():
            episode.unstable = True
        terminated, truncated = self._episode_end(episode)
        reward, info = self._get_rew(action, episode, terminated, truncated)
        if terminated:
            info["flight"] = physics.flight(episode.landing)
        if terminated or truncated:
            episode.done = True
            info.update(self._final_info(episode))
        obs = self._get_obs()
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        options = dict(options or {})
        target = options.pop("target", None)
        perturbation = options.pop("perturbation", None)
        if options:
            raise ValueError(
                f"unknown reset option(s) {sorted(options)}; valid: ['perturbation', 'target']"
            )
        self._check_time_limit()
        self._reset_target = None if target is None else self._check_target(target)
        self._reset_perturbation = (
            None if perturbation is None else self._check_perturbation(perturbation)
        )
        return super().reset(seed=seed)

    def reset_model(self) -> np.ndarray:
        rng = self.np_random
        if self._reset_perturbation is not None:  # the same robot again (a match, say)
            self.perturbation = self._reset_perturbation
        else:
            self.perturbation = pert.Perturbation.sample(self._ranges, rng)
        self.physics.apply_perturbation(self.perturbation)
        self.physics.release_delay = self.perturbation.release_delay(rng)
        # mj_setConst leaves data untouched except derived constants; start from a clean state.
        mujoco.mj_resetData(self.model, self.data)
        noise = rng.uniform(-self._reset_noise_scale, self._reset_noise_scale, size=2)
        target = self._reset_target if self._reset_target is not None else self._sample_target(rng)
        # The per-step torque noise has its own stream, seeded by one draw here: however many
        # steps a swing takes, the next episode's robot, target and start pose are the same, so
        # two policies meet the same episodes (paired comparisons, matches included).
        self._step_rng = np.random.default_rng(int(rng.integers(2**63)))
        self.physics.set_start_state(self.physics.home_q + noise)
        self.physics.set_target_marker(target, self._success_radius)
        mujoco.mj_forward(self.model, self.data)
        target = np.asarray(target, dtype=float).copy()
        self._episode = Episode(target=target, target_xz=(float(target[0]), float(target[1])))
        return self._get_obs()

    def _get_reset_info(self) -> dict[str, Any]:
        assert self._episode is not None
        return {
            "target": self._episode.target.copy(),
            "perturbation": self.perturbation.as_dict(),
            "preset": self._preset,
        }

    # --- Copying: a copy continues the episode ----------------------------------------------

    def __getstate__(self) -> dict[str, Any]:
        state = dict(utils.EzPickle.__getstate__(self))
        state["_throwarm_spec"] = self.spec  # what gym.make recorded, for the wrappers above
        if self._episode is not None:
            state["_throwarm_episode"] = self._snapshot()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        snapshot = state.pop("_throwarm_episode", None)
        spec = state.pop("_throwarm_spec", None)
        utils.EzPickle.__setstate__(self, state)
        self.spec = spec
        if snapshot is not None:
            self._restore(snapshot)

    def _snapshot(self) -> dict[str, Any]:
        return {
            "rng": copy.deepcopy(self._np_random),
            "rng_seed": self._np_random_seed,
            "step_rng": copy.deepcopy(self._step_rng),
            "perturbation": self.perturbation,
            "reset_target": self._reset_target,
            "reset_perturbation": self._reset_perturbation,
            "episode": copy.deepcopy(self._episode),
            "last_obs": self._last_obs.copy(),
            "physics": self.physics.snapshot(),
        }

    def _restore(self, snapshot: dict[str, Any]) -> None:
        self._np_random = snapshot["rng"]
        self._np_random_seed = snapshot["rng_seed"]
        self._step_rng = snapshot["step_rng"]
        self.perturbation = snapshot["perturbation"]
        self._reset_target = snapshot["reset_target"]
        self._reset_perturbation = snapshot["reset_perturbation"]
        self.physics.apply_perturbation(self.perturbation)
        self.physics.restore(snapshot["physics"])
        self._episode = snapshot["episode"]
        self._last_obs = snapshot["last_obs"]

    # --- What the env exposes ---------------------------------------------------------------

    @property
    def released(self) -> bool:
        """Whether the ball has left the hand."""
        return self.physics.released

    @property
    def target(self) -> np.ndarray:
        """Target (x, z), m, world frame."""
        return self._current_episode(allow_done=True).target.copy()

    @property
    def success_radius(self) -> float:
        """m."""
        return self._success_radius

    @property
    def reset_noise_scale(self) -> float:
        """rad: the uniform noise on each joint of the home pose at reset."""
        return self._reset_noise_scale

    @property
    def perturbation_ranges(self) -> dict[str, tuple[float, float]]:
        """The ``(low, high)`` range of each perturbation that :meth:`reset` draws from (the
        preset with the ``perturbations`` overrides; module ``throw_env.perturbations`` gives
        the units)."""
        return dict(self._ranges)

    @property
    def max_swing_time(self) -> float:
        """s: the swing is truncated after this long without a release."""
        return self._max_swing_time

    @property
    def flight_in_one_step(self) -> bool:
        """Whether the releasing step simulates the whole flight."""
        return self._flight_in_one_step

    @property
    def target_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``(target_distance_range, target_height_range)``, m."""
        return self._target_distance_range, self._target_height_range

    @property
    def horizon(self) -> int:
        """The most control steps an episode can take (it ends by itself after them)."""
        swing = int(math.ceil(self._max_swing_time / self.dt - 1e-9))
        if self._flight_in_one_step:
            return swing
        return swing + int(math.ceil(self._flight_timeout / self.dt - 1e-9))

    # --- Internals ---------------------------------------------------------------------------

    def _current_episode(self, allow_done: bool = False) -> Episode:
        episode = self._episode
        if episode is None:
            raise RuntimeError("the env has not been reset: call reset() first")
        if episode.done and not allow_done:
            raise RuntimeError("step() called after the episode ended; call reset() first")
        return episode

    def _check_time_limit(self) -> None:
        """Warn (once) when the ``TimeLimit`` this reset comes through is shorter than this
        configuration's episodes (:func:`warn_if_time_limit_is_short`). Only for an env that
        ``gym.make`` made as itself: one made by another entry point (a residual wrapper's) is
        checked there, where a step is what the ``TimeLimit`` counts."""
        spec = self.spec
        if self._warned_time_limit or spec is None:
            return
        if spec.entry_point == f"{type(self).__module__}:{type(self).__name__}":
            self._warned_time_limit = warn_if_time_limit_is_short(spec.id, self.horizon, self, self)

    def _check_reset_noise(self) -> None:
        """The noisy start pose must stay inside the joint range."""
        lo = self.physics.home_q - self._reset_noise_scale
        hi = self.physics.home_q + self._reset_noise_scale
        rng = self.physics.joint_range
        if np.any(lo < rng[:, 0]) or np.any(hi > rng[:, 1]):
            room = float(
                np.min(np.minimum(self.physics.home_q - rng[:, 0], rng[:, 1] - self.physics.home_q))
            )
            raise ValueError(
                f"reset_noise_scale = {self._reset_noise_scale!r} rad would start the arm outside "
                f"its joint range; it must be <= {room:.3f} rad (the home pose's distance to "
                "the nearest joint limit)"
            )

    def _landing_levels(self, episode: Episode) -> tuple[float, float]:
        """The heights that end a flight: the target's, then the floor (a ball resting on it)."""
        return float(episode.target[1]), self.physics.ball_radius

    def _sample_target(self, rng: np.random.Generator) -> np.ndarray:
        return np.array(
            [rng.uniform(*self._target_distance_range), rng.uniform(*self._target_height_range)]
        )

    def _check_target(self, target: Any) -> np.ndarray:
        t = validation.vector("target", target, 2)
        (x_lo, x_hi), (z_lo, z_hi) = self.target_bounds
        if not (x_lo <= t[0] <= x_hi and z_lo <= t[1] <= z_hi):
            raise ValueError(
                f"target = ({t[0]:.3f}, {t[1]:.3f}) m is out of bounds: a target lies in x "
                f"[{x_lo}, {x_hi}] m, z [{z_lo:.4f}, {z_hi}] m (above the floor)"
            )
        return t

    def _check_perturbation(self, value: Any) -> pert.Perturbation:
        """A given perturbation (a :class:`throw_env.perturbations.Perturbation` or a dict like
        ``info["perturbation"]``), checked against the physical domain and the servo's input."""
        perturbation = pert.Perturbation.of(value)
        try:
            self.physics.limits_at(perturbation.supply_voltage_offset)
        except ValueError as exc:
            raise ValueError(f"perturbation: {exc}") from exc
        pert.check_air_density(
            {"air_density": (perturbation.air_density,) * 2},
            float(self.physics.nominal_model.opt.density),
        )
        return perturbation

    def _check_action(self, action: Any) -> tuple[float, float, float]:
        """The action as three floats clipped to [-1, 1]; ``ValueError`` for a wrong shape or a
        NaN or infinite entry."""
        if type(action) is np.ndarray and action.shape == (3,):
            a1, a2, a3 = action.tolist()  # the per-step fast path: Python floats, exactly
        else:
            a = np.asarray(action, dtype=np.float64)
            if a.shape != (3,):
                raise ValueError(
                    f"action has shape {a.shape}: expected (3,) = {list(ACTION_NAMES)}"
                )
            a1, a2, a3 = a.tolist()
        if not (math.isfinite(a1) and math.isfinite(a2) and math.isfinite(a3)):
            raise ValueError(
                f"action = {[a1, a2, a3]} is not finite; every entry of {list(ACTION_NAMES)} "
                "must be a finite number (values outside [-1, 1] are clipped)"
            )
        return (
            -1.0 if a1 < -1.0 else 1.0 if a1 > 1.0 else a1,
            -1.0 if a2 < -1.0 else 1.0 if a2 > 1.0 else a2,
            -1.0 if a3 < -1.0 else 1.0 if a3 > 1.0 else a3,
        )

    def _follow_flight(self, episode: Episode, released_now: bool) -> None:
        """After a step with the ball free: find where it landed in that step, or (in the step
        that released, with ``flight_in_one_step``) fly it to its landing."""
        physics = self.physics
        # The step that released is checked too: a ball let go just above the target's
        # height, falling, can pass it within this step.
        episode.landing = physics.landing_in_last_step(self._landing_levels(episode))
        if episode.landing is None and released_now and self._flight_in_one_step:
            episode.landing, episode.unstable = physics.fly(
                self._landing_levels(episode), self._flight_timeout
            )

    def _flight_over(self, episode: Episode) -> bool:
        """Whether the ball's flight has ended (it landed: the episode terminates)."""
        return episode.landing is not None

    def _is_success(self, episode: Episode) -> bool:
        """Whether the throw succeeded: it landed within ``success_radius`` of the target."""
        return episode.landing is not None and self._landing_error(episode) <= self._success_radius

    def _episode_end(self, episode: Episode) -> tuple[bool, bool]:
        """``(terminated, truncated)`` after a step."""
        physics = self.physics
        if episode.unstable:
            return False, True
        if self._flight_over(episode):
            return True, False
        if not physics.released:
            return False, physics.time >= self._max_swing_time - 1e-9
        assert episode.release is not None
        return False, physics.time - episode.release.time >= self._flight_timeout

    def _get_obs(self) -> np.ndarray:
        """The observation (class docstring), assembled in place."""
        episode = self._episode
        if episode is not None and episode.unstable:
            # The state is garbage (or MuJoCo's reset of it): report the last sound observation.
            return self._last_obs.copy()
        physics, obs = self.physics, self._obs_buffer
        physics.arm_state(obs)  # q, qd, hand position and velocity: entries 0-7
        if episode is not None:
            obs[_TARGET_X], obs[_TARGET_Z] = episode.target_xz
        else:
            obs[_TARGET_X] = obs[_TARGET_Z] = 0.0
        obs[_TIME] = physics.data.time
        obs[_RELEASED] = 0.0 if not physics.released else 1.0
        last = self._last_obs
        np.minimum(np.maximum(obs, self._obs_low, out=last), self._obs_high, out=last)
        return last.copy()

    def _get_rew(
        self,
        action: tuple[float, float, float],
        episode: Episode,
        terminated: bool,
        truncated: bool,
    ) -> tuple[float, dict[str, Any]]:
        """The reward and its terms (class docstring), plus ``released`` and ``sim_time``."""
        reward_ctrl = -self._ctrl_cost_weight * (action[0] * action[0] + action[1] * action[1])
        reward_landing = 0.0
        reward_success = 0.0
        reward_no_release = 0.0
        if terminated and episode.landing is not None:
            reward_landing = -self._landing_error_weight * self._landing_error(episode)
            reward_success = self._success_bonus if self._is_success(episode) else 0.0
        elif truncated and not episode.unstable:
            # no release in time, or a flight that never ended (a ball lodged somewhere): no
            # throw at all, whatever the ball's place, so never better than a miss
            reward_no_release = -self._no_release_penalty
        info = {
            "reward_ctrl": reward_ctrl,
            "reward_landing": reward_landing,
            "reward_success": reward_success,
            "reward_no_release": reward_no_release,
            "released": self.physics.released,
            "sim_time": self.physics.time,
        }
        return reward_ctrl + reward_landing + reward_success + reward_no_release, info

    @staticmethod
    def _landing_error(episode: Episode) -> float:
        assert episode.landing is not None
        return float(np.linalg.norm(episode.landing.point - episode.target))

    def _final_info(self, episode: Episode) -> dict[str, Any]:
        landed = episode.landing is not None
        error = self._landing_error(episode) if landed else float("inf")
        info: dict[str, Any] = {
            "target": episode.target.copy(),
            "landing_error": error,
            "is_success": bool(self._is_success(episode)),
            "peak_torque": np.array(episode.peak_torque),
            "saturated_steps": self.physics.bus.saturated_steps,
            "unstable": episode.unstable,
            "perturbation": self.perturbation.as_dict(),
        }
        if math.isfinite(episode.min_elbow_angle):
            info["min_elbow_angle"] = episode.min_elbow_angle
        if episode.release is not None:
            info["release_time"] = episode.release.time
            info["release_position"] = episode.release.ball_position.copy()
            info["release_velocity"] = episode.release.ball_velocity.copy()
            info["hand_velocity_at_release"] = episode.release.hand_velocity.copy()
        if episode.landing is not None:
            info["landing_point"] = episode.landing.point.copy()
            info["landed_at"] = episode.landing.level
        return info

    def _observation_bounds(self, t_max: float) -> tuple[np.ndarray, np.ndarray]:
        bounds = {
            "q_shoulder": (-np.pi, np.pi),
            "q_elbow": (-np.pi, np.pi),
            "qd_shoulder": (-_QD_BOUND, _QD_BOUND),
            "qd_elbow": (-_QD_BOUND, _QD_BOUND),
            "hand_x": (-1.0, 1.0),
            "hand_z": (-1.0, 2.0),
            "hand_vx": (-_HAND_V_BOUND, _HAND_V_BOUND),
            "hand_vz": (-_HAND_V_BOUND, _HAND_V_BOUND),
            "target_x": (0.0, 2.0),
            "target_z": (0.0, 2.0),
            "time": (0.0, t_max),
            "released": (0.0, 1.0),
        }
        lo = np.array([bounds[name][0] for name in OBSERVATION_NAMES])
        hi = np.array([bounds[name][1] for name in OBSERVATION_NAMES])
        return lo, hi


def applied_time_limit(env: Any) -> int | None:
    """The step limit of the ``TimeLimit`` wrappers around ``env`` that are resetting it now:
    the smallest ``max_episode_steps`` among the ``TimeLimit`` objects, wrapping ``env``, whose
    ``reset`` is on the call stack (None if there is none: ``env`` was reset directly, or no
    ``TimeLimit`` wraps it).

    A Gymnasium env has no link to the wrappers around it, but a wrapper's ``reset`` calls the
    env's, so while ``env`` resets, the frames above it hold every wrapper that reset it. This
    reads the limit ``gym.make`` actually applied (its ``max_episode_steps`` argument, or the
    registered one), not the registry's.
    """
    return _resets_of(env)[0]


def _resets_of(env: Any) -> tuple[int | None, int]:
    """``(applied_time_limit(env), depth)``: ``depth`` counts the frames from the caller of
    this function up to the outermost wrapper ``reset`` of ``env`` on the stack (0 if none)."""
    from gymnasium.wrappers import TimeLimit

    limit: int | None = None
    frame: FrameType | None = sys._getframe(2)
    depth = outermost = 0
    while frame is not None:
        depth += 1
        if frame.f_code.co_name == "reset":
            caller = frame.f_locals.get("self")
            if caller is not env and _wraps(caller, env):
                outermost = depth
                if isinstance(caller, TimeLimit):
                    steps = int(caller._max_episode_steps)
                    limit = steps if limit is None else min(limit, steps)
        frame = frame.f_back
    return limit, outermost


def _wraps(wrapper: Any, env: Any) -> bool:
    """Whether ``env`` is ``wrapper`` or inside it (along ``.env``)."""
    inner = wrapper
    while inner is not None:
        if inner is env:
            return True
        inner = getattr(inner, "env", None)
    return False


def warn_if_time_limit_is_short(env_id: str, horizon: int, env: Any, base: ThrowArmEnv) -> bool:
    """Warn if a ``TimeLimit`` resetting ``env`` now (:func:`applied_time_limit`) is shorter
    than ``horizon`` steps, the most an episode of ``env`` can take; returns whether it warned.
    ``base`` is the ThrowArm env underneath, whose settings the message names. A limit passed
    to ``gym.make`` as ``max_episode_steps`` that covers the horizon does not warn, nor does a
    reset of the env itself (``env.unwrapped.reset()``: no ``TimeLimit`` is involved)."""
    limit, depth = _resets_of(env)
    if limit is None or limit >= horizon:
        return False
    warnings.warn(
        f"{env_id} runs under a TimeLimit of {limit} steps, but with max_swing_time = "
        f"{base.max_swing_time} s, frame_skip = {base.frame_skip} and flight_in_one_step = "
        f"{base.flight_in_one_step} its episodes last up to {horizon} steps: pass "
        f"max_episode_steps={horizon} to gym.make, or TimeLimit will cut them short",
        stacklevel=depth + 2,  # the code that called the outermost wrapper's reset
    )
    return True


#: The constructor's keyword arguments, from its signature (one list, not three).
THROW_ARM_KWARGS = _VALID_KWARGS = tuple(
    name
    for name in inspect.signature(ThrowArmEnv.__init__).parameters
    if name not in ("self", "kwargs")
)


def _check_target_range(name: str, value: Any, bounds: tuple[float, float]) -> tuple[float, float]:
    low, high = validation.real_pair(name, value, unit="m")
    if low < bounds[0] or high > bounds[1]:
        raise ValueError(
            f"{name} = ({low}, {high}) m is out of bounds: it must lie in [{bounds[0]:.4g}, "
            f"{bounds[1]:.4g}] m (where the arm can throw is the planner's map, "
            "docs/results/throwability.md)"
        )
    return low, high
