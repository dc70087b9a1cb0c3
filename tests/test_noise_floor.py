"""The noise floor study (agents/noise_floor.py) on real MuJoCo throws: a group replayed with
nothing redrawn is the match's throw to the bit, with the noise off its replications are
bit-identical, and its report names the command that made it."""

import dataclasses
import json
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import run_script

from agents.noise_floor import (
    RECORD,
    REPORT,
    THROWS,
    MatchReplay,
    NoiseFloorConfig,
    check_quiet,
    main,
    replication_rngs,
)
from agents.sweep import EVAL_SETS, SweepConfig
from throw_env.errors import ConfigError

MATCHES, REPLICATIONS = 2, 3
FIRST_SEED = EVAL_SETS["test"].seed


@pytest.fixture(scope="module")
def replay() -> Iterator[MatchReplay]:
    replay = MatchReplay("realistic")
    yield replay
    replay.close()


def test_the_study_replays_the_sweeps_matches() -> None:
    assert THROWS == SweepConfig.throws  # the sweep's match length


def test_a_replayed_throw_is_the_matchs_to_the_bit(replay: MatchReplay) -> None:
    for k in range(MATCHES):
        match = replay.play(FIRST_SEED + k)
        groups = replay.groups(FIRST_SEED + k, k)
        assert [g.throw for g in groups] == list(range(THROWS))
        for group in reversed(groups):  # in any order: each group carries its own state
            again = replay.throw(group)
            thrown = match[group.throw]
            assert again.error == thrown.error, (k, group.throw)
            assert np.array_equal(again.point, thrown.point)
            assert np.array_equal(again.target, thrown.target)
            assert again.release_time == thrown.release_time
            assert again.identical(thrown) and again.landed_at == "target"


def test_only_the_noise_varies_between_replications(replay: MatchReplay) -> None:
    match = replay.play(FIRST_SEED)
    for group in replay.groups(FIRST_SEED, 0)[:2]:  # the first throw (seeded) and a later one
        check_quiet(replay, group, REPLICATIONS)  # raises ReplayError unless bit-identical
        quiet = dataclasses.replace(group.robot, torque_noise=0.0, release_jitter=0.0)
        off = [
            replay.throw(group, *replication_rngs(group, r, "both"), robot=quiet)
            for r in range(REPLICATIONS)
        ]
        assert all(t.identical(off[0]) for t in off)
        assert np.array_equal(off[0].target, match[group.throw].target)  # the same target
        # with the noise on, the redrawn streams reach the simulator
        both, torque, jitter = (
            [replay.throw(group, *replication_rngs(group, r, v)) for r in range(REPLICATIONS)]
            for v in ("both", "torque", "jitter")
        )
        assert len({t.point[0] for t in both}) == REPLICATIONS
        assert len({t.point[0] for t in torque}) == REPLICATIONS
        # the torque noise alone leaves the match's release; the jitter alone moves it by whole
        # physics steps, and releases at the same instant land alike to the bit
        assert {t.release_time for t in torque} == {match[group.throw].release_time}
        step = replay.physics_timestep
        for t in jitter:
            shift = (t.release_time - match[group.throw].release_time) / step
            assert shift == pytest.approx(round(shift), abs=1e-6), shift
            same = [u for u in jitter if u.release_time == t.release_time]
            assert all(np.array_equal(u.point, t.point) for u in same)


def test_the_script_writes_its_report_and_names_its_command(tmp_path: Path) -> None:
    args = ["--matches", str(MATCHES), "--replications", str(REPLICATIONS)]
    args += ["--presets", "realistic", "--bootstrap", "200", "--out", "out"]
    done = run_script("noise_floor.py", *args, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "out"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in out.iterdir()) == sorted([REPORT, RECORD])  # nothing else
    text = (out / REPORT).read_text()
    command = "python scripts/noise_floor.py " + " ".join(args)
    assert f"Made by `{command}` at commit `" in text
    assert "## The floor per preset" in text and "| `realistic` |" in text
    assert "## What the floor means for the goal" in text and "indicative" in text
    assert "## The split by source (`realistic`" in text and "whole 1 ms physics steps" in text
    record = json.loads((out / RECORD).read_text())
    assert record["provenance"]["command"] == command and record["config"]["out"] == "out"
    realistic = record["presets"]["realistic"]
    assert realistic["checks"] == {
        "reproduced_groups": MATCHES * THROWS,
        "quiet_groups": MATCHES * THROWS,
        "quiet_replications": 4,
    }
    assert set(realistic["variants"]) == {"both", "torque", "jitter"}
    floor = realistic["variants"]["both"]["throws2to5"]
    assert floor["groups"] == MATCHES * 4 and floor["reps"] == REPLICATIONS
    assert 0.0 < floor["point"]["A"] < floor["point"]["static"]
    assert str(tmp_path) not in text and str(tmp_path) not in (out / RECORD).read_text()


@pytest.mark.parametrize(
    ("setting", "named"),
    [
        ({"replications": 0}, "replications = 0"),
        ({"replications": 1}, "replications = 1"),
        ({"matches": 0}, "matches = 0"),
        ({"presets": ("windy",)}, "preset = 'windy'"),
        ({"presets": ()}, "presets = ()"),
        ({"presets": ("hard",), "split": ("realistic",)}, "split = 'realistic'"),
    ],
)
def test_a_bad_setting_is_refused_naming_its_value(
    tmp_path: Path, setting: dict, named: str
) -> None:
    with pytest.raises(ConfigError, match=re.escape(named)):
        main(NoiseFloorConfig(out=tmp_path / "out", **setting))
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_the_script_refuses_an_unknown_preset_in_one_line(tmp_path: Path) -> None:
    bad = run_script("noise_floor.py", "--presets", "windy", "--out", "out", cwd=tmp_path)
    assert bad.returncode == 2 and "'windy'" in bad.stderr and "Traceback" not in bad.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
