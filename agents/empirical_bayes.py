"""An empirical-Bayes adaptive update for matches: the classical update's sensitivities, with the
prior over robots learned from training robots instead of set by hand
(``python scripts/empirical_bayes.py``; docs/results/empirical-bayes.md). As the sweep method
``empirical_bayes_adaptive`` (agents/sweep.py) a run fits one prior per seed into its folder's
:data:`PRIOR_FILE`; ``empirical_bayes_release`` is the release-aware update below
(docs/results/match-ebr/match.md, both), and ``empirical_bayes_hedged`` the same with the
classical hypothesis (docs/results/match-ebh/match.md).

Model. Throw ``k`` of a match by one robot, to target ``(x_k, z_k)`` with the speed change
``sigma_k`` applied, lands ``o_k`` (m, along x) from its target. With ``S_k`` and ``T_k`` the
classical update's analytic sensitivities of the landing at that target
(:func:`agents.adaptive.sensitivities`: per unit speed change, per second of later release),

    r_k = o_k - S_k (g sigma_k + h sigma_k^2) = phi_k^T theta + eps_k,    eps_k ~ N(0, s^2),
    phi_k = (S_k, T_k, 1, x_k - x_c, z_k - z_c),

``(x_c, z_c)`` the centre of the target box. ``theta`` is the robot's own: a speed loss and a
late release the sensitivities carry, and a bias that moves with the target. ``g`` and ``h``
are how the landing answers a speed change (``g`` = 1 if the analytic model were right; ``h``
the range's curvature in the speed, about 1/2 for a drag-free range that goes as the speed
squared: without it, a nominal robot's training throws scatter 0.07 mm about the model instead
of 0.02 mm). Over the training robots of one preset ``c``, ``theta ~ N(mu_c, Sigma_c)``.

The prior over a robot is a mixture: for each training preset, its share of the training
robots, split evenly over :data:`PRIOR_SCALES` copies of ``N(mu_c, lambda Sigma_c)``. This
discrete scale mixture of Gaussians has heavier tails than one Gaussian (as a Student-t does),
so a robot unlike every training robot is believed from its own throws rather than pulled
back to the training robots' shape. (A damped robot's miss, fitted over many throws, lies 8 to
16 of the training presets' standard deviations from their means, in Mahalanobis distance.)

Fit, per training preset, from training matches whose later throws carry random speed changes:
- ``g_c``, ``h_c``: least squares of the offsets on ``S sigma`` and ``S sigma^2`` within robots
  (each robot's own ``phi`` columns projected out, so its bias does not enter);
- ``mu_c``, ``Sigma_c``, ``s_c``: expectation-maximisation of the marginal likelihood of the
  residuals ``r`` (``theta`` Gaussian per robot).

Policy. After throws ``1 .. k-1``, each component's posterior mean ``m_c`` of ``theta`` and its
evidence (the marginal likelihood of the match's residuals) give weights ``w_c``; the next
throw's speed change zeroes the predicted offset at the new target,

    S (g sigma + h sigma^2) = -sum_c w_c phi^T m_c,    g = sum_c w_c g_c,  h = sum_c w_c h_c,

the root nearer zero (the linear one if there is none), clipped to the action box. The release
angle and time are left as planned: the fitted response to a release shift is about twice what
``T`` says, and a shift comes in whole 4 ms control steps, so correcting it made throws worse
when this was designed (on the tuning matches). The first throw is the static baseline's: the
mean over training robots is no better a first guess there (their biases are skewed).

The release-aware update (``fit(..., release=True)``; the sweep method
``empirical_bayes_release``). A robot's miss is nearly all in how it releases: over 300
realistic training throws the release's speed error, lateness and direction error against the
plan (:func:`agents.match.release_errors`) explain 98.8 % of the miss's variance, and a robot's
speed error on its first throw correlates 0.90 with its mean over the next four
(docs/results.md). A match with ``release_state=True`` shows these for each past throw, and
this update reads them as three more outputs of the same robot. Per throw,

    r_k = phi_k^T theta_r + eps_r,         e_k = psi_k^T theta_e + eps_e,
    l_k = theta_l + eps_l,                 a_k = psi_k^T theta_a + eps_a,
    psi_k = (1, x_k - x_c, z_k - z_c),

``e`` the speed error (fraction), ``l`` the lateness (s) and ``a`` the direction error (rad).
``theta = (theta_r, theta_e, theta_l, theta_a)`` (:data:`RELEASE_FEATURES`, 12 entries) is
Gaussian per preset, jointly, so the release a robot shows moves the belief about its miss
through the prior's covariance; and each throw's four noises are correlated, ``eps_k ~ N(0,
N)`` with ``N`` a 4 x 4 covariance fitted per preset (a throw released faster than the robot's
mean lands further than its mean: their correlation is about 0.9). The fit is the same
expectation-maximisation with ``N`` in place of ``s^2 I`` (:func:`fit_em_release`); the policy
is the same, with the match's release entries in the evidence and the prediction ``phi^T
m_r``. What this costs: nothing at the first throw, which is still the static baseline's.

The classical hypothesis (``fit(..., release=True, classical=True)``; the sweep method
``empirical_bayes_hedged``). A robot unlike every training robot is still read through some
training preset's shape: a damped arm (joint damping 0.15, beyond every training range) falls
about 4 % short in release speed on every throw, whatever the target, and the update takes it
for a ``hard`` robot, whose misses move with the target and whose landing answers a speed
change with ``g`` = 0.86, so its speed changes jump from throw to throw (6.5, 4.3, 0.4, 2.1 %
in one match, where about 4 % is right) and its later throws miss by 2-3 mm where the classical
update's settle to 1 mm. The prior therefore holds the classical update's own model as one
more component (:func:`classical_component`): a speed loss and a late release with the
classical update's prior spreads, the analytic speed response, and release errors that say
nothing about the miss, with prior weight :data:`CLASSICAL_WEIGHT`. It adds no setting to
tune: the evidence of a match's throws weighs it against the training presets, so a robot
the training presets explain keeps their belief, and one only the classical model explains
gets the classical update's reading, through the same posterior. It was tried on the tuning
matches of two training draws before its sweep (docs/results.md, with what else was tried).

The design (and :data:`PRIOR_SCALES`) was chosen on the ``tuning`` matches of
:data:`agents.sweep.EVAL_SETS`; the reports judge it on ``test`` as well.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np

import agents
from agents.adaptive import PRIOR_SPEED, PRIOR_TIME, NewtonAdaptivePolicy
from agents.conditions import MATCH_CONDITIONS
from agents.files import check_writable, portable_path, read_json
from agents.match import RELEASE_NAMES, RELEASE_SCALES
from agents.match_report import iqm
from agents.reporting import RESULTS_DIR, Provenance, markdown_table, write_atomically
from agents.sweep import EVAL_SETS, match_env_kwargs
from baselines.evaluation import play_episode
from throw_env import validation
from throw_env.errors import ConfigError, settings_check

#: The robots the prior is learned on: the learned match methods' training mixture.
TRAINING_PRESETS = ("nominal", "realistic", "hard")
#: Match seeds of training draw ``seed`` start here (well below the evaluation sets' 2e6).
TRAINING_SEED_STRIDE = 10_000
#: Half-width of the random speed action of a training match's later throws (action units).
SPEED_SPREAD = 0.4
#: The features' names, in order (module docstring).
FEATURES = ("S", "T", "bias", "target_x", "target_z")
#: The release-aware update's ``theta`` (module docstring): the miss's features, then the speed
#: error's, the lateness's and the direction error's.
RELEASE_FEATURES = (
    *FEATURES,
    *(f"speed_error/{n}" for n in ("bias", "target_x", "target_z")),
    "late/bias",
    *(f"angle_error/{n}" for n in ("bias", "target_x", "target_z")),
)
#: The outputs of one throw the release-aware update reads: the miss's residual ``r``, the
#: speed error ``e``, the lateness ``l``, the direction error ``a`` (module docstring).
RELEASE_OUTPUTS = ("r", "e", "l", "a")
#: The prior's covariance scales (module docstring), chosen on the tuning matches: 1 alone made
#: a damped robot's throws 2-5 miss by 2.1-2.9 mm for two training draws, these 1.7-2.4 mm.
PRIOR_SCALES = (1.0, 4.0, 16.0, 64.0)
#: Training matches (robots) and throws per match of one draw, the study's and a sweep run's.
TRAINING_ROBOTS = 200
TRAINING_THROWS = 12
#: A sweep run's fitted prior, in its run folder (the learned methods' model.zip).
PRIOR_FILE = "prior.json"
#: Expectation-maximisation iterations of a component's fit.
EM_ITERATIONS = 300
#: Throws per evaluation match, and the later ones the table judges.
THROWS = 5
REPORT = "empirical-bayes.md"
RECORD = "empirical-bayes.json"


def target_centre(env: Any) -> tuple[float, float]:
    """The centre of a match env's target box ``(x_c, z_c)``, m."""
    (x0, x1), (z0, z1) = env.unwrapped.residual.unwrapped.target_ranges
    return 0.5 * (x0 + x1), 0.5 * (z0 + z1)


