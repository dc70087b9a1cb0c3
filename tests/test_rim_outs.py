"""The rim-out diagnosis (agents/rim_outs.py) read from real basket throws in MuJoCo."""

import math
from pathlib import Path

import pytest
from conftest import run_script

from agents.rim_outs import apex_above_rim, first_rim_touch, play, release_angle
from throw_env.errors import ConfigError
from throw_env.throw_arm_basket_v0 import ThrowArmBasketEnv

DAMPING = "held-out: joint damping 0.15 alone"


def test_a_rim_out_is_read_where_the_rim_is() -> None:
    throws = play("newton", DAMPING, matches=2, first_seed=2_000_000)
    rim_outs = [t for t in throws if t["outcome"] == "rim_out"]
    assert rim_outs, "two matches under large damping have a rim-out (the report's premise)"
    ph = ThrowArmBasketEnv().physics
    reach = ph.ball_radius + ph.rim_tube_radius  # centre to the tube's centre line at a touch
    for info in rim_outs:
        touch = first_rim_touch(info)
        assert touch is not None
        # the ball's centre is a tube-and-ball radius from the rim's circle (x, z in its
        # plane), to within the few millimetres the ball travels in the physics step that found
        # the touch and the control step the flight is sampled at; never inside the opening
        distance = math.hypot(abs(touch.dx) / 1e3 - ph.hoop_radius - ph.rim_tube_radius,
                              touch.dz / 1e3)  # fmt: skip
        assert abs(distance - reach) < 0.005, (touch, distance)
        assert abs(touch.dx) / 1e3 > ph.hoop_radius - ph.ball_radius
    for info in throws:
        if not any(kind == "rim" for _, kind in info["touches"]):
            assert first_rim_touch(info) is None
        if info["scored"]:
            assert apex_above_rim(info) > 0.0  # a basket comes down through the rim's plane


def test_an_angle_change_tilts_the_release_by_the_change_as_applied() -> None:
    flat, tilted = (play("static", DAMPING, 1, 2_000_000, angle)[0] for angle in (0.0, 0.05))
    applied = tilted["correction"].angle_offset
    assert 0.0 < applied <= 0.05 and flat["correction"].angle_offset == 0.0
    angle = [math.atan2(i["release_velocity"][1], i["release_velocity"][0]) for i in (flat, tilted)]
    # the swing delivers the planned change to within a tenth (the damped arm lags its plan)
    assert abs((angle[1] - angle[0]) - applied) < 0.1 * applied, (angle, applied)


def test_a_later_release_leaves_on_a_steeper_arc_from_the_same_swing() -> None:
    on_time, late = (play("static", DAMPING, 1, 2_000_000, time_change=t)[0] for t in (0, 0.008))
    assert late["correction"].time_offset == pytest.approx(0.008)  # two 4 ms control steps
    assert not late["correction_shrunk"]
    assert late["release_time"] - on_time["release_time"] == pytest.approx(0.008, abs=1.5e-3)
    # the hand rotates upward through the release: 8 ms later is degrees steeper
    assert release_angle(late) - release_angle(on_time) > 1.0, (on_time, late)


def test_the_script_writes_its_report(tmp_path: Path) -> None:
    out = run_script(
        "rim_outs.py", "--matches", "1", "--conditions", DAMPING, "--delay-conditions", DAMPING,
        "--out", str(tmp_path), cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "basket-rim-outs.md").read_text()
    assert "at commit `" in text and "| newton, held-out: joint damping 0.15 alone | 5 |" in text
    delays = text.split("release delay, in every condition")[1]
    assert "| newton, +8 ms |" in delays and f"| {DAMPING} | " in delays
    with pytest.raises(ConfigError, match="'learned'"):
        play("learned", DAMPING, 1, 2_000_000)  # not a classical method: refused, not static
    bad = run_script("rim_outs.py", "--conditions", "nope", "--out", str(tmp_path), cwd=tmp_path)
    assert bad.returncode != 0 and "nope" in bad.stderr and "Traceback" not in bad.stderr
