"""ThrowArm-v0: a 2-link arm in a vertical plane throws a ball at a target."""

from __future__ import annotations

import collections
import math
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv

from throw_env import perturbations as pert
from throw_env import servo
from throw_env.assets import MODEL_PATH

# Ball-park figures for the defaults below; every one is also a constructor argument.
_FRAME_SKIP = 4  # physics steps per control step: 1 ms physics, 4 ms (250 Hz) control
_MAX_SWING_TIME = 0.8  # (seconds) without a release the episode is truncated: 200 steps
_FLIGHT_TIMEOUT = 3.0  # (seconds) after release, a flight this long ends the episode
_SUCCESS_RADIUS = 0.05  # (m)
_TARGET_DISTANCE_RANGE = (0.30, 0.55)  # (m) target x, measured from the shoulder axis
_TARGET_HEIGHT_RANGE = (0.05, 0.30)  # (m) target z (ball-centre height) above the floor
_RESET_NOISE_SCALE = 0.02  # (rad) uniform noise on the home pose
_BRAKE_GAIN = 0.05  # (N m s / rad) servo brake after release, one-step-flight mode

#: Throwable targets under the actuator limits: distance from the shoulder axis and height of
#: the ball's centre, m. Mapped by `python scripts/throwability_map.py` with the analytic
#: planner (docs/results/throwability.md); target ranges must lie inside.
THROWABLE_DISTANCE = (0.2, 0.575)
THROWABLE_HEIGHT = (0.04, 0.39)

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

_JOINTS = ("shoulder", "elbow")
_QD_BOUND = 40.0  # (rad/s) observation bound on joint speed
_HAND_V_BOUND = 20.0  # (m/s) observation bound on hand speed