def features(
    target: np.ndarray, s: np.ndarray, t: np.ndarray, centre: tuple[float, float]
) -> np.ndarray:
    """``phi`` ``(n, 5)`` (:data:`FEATURES`) for targets ``(n, 2)`` (m) with sensitivities
    ``s`` (m) and ``t`` (m/s), ``(n,)`` each."""
    target = np.atleast_2d(target)
    return np.column_stack(
        (s, t, np.ones(len(target)), target[:, 0] - centre[0], target[:, 1] - centre[1])
    )


@dataclasses.dataclass(frozen=True)
class Throws:
    """Training throws, one row each: the robot (an index), its preset (an index into
    :data:`TRAINING_PRESETS`), the target ``(n, 2)`` (m), the sensitivities ``s``, ``t``, the
    speed change as applied ``sigma``, the landing offset along x (m), whether it came down
    through the target's height and its release errors ``(n, 3)`` (fraction, s, rad:
    :func:`agents.match.release_errors`, zeros if never released); and the centre of the
    training env's target box ``(x_c, z_c)`` (m), which the features are taken about."""

    robot: np.ndarray
    preset: np.ndarray
    target: np.ndarray
    s: np.ndarray
    t: np.ndarray
    sigma: np.ndarray
    offset: np.ndarray
    landed: np.ndarray
    release: np.ndarray
    centre: tuple[float, float]

    def where(self, mask: np.ndarray) -> Throws:
        rows = {f.name: getattr(self, f.name)[mask] for f in dataclasses.fields(self)[:-1]}
        return Throws(**rows, centre=self.centre)


