"""The integrator study (agents.integrators) on a few real throws: a setting's scene is the
shipped one but for its options, the reference against itself is exact, a coarse first-order
integrator is not, and a common release grid makes every setting open the grip together."""

import dataclasses
import math

import pytest

from agents import integrators as integ
from baselines.evaluation import EVAL_SEED_START

SEEDS = [EVAL_SEED_START, EVAL_SEED_START + 1]
EULER_1MS = integ.Setting("Euler", 1e-3)
RK4_2MS = integ.Setting("RK4", 2e-3)


def test_a_setting_keeps_the_control_period_and_its_scene_only_its_options(tmp_path):
    assert [s.frame_skip for s in integ.SETTINGS] == [40, 4, 2, 8, 4, 8, 4]
    with pytest.raises(ValueError, match="control period"):
        integ.Setting("RK4", 3e-4)
    for task in integ.TASKS:
        scene = integ.write_scene(task, EULER_1MS, tmp_path / task)
        integ.check_scene(task, EULER_1MS, scene, "hurocup2015_kid")
    # Anything else changed is caught: here the gravity.
    arm = tmp_path / "point" / "arm.xml"
    arm.write_text(arm.read_text().replace('gravity="0 0 -9.81"', 'gravity="0 0 -9.8"'))
    with pytest.raises(RuntimeError, match="more than its options"):
        integ.check_scene("point", EULER_1MS, tmp_path / "point" / "throw_arm.xml", "")


def test_the_reference_against_itself_is_exact_and_coarse_euler_is_not():
    settings = (integ.REFERENCE, integ.CURRENT, EULER_1MS)
    results = integ.play("point", "nominal", SEEDS, settings)
    rows = {r.setting: r for r in integ.compare("point", "nominal", results)}
    reference, current, euler = rows[integ.REFERENCE], rows[integ.CURRENT], rows[EULER_1MS]
    assert reference.max_error == 0.0 and reference.release_shift == 0.0
    assert current.cost == 1.0
    assert current.median_error < 1e-5  # RK4 at 1 ms: converged to well under a micron
    assert euler.median_error > 1e-4  # a first-order integrator at 1 ms: a fraction of a mm
    assert euler.plan_differs == 0 and euler.unmatched == 0
    assert integ.decide(list(rows.values()))[0] == integ.CURRENT
    # The rule keeps today's setting unless a cheaper one passes: a (made-up) cheap, exact one.
    exact = dataclasses.replace(euler, median_error=0.0, cost=0.5)
    assert integ.decide([reference, current, exact])[0] == EULER_1MS


def test_a_common_release_grid_opens_the_grip_at_one_instant_and_keeps_basket_outcomes():
    settings = (integ.REFERENCE, integ.CURRENT, RK4_2MS)
    seeds = SEEDS[:1]
    played = integ.compare(
        "basket", "realistic", integ.play("basket", "realistic", seeds, settings)
    )
    gridded = integ.play("basket", "realistic", seeds, settings, release_grid=integ.COMMON_GRID)
    for r in integ.compare("basket", "realistic", gridded):
        assert r.release_shift < 1e-9
        assert r.outcome_differs == 0 and r.scored_differs == 0 and math.isfinite(r.median_error)
    # As played, the gripper's latency is quantised to each timestep: the instants differ.
    assert max(r.release_shift for r in played) > 1e-4
