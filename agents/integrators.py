"""Which integrator the accuracy needs: the same seeded throws of the analytic baseline under
several MuJoCo integrators and timesteps, each judged against a converged reference (RK4 at
0.1 ms) and timed against today's setting (RK4 at 1 ms) in the same, interleaved run.

A setting is a physics timestep and an integrator; the control period stays 4 ms, so a setting
of timestep ``h`` runs ``4 ms / h`` physics steps per control step (``frame_skip``). The scene
of a setting is a copy of the shipped MJCF with only the arm's ``<option timestep integrator>``
changed, written to a temporary folder and passed to the env as ``xml_file``; the copy is
checked to compile to the shipped model but for those two options (:func:`check_scene`).

What a setting changes is the whole episode: the swing is closed-loop (the policy's feedback
sees the states this integrator produced), so a landing difference is the swing's, the
release's and the flight's together, not the flight's alone. And what depends on the timestep
by design moves with it: the gripper opens "at the nearest physics step" (under the
``realistic`` and ``hard`` presets its latency and jitter are continuous, so the release
instant is quantised to ``h``), the basket's flight is watched and sub-stepped
(:class:`throw_env.contacts.ContactStepper`) per physics step, and MuJoCo raises a constraint's
time constant to two (sub)steps.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import statistics
import tempfile
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from agents.files import check_writable
from agents.reporting import Provenance, markdown_table
from baselines.evaluation import EVAL_SEED_START, play_episode
from baselines.planning import physics_of
from baselines.policy import AnalyticThrowPolicy
from throw_env import basket_scene, hurocup, validation
from throw_env.assets import BASKET_SCENE_PATH, MODEL_PATH
from throw_env.errors import settings_check
from throw_env.perturbations import BASKET_PRESETS, PRESETS

#: The control period every setting keeps, s (ThrowArm's 250 Hz).
CONTROL_DT = 0.004
#: MuJoCo's integrators by their MJCF names.
INTEGRATORS: dict[str, int] = {
    "RK4": int(mujoco.mjtIntegrator.mjINT_RK4),
    "implicitfast": int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
    "Euler": int(mujoco.mjtIntegrator.mjINT_EULER),
}
#: The tasks: env id and shipped scene.
TASKS: dict[str, tuple[str, Path]] = {
    "point": ("ThrowArm-v0", MODEL_PATH),
    "basket": ("ThrowArmBasket-v0", BASKET_SCENE_PATH),
}
#: The file holding the ``<option>`` that both scenes include, and the other MJCF files a scene
#: needs next to it.
_ARM_XML = "arm.xml"
_SCENE_FILES = (_ARM_XML, MODEL_PATH.name, BASKET_SCENE_PATH.name)
#: The basket's ball, m (ITTF: 40 mm across; throw_env/assets/basket_scene.xml).
TABLE_TENNIS_BALL_RADIUS = 0.02
#: The issue's accuracy bound: median error from the reference, m.
MEDIAN_BOUND = 0.05e-3


@dataclasses.dataclass(frozen=True)
class Setting:
    """A physics timestep (s) and a MuJoCo integrator (MJCF name, :data:`INTEGRATORS`)."""

    integrator: str
    timestep: float

    def __post_init__(self) -> None:
        validation.choice("integrator", self.integrator, tuple(INTEGRATORS))
        validation.positive("timestep", self.timestep)
        if abs(self.frame_skip * self.timestep - CONTROL_DT) > 1e-12:
            raise ValueError(
                f"timestep = {self.timestep} s does not divide the {CONTROL_DT * 1e3:g} ms "
                "control period"
            )

    @property
    def frame_skip(self) -> int:
        """Physics steps per 4 ms control step."""
        return max(1, round(CONTROL_DT / self.timestep))

    @property
    def label(self) -> str:
        return f"{self.integrator} {self.timestep * 1e3:g} ms"


#: The converged reference and today's setting.
REFERENCE = Setting("RK4", 1e-4)
CURRENT = Setting("RK4", 1e-3)
#: What the issue asks to compare, the reference and today's first.
SETTINGS: tuple[Setting, ...] = (
    REFERENCE,
    CURRENT,
    Setting("RK4", 2e-3),
    Setting("implicitfast", 5e-4),
    Setting("implicitfast", 1e-3),
    Setting("Euler", 5e-4),
    Setting("Euler", 1e-3),
)


# --- Scenes -------------------------------------------------------------------------------------


def write_scene(task: str, setting: Setting, folder: Path) -> Path:
    """A copy of ``task``'s shipped scene in ``folder`` (made if missing) with the arm's
    ``<option>`` set to ``setting``'s timestep and integrator; returns the scene's path."""
    _, shipped = TASKS[task]
    folder.mkdir(parents=True, exist_ok=True)
    for name in _SCENE_FILES:
        shutil.copyfile(shipped.parent / name, folder / name)
    tree = ET.parse(folder / _ARM_XML)
    option = tree.getroot().find("option")
    if option is None:
        raise ValueError(f"{shipped.parent / _ARM_XML} has no <option> to set")
    option.set("timestep", repr(setting.timestep))
    option.set("integrator", setting.integrator)
    tree.write(folder / _ARM_XML)
    return folder / shipped.name


def _compile(task: str, path: Path, rules: str) -> mujoco.MjModel:
    if task == "basket":
        return basket_scene.compile_scene(str(path), hurocup.rules_named(rules))
    return mujoco.MjModel.from_xml_path(str(path))


def _model_bytes(model: mujoco.MjModel) -> bytes:
    buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return buffer.tobytes()


def check_scene(task: str, setting: Setting, path: Path, rules: str) -> None:
    """The scene at ``path`` must compile to ``task``'s shipped model with only the timestep
    and the integrator changed, to ``setting``'s: the same model, byte for byte, once the
    shipped one is given those two options.

    Raises:
        RuntimeError: if it does not.
    """
    model = _compile(task, path, rules)
    if (model.opt.timestep, int(model.opt.integrator)) != (
        setting.timestep,
        INTEGRATORS[setting.integrator],
    ):
        raise RuntimeError(f"{path} compiled with the wrong timestep or integrator")
    shipped = _compile(task, TASKS[task][1], rules)
    shipped.opt.timestep = setting.timestep
    shipped.opt.integrator = INTEGRATORS[setting.integrator]
    if _model_bytes(model) != _model_bytes(shipped):
        raise RuntimeError(f"{path} differs from the shipped {task} scene in more than its options")


# --- Throws -------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ThrowResult:
    """One throw under one setting: what its final ``info`` says, and its wall time, s."""

    seed: int
    seconds: float
    landing_point: tuple[float, float] | None
    landed_at: str | None
    planned_release: float  # s: the plan's release time (the same in every setting)
    release_time: float | None  # s: when the grip opened
    offset: float | None = None  # m, the basket's rim-plane offset
    outcome: str | None = None
    scored: bool | None = None
    unstable: bool = False


@dataclasses.dataclass
class Player:
    """An env and the analytic baseline for one task, preset and setting. With a
    ``release_grid`` (s), each episode's gripper delay is rounded to a multiple of it after the
    reset: on a grid every setting's timestep divides, every setting opens the grip at the same
    instant (the release command arrives on a control step)."""

    setting: Setting
    env: gym.Env
    policy: AnalyticThrowPolicy
    release_grid: float | None = None

    def throw(self, seed: int) -> ThrowResult:
        """One episode with seed ``seed``, timed whole (reset, plan, swing and flight)."""
        t0 = time.perf_counter()
        obs, _ = self.env.reset(seed=seed)
        if self.release_grid is not None:
            physics = physics_of(self.env)
            physics.release_delay = self.release_grid * round(
                physics.release_delay / self.release_grid
            )
        info = play_episode(self.env, self.policy, obs).info
        seconds = time.perf_counter() - t0
        plan = self.policy.plan
        assert plan is not None
        point = info.get("landing_point")
        return ThrowResult(
            seed=seed,
            seconds=seconds,
            landing_point=None if point is None else (float(point[0]), float(point[1])),
            landed_at=info.get("landed_at"),
            planned_release=float(plan.release_time),
            release_time=info.get("release_time"),
            offset=info.get("offset"),
            outcome=info.get("outcome"),
            scored=info.get("scored"),
            unstable=bool(info.get("unstable", False)),
        )


def make_player(
    task: str,
    preset: str,
    setting: Setting,
    folder: Path,
    rules: str,
    release_grid: float | None = None,
) -> Player:
    """The env of ``task`` under ``preset`` on ``setting``'s scene (written into ``folder`` and
    checked), with the analytic baseline (joint controller; on the basket the drag-aware plan,
    as ``agents.basket_report`` evaluates it)."""
    env_id, _ = TASKS[task]
    scene = write_scene(task, setting, folder)
    check_scene(task, setting, scene, rules)
    kwargs: dict[str, Any] = {"preset": preset, "frame_skip": setting.frame_skip}
    if task == "basket":
        kwargs["rules"] = rules
    env = gym.make(env_id, xml_file=str(scene), **kwargs)
    physics = physics_of(env)
    if (
        physics.control_dt != setting.frame_skip * setting.timestep
        or abs(physics.control_dt - CONTROL_DT) > 1e-12
    ):
        raise RuntimeError(f"{setting.label}: control period {physics.control_dt} s")
    policy = AnalyticThrowPolicy(
        env, controller="joint", drag_aware=True if task == "basket" else None
    )
    return Player(setting, env, policy, release_grid)


def play(
    task: str,
    preset: str,
    seeds: Sequence[int],
    settings: Sequence[Setting] = SETTINGS,
    rules: str = hurocup.DEFAULT_RULES,
    release_grid: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[Setting, list[ThrowResult]]:
    """The throws of ``seeds`` under every setting, interleaved: seed by seed, the settings in
    an order rotated by one each seed, so that each setting's time per throw is measured on the
    same seconds of the machine as the others'. One untimed throw per setting first (warm-up).
    ``release_grid``: :class:`Player`'s."""
    out: dict[Setting, list[ThrowResult]] = {s: [] for s in settings}
    with tempfile.TemporaryDirectory(prefix="throwarm-integrators-") as tmp:
        players = [
            make_player(task, preset, s, Path(tmp) / f"{k}", rules, release_grid)
            for k, s in enumerate(settings)
        ]
        try:
            for player in players:
                player.throw(int(seeds[0]))
            for i, seed in enumerate(seeds):
                k = i % len(players)
                for player in players[k:] + players[:k]:
                    out[player.setting].append(player.throw(int(seed)))
                if progress is not None and (i + 1) % 20 == 0:
                    progress(f"{task} {preset}: {i + 1}/{len(seeds)} throws")
        finally:
            for player in players:
                player.env.close()
    return out


