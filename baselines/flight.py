"""The ball's flight as the analytic controller believes it: gravity, drag and spin lift.

For a ball of mass ``m``, radius ``r`` (volume ``V``, frontal area ``A = pi r^2``) at velocity
``v`` spinning at ``w``, in air of density ``rho`` and viscosity ``beta`` (the terms of
MuJoCo's ellipsoid fluid model for a sphere, which the simulator applies; throw_env/assets/
README.md)::

    m dv/dt = m g - rho C_blunt A |v| v - 6 pi beta r v + (C_M - 1/2) rho V (w x v)
    I dw/dt = -rho C_ang (8 pi / 15) r^5 |w| w - 8 pi beta r^3 w

with ``C_blunt = Cd / 2`` (MuJoCo's blunt drag has no 1/2), the Magnus coefficient ``C_M``
less the sphere's added-mass term, and ``I`` the ball's moment of inertia. In the arm's plane
``w = w_y`` (the y axis), so ``w x v = (w_y v_z, -w_y v_x)`` in ``(x, z)``.

:meth:`BallFlight.crossing` integrates it (RK4, :data:`STEP` s) until the ball passes down
through a height, and :meth:`BallFlight.speed_to_pass` shoots on it: the release speed at a
given angle whose flight passes a target. With no air (``rho = 0`` and ``beta = 0``) it is the
vacuum parabola of :func:`baselines.planning.projectile_speed`.

Units: m, s, kg, rad; ``(x, z)`` in the world frame.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from throw_env import ballistics
from throw_env.physics import BALL_BODY, BALL_GEOM

#: Integration step, s: RK4 on this smooth flight is exact to well under a micrometre here.
STEP = 0.002
#: The longest flight integrated, s.
MAX_FLIGHT_TIME = 3.0
# Where MuJoCo keeps a geom's fluid coefficients in ``geom_fluid``: the ellipsoid flag, then
# blunt drag, slender drag, angular drag, Kutta lift, Magnus lift.
_BLUNT, _ANGULAR, _MAGNUS = 1, 3, 5


@dataclasses.dataclass(frozen=True)
class BallFlight:
    """A ball in air (module docstring). SI units.

    Attributes:
        mass: kg.
        radius: m.
        inertia: kg m^2, about any axis (a sphere).
        density: air density, kg/m^3 (0: vacuum).
        viscosity: air viscosity, Pa s.
        blunt_drag: MuJoCo's ``C_blunt`` (half the drag coefficient).
        angular_drag: ``C_ang``.
        magnus: ``C_M``.
        g: gravity, m/s^2 (downward).
    """

    mass: float
    radius: float
    inertia: float
    density: float
    viscosity: float
    blunt_drag: float
    angular_drag: float
    magnus: float
    g: float

    @classmethod
    def from_mjmodel(cls, model: Any) -> BallFlight:
        """The ball and the air of a ThrowArm MJCF, as compiled (pass the nominal model: the
        controller's belief)."""
        geom = model.geom(BALL_GEOM).id
        body = model.body(BALL_BODY).id
        fluid = model.geom_fluid[geom]
        return cls(
            mass=float(model.body_mass[body]),
            radius=float(model.geom_size[geom, 0]),
            inertia=float(model.body_inertia[body, 0]),
            density=float(model.opt.density),
            viscosity=float(model.opt.viscosity),
            blunt_drag=float(fluid[_BLUNT]) if fluid[0] else 0.0,
            angular_drag=float(fluid[_ANGULAR]) if fluid[0] else 0.0,
            magnus=float(fluid[_MAGNUS]) if fluid[0] else 0.0,
            g=float(-model.opt.gravity[2]),
        )

    @property
    def in_vacuum(self) -> bool:
        return self.density == 0.0 and self.viscosity == 0.0

    def crossing(
        self,
        position: tuple[float, float],
        velocity: tuple[float, float],
        spin: float,
        height: float,
    ) -> tuple[float, float, tuple[float, float]] | None:
        """Where the ball, released at ``position`` with ``velocity`` and spin ``spin`` (rad/s
        about y), first passes down through ``height``: ``(x, time, velocity there)``, or None
        if it never does within :data:`MAX_FLIGHT_TIME`."""
        return self._fly(position, velocity, spin, height, None)

    def path(
        self,
        position: tuple[float, float],
        velocity: tuple[float, float],
        spin: float,
        height: float,
    ) -> np.ndarray:
        """The ball's centre ``(x, z)`` every :data:`STEP` s from release until it passes down
        through ``height`` (the crossing is the last point), shape ``(n, 2)``."""
        points: list[tuple[float, float]] = []
        hit = self._fly(position, velocity, spin, height, points)
        if hit is not None:
            points.append((hit[0], height))
        return np.array(points, dtype=float).reshape(-1, 2)

    def _fly(
        self,
        position: tuple[float, float],
        velocity: tuple[float, float],
        spin: float,
        height: float,
        points: list[tuple[float, float]] | None,
    ) -> tuple[float, float, tuple[float, float]] | None:
        """RK4 in plain floats (a flight is ~100 steps; numpy's per-call cost would dominate),
        appending the positions to ``points`` if given."""
        x, z = float(position[0]), float(position[1])
        vx, vz = float(velocity[0]), float(velocity[1])
        w = float(spin)
        m, r = self.mass, self.radius
        area, volume = math.pi * r * r, 4.0 / 3.0 * math.pi * r**3
        kd = self.density * self.blunt_drag * area / m  # 1/m
        ks = 6.0 * math.pi * self.viscosity * r / m  # 1/s
        kl = (self.magnus - 0.5) * self.density * volume / m  # 1 (times w x v)
        kw = self.density * self.angular_drag * (8.0 * math.pi / 15.0) * r**5 / self.inertia
        kv = 8.0 * math.pi * self.viscosity * r**3 / self.inertia
        g = self.g

        # The right-hand side, written out at each of RK4's four stages (a call and a tuple per
        # stage cost as much as the arithmetic): the acceleration and spin decay at (u, v, s),
        #   ax = -kd |v| vx - ks vx + kl w vz,  az = -g - kd |v| vz - ks vz - kl w vx,
        #   dw/dt = -kw |w| w - kv w.
        h, t = STEP, 0.0
        for _ in range(int(MAX_FLIGHT_TIME / h)):
            if points is not None:
                points.append((x, z))
            speed = math.sqrt(vx * vx + vz * vz)
            a1x = -kd * speed * vx - ks * vx + kl * w * vz
            a1z = -g - kd * speed * vz - ks * vz - kl * w * vx
            a1w = -kw * abs(w) * w - kv * w
            ux, uz, uw = vx + 0.5 * h * a1x, vz + 0.5 * h * a1z, w + 0.5 * h * a1w
            speed = math.sqrt(ux * ux + uz * uz)
            a2x = -kd * speed * ux - ks * ux + kl * uw * uz
            a2z = -g - kd * speed * uz - ks * uz - kl * uw * ux
            a2w = -kw * abs(uw) * uw - kv * uw
            ux, uz, uw = vx + 0.5 * h * a2x, vz + 0.5 * h * a2z, w + 0.5 * h * a2w
            speed = math.sqrt(ux * ux + uz * uz)
            a3x = -kd * speed * ux - ks * ux + kl * uw * uz
            a3z = -g - kd * speed * uz - ks * uz - kl * uw * ux
            a3w = -kw * abs(uw) * uw - kv * uw
            ux, uz, uw = vx + h * a3x, vz + h * a3z, w + h * a3w
            speed = math.sqrt(ux * ux + uz * uz)
            a4x = -kd * speed * ux - ks * ux + kl * uw * uz
            a4z = -g - kd * speed * uz - ks * uz - kl * uw * ux
            a4w = -kw * abs(uw) * uw - kv * uw
            # dx/dt = v at the stages v, v + h/2 a1, v + h/2 a2, v + h a3, with RK4's weights
            x1 = x + h / 6.0 * (6.0 * vx + h * (a1x + a2x + a3x))
            z1 = z + h / 6.0 * (6.0 * vz + h * (a1z + a2z + a3z))
            vx1 = vx + h / 6.0 * (a1x + 2 * a2x + 2 * a3x + a4x)
            vz1 = vz + h / 6.0 * (a1z + 2 * a2z + 2 * a3z + a4z)
            w = w + h / 6.0 * (a1w + 2 * a2w + 2 * a3w + a4w)
            if vz1 < 0.0 and z1 < height <= z:
                # cubic Hermite between the two states, solved for the height by bisection
                s = ballistics.hermite_root(z, vz, z1, vz1, h, height)
                xs = ballistics.hermite(x, vx, x1, vx1, h, s)
                return xs, t + s * h, (vx + s * (vx1 - vx), vz + s * (vz1 - vz))
            x, z, vx, vz, t = x1, z1, vx1, vz1, t + h
        return None

    def speed_to_pass(
        self,
        position: tuple[float, float],
        angle: float,
        spin_per_speed: float,
        target: tuple[float, float],
        guess: float,
        tolerance: float = 1e-5,
    ) -> float | None:
        """The release speed at ``angle`` (rad above the horizontal) from ``position`` whose
        flight passes down through ``target``'s height at ``target``'s x (within
        ``tolerance`` m), by the secant method from ``guess`` (the vacuum speed, say). The spin
        is ``spin_per_speed * speed`` (the arm's joint speeds, hence the ball's spin, scale with
        the release speed at a fixed release point and angle). None if no speed up to twice the
        guess passes it."""
        c, s = math.cos(angle), math.sin(angle)

        def miss(speed: float) -> float | None:
            hit = self.crossing(position, (speed * c, speed * s), spin_per_speed * speed, target[1])
            return None if hit is None else hit[0] - target[0]

        v0, m0 = guess, miss(guess)
        if m0 is None:
            return None
        v1 = guess * (1.02 if m0 < 0 else 0.98)
        for _ in range(20):
            m1 = miss(v1)
            if m1 is None:
                v1 = 0.5 * (v0 + v1)  # it no longer reaches the height: back off
                continue
            if abs(m1) < tolerance:
                return v1
            if m1 == m0:
                return None
            v0, v1, m0 = v1, v1 - m1 * (v1 - v0) / (m1 - m0), m1
            if not 0.0 < v1 < 2.0 * guess:
                return None
        return None


def clearance(path: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """The least distance (m) from the points of ``path`` (``(n, 2)``) to each of ``segments``
    (``(k, 2, 2)``: start and end ``(x, z)``), shape ``(k,)``."""
    a, b = segments[:, None, 0], segments[:, None, 1]  # (k, 1, 2)
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)
    s = np.clip(np.sum((path[None] - a) * ab, axis=-1) / length2, 0.0, 1.0)  # (k, n)
    nearest = a + s[..., None] * ab
    return np.min(np.linalg.norm(path[None] - nearest, axis=-1), axis=1)