def collect(seed: int, robots: int, throws: int) -> Throws:
    """Training throws: ``robots`` matches of ``throws`` throws on the training mixture (match
    ``i`` seeded ``seed * TRAINING_SEED_STRIDE + i``); the first throw of each is the static
    baseline's, the later ones carry a speed action drawn uniformly in +-:data:`SPEED_SPREAD`
    (from a generator seeded ``seed``), no angle or time change. The release errors are read
    from the match's observation (``release_state=True``), as the policy reads them."""
    env = gym.make(
        "ThrowArmMatch-v0",
        task="throw",
        preset=TRAINING_PRESETS,
        throws=throws,
        base="static",
        release_state=True,
    )
    release_entries = [
        cast(Any, env.unwrapped).names.index(f"past0/{name}") for name in RELEASE_NAMES
    ]
    newton = NewtonAdaptivePolicy(env)
    rng = np.random.default_rng(seed)
    rows: list[tuple[float, ...]] = []
    for i in range(robots):
        obs, _ = env.reset(seed=seed * TRAINING_SEED_STRIDE + i)
        preset = TRAINING_PRESETS.index(cast(Any, env.unwrapped).match_preset)
        for j in range(throws):
            target = (float(obs[0]), float(obs[1]))
            speed = 0.0 if j == 0 else rng.uniform(-SPEED_SPREAD, SPEED_SPREAD)
            obs, _, _, _, info = env.step(np.array([speed, 0.0, 0.0], dtype=np.float32))
            s, t = newton.sensitivity(*target)
            landed = info["landed_at"] == "target"
            offset = float(info["landing_point"][0]) - target[0] if landed else np.nan
            sigma = info["correction"].speed_scale - 1.0
            release = obs[release_entries] / np.array(RELEASE_SCALES)
            rows.append((i, preset, *target, s, t, sigma, offset, float(landed), *release))
    env.close()
    a = np.array(rows, dtype=float)
    return Throws(
        robot=a[:, 0].astype(int),
        preset=a[:, 1].astype(int),
        target=a[:, 2:4],
        s=a[:, 4],
        t=a[:, 5],
        sigma=a[:, 6],
        offset=a[:, 7],
        landed=a[:, 8] > 0.5,
        release=a[:, 9:12],
        centre=target_centre(env),
    )


@dataclasses.dataclass(frozen=True)
class Component:
    """One training preset's prior (module docstring): its weight, the speed response ``g`` and
    its curvature ``h``, ``theta``'s mean ``(5,)`` and covariance ``(5, 5)``, the scatter ``s``
    (m), and the centre ``(x_c, z_c)`` (m) its features are taken about. The release-aware
    update's also has ``noise``, the per-throw noise covariance ``N`` ``(4, 4)`` of
    :data:`RELEASE_OUTPUTS` (m, 1, s, rad), and ``theta`` of :data:`RELEASE_FEATURES` (12);
    ``scatter`` is then ``sqrt(N[0, 0])``."""

    weight: float
    gain: float
    curvature: float
    mean: np.ndarray
    cov: np.ndarray
    scatter: float
    centre: tuple[float, float]
    noise: np.ndarray | None = None

    @property
    def release(self) -> bool:
        """Whether this is the release-aware update's component."""
        return self.noise is not None

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> Component:
        """The component :meth:`as_record` wrote.

        Raises:
            ValueError: for a mean, covariance or noise of the wrong shape.
        """
        component = cls(
            weight=float(record["weight"]),
            gain=float(record["gain"]),
            curvature=float(record["curvature"]),
            mean=np.asarray(record["mean"], dtype=float),
            cov=np.asarray(record["cov"], dtype=float),
            scatter=float(record["scatter"]),
            centre=(float(record["centre"][0]), float(record["centre"][1])),
            noise=None if "noise" not in record else np.asarray(record["noise"], dtype=float),
        )
        p = len(RELEASE_FEATURES if component.release else FEATURES)
        shapes = {"mean": (p,), "cov": (p, p)}
        if component.noise is not None:
            shapes["noise"] = (len(RELEASE_OUTPUTS),) * 2
        for name, shape in shapes.items():
            if getattr(component, name).shape != shape:
                raise ValueError(f"{name} has shape {getattr(component, name).shape}, not {shape}")
        return component

    def as_record(self) -> dict[str, Any]:
        return {
            "weight": self.weight,
            "gain": self.gain,
            "curvature": self.curvature,
            "mean": self.mean.tolist(),
            "cov": self.cov.tolist(),
            "scatter": self.scatter,
            "centre": list(self.centre),
            **({} if self.noise is None else {"noise": self.noise.tolist()}),
        }


def _by_robot(throws: Throws, x: np.ndarray, y: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(x[throws.robot == r], y[throws.robot == r]) for r in np.unique(throws.robot)]


def speed_response(s: np.ndarray, sigma: np.ndarray, gain: float, curvature: float) -> np.ndarray:
    """The landing's answer to the speed change ``sigma``, ``S (g sigma + h sigma^2)`` (m)."""
    return s * (gain * sigma + curvature * sigma**2)