# --- Comparison ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class OutcomeChange:
    """A basket throw whose outcome differs from the reference's: its seed, both outcomes, the
    reference's offset and the offsets' difference (m; None without both)."""

    seed: int
    reference: str | None
    outcome: str | None
    reference_offset: float | None
    offset_difference: float | None


@dataclasses.dataclass(frozen=True)
class Comparison:
    """One setting's throws against the reference's (same seeds), for one task and preset.

    Errors in m: on the point task ``|landing point - reference landing point|``, on the basket
    ``|offset - reference offset|`` (the rim-plane crossing); over the throws where both have
    one (``unmatched`` counts the others). ``cost``: the median over throws of this setting's
    wall time / today's (RK4 1 ms) on the same throw."""

    task: str
    preset: str
    setting: Setting
    n: int
    median_error: float
    p90_error: float
    max_error: float
    unmatched: int
    level_differs: int  # point task: landed at the target's height in one, the floor in the other
    outcome_differs: int  # basket: outcome labels that differ from the reference's
    scored_differs: int  # basket: scored in one and not the other
    plan_differs: int  # plans whose release time differs from the reference's (expect 0)
    release_shift: float  # s: the largest |release instant - the reference's|
    unstable: int
    cost: float
    release_grid: float | None = None  # s: the gripper delay's common grid, if one was imposed
    changes: tuple[OutcomeChange, ...] = ()  # basket: the throws whose outcome differs


