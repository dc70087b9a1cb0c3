"""Many arms' held swings stepped by one call: ``mujoco.rollout`` in C, outside Python's GIL.

The native vector env's common step (the grip shut and staying shut) is ``frame_skip`` physics
steps at a constant joint torque, then the observation's arm state. :class:`HeldSwings` takes
that step for many arms at once:

- the arms' physics states live in one array, ``(num_arms, nstate)``, MuJoCo's
  ``mjSTATE_FULLPHYSICS`` (time, qpos, qvel, ...);
- ``mujoco.rollout`` steps them from there, each arm with its own model (its own robot), on
  its own thread pool, without the GIL and without a Python call per arm;
- the arm state (joint angles and speeds, the hand's position and velocity) is computed from
  the new states for all arms at once in NumPy.

An arm's own ``MjData`` lags the array while its swing is stepped here; :meth:`HeldSwings.sync`
writes the state back, and the vector env calls it before any of the arm's own code reads its
data. Besides the state, the arm's code reads what a physics step leaves in the data: the
kinematics (its queries) and the contact list (the basket's :class:`ContactStepper` chooses
between one step and substeps by it). ``sync`` takes the last physics step again from the state
before it, for those, then writes the state rollout reached.

**What is exact.** ``mujoco.rollout`` starts each call's constraint solver cold, and so does
``ThrowArmPhysics.actuate_transmitted`` for every control step, so the states are the single
env's to the bit. The hand's position and velocity are the forward kinematics of the model's
planar chain (shoulder, elbow, hand site) and ``v = J qd`` written out for two hinges; they
equal MuJoCo's (``mj_kinematics``, ``mj_jacSite``) to about 1e-16 m and m/s, not to the bit
(both compose the two rotations, in different operations). Nothing in an episode is computed
from them: the reward, the release and the flight read the physics state. The contact list
``sync`` leaves is that of the last physics step taken again from a cold solver (rollout's own
warm start there is not returned), so its contacts' positions agree to about 1e-16 m and the
set of touching geoms, which is all the basket reads, is the same.

(:class:`ContactStepper`: ``throw_env.contacts.ContactStepper``.)
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import rollout

from throw_env.errors import ConfigError
from throw_env.physics import ARM_JOINTS, HAND_SITE, LINK_BODIES, ThrowArmPhysics

#: The physics state rollout starts from and returns.
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
#: What rollout sets before each physics step: the joint torques, and the grip's weld and the
#: mocap bodies as the arm's data has them (rollout would otherwise reset the mocap bodies to
#: the model's and leave the equality constraints as its scratch data has them).
CONTROL_SPEC = (
    mujoco.mjtState.mjSTATE_CTRL
    | mujoco.mjtState.mjSTATE_EQ_ACTIVE
    | mujoco.mjtState.mjSTATE_MOCAP_POS
    | mujoco.mjtState.mjSTATE_MOCAP_QUAT
)
#: Where a state row holds the time (``mjSTATE_FULLPHYSICS`` starts with it).
_TIME = 0
#: The planar chain's joint axis (both hinges, ``docs/design.md``): a positive angle lifts the
#: hand, ``(x, z) -> (x cos q - z sin q, x sin q + z cos q)``.
_AXIS = (0.0, -1.0, 0.0)


class HeldSwings:
    """The held control steps of ``physics`` (one per arm), stepped together.

    Args:
        physics: the arms' physics, each with its own model and data; the models must have the
            same sizes (one scene, different robots).
        num_threads: rollout's threads (1: the calling thread).
        kinematics: whether :meth:`step` will be used, so the arms' chains are read (and a
            model that is not the planar arm refused) now.

    Attributes:
        states: ``(num_arms, nstate)``, each arm's physics state (``STATE_SPEC``): current for
            every arm between steps (its data may lag it: :attr:`stale`).
        stale: ``(num_arms,)``, whether the arm's data lags :attr:`states`.
    """

    def __init__(self, physics: Sequence[ThrowArmPhysics], num_threads: int, kinematics: bool):
        self._physics = list(physics)
        first = self._physics[0]
        model = first.model
        n = len(self._physics)
        self._models = [p.model for p in self._physics]
        self.frame_skip = first.frame_skip
        self._least_advance = first.least_control_advance  # s (ThrowArmPhysics.was_reset)
        self.states = np.zeros((n, mujoco.mj_stateSize(model, STATE_SPEC)))
        self.stale = np.zeros(n, dtype=bool)
        # Each arm's state one physics step before :attr:`states`, for sync to take that step
        # again (the contacts it leaves).
        self._before_last = np.zeros_like(self.states)
        # One control row per arm (torques, weld, mocap), repeated for each physics step.
        self._controls = np.zeros((n, mujoco.mj_stateSize(model, CONTROL_SPEC)))
        self._nu = model.nu
        self._pool = rollout.Rollout(nthread=num_threads if num_threads > 1 else 0)
        self._scratch = [mujoco.MjData(model) for _ in range(num_threads)]
        # Where the arm's angles and speeds, and the speeds a blow-up check reads
        # (ThrowArmPhysics.state_is_finite), are in a state row: time, then qpos, then qvel.
        qvel = 1 + model.nq
        self._q = [1 + int(i) for i in first._arm_qpos]
        self._w = [qvel + dof for dof in first.arm_dofs]
        self._checked = [qvel + dof for dof in first.checked_dofs]
        # Read once: a robot's perturbation changes masses, inertias, joints and drag, never
        # where a body or the hand site is (throw_env.perturbations.apply).
        self._chain = (
            np.array([chain_of(p.model) for p in self._physics])  # (n, 3, 2), m
            if kinematics
            else np.zeros((n, 3, 2))
        )

    # --- Per arm, at its own events -----------------------------------------------------------

    def load(self, i: int) -> None:
        """Take arm ``i``'s state and controls from its data (after a reset or a step of its
        own code)."""
        physics = self._physics[i]
        m, d = physics.model, physics.data
        mujoco.mj_getState(m, d, self.states[i], STATE_SPEC)
        mujoco.mj_getState(m, d, self._controls[i], CONTROL_SPEC)
        self.stale[i] = False

    def sync(self, i: int) -> None:
        """If arm ``i``'s data lags: take its last physics step again (for the contact list a
        step leaves), then write the state rollout reached and the last torques into its data,
        with the kinematics its queries read."""
        if not self.stale[i]:
            return
        physics = self._physics[i]
        m, d = physics.model, physics.data
        d.ctrl[:] = self._controls[i, : self._nu]
        mujoco.mj_setState(m, d, self._before_last[i], STATE_SPEC)
        d.qacc_warmstart[:] = 0.0
        mujoco.mj_step(m, d)
        mujoco.mj_setState(m, d, self.states[i], STATE_SPEC)
        physics.update_kinematics()
        self.stale[i] = False

    @property
    def times(self) -> np.ndarray:
        """``(num_arms,)``, each arm's simulation time, s (a view of :attr:`states`)."""
        return self.states[:, _TIME]

    def sync_all(self) -> None:
        for i in np.flatnonzero(self.stale).tolist():
            self.sync(i)

    # --- All at once --------------------------------------------------------------------------

    def step(
        self, arms: np.ndarray, torques: np.ndarray, swing_end: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """One held control step of ``arms``: ``frame_skip`` physics steps at joint torques
        ``torques`` ``(len(arms), 2)`` (N m), by one ``mujoco.rollout`` call.

        An arm's step is kept (its state row replaced, its data then stale) only if it is a
        common one: time advanced by the whole control step (MuJoCo did not reset a blown-up
        state), the arm's and the ball's speeds are finite and the swing has not reached
        ``swing_end`` (s). Any other arm's state is left as it was, for its own code to take
        the step again and handle what happened.

        Returns:
            ``(kept, arm_state)``: ``(len(arms),)`` bool, and ``(len(arms), 8)``
            ``(q_shoulder, q_elbow, qd_shoulder, qd_elbow, hand_x, hand_z, hand_vx, hand_vz)``
            (rad, rad/s, m, m/s) after the step (rows of arms not kept are not meaningful).
        """
        controls = self._controls[arms]
        controls[:, : self._nu] = torques
        start = self.states[arms]
        out = np.empty((len(arms), self.frame_skip, self.states.shape[1]))
        # Every array is made here with rollout's shapes, so its checks are skipped (they cost
        # about 0.6 ms a call for 64 models).
        self._pool.rollout(
            [self._models[i] for i in arms.tolist()],
            self._scratch,
            start,
            np.repeat(controls[:, None, :], self.frame_skip, axis=1),
            control_spec=int(CONTROL_SPEC),
            nstep=self.frame_skip,
            state=out,
            skip_checks=True,
        )
        end = out[:, -1]
        advanced = end[:, _TIME] >= start[:, _TIME] + self._least_advance
        kept = (
            advanced & np.isfinite(end[:, self._checked]).all(axis=1) & (end[:, _TIME] < swing_end)
        )
        mine = arms[kept]
        self._before_last[mine] = (out[:, -2] if self.frame_skip > 1 else start)[kept]
        self.states[mine] = end[kept]
        self._controls[mine] = controls[kept]
        self.stale[mine] = True
        return kept, arm_state(end[:, self._q], end[:, self._w], self._chain[arms])

    def close(self) -> None:
        self._pool.close()


def chain_of(model: mujoco.MjModel) -> np.ndarray:
    """The planar chain the hand's kinematics need, ``(3, 2)`` (x, z), m: the shoulder's world
    position, the elbow's in the upper arm's frame and the hand site's in the forearm's.

    Raises:
        ConfigError: if the arm is not that chain (two hinges about ``(0, -1, 0)`` at their
            bodies' origins, no body rotation, the upper arm on the world, the site on the
            forearm).
    """
    upper, fore = (model.body(name) for name in LINK_BODIES)
    site = model.site(HAND_SITE)
    problems = []
    if upper.parentid[0] != 0 or fore.parentid[0] != upper.id or site.bodyid[0] != fore.id:
        problems.append("the bodies are not world > upper arm > forearm > hand site")
    for name in ARM_JOINTS:
        joint = model.joint(name)
        if not (np.allclose(joint.axis, _AXIS) and np.allclose(joint.pos, 0.0)):
            problems.append(f"joint {name!r} is not a hinge about {_AXIS} at its body's origin")
    for body in (upper, fore):
        if not np.allclose(body.quat, (1.0, 0.0, 0.0, 0.0)):
            problems.append(f"body {body.name!r} is rotated ({body.quat.tolist()})")
    if problems:
        raise ConfigError(
            "the native vector env's batched kinematics needs the planar arm of "
            f"throw_env/assets/arm.xml: {'; '.join(problems)}"
        )
    return np.array([upper.pos[[0, 2]], fore.pos[[0, 2]], site.pos[[0, 2]]], dtype=float)


def arm_state(q: np.ndarray, qd: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """The observation's arm part for many arms, ``(n, 8)``: ``q``, ``qd`` ``(n, 2)`` (rad,
    rad/s), then the hand's position ``p`` and velocity ``v = J qd`` (m, m/s) from the chain
    ``(n, 3, 2)`` (:func:`chain_of`):

        elbow = shoulder + R(q1) e,    p = elbow + R(q1) R(q2) h,
        v = qd1 * perp(p - shoulder) + qd2 * perp(p - elbow),    perp(x, z) = (-z, x),

    with ``R(q) (x, z) = (x cos q - z sin q, x sin q + z cos q)`` (rotation about -y). The
    forearm's rotation is composed from the two joints' (angle addition), as MuJoCo composes
    them, not taken from ``q1 + q2``: at large angles (an arm spinning up to a blow-up) the
    sum would lose digits the composition keeps.
    """
    shoulder, e, h = chain[:, 0], chain[:, 1], chain[:, 2]
    c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
    ce, se = np.cos(q[:, 1]), np.sin(q[:, 1])
    c2, s2 = c1 * ce - s1 * se, s1 * ce + c1 * se
    elbow_x = shoulder[:, 0] + (e[:, 0] * c1 - e[:, 1] * s1)
    elbow_z = shoulder[:, 1] + (e[:, 0] * s1 + e[:, 1] * c1)
    hand_x = elbow_x + (h[:, 0] * c2 - h[:, 1] * s2)
    hand_z = elbow_z + (h[:, 0] * s2 + h[:, 1] * c2)
    w1, w2 = qd[:, 0], qd[:, 1]
    vx = -w1 * (hand_z - shoulder[:, 1]) - w2 * (hand_z - elbow_z)
    vz = w1 * (hand_x - shoulder[:, 0]) + w2 * (hand_x - elbow_x)
    return np.column_stack((q, qd, hand_x, hand_z, vx, vz))
