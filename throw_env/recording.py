"""Record ThrowArm episodes to a Rerun ``.rrd`` file, one wrapper around the env.

    import gymnasium as gym
    import throw_env
    from baselines.policy import AnalyticThrowPolicy

    env = gym.make("ThrowArm-v0")
    policy = AnalyticThrowPolicy(env)
    env = throw_env.RerunRecorder(env, "recordings/throwarm.rrd", reference_fn=policy.reference)
    try:
        for seed in range(3):
            obs, info = env.reset(seed=seed)
            done = False
            while not done:
                obs, reward, terminated, truncated, info = env.step(policy(obs))
                done = terminated or truncated
    finally:
        env.close()  # flushes; the file stays valid after Ctrl-C too

View it with ``rerun recordings/throwarm.rrd`` (or ``rerun --serve-web ...`` on a machine without
a display).

## Timelines
- ``step`` (sequence): the global index of the ``env.step`` call, counted from 0 over all
  episodes of this recorder. An episode's reset state shares the value of its first step.
- ``episode`` (sequence): the episode index, 0 for the first ``reset``. Episodes share one entity
  tree; this timeline (and ``step``) tells them apart: on ``episode`` each value shows that
  episode's final state, on ``step`` the episodes play one after another (the blueprint's default).
- ``sim_time`` (duration, s): the env's ``data.time``, which restarts at 0 every episode, so on
  this timeline several episodes lie on top of each other. Use it for a one-episode recording.

## Entities (3D in the x-z plane, y = 0; m)
| path                          | archetype          | when                                        |
|-------------------------------|--------------------|---------------------------------------------|
| ``world``                     | ViewCoordinates    | static: right-handed, z up                  |
| ``world/floor``               | LineStrips3D       | static: the floor line, 0.1 m ticks         |
| ``world/arm/shoulder``        | Points3D           | static: the shoulder axis                   |
| ``world/arm/links``           | LineStrips3D       | reset, every step: shoulder -> elbow -> hand |
| ``world/arm/joints``          | Points3D           | reset, every step: elbow and hand           |
| ``world/ball``                | Points3D           | reset, every step (+ the drawn flight)      |
| ``world/ball/trail``          | LineStrips3D       | with ``world/ball``: its path so far        |
| ``world/target``              | Points3D           | reset                                       |
| ``world/target/success_radius`` | LineStrips3D     | reset: circle of ``success_radius``         |
| ``world/release``             | Points3D           | release (cleared at reset)                  |
| ``world/release/velocity``    | Arrows3D           | release: velocity x 0.1 s                   |
| ``world/landing``             | Points3D           | landing (cleared at reset)                  |
| ``plots/q/{shoulder,elbow}``  | Scalars (rad)      | every step, after it                        |
| ``plots/q_d/{shoulder,elbow}``| Scalars (rad)      | every step with a reference, at its start   |
| ``plots/tau/{joint}/command`` | Scalars (N m)      | every step, at its start (no residual info) |
| ``plots/tau/{joint}/base``, ``.../residual`` | Scalars (N m) | instead, when ``info`` has them     |
| ``plots/landing_error``       | Scalars (m)        | the final step of an episode that landed    |
| ``events``                    | TextLog            | episode start, release, landing, end        |

A step's torque and reference act from the start of the step, so they are logged at the
``sim_time`` before it; the state (``q``, arm, ball) is logged at the ``sim_time`` after it.
``command`` is the clipped action times ``torque_limit``: the torque asked for, before the servo
model's delay, noise and torque-speed limit. With a residual wrapper the recorder sees the
residual action, so it logs ``info["base_torque"]`` and ``info["residual_torque"]`` instead.

## Residual wrappers (``agents.residual``)
- Around ``ThrowArmResidual-v0`` (per-step torque residual): the recorder logs
  ``plots/tau/{joint}/base`` and ``.../residual`` from the wrapper's ``info``; pass
  ``reference_fn=env.get_wrapper_attr("base_policy").reference`` for q_d.
- Inside ``ReleaseResidualWrapper`` (one env step = one whole throw), i.e.
  ``ReleaseResidualWrapper(RerunRecorder(gym.make("ThrowArm-v0"), path))``: the recorder then
  sees every control step of the throw.

## The flight
With ``flight_in_one_step=True`` the step that releases simulates the whole flight internally and
the env keeps no path of it. The recorder *draws* the flight: the drag-free arc from
``release_position`` with ``release_velocity`` under the model's gravity, sampled every control
step ``dt``, with a linear correction (zero at release, growing with time) so that it ends exactly
at ``info["landing_point"]``; it is spread over the ``sim_time`` between release and the end of
the step. The last logged ``world/ball`` position is ``info["landing_point"]`` in every mode
(float32, as Rerun stores positions).

## Batching and safety
Per-step data is buffered and sent with ``send_columns`` at the end of each episode, then the
stream is flushed. One ``log`` call costs 50-130 us here: logging the same entities per step
with ``log`` cost 1.7x the rollout (env step + AnalyticThrowPolicy); buffered, the recorder
costs about 0.3x.
``close()`` sends a partial episode, flushes and disconnects; it also runs at interpreter exit
(``atexit``), so a ``KeyboardInterrupt`` leaves a valid file whether or not the caller's
``finally`` calls ``close()``.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import os
import signal
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

APPLICATION_ID = "throwarm"
_JOINTS = ("shoulder", "elbow")
_FLOOR_X = (-0.3, 1.0)  # (m) extent of the floor line
_FLOOR_TICK = 0.1  # (m) spacing of the floor's tick marks
_TICK_HEIGHT = 0.01  # (m)
_CIRCLE_POINTS = 65  # vertices of the success-radius circle (closed)
_ARROW_SCALE = 0.1  # (s) release-velocity arrow length per m/s
_LINK_RADIUS = 0.006  # (m) drawing radius of the links
_JOINT_RADIUS = 0.012  # (m)
_MARKER_RADIUS = 0.01  # (m) target, release and landing points
_TRAIL_RADIUS = 0.002  # (m)

_JOINT_COLORS = {"shoulder": (31, 119, 180), "elbow": (255, 127, 14)}
_PLANNED_COLORS = {"shoulder": (140, 190, 230), "elbow": (255, 195, 140)}
_TORQUE_COLORS = {
    "command": {"shoulder": (31, 119, 180), "elbow": (255, 127, 14)},
    "base": {"shoulder": (31, 119, 180), "elbow": (255, 127, 14)},
    "residual": {"shoulder": (44, 160, 44), "elbow": (214, 39, 40)},
}
_ARM_COLOR = (60, 60, 70)
_BALL_COLOR = (217, 242, 51)
_TARGET_COLOR = (230, 38, 38)
_RELEASE_COLOR = (40, 120, 255)
_LANDING_COLOR = (148, 103, 189)
_FLOOR_COLOR = (120, 120, 120)

ReferenceFn = Callable[[], Any]


def _check_path(path: Any) -> Path:
    """The output path, or ``ValueError`` saying what is wrong and what is allowed."""
    if not isinstance(path, str | os.PathLike):
        raise ValueError(f"path = {path!r}: must be a str or os.PathLike ending in '.rrd'")
    p = Path(path).expanduser()
    rule = "a '.rrd' file in an existing, writable directory"
    if p.suffix != ".rrd":
        raise ValueError(
            f"path = '{p}': suffix {p.suffix or '(none)'!r} is not allowed; need {rule}"
        )
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"path = '{p}': directory '{parent}' does not exist; need {rule}")
    if p.is_dir():
        raise ValueError(f"path = '{p}' is a directory; need {rule}")
    if p.exists() and not os.access(p, os.W_OK):
        raise ValueError(f"path = '{p}' exists and is not writable; need {rule}")
    try:  # os.access says yes to root on a read-only file system: try for real
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise ValueError(f"path = '{p}': cannot write in '{parent}' ({exc}); need {rule}") from exc
    return p


def _xyz(xz: np.ndarray) -> np.ndarray:
    """(..., 2) x-z points to (..., 3) world points at y = 0."""
    xz = np.asarray(xz, dtype=float)
    return np.stack([xz[..., 0], np.zeros(xz.shape[:-1]), xz[..., 1]], axis=-1)


def _circle(center: np.ndarray, radius: float) -> np.ndarray:
    angle = np.linspace(0.0, 2.0 * np.pi, _CIRCLE_POINTS)
    return _xyz(np.asarray(center) + radius * np.stack([np.cos(angle), np.sin(angle)], axis=-1))


def _finite(v: Any) -> bool:
    return v is not None and bool(np.all(np.isfinite(np.asarray(v, dtype=float))))


def _prefix_strips(points: np.ndarray) -> pa.Array:
    """Row k = the strip ``points[: k + 1]``, built as one Arrow list array: a list of n numpy
    strips costs Rerun a conversion per strip (about 20 ms for a 200-row episode)."""
    n = len(points)
    strip_type = rr.components.LineStrip3DBatch([[[0.0, 0.0, 0.0]]]).as_arrow_array().type
    lengths = np.arange(1, n + 1)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    # the flattened prefixes: 0; 0 1; 0 1 2; ...
    index = np.arange(offsets[-1]) - np.repeat(offsets[:-1], lengths)
    values = pa.array(points[index].astype(np.float32).reshape(-1), type=pa.float32())
    inner = pa.FixedSizeListArray.from_arrays(values, type=strip_type.value_type)
    return pa.ListArray.from_arrays(pa.array(offsets, type=pa.int32()), inner, type=strip_type)


def drawn_flight(
    release_position: np.ndarray,
    release_velocity: np.ndarray,
    landing_point: np.ndarray,
    gravity_z: float,
    sample_dt: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The drawn flight: ``(s, points)``, times since release (s, ``(n,)``) and x-z points (m,
    ``(n, 2)``), excluding the release point itself and ending exactly at ``landing_point``.

    ``p(s) = p_r + v_r s + g s^2 / 2``, drag-free; ``s*`` is when ``p_z`` comes down to the
    landing height, and the drawn point is ``p(s) + (s / s*) (landing_point - p(s*))``.
    Without such a crossing (the ball never rose that high drag-free), a straight line is drawn.
    """
    p0 = np.asarray(release_position, dtype=float)
    v0 = np.asarray(release_velocity, dtype=float)
    landing = np.asarray(landing_point, dtype=float)
    g = np.array([0.0, gravity_z])
    a, b, c = 0.5 * gravity_z, v0[1], p0[1] - landing[1]
    disc = b * b - 4.0 * a * c
    if a < 0.0 and disc >= 0.0:
        s_end = (-b - math.sqrt(disc)) / (2.0 * a)  # the later root: descending
    else:
        s_end = float("nan")
    if not (math.isfinite(s_end) and s_end > 0.0):
        s = np.array([1.0])
        return s, landing[None].copy()
    n = max(2, math.ceil(s_end / sample_dt))
    s = np.linspace(0.0, s_end, n + 1)[1:]
    arc = p0 + v0 * s[:, None] + 0.5 * g * s[:, None] ** 2
    end = p0 + v0 * s_end + 0.5 * g * s_end**2
    points = arc + (s / s_end)[:, None] * (landing - end)
    points[-1] = landing
    return s, points