class ThrowArmEnv(MujocoEnv, utils.EzPickle):
    r"""
    ## Description
    A planar 2-link arm (ROBOTIS OP3 proportions, ROBOTIS XW540-T140 servos) stands at the
    origin with its shoulder axis 0.40 m above the floor and holds a tennis ball in its hand.
    It must swing and let go so that the ball passes through a target point in the vertical
    plane in front of it, as in the FIRA HuroCup throwing events. MuJoCo is the ground truth:
    with the `"realistic"` or `"hard"` preset each episode draws friction, damping, armature,
    mass and centre-of-mass errors, ball mass, air drag, torque noise and an actuation delay
    that the analytic model in `baselines/` does not know.

    World frame: x forward, z up, joint axes along y. Joint angles: `q_shoulder` from the
    forward horizontal to the upper arm, `q_elbow` of the forearm relative to the upper arm,
    positive counter-clockwise seen from -y (positive lifts the hand).

    ## Action Space
    `Box(-1, 1, (3,), float32)`. An action outside the box is clipped to it; a NaN or infinite
    action raises `ValueError`.

    | Num | Action                                                   | Min | Max | Unit |
    |-----|----------------------------------------------------------|-----|-----|------|
    | 0   | shoulder torque, as a fraction of the stall torque 8.3 N m | -1  | 1   | 1    |
    | 1   | elbow torque, as a fraction of the stall torque 8.3 N m    | -1  | 1   | 1    |
    | 2   | release command: the ball leaves the hand when it is > 0  | -1  | 1   | 1    |

    Torque goes through the servo model before it reaches the joint: an actuation delay of
    `delay_steps` control steps, Gaussian torque noise, then the torque-speed limit of a DC
    servo: the torque available in the direction of motion falls linearly from the stall
    torque at rest to zero at the no-load speed (9.215 rad/s, MJCF `custom/no_load_speed`);
    braking torque is limited to the stall torque. The release acts at the start of the step
    in which the command first goes positive and cannot be undone.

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
    observed; they are in `info["perturbation"]`.

    ## Rewards
    `reward = reward_ctrl + reward_landing + reward_success + reward_no_release`, each in
    `info`:
    - `reward_ctrl = -ctrl_cost_weight * (a_0^2 + a_1^2)`, every step.
    - `reward_landing = -landing_error_weight * landing_error`, on the final step, where
      `landing_error` (m) is the distance from the target to where the ball crosses the
      target's height descending (or touches the floor first).
    - `reward_success = success_bonus` on the final step if `landing_error <= success_radius`.
    - `reward_no_release = -no_release_penalty` if the swing time runs out without a release.

    ## Starting State
    The `home` keyframe (upper arm 69 deg below the horizontal, elbow flexed 80 deg) plus
    uniform noise of `reset_noise_scale` rad on each joint, at rest, the ball welded to the
    hand. The target is drawn uniformly from `target_distance_range` x `target_height_range`,
    or given with `reset(options={"target": (x, z)})`. All randomness comes from the env's RNG
    (`reset(seed=...)`).

    ## Episode End
    - Termination: the ball crosses the target's height descending, or touches the floor.
      With `flight_in_one_step=True` (default) the flight is simulated inside the step that
      releases, so the agent's horizon is the swing; the arm brakes during the flight.
      Otherwise the episode goes on after release with the agent's torques.
    - Truncation: `max_swing_time` passes without a release (200 steps by default); a flight
      longer than `flight_timeout`; or the simulation going unstable (a MuJoCo warning or a
      non-finite state), flagged by `info["unstable"] = True`.

    On the final step `info` holds `target`, `release_position`, `release_velocity`,
    `hand_velocity_at_release`, `landing_point` (each (x, z) or (vx, vz), world frame; NaN if
    there was none), `landing_error` (m; inf without a landing), `is_success`, `release_time`
    (s), `peak_torque` (N m per joint, before release), `saturated_steps` (control steps in which
    the servo model clipped the torque), `unstable` and `perturbation`.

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
    | `target_distance_range`| (float, float) | `(0.30, 0.55)`  | m, from the shoulder axis            |
    | `target_height_range`  | (float, float) | `(0.05, 0.30)`  | m, ball-centre height                |
    | `success_radius`       | float       | `0.05`             | m                                    |
    | `reset_noise_scale`    | float       | `0.02`             | rad                                  |
    | `ctrl_cost_weight`     | float       | `0.001`            | per normalised torque squared        |
    | `landing_error_weight` | float       | `10.0`             | per m of landing error               |
    | `success_bonus`        | float       | `1.0`              |                                      |
    | `no_release_penalty`   | float       | `10.0`             |                                      |

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"]}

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
        camera_name: str | None = "side",
        **kwargs: Any,
    ):
        if kwargs:
            raise ValueError(
                f"unknown keyword argument(s) {sorted(kwargs)}; valid: {sorted(_VALID_KWARGS)}"
            )
        utils.EzPickle.__init__(
            self,
            xml_file=xml_file,
            preset=preset,
            perturbations=perturbations,
            frame_skip=frame_skip,
            max_swing_time=max_swing_time,
            flight_timeout=flight_timeout,
            flight_in_one_step=flight_in_one_step,
            target_distance_range=target_distance_range,
            target_height_range=target_height_range,
            success_radius=success_radius,
            reset_noise_scale=reset_noise_scale,
            ctrl_cost_weight=ctrl_cost_weight,
            landing_error_weight=landing_error_weight,
            success_bonus=success_bonus,
            no_release_penalty=no_release_penalty,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
        )
        self._ranges = pert.resolve_ranges(preset, perturbations)
        self._preset = preset
        if not (isinstance(frame_skip, int) and frame_skip >= 1):
            raise ValueError(f"frame_skip = {frame_skip!r}: must be an integer >= 1")
        for name, value in (
            ("max_swing_time", max_swing_time),
            ("flight_timeout", flight_timeout),
            ("success_radius", success_radius),
        ):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: must be a finite number > 0")
        for name, value in (
            ("reset_noise_scale", reset_noise_scale),
            ("ctrl_cost_weight", ctrl_cost_weight),
            ("landing_error_weight", landing_error_weight),
            ("success_bonus", success_bonus),
            ("no_release_penalty", no_release_penalty),
        ):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r}: must be a finite number >= 0")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r}; valid: {self.metadata['render_modes']} or None"
            )
        self._target_distance_range = _check_target_range(
            "target_distance_range", target_distance_range, THROWABLE_DISTANCE
        )
        self._target_height_range = _check_target_range(
            "target_height_range", target_height_range, THROWABLE_HEIGHT
        )
        self._max_swing_time = float(max_swing_time)
        self._flight_timeout = float(flight_timeout)
        self._flight_in_one_step = bool(flight_in_one_step)
        self._success_radius = float(success_radius)
        self._reset_noise_scale = float(reset_noise_scale)
        self._ctrl_cost_weight = float(ctrl_cost_weight)
        self._landing_error_weight = float(landing_error_weight)
        self._success_bonus = float(success_bonus)
        self._no_release_penalty = float(no_release_penalty)

        MujocoEnv.__init__(
            self,
            xml_file,
            frame_skip,
            observation_space=None,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
            default_camera_config={
                "distance": 1.9,
                "lookat": np.array([0.45, 0.0, 0.35]),
                "azimuth": 90.0,
                "elevation": -5.0,
            },
        )
        self.metadata = {**self.metadata, "render_fps": int(np.round(1.0 / self.dt))}

        m = self.model
        self._arm_qpos = np.array([m.joint(j).qposadr[0] for j in _JOINTS])
        self._arm_dofs = np.array([m.joint(j).dofadr[0] for j in _JOINTS])
        ball_joint = m.joint("ball")
        self._ball_qpos = int(ball_joint.qposadr[0])
        self._ball_dof = int(ball_joint.dofadr[0])
        self._ball_body = m.body("ball").id
        self._ball_radius = float(m.geom("ball").size[0])
        self._hand_site = m.site("hand").id
        self._grip = m.equality("grip").id
        self._link_bodies = (m.body("upper_arm").id, m.body("forearm").id)
        self._target_mocap = int(m.body_mocapid[m.body("target").id])
        self._target_disc = m.geom("target_disc").id
        self.shoulder_position = m.body("upper_arm").pos[[0, 2]].copy()
        self.torque_limit = m.actuator_ctrlrange[:, 1].copy()
        self.no_load_speed = np.asarray(m.numeric("no_load_speed").data, dtype=float).copy()
        self._home_qpos = m.key("home").qpos.copy()
        self._nominal_values = pert.NominalModelValues.read(m)
        m.geom_size[self._target_disc, 0] = self._success_radius

        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        t_max = self._max_swing_time + self._flight_timeout
        lo, hi = self._observation_bounds(t_max)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float64)
        self._obs_low, self._obs_high = lo, hi

        self._jac = np.zeros((3, m.nv))
        self._obs_buffer = np.zeros(len(OBSERVATION_NAMES))
        self._last_obs = np.zeros(len(OBSERVATION_NAMES))
        self._target = np.zeros(2)
        self._reset_target: np.ndarray | None = None  # a target given to reset(options=...)
        self.perturbation = pert.Perturbation.sample(self._ranges, np.random.default_rng(0))
        self._reset_episode_state()

    # --- Gymnasium API ----------------------------------------------------------------------

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = self._check_action(action)
        if self._done:
            raise RuntimeError("step() called after the episode ended; call reset() first")
        released_now = False
        if not self._released and action[2] > 0.0:
            self._release()
            released_now = True

        tau_command = action[:2] * self.torque_limit
        time_before = self.data.time
        self._advance(tau_command)
        terminated, truncated = False, False
        if self._released and self._landing is None:
            # The step that released is checked too: a ball let go just above the target's
            # height, falling, can pass it within this step.
            landed = self._check_landing()
            if not landed and released_now and self._flight_in_one_step:
                self._simulate_flight()
        # MuJoCo resets the state (time included) when it meets a NaN, infinite or huge
        # position, velocity or acceleration, with a warning: time going back means a blow-up.
        if self._was_reset(time_before) or not math.isfinite(float(self.data.qvel.sum())):
            self._unstable = True
        if self._unstable:
            truncated = True
        elif self._landing is not None:
            terminated = True
        elif not self._released and self.data.time >= self._max_swing_time - 1e-9:
            truncated = True
        elif self._released and self.data.time - self._release_time >= self._flight_timeout:
            truncated = True

        reward, info = self._get_rew(action, terminated, truncated)
        if terminated or truncated:
            self._done = True
            info.update(self._final_info())
        obs = self._get_obs()
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def reset_model(self) -> np.ndarray:
        rng = self.np_random
        self.perturbation = pert.Perturbation.sample(self._ranges, rng)
        pert.apply(
            self.model,
            self.data,
            self._nominal_values,
            self.perturbation,
            self._link_bodies,
            tuple(self._arm_dofs),
            self._ball_body,
        )
        # MjSetConst leaves data untouched except derived constants; start from a clean state.
        mujoco.mj_resetData(self.model, self.data)
        noise = rng.uniform(-self._reset_noise_scale, self._reset_noise_scale, size=2)
        target = self._reset_target if self._reset_target is not None else self._sample_target(rng)
        self._set_start_state(self._home_qpos[self._arm_qpos] + noise, target)
        self._reset_episode_state()
        return self._get_obs()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        target = options.pop("target", None)
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; valid: ['target']")
        self._reset_target = None if target is None else self._check_target(target)
        obs, info = super().reset(seed=seed)
        info.update(
            {
                "target": self._target.copy(),
                "perturbation": self.perturbation.as_dict(),
                "preset": self._preset,
            }
        )
        return obs, info

    def _get_reset_info(self) -> dict[str, Any]:
        return {}

    # --- Physics helpers: what MuJoCo says about the throw ------------------------------------

    @property
    def released(self) -> bool:
        """Whether the ball has left the hand."""
        return self._released

    @property
    def target(self) -> np.ndarray:
        """Target (x, z), m, world frame."""
        return self._target.copy()

    @property
    def success_radius(self) -> float:
        return self._success_radius

    @property
    def target_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``(target_distance_range, target_height_range)``, m."""
        return self._target_distance_range, self._target_height_range

    def ball_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Ball centre position (x, z) and velocity (vx, vz) in the world frame, m and m/s."""
        pos = self.data.qpos[self._ball_qpos : self._ball_qpos + 3]
        vel = self.data.qvel[self._ball_dof : self._ball_dof + 3]
        return pos[[0, 2]].copy(), vel[[0, 2]].copy()

    def hand_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Hand site position (x, z) and velocity (vx, vz), world frame; needs current
        kinematics (the env updates them after every step and reset)."""
        return self.data.site_xpos[self._hand_site][[0, 2]].copy(), self._hand_velocity()

    def _hand_velocity(self) -> np.ndarray:
        """``(vx, vz)`` of the hand site, m/s: the site Jacobian's x and z rows times qvel."""
        mujoco.mj_jacSite(self.model, self.data, self._jac, None, self._hand_site)
        return self._jac[::2] @ self.data.qvel

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint angles (rad) and speeds (rad/s): the analytic q and qd."""
        return self.data.qpos[self._arm_qpos].copy(), self.data.qvel[self._arm_dofs].copy()

    def available_torque(self, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Servo torque limits ``(low, high)`` at joint speeds ``qd``, N m
        (:func:`throw_env.servo.available_torque`)."""
        return servo.available_torque(qd, self.torque_limit, self.no_load_speed)

    # --- Internals ---------------------------------------------------------------------------

    def _reset_episode_state(self) -> None:
        self._released = False
        self._release_time: float | None = None
        self._release_position: np.ndarray | None = None
        self._release_velocity: np.ndarray | None = None
        self._hand_velocity_at_release: np.ndarray | None = None
        self._landing: np.ndarray | None = None
        self._unstable = False
        self._done = False
        self._peak_torque = np.zeros(2)
        self._saturated_steps = 0
        self._prev_ball = (0.0, 0.0, 0.0, 0.0)
        self._prev_dt = self.dt
        delay = self.perturbation.delay_steps
        self._torque_queue = collections.deque([np.zeros(2)] * delay, maxlen=delay + 1)

    def _set_start_state(self, q: np.ndarray, target: np.ndarray) -> None:
        """Arm at ``q`` at rest, the ball on the hand with the grip's pose, the target placed."""
        d = self.data
        d.qpos[self._arm_qpos] = q
        d.qvel[:] = 0.0
        mujoco.mj_kinematics(self.model, d)
        d.qpos[self._ball_qpos : self._ball_qpos + 3] = d.site_xpos[self._hand_site]
        d.qpos[self._ball_qpos + 3 : self._ball_qpos + 7] = d.xquat[self._link_bodies[1]]
        d.eq_active[self._grip] = 1
        self._target = np.asarray(target, dtype=float).copy()
        d.mocap_pos[self._target_mocap] = [self._target[0], 0.0, self._target[1]]
        mujoco.mj_forward(self.model, d)

    def _sample_target(self, rng: np.random.Generator) -> np.ndarray:
        return np.array(
            [rng.uniform(*self._target_distance_range), rng.uniform(*self._target_height_range)]
        )

    def _check_target(self, target: Any) -> np.ndarray:
        t = np.asarray(target, dtype=float)
        if t.shape != (2,) or not np.all(np.isfinite(t)):
            raise ValueError(f"target = {target!r}: must be two finite numbers (x, z) in m")
        if not (
            THROWABLE_DISTANCE[0] <= t[0] <= THROWABLE_DISTANCE[1]
            and THROWABLE_HEIGHT[0] <= t[1] <= THROWABLE_HEIGHT[1]
        ):
            raise ValueError(
                f"target = ({t[0]:.3f}, {t[1]:.3f}) m is not throwable; the throwable range is "
                f"x in {list(THROWABLE_DISTANCE)} m, z in {list(THROWABLE_HEIGHT)} m"
            )
        return t

    def _check_action(self, action: Any) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (3,):
            raise ValueError(f"action has shape {a.shape}: expected (3,) = {list(ACTION_NAMES)}")
        if not math.isfinite(a[0] + a[1] + a[2]):
            raise ValueError(
                f"action = {a.tolist()} is not finite; every entry of {list(ACTION_NAMES)} "
                "must be a finite number in [-1, 1]"
            )
        return a.clip(-1.0, 1.0)

    def _release(self) -> None:
        """Switch the grip off; log the ball's and hand's states at this instant."""
        self.data.eq_active[self._grip] = 0
        self._released = True
        self._release_time = float(self.data.time)
        self._release_position, self._release_velocity = self.ball_state()
        _, self._hand_velocity_at_release = self.hand_state()

    def _servo_torque(self, tau_command: np.ndarray) -> np.ndarray:
        """The torque the joints get: delayed, noisy, and inside the torque-speed limit."""
        self._torque_queue.append(tau_command)
        tau = self._torque_queue[0].copy()
        if self.perturbation.torque_noise > 0:
            tau += self.np_random.normal(0.0, self.perturbation.torque_noise, 2) * self.torque_limit
        applied, clipped = servo.clip_torque(
            tau, self.data.qvel[self._arm_dofs], self.torque_limit, self.no_load_speed
        )
        self._saturated_steps += int(clipped)
        return applied

    def _advance(self, tau_command: np.ndarray) -> None:
        """One control step: ``frame_skip`` physics steps at constant torque."""
        applied = self._servo_torque(tau_command)
        if not self._released:
            self._peak_torque = np.maximum(self._peak_torque, np.abs(applied))
        self._simulate(applied, self.frame_skip)

    def _simulate(self, ctrl: np.ndarray, n_steps: int) -> None:
        """``n_steps`` physics steps at constant ``ctrl``, then the derived quantities the
        observation reads (positions and the hand's Jacobian) for the new state."""
        d = self.data
        self._prev_ball = (
            float(d.qpos[self._ball_qpos]),
            float(d.qpos[self._ball_qpos + 2]),
            float(d.qvel[self._ball_dof]),
            float(d.qvel[self._ball_dof + 2]),
        )
        self._prev_dt = n_steps * self.model.opt.timestep
        d.ctrl[:] = ctrl
        mujoco.mj_step(self.model, d, nstep=n_steps)
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)

    def _was_reset(self, time_before: float) -> bool:
        """Whether MuJoCo reset a blown-up state during the last control step: it restarts time
        at 0, so time then advanced by less than ``frame_skip`` physics steps."""
        return self.data.time < time_before + (self.frame_skip - 0.5) * self.model.opt.timestep

    def _simulate_flight(self) -> None:
        """Fly the ball to its landing, one control step at a time, the arm braking."""
        n = int(math.ceil(self._flight_timeout / self.dt))
        arm = self._arm_dofs
        for _ in range(n):
            qd = self.data.qvel[arm]
            brake, _ = servo.clip_torque(
                -_BRAKE_GAIN * qd, qd, self.torque_limit, self.no_load_speed
            )
            time_before = self.data.time
            self._simulate(brake, self.frame_skip)
            if self._was_reset(time_before):
                self._unstable = True
                return
            if self._check_landing():
                return

    def _check_landing(self) -> bool:
        """Detect the ball crossing the target height descending, or reaching the floor,
        during the last control step, and record where.

        The path over the step is the cubic Hermite curve through the ball's positions and
        velocities at both ends (exact for a drag-free parabola, O(dt^4) with drag), so a
        crossing near the apex, or one that rises and falls within the step, is found too.
        """
        x0, z0, vx0, vz0 = self._prev_ball
        d = self.data
        x1, z1 = d.qpos[self._ball_qpos], d.qpos[self._ball_qpos + 2]
        vx1, vz1 = d.qvel[self._ball_dof], d.qvel[self._ball_dof + 2]
        h = self._prev_dt
        if z1 >= z0 and vz1 >= 0.0:
            return False  # still rising

        def hermite(p0: float, v0: float, p1: float, v1: float, s: float) -> float:
            s2, s3 = s * s, s * s * s
            return (
                (2 * s3 - 3 * s2 + 1) * p0
                + (s3 - 2 * s2 + s) * h * v0
                + (-2 * s3 + 3 * s2) * p1
                + (s3 - s2) * h * v1
            )

        samples = np.linspace(0.0, 1.0, 9)
        zs = [hermite(z0, vz0, z1, vz1, t) for t in samples]
        for level in (self._target[1], self._ball_radius):
            for k in range(len(samples) - 1):
                if zs[k] >= level > zs[k + 1]:  # the first descending crossing
                    lo, hi = samples[k], samples[k + 1]
                    for _ in range(40):
                        mid = 0.5 * (lo + hi)
                        if hermite(z0, vz0, z1, vz1, mid) >= level:
                            lo = mid
                        else:
                            hi = mid
                    x = hermite(x0, vx0, x1, vx1, 0.5 * (lo + hi))
                    self._landing = np.array([x, level])
                    return True
        return False

    def _get_obs(self) -> np.ndarray:
        """The observation (class docstring), built in place: this runs every control step."""
        if self._unstable:
            # The state is garbage (or MuJoCo's reset of it): report the last sound observation.
            return self._last_obs.copy()
        d, obs = self.data, self._obs_buffer
        obs[0:2] = d.qpos[self._arm_qpos]
        obs[2:4] = d.qvel[self._arm_dofs]
        obs[4:6] = d.site_xpos[self._hand_site, ::2]
        obs[6:8] = self._hand_velocity()
        obs[8:10] = self._target
        obs[10] = d.time
        obs[11] = 1.0 if self._released else 0.0
        np.clip(obs, self._obs_low, self._obs_high, out=self._last_obs)
        return self._last_obs.copy()

    def _get_rew(
        self, action: np.ndarray, terminated: bool, truncated: bool
    ) -> tuple[float, dict[str, Any]]:
        reward_ctrl = -self._ctrl_cost_weight * float(action[0] ** 2 + action[1] ** 2)
        reward_landing = 0.0
        reward_success = 0.0
        reward_no_release = 0.0
        if terminated and self._landing is not None:
            error = self._landing_error()
            reward_landing = -self._landing_error_weight * error
            reward_success = self._success_bonus if error <= self._success_radius else 0.0
        elif truncated and not self._released and not self._unstable:
            reward_no_release = -self._no_release_penalty
        info = {
            "reward_ctrl": reward_ctrl,
            "reward_landing": reward_landing,
            "reward_success": reward_success,
            "reward_no_release": reward_no_release,
            "released": self._released,
            "sim_time": float(self.data.time),
        }
        return reward_ctrl + reward_landing + reward_success + reward_no_release, info

    def _landing_error(self) -> float:
        return float(np.linalg.norm(self._landing - self._target))

    def _final_info(self) -> dict[str, Any]:
        landed = self._landing is not None
        error = self._landing_error() if landed else float("inf")
        nan2 = np.full(2, np.nan)
        return {
            "target": self._target.copy(),
            "release_position": nan2 if self._release_position is None else self._release_position,
            "release_velocity": nan2 if self._release_velocity is None else self._release_velocity,
            "hand_velocity_at_release": nan2
            if self._hand_velocity_at_release is None
            else self._hand_velocity_at_release,
            "landing_point": self._landing.copy() if landed else nan2,
            "landing_error": error,
            "is_success": bool(landed and error <= self._success_radius),
            "release_time": float("nan") if self._release_time is None else self._release_time,
            "peak_torque": self._peak_torque.copy(),
            "saturated_steps": self._saturated_steps,
            "unstable": self._unstable,
            "perturbation": self.perturbation.as_dict(),
        }

    def _observation_bounds(self, t_max: float) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array(
            [-np.pi, -np.pi, -_QD_BOUND, -_QD_BOUND, -1.0, -1.0]
            + [-_HAND_V_BOUND, -_HAND_V_BOUND, 0.0, 0.0, 0.0, 0.0]
        )
        hi = np.array(
            [np.pi, np.pi, _QD_BOUND, _QD_BOUND, 1.0, 2.0]
            + [_HAND_V_BOUND, _HAND_V_BOUND, 2.0, 2.0, t_max, 1.0]
        )
        return lo, hi


_VALID_KWARGS = (
    "xml_file",
    "preset",
    "perturbations",
    "frame_skip",
    "max_swing_time",
    "flight_timeout",
    "flight_in_one_step",
    "target_distance_range",
    "target_height_range",
    "success_radius",
    "reset_noise_scale",
    "ctrl_cost_weight",
    "landing_error_weight",
    "success_bonus",
    "no_release_penalty",
    "render_mode",
    "width",
    "height",
    "camera_name",
)


def _check_target_range(
    name: str, value: tuple[float, float], throwable: tuple[float, float]
) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} = {value!r}: must be (low, high) in m") from exc
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ValueError(f"{name} = {value!r}: must be finite with low <= high")
    if low < throwable[0] or high > throwable[1]:
        raise ValueError(
            f"{name} = ({low}, {high}) m is outside what the arm can throw to: the throwable "
            f"range is {list(throwable)} m"
        )
    return low, high