def compare(
    task: str,
    preset: str,
    results: Mapping[Setting, Sequence[ThrowResult]],
    reference: Setting = REFERENCE,
    current: Setting = CURRENT,
    release_grid: float | None = None,
) -> list[Comparison]:
    """Each setting of ``results`` against ``reference`` (which must be among them, as must
    ``current``, the cost's yardstick); ``release_grid``: what the throws were played with
    (:class:`Player`), recorded in the rows."""
    ref, now = results[reference], results[current]
    rows = []
    for setting, throws in results.items():
        if [t.seed for t in throws] != [t.seed for t in ref]:
            raise ValueError(f"{setting.label}: not the reference's seeds")
        errors, unmatched, level = [], 0, 0
        outcome = scored = plans = 0
        shift = 0.0
        changes = []
        for a, b in zip(throws, ref, strict=True):
            if task == "point":
                pa, pb = a.landing_point, b.landing_point
                if pa is None or pb is None:
                    unmatched += pa is not pb
                else:
                    errors.append(math.dist(pa, pb))
                    level += a.landed_at != b.landed_at
            else:
                if a.offset is None or b.offset is None:
                    unmatched += (a.offset is None) != (b.offset is None)
                else:
                    errors.append(abs(a.offset - b.offset))
                outcome += a.outcome != b.outcome
                scored += a.scored != b.scored
                if a.outcome != b.outcome or a.scored != b.scored:
                    diff = None if a.offset is None or b.offset is None else a.offset - b.offset
                    changes.append(
                        OutcomeChange(
                            a.seed,
                            b.outcome,
                            a.outcome,
                            b.offset,
                            None if diff is None else abs(diff),
                        )
                    )
            plans += a.planned_release != b.planned_release
            if a.release_time is not None and b.release_time is not None:
                shift = max(shift, abs(a.release_time - b.release_time))
        e = np.array(errors) if errors else np.array([math.nan])
        rows.append(
            Comparison(
                task=task,
                preset=preset,
                setting=setting,
                n=len(throws),
                median_error=float(np.median(e)),
                p90_error=float(np.percentile(e, 90)),
                max_error=float(np.max(e)),
                unmatched=unmatched,
                level_differs=level,
                outcome_differs=outcome,
                scored_differs=scored,
                plan_differs=plans,
                release_shift=shift,
                unstable=sum(t.unstable for t in throws),
                cost=statistics.median(
                    a.seconds / b.seconds for a, b in zip(throws, now, strict=True)
                ),
                release_grid=release_grid,
                changes=tuple(changes),
            )
        )
    return rows


