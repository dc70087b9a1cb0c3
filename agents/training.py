"""Stable-Baselines3 training for ThrowArm's envs: hyperparameters, envs, callbacks, saving.

Hyperparameters live in RL Zoo-format YAML (``hyperparams/{algo}.yml``), keyed by env id, so
the same files train under ``python -m rl_zoo3.train --gym-packages throw_env -conf ...``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from baselines.evaluation import EVAL_SEED_START

ALGOS = ("sac", "ppo", "td3")
ENV_IDS = ("ThrowArmResidual-v0", "ThrowArmReleaseResidual-v0", "ThrowArm-v0")
ROOT = Path(__file__).resolve().parents[1]
HYPERPARAMS_DIR = ROOT / "hyperparams"
MONITOR_KEYWORDS = ("is_success", "landing_error")

#: Keys of an RL Zoo entry that are not arguments of the algorithm's constructor.
_ZOO_KEYS = (
    "n_timesteps",
    "n_envs",
    "policy",
    "env_kwargs",
    "normalize",
    "env_wrapper",
    "monitor_kwargs",
    "callback",
    "frame_stack",
    "noise_type",
    "noise_std",
)


def action_noise(zoo: dict[str, Any], n_actions: int) -> Any:
    """RL Zoo's ``noise_type: normal`` / ``noise_std`` as an SB3 action noise (or None)."""
    from stable_baselines3.common.noise import NormalActionNoise

    kind = zoo.get("noise_type")
    if kind is None:
        return None
    if kind.strip() != "normal":
        raise ValueError(f"noise_type = {kind!r}: only 'normal' is supported here")
    std = float(zoo.get("noise_std", 0.1))
    return NormalActionNoise(np.zeros(n_actions), std * np.ones(n_actions))


def algo_class(algo: str) -> type:
    """The SB3 class of an algorithm name."""
    import stable_baselines3 as sb3

    if algo not in ALGOS:
        raise ValueError(f"algo = {algo!r}; valid algorithms: {list(ALGOS)}")
    return {"sac": sb3.SAC, "ppo": sb3.PPO, "td3": sb3.TD3}[algo]


def load_hyperparams(algo: str, env_id: str, path: Path | None = None) -> dict[str, Any]:
    """The RL Zoo YAML entry of ``env_id`` in ``hyperparams/{algo}.yml`` (or ``path``).

    Raises:
        ValueError: if the file or the entry is missing.
    """
    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ValueError(f"hyperparameter file {path} does not exist")
    entries = yaml.safe_load(path.read_text()) or {}
    if env_id not in entries:
        raise ValueError(f"{path} has no entry for {env_id!r}; it has {sorted(entries)}")
    return dict(entries[env_id])


def split_hyperparams(hp: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(zoo_settings, algorithm_kwargs)``; ``policy_kwargs`` strings are evaluated as RL Zoo
    does (with ``dict`` and ``torch.nn`` in scope)."""
    import torch

    zoo = {k: hp[k] for k in _ZOO_KEYS if k in hp}
    kwargs = {k: v for k, v in hp.items() if k not in _ZOO_KEYS}
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"], {"dict": dict, "nn": torch.nn})
    for key in ("learning_rate",):
        if isinstance(kwargs.get(key), str) and kwargs[key].startswith("lin_"):
            raise ValueError(f"{key} = {kwargs[key]!r}: schedules are not supported here")
    return zoo, kwargs


def qualified(env_id: str) -> str:
    """``throw_env:<id>``, so that subprocess workers import (and register) throw_env."""
    return env_id if ":" in env_id else f"throw_env:{env_id}"


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], subproc: bool):
    """SB3 VecEnv of ``n_envs`` Monitor-wrapped envs, seeded ``seed, seed + 1, ...``."""
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    return sb3_make_vec_env(
        qualified(env_id),
        n_envs=n_envs,
        seed=seed,
        env_kwargs=env_kwargs,
        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv,
        monitor_kwargs={"info_keywords": MONITOR_KEYWORDS},
    )


def zero_init_actor(model: Any) -> None:
    """Start at the base policy (Silver et al. 2018): zero the actor's output layer so the
    residual's mean is 0 everywhere. SAC also starts with a small exploration std."""
    import torch

    with torch.no_grad():
        actor = getattr(model, "actor", None)
        if actor is not None and hasattr(actor, "mu"):  # SAC, TD3
            layers = actor.mu if isinstance(actor.mu, torch.nn.Sequential) else [actor.mu]
            # The output layer: the last Linear (TD3's is followed by a Tanh).
            last = [m for m in layers if isinstance(m, torch.nn.Linear)][-1]
            last.weight.zero_()
            last.bias.zero_()
            if hasattr(actor, "log_std") and isinstance(actor.log_std, torch.nn.Linear):
                actor.log_std.weight.zero_()
                actor.log_std.bias.fill_(-2.0)
            target = getattr(model, "actor_target", None)
            if target is not None:
                target.load_state_dict(actor.state_dict())
        elif hasattr(model.policy, "action_net"):  # PPO
            model.policy.action_net.weight.zero_()
            model.policy.action_net.bias.zero_()


def git_commit() -> str:
    """The checked-out commit, with ``-dirty`` when tracked files have uncommitted changes."""
    try:
        return subprocess.run(
            ["git", "describe", "--always", "--dirty", "--abbrev=7"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def train_seeds(seed: int) -> int:
    """Training envs are seeded far below the held-out evaluation seeds."""
    start = 1000 * seed
    if start >= EVAL_SEED_START:
        raise ValueError(f"seed = {seed}: training seeds must stay below {EVAL_SEED_START // 1000}")
    return start


@dataclasses.dataclass
class RunRecord:
    """What is written next to a saved model: enough to train it again."""

    env_id: str
    algo: str
    seed: int
    command: str
    timesteps: int
    wall_time_s: float
    git_commit: str
    interrupted: bool
    hyperparams: dict[str, Any]
    run_dir: str = ""
    machine: str = dataclasses.field(
        default_factory=lambda: (
            f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
        )
    )
    finished_at: str = dataclasses.field(default_factory=lambda: time.strftime("%Y-%m-%d %H:%M"))

    def save(self, path: Path) -> None:
        path.write_text(json.dumps(dataclasses.asdict(self), indent=1, default=_jsonable))


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return repr(value)