def blueprint() -> rrb.Blueprint:
    """The viewer layout: the 3D arm and the event log beside q/q_d, torque and landing error."""
    joints = rrb.TimeSeriesView(
        name="Joint angles: q and planned q_d (rad)",
        origin="plots",
        contents=["plots/q/**", "plots/q_d/**"],
    )
    torques = rrb.TimeSeriesView(name="Joint torques (N m)", origin="plots/tau")
    landing = rrb.TimeSeriesView(name="Landing error (m)", origin="plots/landing_error")
    arm = rrb.Spatial3DView(
        name="Arm (x-z plane, seen from -y)",
        origin="world",
        eye_controls=rrb.EyeControls3D(
            position=[0.35, -1.6, 0.35], look_target=[0.35, 0.0, 0.3], eye_up=[0.0, 0.0, 1.0]
        ),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(arm, rrb.TextLogView(name="Events", origin="events"), row_shares=[4, 1]),
            rrb.Vertical(joints, torques, landing, row_shares=[2, 2, 1]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="step"),
        collapse_panels=False,
    )


@contextlib.contextmanager
def _sigint_deferred():
    """Hold a SIGINT (Ctrl-C) that arrives inside the block and deliver it at its end.

    Only the main thread receives signals; elsewhere this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[tuple[int, Any]] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append((signum, frame)))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught and callable(previous):
            previous(*caught[0])


class _Episode:
    """One episode's buffered rows; each list gets one complete tuple per append, so an
    interrupt between appends never leaves the columns with different lengths."""

    def __init__(self, index: int):
        self.index = index
        self.arm: list[tuple[int, float, np.ndarray, np.ndarray]] = []  # step, t, elbow, hand
        self.ball: list[tuple[int, float, np.ndarray]] = []  # step, t, ball (x, z)
        self.q: list[tuple[int, float, np.ndarray]] = []  # step, t after, q
        self.q_d: list[tuple[int, float, np.ndarray]] = []  # step, t before, q_d
        self.tau: dict[str, list[tuple[int, float, np.ndarray]]] = {}  # kind -> rows
        self.sent = False


class RerunRecorder(gym.Wrapper):
    """Logs every step of every episode of a ThrowArm env to a Rerun ``.rrd`` file.

    Args:
        env: a ThrowArm-v0 env, or any wrapper around one (``env.unwrapped`` is read).
        path: the ``.rrd`` file to write (overwritten); its directory must exist.
        reference_fn: optional; called with no arguments in every ``step``, right after the
            wrapped env has stepped, it returns the planned joint angles q_d ``(2,)`` rad that
            this step's action tracked, or a tuple whose first entry is q_d (e.g.
            ``AnalyticThrowPolicy.reference``, which returns ``(q_d, qd_d, qdd_d)``), or None
            for no reference. Pass the policy's ``reference`` whether the policy is called
            outside (``step(policy(obs))``) or inside a wrapped env (a residual wrapper's
            ``base_policy.reference``). Can also be set later as the attribute
            ``reference_fn``. Alternatively call :meth:`log_reference` before each ``step``;
            an explicit ``log_reference`` wins over ``reference_fn``.

    Raises:
        ValueError: for a path that is not a ``.rrd`` file in an existing writable directory
            (checked before anything else), or an env that is not a ThrowArm env.

    See the module docstring for the timelines, entity paths and the drawn flight.
    """

    def __init__(
        self, env: gym.Env, path: str | os.PathLike, reference_fn: ReferenceFn | None = None
    ):
        self.path = _check_path(path)
        base = env.unwrapped
        missing = [
            name
            for name in ("joint_state", "hand_state", "ball_state", "target", "torque_limit")
            if not hasattr(base, name)
        ]
        if missing:
            raise ValueError(
                f"env {env!r} is not a ThrowArm env (its unwrapped env lacks {missing}); "
                "RerunRecorder records ThrowArm-v0"
            )
        super().__init__(env)
        self.reference_fn = reference_fn
        self._base = base
        self._forearm = base.model.body("forearm").id
        self._hand = base.model.site("hand").id
        self._shoulder = np.asarray(base.shoulder_position, dtype=float).copy()
        self._ball_radius = float(base.model.geom("ball").size[0])
        self._gravity_z = float(base.model.opt.gravity[2])
        self._torque_limit = np.asarray(base.torque_limit, dtype=float).copy()

        self._stream = rr.RecordingStream(APPLICATION_ID, make_default=False)
        self._stream.save(self.path, default_blueprint=blueprint())
        self._stream.send_recording_name(self.path.stem)
        self._closed = False
        self._episode_count = 0
        self._step_count = 0
        self._episode: _Episode | None = None
        self._pending_reference: np.ndarray | None = None
        self._styled: set[str] = set()
        self._log_static()
        atexit.register(self._close_at_exit)

    # --- Gymnasium API ----------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._check_open()
        self._finish_episode()
        obs, info = self.env.reset(seed=seed, options=options)
        episode = _Episode(self._episode_count)
        self._episode_count += 1
        self._pending_reference = None
        base = self._base
        t = float(base.data.time)
        step = self._step_count
        elbow, hand, ball, ball_v = self._state()
        episode.arm.append((step, t, elbow, hand))
        episode.ball.append((step, t, ball))
        self._prev_ball = (ball, ball_v)  # where a release at the next step starts
        self._episode = episode

        target = np.asarray(base.target, dtype=float)
        radius = float(base.success_radius)
        s = self._stream
        self._set_time(step, t)
        s.log("world/release", rr.Clear(recursive=True))
        s.log("world/landing", rr.Clear(recursive=True))
        s.log(
            "world/target",
            rr.Points3D(
                _xyz(target)[None],
                radii=[_MARKER_RADIUS],
                colors=[_TARGET_COLOR],
                labels=["target"],
            ),
        )
        s.log(
            "world/target/success_radius",
            rr.LineStrips3D([_circle(target, radius)], radii=[0.0015], colors=[_TARGET_COLOR]),
        )
        s.log(
            "events",
            rr.TextLog(
                f"episode {episode.index}: target ({target[0]:.3f}, {target[1]:.3f}) m, "
                f"success radius {radius:.3f} m",
                level="INFO",
            ),
        )
        return obs, info

    def step(self, action: Any):
        self._check_open()
        episode = self._episode
        if episode is None or episode.sent:
            raise RuntimeError(
                "RerunRecorder.step() before reset() or after the episode ended: call reset()"
            )
        base = self._base
        step, t_before = self._step_count, float(base.data.time)
        was_released = bool(base.released)
        prev_ball = self._prev_ball

        obs, reward, terminated, truncated, info = self.env.step(action)
        # after the step: a wrapper inside (a residual one) calls its base policy in step()
        q_d = self._take_reference()

        self._step_count += 1
        t_after = float(base.data.time)
        q, _ = base.joint_state()
        elbow, hand, ball, ball_v = self._state()
        self._prev_ball = (ball, ball_v)
        released_now = bool(base.released) and not was_released
        landing = info.get("landing_point") if (terminated or truncated) else None
        landed = _finite(landing)

        if q_d is not None:
            episode.q_d.append((step, t_before, q_d))
        if "base_torque" in info and "residual_torque" in info:
            for kind in ("base", "residual"):
                tau = np.asarray(info[f"{kind}_torque"], dtype=float).reshape(2)
                episode.tau.setdefault(kind, []).append((step, t_before, tau))
        else:
            a = np.clip(np.asarray(action, dtype=float).reshape(-1)[:2], -1.0, 1.0)
            episode.tau.setdefault("command", []).append((step, t_before, a * self._torque_limit))
        episode.q.append((step, t_after, q))
        episode.arm.append((step, t_after, elbow, hand))

        if released_now:
            # the release acts at the start of the step: the ball state after the previous step
            # is the release state; the final info says the same when this step ends the episode
            p_r = np.asarray(info.get("release_position", prev_ball[0]), dtype=float)
            v_r = np.asarray(info.get("release_velocity", prev_ball[1]), dtype=float)
            t_r = float(info.get("release_time", t_before))
            self._log_release(step, t_r, p_r, v_r)
        if released_now and landed:
            # the flight happened inside this step: draw it, ending at the landing point
            s, points = drawn_flight(p_r, v_r, landing, self._gravity_z, float(base.dt))
            times = t_r + (t_after - t_r) * s / s[-1]
            times[-1] = t_after
            for t_k, p_k in zip(times, points, strict=True):
                episode.ball.append((step, float(t_k), p_k))
        else:
            episode.ball.append((step, t_after, np.asarray(landing, float) if landed else ball))

        if terminated or truncated:
            self._log_end(step, t_after, info, landed)
            self._finish_episode()
        return obs, reward, terminated, truncated, info

    def close(self) -> None:
        """Send what is buffered, flush the file and disconnect; then close the env. Idempotent."""
        if self._closed:
            return
        try:
            self._finish_episode()
        finally:
            self._closed = True
            atexit.unregister(self._close_at_exit)
            try:
                self._stream.flush()
            finally:
                self._stream.disconnect()
                super().close()

    # --- Logging the reference ----------------------------------------------------------------

    def log_reference(self, q_d: Any) -> None:
        """Log the planned joint angles q_d ``(2,)`` (rad) for the next ``step``, at its start
        time; call it after the policy has acted and before ``step``."""
        q = np.asarray(q_d, dtype=float).reshape(-1)
        if q.shape != (2,):
            raise ValueError(f"q_d has shape {q.shape}: expected (2,) = (shoulder, elbow) in rad")
        self._pending_reference = q

    # --- Internals ---------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"RerunRecorder for '{self.path}' is closed")

    def _take_reference(self) -> np.ndarray | None:
        q_d, self._pending_reference = self._pending_reference, None
        if q_d is None and self.reference_fn is not None:
            ref = self.reference_fn()
            if isinstance(ref, tuple):  # (q_d, qd_d, qdd_d), as AnalyticThrowPolicy.reference
                ref = ref[0] if ref else None
            if ref is not None:
                q_d = np.array(ref, dtype=float).reshape(2)
        return q_d

    def _state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Elbow, hand and ball (x, z) and the ball's velocity, from the MuJoCo state."""
        base = self._base
        elbow = base.data.xpos[self._forearm][[0, 2]]
        hand = base.data.site_xpos[self._hand][[0, 2]]  # hand_state() without the Jacobian
        ball, ball_v = base.ball_state()
        return elbow, hand, ball, ball_v

    def _set_time(self, step: int, t: float) -> None:
        s = self._stream
        s.set_time("episode", sequence=self._episode.index if self._episode else 0)
        s.set_time("step", sequence=step)
        s.set_time("sim_time", duration=t)

    def _log_static(self) -> None:
        s = self._stream
        s.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        ticks = np.arange(
            math.ceil(_FLOOR_X[0] / _FLOOR_TICK), math.floor(_FLOOR_X[1] / _FLOOR_TICK) + 1
        )
        floor = [_xyz(np.array([[_FLOOR_X[0], 0.0], [_FLOOR_X[1], 0.0]]))]
        floor += [
            _xyz(np.array([[k * _FLOOR_TICK, 0.0], [k * _FLOOR_TICK, _TICK_HEIGHT]])) for k in ticks
        ]
        s.log(
            "world/floor",
            rr.LineStrips3D(floor, radii=[0.0015], colors=[_FLOOR_COLOR]),
            static=True,
        )
        s.log(
            "world/arm/shoulder",
            rr.Points3D(
                _xyz(self._shoulder)[None],
                radii=[_JOINT_RADIUS],
                colors=[_ARM_COLOR],
                labels=["shoulder"],
            ),
            static=True,
        )
        s.log(
            "world/arm/links",
            rr.LineStrips3D.from_fields(radii=[_LINK_RADIUS], colors=[_ARM_COLOR]),
            static=True,
        )
        s.log(
            "world/arm/joints",
            rr.Points3D.from_fields(radii=[_JOINT_RADIUS], colors=[_ARM_COLOR]),
            static=True,
        )
        s.log(
            "world/ball",
            rr.Points3D.from_fields(radii=[self._ball_radius], colors=[_BALL_COLOR]),
            static=True,
        )
        s.log(
            "world/ball/trail",
            rr.LineStrips3D.from_fields(radii=[_TRAIL_RADIUS], colors=[_BALL_COLOR]),
            static=True,
        )
        for joint in _JOINTS:
            s.log(
                f"plots/q/{joint}",
                rr.SeriesLines(colors=[_JOINT_COLORS[joint]], names=[f"q {joint}"], widths=[2.0]),
                static=True,
            )
            s.log(
                f"plots/q_d/{joint}",
                rr.SeriesLines(
                    colors=[_PLANNED_COLORS[joint]], names=[f"q_d {joint} (planned)"], widths=[1.0]
                ),
                static=True,
            )
        s.log(
            "plots/landing_error",
            rr.SeriesPoints(colors=[_LANDING_COLOR], names=["landing error"], marker_sizes=[4.0]),
            static=True,
        )

    def _log_release(self, step: int, t: float, p: np.ndarray, v: np.ndarray) -> None:
        s = self._stream
        self._set_time(step, t)
        s.log(
            "world/release",
            rr.Points3D(
                _xyz(p)[None], radii=[_MARKER_RADIUS], colors=[_RELEASE_COLOR], labels=["release"]
            ),
        )
        s.log(
            "world/release/velocity",
            rr.Arrows3D(
                vectors=_xyz(v * _ARROW_SCALE)[None],
                origins=_xyz(p)[None],
                radii=[0.002],
                colors=[_RELEASE_COLOR],
            ),
        )
        s.log(
            "events",
            rr.TextLog(
                f"episode {self._episode.index}: release at t = {t:.3f} s, "
                f"({p[0]:.3f}, {p[1]:.3f}) m, {np.linalg.norm(v):.3f} m/s at "
                f"{math.degrees(math.atan2(v[1], v[0])):.1f} deg",
                level="INFO",
            ),
        )

    def _log_end(self, step: int, t: float, info: dict[str, Any], landed: bool) -> None:
        s = self._stream
        self._set_time(step, t)
        index = self._episode.index
        if landed:
            landing = np.asarray(info["landing_point"], dtype=float)
            error = float(info["landing_error"])
            hit = bool(info.get("is_success", False))
            s.log(
                "world/landing",
                rr.Points3D(
                    _xyz(landing)[None],
                    radii=[_MARKER_RADIUS],
                    colors=[_LANDING_COLOR],
                    labels=[f"landing: {100 * error:.1f} cm"],
                ),
            )
            s.log("plots/landing_error", rr.Scalars([error]))
            s.log(
                "events",
                rr.TextLog(
                    f"episode {index}: landed at ({landing[0]:.3f}, {landing[1]:.3f}) m, "
                    f"t = {t:.3f} s, error {100 * error:.1f} cm: {'hit' if hit else 'miss'}",
                    level="INFO" if hit else "WARN",
                ),
            )
        elif info.get("unstable", False):
            s.log("events", rr.TextLog(f"episode {index}: simulation unstable", level="ERROR"))
        elif not self._base.released:
            s.log("events", rr.TextLog(f"episode {index}: no release, truncated", level="WARN"))
        else:
            s.log("events", rr.TextLog(f"episode {index}: flight timed out", level="WARN"))

    def _finish_episode(self) -> None:
        """Send the buffered episode in columns and flush (once per episode).

        Ctrl-C is held back until the episode is sent: an interrupt in the middle would leave
        it half sent, and marked or not, part of it would be lost or sent twice.
        """
        episode = self._episode
        if episode is None or episode.sent:
            return
        with _sigint_deferred():
            self._send_columns(episode)
            self._stream.flush()
            episode.sent = True

    def _indexes(self, episode: _Episode, rows: list[tuple]) -> list[rr.TimeColumn]:
        return [
            rr.TimeColumn("episode", sequence=np.full(len(rows), episode.index, dtype=np.int64)),
            rr.TimeColumn("step", sequence=np.array([r[0] for r in rows], dtype=np.int64)),
            rr.TimeColumn("sim_time", duration=np.array([r[1] for r in rows], dtype=float)),
        ]

    def _send_columns(self, episode: _Episode) -> None:
        s = self._stream
        if episode.arm:
            rows = list(episode.arm)
            elbow = np.array([r[2] for r in rows])
            hand = np.array([r[3] for r in rows])
            shoulder = np.broadcast_to(self._shoulder, elbow.shape)
            links = _xyz(np.stack([shoulder, elbow, hand], axis=1))
            idx = self._indexes(episode, rows)
            s.send_columns("world/arm/links", idx, rr.LineStrips3D.columns(strips=links))
            joints = _xyz(np.stack([elbow, hand], axis=1)).reshape(-1, 3)
            s.send_columns(
                "world/arm/joints",
                idx,
                rr.Points3D.columns(positions=joints).partition([2] * len(rows)),
            )
        if episode.ball:
            rows = list(episode.ball)
            ball = _xyz(np.array([r[2] for r in rows]))
            idx = self._indexes(episode, rows)
            s.send_columns("world/ball", idx, rr.Points3D.columns(positions=ball))
            trail = rr.LineStrips3D.columns(strips=_prefix_strips(ball))
            s.send_columns("world/ball/trail", idx, trail)
        # (group, suffix, rows): the entity is plots/{group}/{joint}{suffix}
        series = [("q", "", episode.q), ("q_d", "", episode.q_d)]
        series += [("tau", f"/{kind}", rows) for kind, rows in episode.tau.items()]
        for group, suffix, rows in series:
            if not rows:
                continue
            rows = list(rows)
            values = np.array([r[2] for r in rows], dtype=float)
            idx = self._indexes(episode, rows)
            for j, joint in enumerate(_JOINTS):
                entity = f"plots/{group}/{joint}{suffix}"
                if group == "tau":
                    self._style_torque(entity, joint, suffix[1:])
                s.send_columns(entity, idx, rr.Scalars.columns(scalars=values[:, j]))

    def _style_torque(self, entity: str, joint: str, kind: str) -> None:
        """Torque series are styled when first sent: which kinds exist depends on the env."""
        if entity in self._styled:
            return
        self._styled.add(entity)
        self._stream.log(
            entity,
            rr.SeriesLines(
                colors=[_TORQUE_COLORS[kind][joint]],
                names=[f"tau {joint} {kind}"],
                widths=[2.0 if kind != "residual" else 1.5],
            ),
            static=True,
        )

    def _close_at_exit(self) -> None:
        try:
            self.close()
        except Exception:  # at exit, never raise over the user's own error
            pass