def passes(rows: Sequence[Comparison], setting: Setting) -> bool:
    """The issue's rule for ``setting`` over ``rows``: in every task and preset, a median error
    within :data:`MEDIAN_BOUND` of the reference, no throw that lands in one and not the other,
    and (on the basket) the reference's outcome for every throw."""
    mine = [r for r in rows if r.setting == setting]
    return bool(mine) and all(
        r.median_error <= MEDIAN_BOUND
        and r.unmatched == 0
        and r.outcome_differs == 0
        and r.scored_differs == 0
        for r in mine
    )


def mean_cost(rows: Sequence[Comparison], setting: Setting) -> float:
    """``setting``'s cost (:class:`Comparison`), averaged over ``rows``."""
    return float(np.mean([r.cost for r in rows if r.setting == setting]))


def decide(rows: Sequence[Comparison], current: Setting = CURRENT) -> tuple[Setting, str]:
    """The issue's decision over ``rows`` (the throws as the env plays them): keep ``current``
    unless a cheaper setting (a lower mean cost) passes (:func:`passes`); then the cheapest of
    those. Returns the setting and the sentence that says why."""
    settings = list(dict.fromkeys(r.setting for r in rows))
    cheaper = [s for s in settings if s not in (current, REFERENCE) and mean_cost(rows, s) < 1.0]
    ok = sorted((s for s in cheaper if passes(rows, s)), key=lambda s: mean_cost(rows, s))
    if ok:
        best = ok[0]
        return best, (
            f"Adopt {best.label}: the cheapest setting ({mean_cost(rows, best):.2f}x the time of "
            f"{current.label} per throw) whose median error stays within "
            f"{MEDIAN_BOUND * 1e3:g} mm of the reference and whose basket outcomes are the "
            "reference's, in every task and preset"
        )
    failed = ", ".join(s.label for s in cheaper) or "none"
    return current, (
        f"Keep {current.label}: no cheaper setting ({failed}) keeps its median error within "
        f"{MEDIAN_BOUND * 1e3:g} mm of the reference with the reference's basket outcomes in "
        "every task and preset"
    )


# --- The study and its report -------------------------------------------------------------------


#: The gripper delay's common grid of the second comparison, s: the coarsest timestep, which
#: every other divides.
COMMON_GRID = max(s.timestep for s in SETTINGS)
assert all(abs(COMMON_GRID / s.timestep - round(COMMON_GRID / s.timestep)) < 1e-9 for s in SETTINGS)