def fit_gain(throws: Throws, phi: np.ndarray) -> tuple[float, float]:
    """``(g, h)``: least squares of the offsets on ``S sigma`` and ``S sigma^2`` with each
    robot's ``phi`` projected out (``P_i = I - Phi_i Phi_i^+``), so that no robot's own bias
    enters."""
    a, b = [], []
    c = np.column_stack((throws.s * throws.sigma, throws.s * throws.sigma**2))
    for r in np.unique(throws.robot):
        mine = throws.robot == r
        p = np.eye(int(mine.sum())) - phi[mine] @ np.linalg.pinv(phi[mine])
        a.append(p @ c[mine])
        b.append(p @ throws.offset[mine])
    a_all, b_all = np.concatenate(a), np.concatenate(b)
    # both columns must keep a part no robot's features explain (relative to their size)
    if np.linalg.svd(a_all, compute_uv=False).min() <= 1e-9 * np.linalg.norm(c):
        raise ValueError(
            "the training throws cannot tell the speed response: no robot has more landed "
            f"throws with differing speed changes than the model's {len(FEATURES)} features"
        )
    gain, curvature = np.linalg.lstsq(a_all, b_all, rcond=None)[0]
    return float(gain), float(curvature)


def fit_em(
    groups: Sequence[tuple[np.ndarray, np.ndarray]], iterations: int = EM_ITERATIONS
) -> tuple[np.ndarray, np.ndarray, float]:
    """``(mu, Sigma, s)`` of ``r_i = Phi_i theta_i + eps``, ``theta_i ~ N(mu, Sigma)``,
    ``eps ~ N(0, s^2 I)``, from the groups ``(Phi_i, r_i)`` of one robot each, by
    expectation-maximisation from the per-robot least-squares estimates."""
    p = groups[0][0].shape[1]
    ridge = 1e-8 * np.eye(p)
    theta = np.array([np.linalg.solve(x.T @ x + ridge, x.T @ r) for x, r in groups])
    mu, cov, s2 = theta.mean(axis=0), np.cov(theta.T) + 1e-10 * np.eye(p), 1e-6
    n = sum(len(r) for _, r in groups)
    for _ in range(iterations):
        precision = np.linalg.inv(cov)
        means, covs, sse = [], [], 0.0
        for x, r in groups:
            v = np.linalg.inv(precision + x.T @ x / s2)
            m = v @ (precision @ mu + x.T @ r / s2)
            e = r - x @ m
            sse += float(e @ e + np.trace(x @ v @ x.T))
            means.append(m)
            covs.append(v)
        mu = np.mean(means, axis=0)
        spread = np.sum([np.outer(m - mu, m - mu) + v for m, v in zip(means, covs, strict=True)], 0)
        cov = spread / len(means) + 1e-12 * np.eye(p)
        s2 = sse / n
    return mu, cov, float(np.sqrt(s2))


