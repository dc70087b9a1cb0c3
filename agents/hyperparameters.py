"""The RL Zoo dialect the trainer reads: hyperparameter YAML keyed by env id (shipped inside
this package as ``agents/hyperparams/{algo}.yml``), RL Zoo's own keys apart from the
algorithm's arguments, its ``noise_type`` / ``noise_std``, ``env_kwargs`` given as
``key=value,...`` text, and the algorithm names.

Of RL Zoo's keys, ``normalize``, ``frame_stack``, ``env_wrapper`` and ``callback`` are refused
(train those under RL Zoo): nothing in a file is silently left out.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from agents import ENVS
from throw_env import validation

Algo = Literal["sac", "ppo", "td3", "ppo_lstm"]
#: ``ppo_lstm`` is sb3-contrib's ``RecurrentPPO`` (RL Zoo's name for it): a policy with memory.
ALGOS: tuple[str, ...] = ("sac", "ppo", "td3", "ppo_lstm")
#: Envs that train here: the residual envs, and ThrowArm-v0 itself (from scratch).
ENV_IDS: tuple[str, ...] = (*ENVS, "ThrowArm-v0", "ThrowArmBasket-v0")
#: Envs with a base policy: their actor starts at a zero residual.
RESIDUAL_ENV_IDS: tuple[str, ...] = tuple(ENVS)

#: RL Zoo keys this trainer does not apply: refused (when set) rather than dropped.
_UNSUPPORTED_ZOO_KEYS = ("normalize", "frame_stack", "env_wrapper", "callback")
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


def hyperparams_path(algo: str) -> Path:
    """The package's RL Zoo YAML for ``algo``."""
    return Path(str(resources.files("agents") / "hyperparams" / f"{algo}.yml"))


def load_hyperparams(algo: str, env_id: str, path: Path | None = None) -> dict[str, Any]:
    """The RL Zoo YAML entry of ``env_id`` for ``algo`` (the package's file, or ``path``).

    Raises:
        ValueError: if the file or the entry is missing, or the file is not a YAML mapping.
    """
    validation.choice("algo", algo, ALGOS)
    path = Path(path) if path is not None else hyperparams_path(algo)
    if not path.is_file():
        raise ValueError(f"hyperparameter file {path} does not exist")
    try:
        entries = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"hyperparameter file {path} is not valid YAML: {exc}") from exc
    if not isinstance(entries, dict):
        raise ValueError(f"hyperparameter file {path} is not a mapping of env id -> settings")
    if env_id not in entries:
        raise ValueError(f"{path} has no entry for {env_id!r}; it has {sorted(entries)}")
    return dict(entries[env_id])


def split_hyperparams(hp: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(zoo_settings, algorithm_kwargs)``; ``policy_kwargs`` strings are evaluated as RL Zoo
    does (with ``dict`` and ``torch.nn`` in scope).

    Returns:
        RL Zoo's own settings (``n_timesteps``, ``env_kwargs``, ...) and the keyword arguments
        of the algorithm's constructor.

    Raises:
        ValueError: for an RL Zoo key this trainer does not apply (``normalize``,
            ``frame_stack``, ``env_wrapper``, ``callback``) set to anything but off, or a
            learning-rate schedule.
    """
    import torch

    for key in _UNSUPPORTED_ZOO_KEYS:
        if hp.get(key):  # RL Zoo's "off" (false, null, {}) is the same as leaving it out
            raise ValueError(
                f"hyperparameter {key} = {hp[key]!r}: not applied by scripts/train.py (train "
                f"with it under python -m rl_zoo3.train, or remove it; of RL Zoo's keys "
                f"{list(_UNSUPPORTED_ZOO_KEYS)} are refused here)"
            )
    zoo = {k: hp[k] for k in _ZOO_KEYS if k in hp}
    kwargs = {k: v for k, v in hp.items() if k not in _ZOO_KEYS}
    if isinstance(kwargs.get("policy_kwargs"), str):
        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"], {"dict": dict, "nn": torch.nn})
    for key in ("learning_rate",):
        if isinstance(kwargs.get(key), str) and kwargs[key].startswith("lin_"):
            raise ValueError(f"{key} = {kwargs[key]!r}: schedules are not supported here")
    return zoo, kwargs


def action_noise(zoo: Mapping[str, Any], n_actions: int) -> Any:
    """RL Zoo's ``noise_type: normal`` / ``noise_std`` as an SB3 action noise (or None)."""
    from stable_baselines3.common.noise import NormalActionNoise

    kind = zoo.get("noise_type")
    if kind is None:
        return None
    if kind.strip() != "normal":
        raise ValueError(f"noise_type = {kind!r}: only 'normal' is supported here")
    std = float(zoo.get("noise_std", 0.1))
    return NormalActionNoise(np.zeros(n_actions), std * np.ones(n_actions))


def parse_env_kwargs(text: str) -> dict[str, Any]:
    """``"a=1,b=x,r=[0.3,0.4]"`` -> ``{"a": 1, "b": "x", "r": [0.3, 0.4]}``: items split at the
    commas outside brackets and quotes, values read as YAML (a number as a number, ``1e-4``
    included, inside a list too).

    Returns:
        The keyword arguments.

    Raises:
        ValueError: for an item that is not ``key=value``, or a value that is not YAML (both
            named).
    """
    out: dict[str, Any] = {}
    for item in filter(None, (part.strip() for part in _split_items(text))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"env_kwargs item {item!r}: expected key=value")
        try:
            out[key.strip()] = _numbers(yaml.safe_load(value.strip()))
        except yaml.YAMLError as exc:
            reason = str(exc).splitlines()[0]
            raise ValueError(
                f"env_kwargs item {item!r}: the value is not YAML ({reason}); e.g. "
                "target_distance_range=[0.3,0.4]"
            ) from exc
    return out


#: A float YAML 1.1 reads as a string (``1e-4``: no dot in the mantissa).
_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def _numbers(value: Any) -> Any:
    """``value`` with every string that is a float in exponent notation read as a float."""
    if isinstance(value, str) and _FLOAT.fullmatch(value):
        return float(value)
    if isinstance(value, list):
        return [_numbers(v) for v in value]
    if isinstance(value, dict):
        return {k: _numbers(v) for k, v in value.items()}
    return value


def _split_items(text: str) -> list[str]:
    """``text`` split at the commas that are outside brackets, braces and quotes."""
    items, depth, quote, start = [], 0, "", 0
    for k, char in enumerate(text):
        if quote:
            quote = "" if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char in "([{":
            depth += 1
        elif char in ")]}":
            depth = max(0, depth - 1)
        elif char == "," and depth == 0:
            items.append(text[start:k])
            start = k + 1
    items.append(text[start:])
    return items


def algo_class(algo: str) -> Any:
    """The SB3 class of an algorithm name."""
    import stable_baselines3 as sb3

    validation.choice("algo", algo, ALGOS)
    if algo == "ppo_lstm":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    classes: dict[str, Any] = {"sac": sb3.SAC, "ppo": sb3.PPO, "td3": sb3.TD3}
    return classes[algo]