@dataclasses.dataclass
class StudyConfig:
    """Which integrator the accuracy needs: the analytic baseline's throws under each setting
    against RK4 at 0.1 ms, and their cost against RK4 at 1 ms (docs/results/integrators.md)."""

    throws: int = 200
    """throws per task and preset (held-out seeds from 1,000,000), each under every setting"""
    presets: tuple[str, ...] = ("nominal", "realistic", "hard")
    """perturbation presets"""
    tasks: tuple[str, ...] = ("point", "basket")
    """tasks: point (ThrowArm-v0), basket (ThrowArmBasket-v0)"""
    rules: str = hurocup.DEFAULT_RULES
    """the basket's HuroCup rule set"""
    common_release: bool = True
    """also play the presets with a gripper latency with its delay rounded to a 2 ms grid, so
    that every setting opens the grip at the same instant (the integration alone)"""
    out: Path | None = None
    """markdown report to write (default: print only)"""


def run(
    config: StudyConfig, progress: Callable[[str], None] | None = None
) -> tuple[list[Comparison], float]:
    """Every task and preset of ``config`` (and, with ``common_release``, again on the common
    release grid where a preset has a gripper latency); returns the comparisons and the
    seconds taken.

    Raises:
        ConfigError: for a bad count, preset, task or rule set, or an ``out`` that cannot be
            written, before anything runs.
    """
    with settings_check():
        validation.integer("throws", config.throws, minimum=1)
        for task in config.tasks:
            validation.choice("task", task, tuple(TASKS))
        for preset in config.presets:
            validation.choice("preset", preset, tuple(PRESETS))
        hurocup.rules_named(config.rules)
    if config.out is not None:
        check_writable(config.out)
    seeds = list(range(EVAL_SEED_START, EVAL_SEED_START + config.throws))
    rows: list[Comparison] = []
    t0 = time.time()
    grids: list[float | None] = [None, COMMON_GRID] if config.common_release else [None]
    for grid in grids:
        for task in config.tasks:
            presets = BASKET_PRESETS if task == "basket" else PRESETS
            for preset in config.presets:
                if grid is not None and not _has_latency(presets[preset]):
                    continue  # the grip opens on a control step anyway: the same throws
                results = play(task, preset, seeds, SETTINGS, config.rules, grid, progress)
                rows += compare(task, preset, results, release_grid=grid)
    return rows, time.time() - t0


def _has_latency(ranges: Mapping[str, tuple[float, float]]) -> bool:
    return any(max(abs(v) for v in ranges[k]) > 0 for k in ("release_latency", "release_jitter"))


def integration_rows(rows: Sequence[Comparison]) -> list[Comparison]:
    """The rows with the release instant common to every setting: the common-grid rows, and
    the rows of presets without a gripper latency (no grid needed there)."""
    gridded = {(r.task, r.preset) for r in rows if r.release_grid is not None}
    return [
        r
        for r in rows
        if r.release_grid is not None
        or (r.release_grid is None and (r.task, r.preset) not in gridded)
    ]


def _mm(x: float) -> str:
    if not math.isfinite(x):
        return "n/a"
    v = x * 1e3
    if v == 0:
        return "0"
    return f"{v:.1e}" if v < 0.01 else f"{v:.3f}" if v < 10 else f"{v:.1f}"


def table(rows: Sequence[Comparison], task: str) -> str:
    """The markdown table of ``task``'s rows."""
    header = ["preset", "setting", "median (mm)", "p90 (mm)", "max (mm)"]
    if task == "point":
        header += ["landed at another level"]
    else:
        header += ["outcomes differ", "scored differ"]
    header += ["release shift (ms)", "cost"]
    body = []
    for r in rows:
        if r.task != task:
            continue
        cells = [f"`{r.preset}`", r.setting.label, _mm(r.median_error), _mm(r.p90_error)]
        cells.append(_mm(r.max_error))
        if task == "point":
            cells.append(str(r.level_differs))
        else:
            cells += [str(r.outcome_differs), str(r.scored_differs)]
        cells += [f"{r.release_shift * 1e3:.2f}", f"{r.cost:.2f}"]
        body.append(cells)
    return markdown_table(header, body)