def release_design(
    phi: np.ndarray, release: np.ndarray, residual: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The release-aware update's design ``X`` ``(4 n, 12)`` and outputs ``y`` ``(4 n,)`` of
    ``n`` throws by one robot (module docstring), a throw's four rows together in the order of
    :data:`RELEASE_OUTPUTS`: from its features ``phi`` ``(n, 5)``, release errors ``(n, 3)``
    (fraction, s, rad) and residuals ``r`` ``(n,)`` (m)."""
    n = len(phi)
    psi = phi[:, FEATURES.index("bias") :]  # (1, x - x_c, z - z_c)
    x = np.zeros((n, len(RELEASE_OUTPUTS), len(RELEASE_FEATURES)))
    speed, late, angle = (
        RELEASE_FEATURES.index(f"{n}/bias") for n in ("speed_error", "late", "angle_error")
    )
    x[:, 0, : len(FEATURES)] = phi
    x[:, 1, speed : speed + 3] = psi
    x[:, 2, late] = 1.0
    x[:, 3, angle : angle + 3] = psi
    y = np.column_stack((residual, release))
    return x.reshape(-1, len(RELEASE_FEATURES)), y.reshape(-1)


def fit_em_release(
    groups: Sequence[tuple[np.ndarray, np.ndarray]], iterations: int = EM_ITERATIONS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(mu, Sigma, N)`` of ``y_i = X_i theta_i + eps``, ``theta_i ~ N(mu, Sigma)``, each
    throw's four noises ``~ N(0, N)`` and the throws' independent, from the groups ``(X_i,
    y_i)`` of one robot each (:func:`release_design`), by expectation-maximisation from the
    per-robot least-squares estimates."""
    k = len(RELEASE_OUTPUTS)
    p = groups[0][0].shape[1]
    theta = np.array([np.linalg.lstsq(x, y, rcond=None)[0] for x, y in groups])
    mu, cov = theta.mean(axis=0), np.cov(theta.T) + 1e-10 * np.eye(p)
    noise = np.diag([1e-6, 1e-5, 1e-6, 1e-5])  # a start of the scale of each output
    throws = sum(len(y) // k for _, y in groups)
    for _ in range(iterations):
        precision = np.linalg.inv(cov)
        noise_inv = np.linalg.inv(noise)
        means, covs, scatter = [], [], np.zeros((k, k))
        for x, y in groups:
            xs = x.reshape(-1, k, p)  # a throw's rows together
            v = np.linalg.inv(precision + np.einsum("nop,oq,nqr->pr", xs, noise_inv, xs))
            b = np.einsum("nop,oq,nq->p", xs, noise_inv, y.reshape(-1, k))
            m = v @ (precision @ mu + b)
            e = (y - x @ m).reshape(-1, k)
            scatter += e.T @ e + np.einsum("nop,pr,nqr->oq", xs, v, xs)
            means.append(m)
            covs.append(v)
        mu = np.mean(means, axis=0)
        spread = np.sum([np.outer(m - mu, m - mu) + v for m, v in zip(means, covs, strict=True)], 0)
        cov = spread / len(means) + 1e-14 * np.eye(p)
        noise = scatter / throws + 1e-16 * np.eye(k)
    return mu, cov, noise


#: The least noise a component's outputs have (m for the miss; 1, s, rad for the release).
NOISE_FLOOR = 1e-5
#: A component needs this many training robots of its preset (a spread needs two).
MIN_ROBOTS = 2


def fit(throws: Throws, release: bool = False, classical: bool = False) -> list[Component]:
    """One :class:`Component` per training preset with at least :data:`MIN_ROBOTS` robots in
    ``throws`` (landed throws only), weighted by its share of those robots; the release-aware
    update's with ``release``; and with ``classical`` (release-aware only), the classical
    update's hypothesis as one more (:func:`classical_component`; module docstring).

    Raises:
        ValueError: if no preset has that many robots, or their throws cannot tell the speed
            response (no robot with more landed throws than the model has features).
    """
    throws = throws.where(throws.landed & np.isfinite(throws.offset))
    counts = [
        len(np.unique(throws.robot[throws.preset == k])) for k in range(len(TRAINING_PRESETS))
    ]
    robots = sum(n for n in counts if n >= MIN_ROBOTS)
    if robots == 0:
        raise ValueError(
            f"training robots per preset {dict(zip(TRAINING_PRESETS, counts, strict=True))}: "
            f"a prior needs at least {MIN_ROBOTS} robots of one preset with landed throws"
        )
    if classical and not release:
        raise ValueError("classical=True needs release=True: it is a release-aware component")
    components = []
    for k in range(len(TRAINING_PRESETS)):
        mine = throws.where(throws.preset == k)
        if counts[k] < MIN_ROBOTS:
            continue
        phi = features(mine.target, mine.s, mine.t, throws.centre)
        gain, curvature = fit_gain(mine, phi)
        residual = mine.offset - speed_response(mine.s, mine.sigma, gain, curvature)
        weight = counts[k] / robots
        if release:
            groups = [
                release_design(phi[r], mine.release[r], residual[r])
                for r in (mine.robot == robot for robot in np.unique(mine.robot))
            ]
            mean, cov, noise = fit_em_release(groups)
            # each output's noise at least 1e-5 (m, 1, s, rad), as the plain update's scatter:
            # a nominal robot's lateness is exactly 0, and a zero variance is no evidence
            noise = noise + NOISE_FLOOR**2 * np.eye(len(RELEASE_OUTPUTS))
            scatter = float(np.sqrt(noise[0, 0]))
            components.append(
                Component(weight, gain, curvature, mean, cov, scatter, throws.centre, noise)
            )
            continue
        mean, cov, scatter = fit_em(_by_robot(mine, phi, residual))
        components.append(
            Component(weight, gain, curvature, mean, cov, max(scatter, NOISE_FLOOR), throws.centre)
        )
    return with_classical(components) if classical else components


#: The classical hypothesis's share of the prior (:func:`with_classical`): one hypothesis beside
#: the three training presets, a quarter of the mass (set before it was tried, not tuned).
CLASSICAL_WEIGHT = 0.25
#: Below this variance (in each entry's own unit squared) a ``theta`` entry is held at its mean.
HELD = 1e-14


def classical_component(components: Sequence[Component]) -> Component:
    """The classical update's model of a robot as a release-aware component (module docstring):
    the miss is a speed loss and a late release only, ``r = S theta_S + T theta_T`` with
    ``theta_S ~ N(0, PRIOR_SPEED^2)``, ``theta_T ~ N(0, PRIOR_TIME^2)`` (the classical update's
    prior spreads, :mod:`agents.adaptive`) and no bias or target slope; the landing answers a
    speed change as the analytic model says (``g`` = 1, ``h`` = 0). Its release part is the
    training ``components``' mixture's (the mean and covariance of their release entries, their
    means' spread included) and independent of the miss, so the releases a robot shows say
    nothing about its miss under this hypothesis; its per-throw noise ``N`` is the components'
    weighted mean. Weight 1 (:func:`with_classical` sets it).

    Raises:
        ValueError: for components that are not release-aware.
    """
    if not components or not all(c.release for c in components):
        raise ValueError("the classical hypothesis is built from release-aware components")
    w = np.array([c.weight for c in components]) / sum(c.weight for c in components)
    miss = len(FEATURES)
    means = np.array([c.mean[miss:] for c in components])
    release_mean = w @ means
    release_cov = sum(
        wc * (c.cov[miss:, miss:] + np.outer(m - release_mean, m - release_mean))
        for wc, c, m in zip(w, components, means, strict=True)
    )
    mean = np.concatenate((np.zeros(miss), release_mean))
    cov = np.zeros((len(RELEASE_FEATURES),) * 2)
    cov[miss:, miss:] = release_cov
    cov[:miss, :miss] = np.diag(
        [PRIOR_SPEED**2 if n == "S" else PRIOR_TIME**2 if n == "T" else HELD for n in FEATURES]
    )
    noise = np.tensordot(w, np.array([c.noise for c in components]), axes=1)
    return Component(
        1.0, 1.0, 0.0, mean, cov, float(np.sqrt(noise[0, 0])), components[0].centre, noise
    )


def with_classical(components: Sequence[Component]) -> list[Component]:
    """``components`` with their weights scaled by ``1 - CLASSICAL_WEIGHT``, then
    :func:`classical_component` with weight :data:`CLASSICAL_WEIGHT`."""
    scaled = [
        dataclasses.replace(c, weight=c.weight * (1.0 - CLASSICAL_WEIGHT)) for c in components
    ]
    return [*scaled, dataclasses.replace(classical_component(components), weight=CLASSICAL_WEIGHT)]


def save_prior(
    path: Path, components: Sequence[Component], settings: dict[str, int], seconds: float
) -> None:
    """Write a fitted prior, the ``settings`` (seed, robots, throws) it was fitted with and the
    ``seconds`` its fit took to ``path`` (JSON, atomically: a run cut short leaves no
    half-written prior)."""
    record = {
        "settings": settings,
        "seconds": round(seconds, 1),
        "components": [c.as_record() for c in components],
    }
    write_atomically(Path(path), json.dumps(record, indent=1))


def load_prior(path: Path, settings: dict[str, int] | None = None) -> list[Component]:
    """The prior :func:`save_prior` wrote to ``path``.

    Raises:
        ConfigError: for a file that is not such a prior, or (given ``settings``) one fitted
            with other settings, naming both.
    """
    return prior_components(read_json(Path(path), "empirical-Bayes prior"), path, settings)


def prior_components(
    record: Any, path: Path, settings: dict[str, int] | None = None
) -> list[Component]:
    """The components of a prior's ``record`` as read from ``path`` (:func:`load_prior`, for a
    caller that needs the record's other fields too).

    Raises:
        ConfigError: as :func:`load_prior`.
    """
    try:
        saved, components = (
            record["settings"],
            [Component.from_record(c) for c in record["components"]],
        )
    except (KeyError, TypeError, ValueError, IndexError) as error:
        raise ConfigError(
            f"{portable_path(path)} is not an empirical-Bayes prior ({error!r}): it holds "
            "'settings' and 'components' as agents.empirical_bayes.save_prior writes them"
        ) from None
    if settings is not None and saved != settings:
        raise ConfigError(
            f"{portable_path(path)} was fitted with {saved}, not this run's {settings}: move it "
            "away to fit again"
        )
    return components


class EmpiricalBayesPolicy(NewtonAdaptivePolicy):
    """The classical update's reading of a match, with the mixture prior of
    :func:`fit` (module docstring): it corrects the release speed only.

    Args:
        env: a ThrowArmMatch-v0 env with ``base="static"`` (as for :class:`NewtonAdaptivePolicy`),
            and ``release_state=True`` for the release-aware update's components.
        components: :func:`fit`'s.

    Raises:
        ConfigError: for an env that is not such a match, no components, a mix of both
            updates' components, or release-aware ones on a match without ``release_state``.
    """

    def __init__(self, env: Any, components: Sequence[Component]) -> None:
        super().__init__(env)
        if not components:
            raise ConfigError("components = []: fit the prior on training throws first")
        kinds = {c.release for c in components}
        if len(kinds) > 1:
            raise ConfigError(
                "components mix the release-aware update's and the plain one's: give one prior"
            )
        self.release = kinds.pop()
        if self.release and not cast(Any, env.unwrapped).release_state:
            raise ConfigError(
                "a release-aware prior on a match with release_state=False: it reads each past "
                "throw's release errors, so make the match with release_state=True"
            )
        self.components = list(components)
        self.centre = components[0].centre  # the training env's, which the prior was fitted about

    def belief(self, obs: np.ndarray) -> Belief | None:
        """What the throws so far say about the next one's target in ``obs`` (None before a
        throw has landed): each component's posterior weight, and the weighted prediction of
        the next throw's residual and of the speed response."""
        past = self.landed_throws(obs)
        if not past:
            return None
        target = np.asarray(obs[:2], dtype=float)
        s0, t0 = self.sensitivity(float(target[0]), float(target[1]))
        phi0 = features(target, np.array([s0]), np.array([t0]), self.centre)[0]
        phi = features(
            np.array([(p.target_x, p.target_z) for p in past]),
            np.array([p.s for p in past]),
            np.array([p.t for p in past]),
            self.centre,
        )
        s = np.array([p.s for p in past])
        sigmas = np.array([p.sigma for p in past])
        offsets = np.array([p.offset for p in past])
        release = np.array([p.release for p in past]) if self.release else None
        log_w, predicted, gains = [], [], []
        for c in self.components:
            r = offsets - speed_response(s, sigmas, c.gain, c.curvature)
            if c.noise is None:
                x, y, noise = phi, r, c.scatter**2 * np.eye(len(r))
            else:
                assert release is not None
                x, y = release_design(phi, release, r)
                noise = np.kron(np.eye(len(r)), c.noise)
            d = y - x @ c.mean
            for scale in PRIOR_SCALES:
                cov = scale * c.cov
                k = x @ cov @ x.T + noise
                _, log_det = np.linalg.slogdet(k)
                solved = np.linalg.solve(k, d)
                share = c.weight / len(PRIOR_SCALES)
                log_w.append(np.log(share) - 0.5 * (log_det + d @ solved))
                theta = c.mean + cov @ x.T @ solved
                predicted.append(phi0 @ theta[: len(FEATURES)])
                gains.append((c.gain, c.curvature))
        w = np.exp(np.array(log_w) - max(log_w))
        w /= w.sum()
        gain, curvature = w @ np.array(gains)
        return Belief(
            weights=w.reshape(len(self.components), len(PRIOR_SCALES)).sum(axis=1),
            residual=float(w @ np.array(predicted)),
            gain=float(gain),
            curvature=float(curvature),
            s=s0,
        )

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The action ``(3,)`` for one match observation (the speed entry only)."""
        belief = self.belief(obs)
        if belief is None:
            return np.zeros(3, dtype=np.float32)
        sigma = _root_nearest_zero(belief.curvature, belief.gain, belief.residual / belief.s)
        return np.array([np.clip(sigma / self.max_speed_change, -1.0, 1.0), 0.0, 0.0], np.float32)


@dataclasses.dataclass(frozen=True)
class Belief:
    """:meth:`EmpiricalBayesPolicy.belief`: the components' posterior weights ``(n,)`` (each
    summed over :data:`PRIOR_SCALES`), the predicted residual ``phi^T m`` at the next target
    (m), the weighted speed response ``g``, ``h``, and the next target's sensitivity ``S``
    (m)."""

    weights: np.ndarray
    residual: float
    gain: float
    curvature: float
    s: float


def _root_nearest_zero(a: float, b: float, c: float) -> float:
    """The root of ``a x^2 + b x + c = 0`` nearer zero, ``-c / b`` if there is none (or
    ``a`` is 0); ``b`` > 0."""
    disc = b * b - 4.0 * a * c
    if disc <= 0.0:
        return -c / b
    return -2.0 * c / (b + float(np.sqrt(disc)))


# --- The study -------------------------------------------------------------------------------


@dataclasses.dataclass
class EmpiricalBayesConfig:
    """The empirical-Bayes adaptive update against the static baseline and the classical update,
    on the sweep's held-out matches (docs/results/empirical-bayes.md)."""

    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    """training draws: each collects its own training robots and fits its own prior"""
    robots: int = TRAINING_ROBOTS
    """training robots (matches) per draw"""
    throws: int = TRAINING_THROWS
    """throws per training match"""
    matches: int = 30
    """evaluation matches per condition and set"""
    sets: tuple[str, ...] = ("tuning", "test")
    """sets of evaluation matches (agents.sweep.EVAL_SETS; 5-throw ones)"""
    out: Path = RESULTS_DIR
    """output folder: empirical-bayes.md and empirical-bayes.json are written there"""


def check_config(config: EmpiricalBayesConfig) -> None:
    """Refuse a bad setting before anything runs.

    Raises:
        ConfigError: naming the value: no seed, a negative or repeated seed, ``robots`` below
            :data:`MIN_ROBOTS`, ``matches`` below 1, ``throws`` below 6 (a robot needs more
            throws than the model has features), an unknown set or one whose matches are not 5
            throws, or an output that cannot be written.
    """
    with settings_check():
        if not config.seeds:
            raise ConfigError("seeds = (): give at least one training draw")
        for seed in config.seeds:
            validation.integer("seed", seed, minimum=0)
        if len(set(config.seeds)) != len(config.seeds):
            raise ConfigError(f"seeds = {list(config.seeds)}: a seed is named twice")
        validation.integer("robots", config.robots, minimum=MIN_ROBOTS)
        validation.integer("throws", config.throws, minimum=len(FEATURES) + 1)
        validation.integer("matches", config.matches, minimum=1)
        fives = [name for name, s in EVAL_SETS.items() if s.throws is None and s.complete]
        for name in config.sets:
            validation.choice("set", name, tuple(fives))
    for name in (REPORT, RECORD):
        check_writable(Path(config.out) / name, "out")


def play(env: Any, policy: Callable[[np.ndarray], np.ndarray], seed: int) -> list[float]:
    """One match seeded ``seed``, to its end: each throw's landing error, m."""
    obs, _ = env.reset(seed=seed)
    errors: list[float] = []
    play_episode(env, policy, obs, on_step=lambda info: errors.append(float(info["landing_error"])))
    return errors


def _static(obs: np.ndarray) -> np.ndarray:
    return np.zeros(3, dtype=np.float32)


def run(
    config: EmpiricalBayesConfig, progress: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Fit a prior per training draw, then play every set's matches with each draw's policy, the
    static baseline and the classical update: ``{"priors": {seed: [component record]},
    "errors": {set: {condition: {method: (matches, throws) errors, m}}}}`` (method
    ``static``, ``newton`` or ``eb<seed>``), and the seconds each part took."""
    check_config(config)
    say = progress or (lambda text: None)
    gym.register_envs(agents)
    t0 = time.perf_counter()
    priors: dict[int, list[Component]] = {}
    for seed in config.seeds:
        priors[seed] = fit(collect(seed, config.robots, config.throws))
        say(f"prior {seed}: fitted ({time.perf_counter() - t0:.0f} s)")
    fitting = time.perf_counter() - t0
    errors: dict[str, dict[str, dict[str, list[list[float]]]]] = {}
    for set_name in config.sets:
        first = EVAL_SETS[set_name].seed
        errors[set_name] = {}
        for condition in MATCH_CONDITIONS:
            env = gym.make(
                "ThrowArmMatch-v0", **match_env_kwargs(condition, "throw"), throws=THROWS
            )
            players: dict[str, Callable[[np.ndarray], np.ndarray]] = {
                "static": _static,
                "newton": NewtonAdaptivePolicy(env),
                **{f"eb{seed}": EmpiricalBayesPolicy(env, priors[seed]) for seed in config.seeds},
            }
            errors[set_name][condition] = {
                name: [play(env, policy, first + k) for k in range(config.matches)]
                for name, policy in players.items()
            }
            env.close()
            say(f"{set_name} / {condition} ({time.perf_counter() - t0:.0f} s)")
    return {
        "priors": {str(s): [c.as_record() for c in cs] for s, cs in priors.items()},
        "errors": errors,
        "seconds": {"fitting": fitting, "all": time.perf_counter() - t0},
    }


def summary(errors: list[list[float]]) -> tuple[float, float]:
    """Median error (mm) of throw 1 and of throws 2-5 over the matches."""
    e = np.asarray(errors) * 1000.0
    return float(np.median(e[:, 0])), float(np.median(e[:, 1:]))


def report(results: dict[str, Any], config: EmpiricalBayesConfig, provenance: Provenance) -> str:
    """The markdown report of :func:`run`'s results."""
    seeds = [f"eb{s}" for s in config.seeds]
    lines = [
        "# An empirical-Bayes adaptive update (a study)",
        "",
        provenance.block(),
        "",
        f"Training: {len(config.seeds)} draws (seeds {', '.join(map(str, config.seeds))}), each "
        f"{config.robots} robots of the training mixture ({', '.join(TRAINING_PRESETS)}) x "
        f"{config.throws} throws, fitted in {results['seconds']['fitting'] / 60:.1f} min in "
        f"all; the study took {results['seconds']['all'] / 60:.1f} min. The model and the "
        "policy: `agents/empirical_bayes.py`'s docstring. The policy corrects the release speed "
        "only; its first throw is the static baseline's.",
        "",
        f"Cells: median landing error of throws 2-5 (mm) over {config.matches} matches per "
        "condition, each method on the same matches (the same robot, targets, start poses and "
        "per-step noise). The empirical-Bayes column is the IQM over the training draws "
        "(rliable's interquartile mean; with 5 draws the mean of the middle 3), then each "
        "draw's own value. No interval is given: the spread of the draws is the spread over "
        "training data, and the difference between the two sets of matches is how much the "
        "matches alone move a number.",
    ]
    for set_name in config.sets:
        rows = []
        for condition, cell in results["errors"][set_name].items():
            static, newton = summary(cell["static"])[1], summary(cell["newton"])[1]
            per_seed = np.array([summary(cell[s])[1] for s in seeds])
            eb = float(iqm(per_seed, axis=0))
            wins = int(np.sum(per_seed < newton))
            rows.append(
                [
                    condition,
                    f"{static:.2f}",
                    f"{newton:.2f}",
                    f"**{eb:.2f}**" if eb < newton else f"{eb:.2f}",
                    ", ".join(f"{v:.2f}" for v in per_seed),
                    f"{wins} of {len(seeds)}",
                ]
            )
        lines += [
            "",
            f"## {set_name}: {EVAL_SETS[set_name].about}",
            "",
            markdown_table(
                [
                    "condition",
                    "static",
                    "classical (Newton)",
                    "empirical Bayes (IQM)",
                    "per draw",
                    "draws below Newton",
                ],
                rows,
            ),
        ]
    lines += [
        "",
        "Conditions are those of `docs/results/match.md`; the training robots are nominal, "
        "realistic and hard ones, so the others are held out. Throw 1 is the static baseline's "
        "for every method here.",
        "",
    ]
    return "\n".join(lines)


def main(
    config: EmpiricalBayesConfig,
    progress: Callable[[str], None] | None = None,
    argv: Sequence[str] | None = None,
) -> str:
    """Run the study, write ``empirical-bayes.md`` and ``empirical-bayes.json`` into
    ``config.out`` (and no other file) and return the markdown.

    Raises:
        ConfigError: for a bad setting or an output that cannot be written, before anything
            runs.
    """
    check_config(config)
    provenance = Provenance.now(argv)
    results = run(config, progress)
    text = report(results, config, provenance)
    record = {
        "study": "empirical-bayes",
        "provenance": dataclasses.asdict(provenance),
        "config": {**dataclasses.asdict(config), "out": portable_path(config.out)},
        **results,
    }
    out = Path(config.out)
    write_atomically(out / RECORD, json.dumps(record, indent=1))
    write_atomically(out / REPORT, text)
    return text
