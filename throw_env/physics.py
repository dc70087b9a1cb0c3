"""The simulator side of a throw, in the style of dm_control's ``Physics``: MuJoCo's model and
data, MJCF names resolved to ids once, and named queries and commands.

:class:`ThrowArmPhysics` answers what the environment, the planner, the wrappers and the
recorder ask of the simulation (joint, hand and ball state, whether the ball has left the
hand), runs the actuator step through the servo bus, and flies the ball to its landing. It
knows nothing of rewards, observations or episodes: that is the env's job.

Frames and units: world frame, x forward, z up, joint axes along y; positions ``(x, z)`` in m,
velocities in m/s, angles in rad, torques in N m, time in s.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
from collections.abc import Iterator, Sequence
from typing import Any, Literal, NamedTuple

import mujoco
import numpy as np

from throw_env import ballistics, servo
from throw_env import perturbations as pert
from throw_env.servo import ServoBus, ServoCurve, available_torque

#: MJCF names the physics resolves (one source: the model file).
ARM_JOINTS = ("shoulder", "elbow")
LINK_BODIES = ("upper_arm", "forearm")
BALL_JOINT = "ball"
BALL_BODY = "ball"
BALL_GEOM = "ball"
HAND_SITE = "hand"
GRIP = "grip"
TARGET_BODY = "target"
TARGET_DISC = "target_disc"
HOME_KEY = "home"

_BRAKE_GAIN = 0.05  # (N m s / rad) servo brake after release, while the ball flies


@dataclasses.dataclass(frozen=True)
class Release:
    """The instant the grip opened: time (s), the ball's position and velocity and the hand's
    velocity (``(x, z)``, m and m/s)."""

    time: float
    ball_position: np.ndarray
    ball_velocity: np.ndarray
    hand_velocity: np.ndarray


#: What a landing crossed: the target's height, or the floor's (in this order of priority).
LandingLevel = Literal["target", "floor"]
LANDING_LEVELS: tuple[LandingLevel, ...] = ("target", "floor")


@dataclasses.dataclass(frozen=True)
class Landing:
    """Where the flight ended: the ball's centre crossed ``point[1]`` descending at ``time``,
    at the task's ``level``: ``"target"`` (the target's height; on the basket, the rim's plane)
    or ``"floor"`` (a ball resting on it, a radius up). Compare ``level``, not heights."""

    point: np.ndarray  # (x, z), m
    time: float  # s, simulation time
    level: LandingLevel = "target"


class Flight(NamedTuple):
    """The ball's simulated path from release: ``times`` (s, ``(n,)``) and ``points``
    (``(x, z)`` m, ``(n, 2)``), sampled at release, at the end of every control step and at the
    landing (the last point, if it landed). A named tuple of arrays, so that Gymnasium's
    ``data_equivalence`` compares two of them."""

    times: np.ndarray
    points: np.ndarray


class ThrowArmPhysics:
    """Named access to a ThrowArm MuJoCo model and its data.

    Args:
        model: the compiled MJCF (the env's live model: perturbations are written into it).
        data: its data.
        frame_skip: physics steps per control step.

    Attributes:
        nominal_model: a copy of ``model`` as compiled, before any perturbation: what the
            analytic controller believes.
        shoulder_position: the shoulder axis ``(x, z)``, m.
        servo_curve: the servo's datasheet points (:class:`throw_env.servo.ServoCurve`).
        supply_voltage: the nominal model's supply voltage, V.
        torque_limit: the servos' stall torque per joint at that voltage, N m (the actuator
            ``ctrlrange``): what a normalised torque command of 1 asks for.
        no_load_speed: the servos' no-load speed per joint at that voltage, rad/s.
        ball_radius: m.
        bus: this episode's :class:`throw_env.servo.ServoBus` (its limits follow the episode's
            supply voltage).

    Raises:
        ValueError: if the MJCF's actuator range is not the servo curve's stall torque at the
            model's supply voltage (the two must agree: one is the datasheet, one its use).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, frame_skip: int):
        self.model = model
        self.data = data
        self.frame_skip = int(frame_skip)
        self._timestep = float(model.opt.timestep)  # s; fixed once compiled
        self.nominal_model = copy.copy(model)  # an independent copy
        m = model
        self._arm_qpos = np.array([m.joint(j).qposadr[0] for j in ARM_JOINTS])
        self._arm_dofs = np.array([m.joint(j).dofadr[0] for j in ARM_JOINTS])
        self.arm_dofs: tuple[int, int] = (int(self._arm_dofs[0]), int(self._arm_dofs[1]))
        ball_joint = m.joint(BALL_JOINT)
        self._ball_qpos = int(ball_joint.qposadr[0])
        self._ball_dof = int(ball_joint.dofadr[0])
        self._ball_body = m.body(BALL_BODY).id
        self._ball_geom = m.geom(BALL_GEOM).id
        self.ball_radius = float(m.geom(BALL_GEOM).size[0])
        self._hand_site = m.site(HAND_SITE).id
        self._grip = m.equality(GRIP).id
        self._link_bodies = (m.body(LINK_BODIES[0]).id, m.body(LINK_BODIES[1]).id)
        self._forearm = self._link_bodies[1]
        self._target_mocap = int(m.body_mocapid[m.body(TARGET_BODY).id])
        self._target_disc = m.geom(TARGET_DISC).id
        self.shoulder_position = m.body(LINK_BODIES[0]).pos[[0, 2]].copy()
        self.servo_curve = ServoCurve.from_mjmodel(m)
        self.supply_voltage = float(m.numeric(servo.SUPPLY_VOLTAGE).data[0])
        stall, no_load = servo.nominal_limits(m)
        self.torque_limit = np.array([m.actuator(j).ctrlrange[1] for j in ARM_JOINTS], float)
        if not np.allclose(self.torque_limit, stall, rtol=1e-6):
            raise ValueError(
                f"the MJCF's actuator ctrlrange {self.torque_limit.tolist()} N m is not the servo's "
                f"stall torque {stall:.4g} N m at its supply voltage {self.supply_voltage} V"
            )
        self.no_load_speed = np.full(2, no_load)
        self.joint_range = np.array([m.joint(j).range for j in ARM_JOINTS], dtype=float)
        self.home_q = m.key(HOME_KEY).qpos[self._arm_qpos].copy()
        self.bus = ServoBus(self.torque_limit, self.no_load_speed)
        self._nominal_values = pert.NominalModelValues.read(m)
        self._jac = np.zeros((3, m.nv))
        # Views into MjData, taken once (MuJoCo never reallocates them): the per-step queries
        # read them with plain indexing, a few hundred nanoseconds each.
        self._qpos, self._qvel, self._ctrl = data.qpos, data.qvel, data.ctrl
        self._eq_active, self._site_xpos = data.eq_active, data.site_xpos
        self._warmstart = data.qacc_warmstart
        self._q1, self._q2 = (int(i) for i in self._arm_qpos)
        self._w1, self._w2 = (int(i) for i in self._arm_dofs)
        #: The speeds a blow-up check reads (:meth:`state_is_finite`): the arm's two joints and
        #: the ball's x and z.
        self.checked_dofs: tuple[int, int, int, int] = (
            self._w1,
            self._w2,
            self._ball_dof,
            self._ball_dof + 2,
        )
        #: s: a control step that advanced time by less than this met a blown-up state, which
        #: MuJoCo reset to time 0 (:meth:`was_reset`).
        self.least_control_advance = (self.frame_skip - 0.5) * self._timestep
        self.ball_before_step = (0.0, 0.0, 0.0, 0.0)
        self.last_step_duration = self.control_dt
        self._path_t: list[float] = []
        self._path_p: list[tuple[float, float]] = []
        self.release_delay = 0.0  # s from the release command's arrival to the grip opening
        self._release_at: float | None = None  # s, when the grip opens (a command arrived)
        self.release_state: Release | None = None

    # --- Timing -----------------------------------------------------------------------------

    @property
    def control_dt(self) -> float:
        """One control step, s: ``frame_skip`` physics steps."""
        return self._timestep * self.frame_skip

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return float(self.data.time)

    # --- Queries ----------------------------------------------------------------------------

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint angles (rad) and speeds (rad/s): the analytic q and qd."""
        return self._qpos[self._arm_qpos], self._qvel[self._arm_dofs]

    @property
    def elbow_angle(self) -> float:
        """q_elbow, rad (0: the straight-arm singularity)."""
        return self._qpos.item(self._q2)

    def arm_state(self, out: np.ndarray) -> None:
        """Write ``(q_shoulder, q_elbow, qd_shoulder, qd_elbow, hand_x, hand_z, hand_vx,
        hand_vz)`` (rad, rad/s, m, m/s) into ``out[0:8]``: the observation's arm part, the
        per-step fast path of :meth:`joint_state` and :meth:`hand_state`."""
        q, v, jac = self._qpos.item, self._qvel.item, self._jac
        c1, c2 = self._w1, self._w2
        w1, w2 = v(c1), v(c2)
        hand = self._site_xpos.item
        mujoco.mj_jacSite(self.model, self.data, jac, None, self._hand_site)
        # The hand's velocity J qd: the site is on the forearm, so only the arm's two columns
        # of its Jacobian are non-zero (equal, to the bit, to the full product).
        j = jac.item
        out[:8] = (
            q(self._q1), q(self._q2), w1, w2,
            hand(self._hand_site, 0), hand(self._hand_site, 2),
            j(0, c1) * w1 + j(0, c2) * w2, j(2, c1) * w1 + j(2, c2) * w2,
        )  # fmt: skip

    def hand_position(self) -> np.ndarray:
        """The hand site ``(x, z)``, m (current kinematics)."""
        return self.data.site_xpos[self._hand_site, ::2].copy()

    def hand_velocity(self) -> np.ndarray:
        """The hand site's ``(vx, vz)``, m/s: the site Jacobian's x and z rows times qvel."""
        mujoco.mj_jacSite(self.model, self.data, self._jac, None, self._hand_site)
        return self._jac[::2] @ self.data.qvel

    def hand_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Hand site position (x, z) and velocity (vx, vz)."""
        return self.hand_position(), self.hand_velocity()

    def elbow_position(self) -> np.ndarray:
        """The elbow axis ``(x, z)``, m."""
        return self.data.xpos[self._forearm, ::2].copy()

    def ball_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Ball centre position (x, z) and velocity (vx, vz)."""
        pos = self.data.qpos[self._ball_qpos : self._ball_qpos + 3]
        vel = self.data.qvel[self._ball_dof : self._ball_dof + 3]
        return pos[[0, 2]].copy(), vel[[0, 2]].copy()

    def _ball_tuple(self) -> tuple[float, float, float, float]:
        q, v, i, j = self._qpos.item, self._qvel.item, self._ball_qpos, self._ball_dof
        return q(i), q(i + 2), v(j), v(j + 2)

    @property
    def released(self) -> bool:
        """Whether the grip is off (the ball has left the hand)."""
        return not self._eq_active[self._grip]

    @property
    def applied_torque(self) -> np.ndarray:
        """The joint torques of the last control step, N m (after the servo bus)."""
        return self._ctrl[:2].copy()

    def available_torque(self, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Servo torque limits ``(low, high)`` at joint speeds ``qd``, N m."""
        return available_torque(qd, self.torque_limit, self.no_load_speed)

    # --- Set-up -----------------------------------------------------------------------------

    def apply_perturbation(self, perturbation: pert.Perturbation) -> None:
        """Write one episode's perturbation into the live model, from the nominal values, and
        reset the servo bus for it: its delay, noise, and the torque-speed line at the episode's
        supply voltage (which also bounds MuJoCo's actuator range)."""
        pert.apply(
            self.model,
            self.data,
            self._nominal_values,
            perturbation,
            self._link_bodies,
            self.arm_dofs,
            self._ball_body,
            self._ball_geom,
        )
        stall, no_load = self.limits_at(perturbation.supply_voltage_offset)
        self.bus.reset(perturbation.delay_steps, perturbation.torque_noise, stall, no_load)
        self.model.actuator_ctrlrange[:, 0] = -stall
        self.model.actuator_ctrlrange[:, 1] = stall

    def limits_at(self, voltage_offset: float) -> tuple[np.ndarray, np.ndarray]:
        """``(stall torque, no-load speed)`` per joint (N m, rad/s) with the supply voltage
        ``voltage_offset`` V away from the model's.

        Raises:
            ValueError: if that voltage is outside the servo's input range.
        """
        stall, no_load = self.servo_curve.at(self.supply_voltage + voltage_offset)
        return np.full(2, stall), np.full(2, no_load)

    def set_target_marker(self, target: np.ndarray, radius: float) -> None:
        """Move the target marker to ``(x, z)`` and size its disc (visual only)."""
        self.data.mocap_pos[self._target_mocap] = [target[0], 0.0, target[1]]
        self.model.geom_size[self._target_disc, 0] = radius

    def set_start_state(self, q: np.ndarray) -> None:
        """The arm at rest at ``q``, the ball held in the hand with the grip's pose."""
        d = self.data
        d.qpos[self._arm_qpos] = q
        d.qvel[:] = 0.0
        mujoco.mj_kinematics(self.model, d)
        d.qpos[self._ball_qpos : self._ball_qpos + 3] = d.site_xpos[self._hand_site]
        d.qpos[self._ball_qpos + 3 : self._ball_qpos + 7] = d.xquat[self._forearm]
        d.eq_active[self._grip] = 1
        mujoco.mj_forward(self.model, d)
        self.ball_before_step = self._ball_tuple()
        self.last_step_duration = self.control_dt
        self._path_t, self._path_p = [], []
        self._release_at = None
        self.release_state = None

    def snapshot(self) -> dict[str, Any]:
        """Everything needed to continue this simulation elsewhere (with the same model
        perturbation applied first): MuJoCo's integration state, the target marker, the servo
        bus and the recorded flight."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        return {
            "mj_state": state,
            "target_marker": self.data.mocap_pos.copy(),
            "target_radius": float(self.model.geom_size[self._target_disc, 0]),
            "bus": copy.deepcopy(self.bus),
            "ball_before_step": self.ball_before_step,
            "last_step_duration": self.last_step_duration,
            "path": (list(self._path_t), list(self._path_p)),
            "release": (self.release_delay, self._release_at, self.release_state),
        }

    def restore(self, snapshot: dict[str, Any]) -> None:
        """Continue from a :meth:`snapshot` (apply the same perturbation first)."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        mujoco.mj_setState(self.model, self.data, snapshot["mj_state"], spec)
        self.data.mocap_pos[:] = snapshot["target_marker"]
        self.model.geom_size[self._target_disc, 0] = snapshot["target_radius"]
        mujoco.mj_forward(self.model, self.data)
        self.bus = copy.deepcopy(snapshot["bus"])
        self.ball_before_step = snapshot["ball_before_step"]
        self.last_step_duration = snapshot["last_step_duration"]
        self._path_t = list(snapshot["path"][0])
        self._path_p = list(snapshot["path"][1])
        self.release_delay, self._release_at, self.release_state = snapshot["release"]

    # --- Commands ---------------------------------------------------------------------------

    def release(self) -> None:
        """Open the grip now (current kinematics); record the instant in ``release_state``. The
        ball's path is recorded from here on."""
        p, v = self.ball_state()
        self.release_state = Release(self.time, p, v, self.hand_velocity())
        self.data.eq_active[self._grip] = 0
        self._path_t, self._path_p = [self.time], [(float(p[0]), float(p[1]))]
        self._release_at = None

    def actuate(
        self, tau_command: Sequence[float], release_command: bool, rng: np.random.Generator
    ) -> tuple[float, float]:
        """One control step: the command through the servo bus, then ``frame_skip`` physics
        steps at the torque the joints get (:meth:`actuate_transmitted`). Returns the torque,
        N m."""
        v = self._qvel.item
        applied, release_arrives = self.bus.transmit(
            tau_command, release_command, (v(self._w1), v(self._w2)), rng
        )
        self.actuate_transmitted(applied, release_arrives)
        return applied

    def actuate_transmitted(self, applied: Sequence[float], release_arrives: bool) -> None:
        """The physics of one control step, with the servo bus's output given: ``frame_skip``
        physics steps at joint torque ``applied`` (N m). A release command that arrives
        (``release_arrives``, ``delay_steps`` after it was sent) opens the grip
        ``release_delay`` s after it, at the nearest physics step, in this control step or a
        later one.

        Each control step starts MuJoCo's constraint solver cold (``qacc_warmstart`` zeroed),
        as ``mujoco.rollout`` starts each rollout: the step is then a function of the state
        and the torque alone, so the native vector env, which steps its arms' held swings with
        ``mujoco.rollout``, plays the single env's episodes to the bit. (The warm start is only
        the solver's first guess: a cold start moves the state by about 1e-14 with the grip's
        weld alone and by less than the solver's tolerance with friction loss; over 40 baseline
        throws per preset the landings moved by at most 1e-10 m under ``realistic`` and
        1e-9 m under ``hard``.)"""
        self._warmstart[:] = 0.0
        if release_arrives and self._release_at is None and not self.released:
            self._release_at = self.time + self.release_delay
        n = self.frame_skip
        if self._release_at is not None:
            k = int(round((self._release_at - self.time) / self._timestep))
            if k < n:  # the grip opens within this control step, after k physics steps
                if k > 0:
                    self.step(applied, max(0, k))
                self.release()
                n -= max(0, k)
        if n > 0:
            self.step(applied, n)

    @property
    def releasing(self) -> bool:
        """Whether the grip is open or opening: the ball has left the hand, or a release command
        has arrived and the grip opens at its time (no control step from here keeps it shut)."""
        return self.released or self._release_at is not None

    def step(self, ctrl: Sequence[float], n_steps: int, kinematics: bool = True) -> None:
        """``n_steps`` physics steps at constant joint torque ``ctrl``, then (unless told not to)
        the kinematics the queries read (positions and the hand's Jacobian) for the new state."""
        d = self.data
        self.ball_before_step = self._ball_tuple()
        self.last_step_duration = n_steps * self._timestep
        self._ctrl[:] = ctrl
        mujoco.mj_step(self.model, d, nstep=n_steps)
        if kinematics:
            self.update_kinematics()
        if self._path_t:
            q, i = self._qpos.item, self._ball_qpos
            self._path_t.append(d.time)
            self._path_p.append((q(i), q(i + 2)))

    def update_kinematics(self) -> None:
        """Positions and the quantities Jacobians need, for the current state (MuJoCo's step
        leaves them at the start of its last step)."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def was_reset(self, time_before: float) -> bool:
        """Whether MuJoCo reset a blown-up state since ``time_before``: it restarts time at 0
        (with a warning) when it meets a NaN, infinite or huge state, so time then advanced by
        less than one control step."""
        return self.data.time < time_before + self.least_control_advance

    def state_is_finite(self) -> bool:
        """Whether the arm's and the ball's speeds are finite after the last step (MuJoCo finds a
        blow-up in the last physics step of a control step only at the next one)."""
        v, (a, b, c, d) = self._qvel.item, self.checked_dofs
        return math.isfinite(v(a) + v(b) + v(c) + v(d))

    # --- The flight -------------------------------------------------------------------------

    def landing_in_last_step(self, levels: tuple[float, ...]) -> Landing | None:
        """Where the ball passed down through one of ``levels`` (heights, m, in priority order:
        the target's, then the floor's, named by :data:`LANDING_LEVELS`) during the last
        :meth:`step`, if it did (:func:`throw_env.ballistics.descending_crossing`)."""
        if self.last_step_duration <= 0.0:
            return None
        crossing = ballistics.descending_crossing(
            self.ball_before_step, self._ball_tuple(), self.last_step_duration, levels
        )
        if crossing is None:
            return None
        t0 = self.time - self.last_step_duration
        return Landing(
            point=np.array([crossing.x, crossing.level]),
            time=t0 + crossing.fraction * self.last_step_duration,
            level=LANDING_LEVELS[min(crossing.index, len(LANDING_LEVELS) - 1)],
        )

    def fly(self, levels: tuple[float, ...], timeout: float) -> tuple[Landing | None, bool]:
        """Fly the released ball, one control step at a time, until it passes down through one
        of ``levels``, or for at most ``timeout`` s. The servos brake the arm meanwhile: a
        viscous brake of ``_BRAKE_GAIN`` N m s/rad, added to the joints' damping for the
        flight (so MuJoCo applies it every physics step), with no torque command.

        This is the simulator's hot loop (a third of a throw's physics): per control step it
        reads the ball's height and speed, records the path, and runs the full crossing check
        (:func:`throw_env.ballistics.descending_crossing`) only when the ball may have reached a
        level.

        Returns:
            ``(landing, unstable)``: the landing (``None`` after a timeout or a blow-up) and
            whether MuJoCo had to reset a blown-up state.
        """
        model, data, qpos, qvel = self.model, self.data, self._qpos, self._qvel
        n = self.frame_skip
        ix, jx = self._ball_qpos, self._ball_dof
        top = max(levels)
        reach = ballistics.HERMITE_BOUND * n * self._timestep
        path_t, path_p = self._path_t, self._path_p
        x0, z0, vx0, vz0 = self._ball_tuple()
        at_least = (n - 0.5) * self._timestep
        t0 = data.time
        pos, vel = qpos.item, qvel.item  # Python floats straight from the arrays
        with self.braking():
            for _ in range(int(math.ceil(timeout / self.control_dt))):
                mujoco.mj_step(model, data, nstep=n)
                t1 = data.time
                if t1 < t0 + at_least:
                    return None, True  # MuJoCo reset a blown-up state
                x1, z1, vz1 = pos(ix), pos(ix + 2), vel(jx + 2)
                path_t.append(t1)
                path_p.append((x1, z1))
                if min(z0, z1) - reach * (max(0.0, -vz0) + max(0.0, vz1)) < top:
                    self.ball_before_step = (x0, z0, vx0, vz0)
                    self.last_step_duration = n * self._timestep
                    landing = self.landing_in_last_step(levels)
                    if landing is not None:
                        return landing, False
                x0, z0, vx0, vz0, t0 = x1, z1, vel(jx), vz1, t1
            return None, False

    @contextlib.contextmanager
    def braking(self) -> Iterator[None]:
        """While the ball flies: no torque command, and the servos' brake, a viscous
        ``_BRAKE_GAIN`` N m s/rad added to the joints' damping (so MuJoCo applies it every
        physics step); on leaving, the damping as it was and the kinematics of the state."""
        damping = self.model.dof_damping
        arm = list(self.arm_dofs)
        saved = damping[arm].copy()
        damping[arm] = saved + _BRAKE_GAIN
        self._ctrl[:] = 0.0
        try:
            yield
        finally:
            damping[arm] = saved
            self.update_kinematics()

    def flight(self, landing: Landing | None) -> Flight:
        """The ball's recorded path since release, cut at ``landing`` (which becomes its last
        point) when there is one."""
        times = np.array(self._path_t, dtype=float)
        points = np.array(self._path_p, dtype=float).reshape(-1, 2)
        if landing is not None:
            keep = times < landing.time
            times = np.append(times[keep], landing.time)
            points = np.vstack([points[keep], landing.point[None]])
        return Flight(times=times, points=points)