def failures(rows: Sequence[Comparison], setting: Setting) -> list[str]:
    """What keeps ``setting`` from passing the rule over ``rows`` (:func:`passes`), in words."""
    mine = [r for r in rows if r.setting == setting]
    out = []
    over = [r for r in mine if not r.median_error <= MEDIAN_BOUND]
    if over:
        out.append(
            f"median > {MEDIAN_BOUND * 1e3:g} mm in {len(over)} of {len(mine)} task x preset rows"
        )
    outcomes = sum(r.outcome_differs for r in mine)
    scored = sum(r.scored_differs for r in mine)
    if outcomes or scored:
        out.append(f"outcome differs on {outcomes} basket throws ({scored} scored vs not)")
    unmatched = sum(r.unmatched for r in mine)
    if unmatched:
        out.append(f"{unmatched} throws land in one and not the other")
    return out


def _summary(rows: Sequence[Comparison]) -> str:
    body = []
    for s in dict.fromkeys(r.setting for r in rows):
        mine = [r for r in rows if r.setting == s]
        verdict = "-" if s == REFERENCE else "; ".join(failures(rows, s)) or "passes"
        body.append(
            [
                s.label,
                f"{mean_cost(rows, s):.2f}",
                _mm(max(r.median_error for r in mine)),
                str(sum(r.outcome_differs for r in mine if r.task == "basket")),
                verdict,
            ]
        )
    header = ["setting", "cost (mean)", "worst median (mm)", "basket outcomes differing", "rule"]
    return markdown_table(header, body)


def _changes_table(rows: Sequence[Comparison]) -> str:
    def mm(x: float | None) -> str:
        return "-" if x is None else _mm(abs(x)) if x == 0 else f"{x * 1e3:+.2f}"

    body = [
        [
            "as played" if r.release_grid is None else f"{r.release_grid * 1e3:g} ms grid",
            f"`{r.preset}`",
            r.setting.label,
            str(c.seed),
            f"{c.reference} -> {c.outcome}",
            mm(c.reference_offset),
            "-" if c.offset_difference is None else _mm(c.offset_difference),
        ]
        for r in rows
        for c in r.changes
    ]
    header = [
        "release",
        "preset",
        "setting",
        "seed",
        "reference -> setting",
        "reference offset (mm)",
        "offset difference, absolute (mm)",
    ]
    return markdown_table(header, body)


def report(rows: Sequence[Comparison], elapsed: float, config: StudyConfig) -> str:
    """The markdown report: the decision, the tables and what they mean."""
    as_played = [r for r in rows if r.release_grid is None]
    common = integration_rows(rows)
    graze = hurocup.rules_named(config.rules).hoop_radius - TABLE_TENNIS_BALL_RADIUS
    _, why = decide(as_played)
    alone = [
        s.label
        for s in dict.fromkeys(r.setting for r in common)
        if s not in (REFERENCE, CURRENT) and passes(common, s)
    ]
    anomalies = [
        f"- {r.task} `{r.preset}` {r.setting.label}"
        + (f" (release on the {r.release_grid * 1e3:g} ms grid)" if r.release_grid else "")
        + ": "
        + ", ".join(
            text
            for text, bad in (
                (f"{r.unmatched} throws landed in one and not the other", r.unmatched),
                (f"{r.plan_differs} plans differ from the reference's", r.plan_differs),
                (f"{r.unstable} unstable episodes", r.unstable),
            )
            if bad
        )
        for r in rows
        if r.unmatched or r.plan_differs or r.unstable
    ]
    sections = []
    for title, subset in (
        ("As the env plays them", as_played),
        (
            f"The integration alone: the gripper's delay on a common {COMMON_GRID * 1e3:g} ms grid",
            [r for r in rows if r.release_grid is not None],
        ),
    ):
        if not subset:
            continue
        sections += [f"## {title}", ""]
        for task in config.tasks:
            if any(r.task == task for r in subset):
                sections += [f"### {TASKS[task][0]}", "", table(subset, task), ""]
    what_point = (
        "ThrowArm-v0: |landing point - the reference's|, where the ball's centre came down "
        'through the target\'s height (`info["landing_point"]`)'
    )
    what_basket = (
        "ThrowArmBasket-v0 (rules `" + config.rules + "`): |offset - the reference's| at the "
        "rim's plane (`info[\"offset\"]`: where the ball's centre first came down through it, "
        "or would have had it not touched the rim or board first), and the throws whose outcome "
        '(`info["outcome"]`) or `scored` differ from the reference\'s'
    )
    lines = [
        "# The integrator the accuracy needs",
        "",
        Provenance.now().block(),
        f"{elapsed:.0f} s. {config.throws} throws per task and preset (seeds "
        f"{EVAL_SEED_START}-{EVAL_SEED_START + config.throws - 1}), the same episodes under "
        "every setting: the analytic baseline, joint-space controller (drag-aware plan on the "
        "basket).",
        "",
        "## Decision",
        "",
        f"**{why}.**",
        "",
        _summary(as_played),
        "",
        f"The rule (issue 20, item 4): keep {CURRENT.label} unless a cheaper setting has a median "
        f"error of at most {MEDIAN_BOUND * 1e3:g} mm from the reference in every task and preset "
        "and the same basket outcome on every throw.",
        "",
    ]
    current = [r for r in as_played if r.setting == CURRENT]
    worst = max(current, key=lambda r: r.median_error, default=None)
    if worst is not None and worst.median_error > MEDIAN_BOUND:
        lines += [
            f"{CURRENT.label} itself is not within {MEDIAN_BOUND * 1e3:g} mm of the reference as "
            f"played: its median error reaches {_mm(worst.median_error)} mm ({worst.task}, "
            f"`{worst.preset}`), where its release instant is up to "
            f"{worst.release_shift * 1e3:.2f} ms from the reference's: the gripper opens on the "
            "physics step nearest its latency, so the timestep is also the gripper's time "
            "resolution.",
            "",
        ]
    if any(r.release_grid is not None for r in rows):
        lines += [
            f"With the release instant common to every setting (the gripper's delay rounded to "
            f"{COMMON_GRID * 1e3:g} ms; `nominal` has no latency and is as played), the "
            f"settings that pass are: {', '.join(alone) or 'none'}.",
            "",
            _summary(common),
            "",
        ]
    lines += [
        "## How to read the tables",
        "",
        f"- Error: {what_point}; {what_basket}. Median, p90 and max over the throws, mm.",
        f"- Reference: {REFERENCE.label}. Every setting keeps the {CONTROL_DT * 1e3:g} ms "
        "control period: `frame_skip` = "
        f"{CONTROL_DT * 1e3:g} ms / timestep ("
        + ", ".join(f"{s.label}: {s.frame_skip}" for s in SETTINGS)
        + "). A setting's scene is the shipped MJCF with only the arm's `<option timestep "
        "integrator>` changed, passed as `xml_file` (checked: the compiled model is the "
        "shipped one byte for byte once given the same two options).",
        "- The error is of the whole episode, not of the flight alone: the swing is closed-loop, "
        "so the policy's feedback acts on the states each integrator produced, and the release "
        "and the flight follow from them.",
        "- What is tied to the physics step moves with it, by design. The gripper opens at the "
        "nearest physics step after its latency: under `realistic` and `hard` (a continuous "
        "latency and jitter) the release instant is quantised to the timestep; `release shift` "
        "is the largest |release instant - the reference's| over the throws. Under `nominal` "
        "the latency is 0 and the grip opens on a control step in every setting. The second "
        f"set of tables rounds every episode's delay to {COMMON_GRID * 1e3:g} ms, which every "
        "timestep divides, so that all settings open the grip at the same instant. The plans "
        "are the same in every setting (their release times are checked equal). The basket's "
        "flight is watched every physics step and sub-stepped 20 times near the basket "
        "(`throw_env/contacts.py`); at 2 ms the substep is 0.1 ms and MuJoCo raises the "
        "ball-basket friction's 0.1 ms time constant to two substeps, 0.2 ms.",
        f"- Cost: the median over throws of the throw's wall time (reset, plan, swing and "
        f"flight) under the setting / under {CURRENT.label} on the same throw, measured "
        "interleaved in this run (seed by seed, the settings' order rotated): a ratio, not "
        "seconds. The plan and Python's share of a throw do not shrink with the physics, so "
        "the ratios are nearer 1 than the physics alone would be.",
        "",
        *sections,
        *(
            [
                "## Basket outcomes that differ from the reference",
                "",
                "Offsets are signed (positive long). A ball whose centre comes down about "
                f"{graze * 1e3:.0f} mm short of the hoop's centre (the hoop's radius less the "
                "ball's) grazes the near rim: there microns decide `swish` or `rim_in`.",
                "",
                _changes_table(rows),
                "",
            ]
            if any(r.changes for r in rows)
            else []
        ),
        *(["## Anomalies", "", *anomalies, ""] if anomalies else []),
    ]
    return "\n".join(lines)
