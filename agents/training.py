"""Stable-Baselines3 training for ThrowArm's envs: one function, :func:`train`, from a
:class:`TrainConfig` to a finished run folder and its :class:`agents.runs.RunRecord`.

Hyperparameters live in RL Zoo-format YAML shipped inside this package
(``agents/hyperparams/{algo}.yml``, read by :mod:`agents.hyperparameters`), keyed by env id, so
the same files train under RL Zoo (from the repository's root): ``python -m rl_zoo3.train
--algo sac --env ThrowArmReleaseResidual-v0 --gym-packages agents -conf
agents/hyperparams/sac.yml``. The envs are :mod:`agents.vec_envs`'; residual actors start at
zero (:mod:`agents.zero_init`).

A run writes everything into its own folder, ``{out_dir}/{env}__{algo}__{seed}__{time}/``
(``out_dir`` by default ``logs/`` in the folder the command runs in, as RL Zoo's):
``config.yml`` (the settings), ``command.txt``, TensorBoard logs, checkpoints, the held-out
evaluations (``evaluations.npz``), ``model.zip`` and ``record.json``. Nothing outside that
folder changes unless ``ship`` asks to copy the model into ``models/`` (:mod:`agents.shipping`);
a shipped model it replaces moves to ``models/archive/`` first, named after the time it was
trained. A record names paths inside the repository relative to it, never by the machine's
absolute location. An interrupted run (Ctrl-C, SIGTERM: :mod:`agents.signals`) still saves its
model and record in its folder, marked ``interrupted``, and ships nothing.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

import throw_env
from agents.files import portable_path
from agents.hyperparameters import (
    ALGOS,
    ENV_IDS,
    RESIDUAL_ENV_IDS,
    Algo,
    action_noise,
    algo_class,
    load_hyperparams,
    parse_env_kwargs,
    split_hyperparams,
)
from agents.reporting import Provenance
from agents.runs import RunRecord, Status, jsonable
from agents.shipping import SHIP_DIR, ship
from agents.signals import check_interrupt, signals_raise_interrupt
from agents.vec_envs import (
    N_ENVS_PER_CPU,
    VECTOR_ENV_IDS,
    close_quietly,
    make_native_vec_env,
    make_vec_env,
    max_n_envs,
    qualified,
)
from agents.zero_init import zero_init_actor
from baselines.evaluation import EVAL_SEED_START
from throw_env import PRESETS, validation
from throw_env.errors import ConfigError, settings_check

#: Where run folders go by default: ``logs/`` in the folder the command runs in.
RUNS_DIR = Path("logs")


@dataclasses.dataclass
class TrainConfig:
    """Train an SB3 agent on a ThrowArm env: a residual over the analytic baseline, or from
    scratch. Everything goes into a run folder; ``--ship`` also copies the model to models/."""

    env: str = "ThrowArmReleaseResidual-v0"
    """env id: ThrowArmResidual-v0 (per-step torque residual), ThrowArmReleaseResidual-v0
    (per-throw release residual), their basket versions ThrowArmBasketResidual-v0 and
    ThrowArmBasketReleaseResidual-v0, or ThrowArm-v0 / ThrowArmBasket-v0 (no base policy:
    from scratch)"""
    algo: Algo = "sac"
    """the SB3 algorithm"""
    preset: str | None = None
    """perturbation preset of the env: nominal, realistic or hard; several, comma-separated,
    for a mixture of robots (ThrowArmMatch-v0 draws one per match); default: the
    hyperparameter file's, else realistic"""
    env_kwargs: str = ""
    """extra env keyword arguments over the hyperparameter file's, as key=value,key=value
    (values read as YAML), e.g. tracking_weight=1e-4,residual_scale=0.03"""
    seed: int = 0
    """seed of the agent and of the training envs (held-out evaluation seeds are separate)"""
    timesteps: int | None = None
    """env steps to train for; default: n_timesteps of the hyperparameter file"""
    n_envs: int | None = None
    """parallel env processes; default: n_envs of the hyperparameter file"""
    vector_envs: int | None = None
    """arms of the env's native vector env (gym.make_vec) in this process, instead of n_envs
    env processes: ThrowArm-v0, ThrowArmBasket-v0, the two release residuals and
    ThrowArmMatch-v0 have one"""
    hyperparams: Path | None = None
    """RL Zoo-format YAML; default: the package's agents/hyperparams/{algo}.yml"""
    out_dir: Path = RUNS_DIR
    """where the run folder is made"""
    eval_freq: int | None = None
    """env steps between held-out evaluations; default: 1/20 of the run"""
    eval_episodes: int = 50
    """episodes per held-out evaluation"""
    checkpoints: int = 5
    """checkpoints kept over the run (0: none)"""
    zero_init: bool = True
    """start residual agents at the baseline: zero the actor's output layer"""
    progress_bar: bool = True
    """show a progress bar"""
    device: str = "cpu"
    """torch device"""
    ship: bool = False
    """copy the final model and its record into models/ (a model there moves to models/archive/)"""
    models_dir: Path = SHIP_DIR
    """where --ship puts the model, as {env}__{algo}.zip"""
    run_name: str | None = None
    """the run folder's name in --out-dir (it must not exist); default:
    {env}__{algo}__{seed}__{time}"""


def train_seed_start(seed: int) -> int:
    """Training envs are seeded ``1000 * seed + rank``, far below the held-out evaluation seeds."""
    seed = validation.integer("seed", seed, minimum=0)
    start = 1000 * seed
    if start >= EVAL_SEED_START:
        raise ValueError(f"seed = {seed}: training seeds must stay below {EVAL_SEED_START // 1000}")
    return start


# --- The run ------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class _Plan:
    """A validated run: everything :func:`train` needs, checked before anything is written."""

    config: TrainConfig
    hyperparams: dict[str, Any]
    algo_kwargs: dict[str, Any]
    zoo: dict[str, Any]
    env_kwargs: dict[str, Any]
    timesteps: int
    n_envs: int
    eval_freq: int


def plan_of(config: TrainConfig) -> _Plan:
    """The settings a run of ``config`` trains with (the hyperparameter file's, with the
    config's overrides), each checked; builds no env and makes no folder.

    Raises:
        ConfigError: for a bad setting.
    """
    with settings_check():
        return _plan(config)


def _plan(config: TrainConfig) -> _Plan:
    validation.choice("env", config.env, ENV_IDS)
    validation.choice("algo", config.algo, ALGOS)
    train_seed_start(config.seed)
    hp = load_hyperparams(config.algo, config.env, config.hyperparams)
    zoo, algo_kwargs = split_hyperparams(hp)
    timesteps = validation.integer(
        "timesteps",
        config.timesteps
        if config.timesteps is not None
        else int(float(zoo.get("n_timesteps", 100_000))),
        minimum=1,
    )
    n_envs = validation.integer(
        "n_envs",
        config.n_envs if config.n_envs is not None else int(zoo.get("n_envs", 1)),
        minimum=1,
    )
    if config.vector_envs is not None:
        validation.choice("env (with vector_envs)", config.env, VECTOR_ENV_IDS)
        n_envs = validation.integer("vector_envs", config.vector_envs, minimum=1)
    elif n_envs > max_n_envs():
        raise ConfigError(
            f"n_envs = {n_envs}: at most {max_n_envs()} here ({N_ENVS_PER_CPU} env processes "
            f"per CPU, {os.cpu_count()} CPUs)"
        )
    validation.integer("eval_episodes", config.eval_episodes, minimum=1)
    validation.integer("checkpoints", config.checkpoints, minimum=0)
    eval_freq = validation.integer(
        "eval_freq",
        config.eval_freq if config.eval_freq is not None else max(1, timesteps // 20),
        minimum=1,
    )
    action_noise(zoo, 1)  # a bad noise_type fails here, not once the run folder exists
    extra = parse_env_kwargs(config.env_kwargs)
    env_kwargs = {**dict(zoo.get("env_kwargs") or {}), **extra}
    env_kwargs["preset"] = _presets(config.preset, env_kwargs.get("preset", "realistic"))
    return _Plan(config, hp, algo_kwargs, zoo, env_kwargs, timesteps, n_envs, eval_freq)


def _validate(config: TrainConfig) -> _Plan:
    """Check every setting (:func:`plan_of`), and build one env in this process, so that a bad
    value fails here with a clear message rather than in a worker's traceback.

    Raises:
        ConfigError: for a bad setting, an env refusing its keyword arguments included.
    """
    gym.register_envs(throw_env)  # ThrowArm-v0 and the basket, for the check below

    checked = plan_of(config)
    with settings_check():
        if config.run_name is not None:
            _check_run_name(Path(config.out_dir), config.run_name)
        try:
            gym.make(qualified(config.env), **checked.env_kwargs).close()
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                f"env {config.env} with env_kwargs {checked.env_kwargs}: {exc}"
            ) from exc
    return checked


def reuse_refusal(run_dir: Path, config: TrainConfig) -> str | None:
    """Why the training saved in ``run_dir`` cannot stand for a run of ``config``, or None when
    it can: its record says ``"finished"`` and it was made with the settings ``config`` asks
    for (env, algorithm, seed, budget, hyperparameters and env keyword arguments).

    Raises:
        ConfigError: for a bad setting in ``config``.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "model.zip").is_file():
        return "it has no model.zip"
    try:
        record = RunRecord.load(run_dir / "record.json")
    except ValueError as exc:
        return str(exc)
    if not record.finished:
        return f"its training is {record.status}, not finished"
    asked = plan_of(config)

    def same(value: Any) -> Any:  # as a record holds it, read back from JSON
        return json.loads(json.dumps(value, default=jsonable))

    wanted = {
        "env_id": config.env,
        "algo": config.algo,
        "seed": config.seed,
        "budget": asked.timesteps,
        "hyperparams": same(asked.hyperparams),
        "env_kwargs": same(asked.env_kwargs),
    }
    differ = {k: (getattr(record, k), v) for k, v in wanted.items() if getattr(record, k) != v}
    if differ:
        return "it was made with other settings: " + ", ".join(
            f"{k} {had!r}, asked {want!r}" for k, (had, want) in differ.items()
        )
    return None


def _presets(given: str | None, default: Any) -> str | list[str]:
    """The env's ``preset``: ``given`` (one name or comma-separated names), else ``default``
    (the hyperparameter file's); each a preset name."""
    value = default if given is None else given
    names = value.split(",") if isinstance(value, str) else list(value)
    names = [str(n).strip() for n in names]
    for name in names:
        validation.choice("preset", name, sorted(PRESETS))
    return names[0] if len(names) == 1 else names


def _check_run_name(out_dir: Path, name: str) -> None:
    if not name or "/" in name or name in (".", ".."):
        raise ConfigError(f"run_name = {name!r}: must be a plain folder name")
    if (out_dir / name).exists():
        raise ConfigError(
            f"run_name = {name!r}: {out_dir / name} exists; a run never writes into another's "
            "folder (move it away, or pick another name)"
        )


def _run_dir(out_dir: Path, name: str) -> Path:
    """A new, empty run folder (``name``, or ``name-2``, ``name-3``, ... if taken)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for k in range(1, 1000):
        path = out_dir / (name if k == 1 else f"{name}-{k}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise ValueError(f"cannot make a run folder for {name} in {out_dir}")


def update_timer() -> Any:
    """A callback that adds up the wall time SB3 spends between collecting rollouts, i.e. in
    its gradient updates (``train()``): ``callback.seconds``."""
    from stable_baselines3.common.callbacks import BaseCallback

    class UpdateTimer(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.seconds = 0.0
            self._since: float | None = None

        def _on_rollout_end(self) -> None:
            self._since = time.perf_counter()

        def _on_rollout_start(self) -> None:
            if self._since is not None:
                self.seconds += time.perf_counter() - self._since
                self._since = None

        def _on_training_end(self) -> None:
            self._on_rollout_start()

        def _on_step(self) -> bool:
            return True

    return UpdateTimer()


def interrupt_check() -> Any:
    """A callback that stops training at the next step once a signal has come
    (:func:`agents.signals.check_interrupt`), where its ``KeyboardInterrupt`` was dropped: a
    signal handled inside a ``__del__`` is lost otherwise, and the run trains on to its end."""
    from stable_baselines3.common.callbacks import BaseCallback

    class InterruptCheck(BaseCallback):
        def _on_step(self) -> bool:
            check_interrupt()
            return True

        def _on_rollout_end(self) -> None:
            check_interrupt()  # (before the gradient updates)

    return InterruptCheck()


def train(
    config: TrainConfig, argv: list[str] | None = None, handle_signals: bool = False
) -> RunRecord:
    """Train one agent (module docstring): validate, make the run folder, learn, save.

    Args:
        config: the settings.
        argv: the command-line arguments to record (default: this process's).
        handle_signals: turn SIGINT and SIGTERM into a clean stop that saves the model (the
            command line does; only possible in the main thread).

    Returns:
        The run's record (also saved as ``record.json`` in its folder): ``status``
        ``"finished"`` when ``learn`` returned, ``"interrupted"`` after a Ctrl-C or SIGTERM
        (the model saved; nothing shipped).

    Raises:
        ConfigError: for a bad setting, before anything is written.
        Exception: whatever stopped the training otherwise, re-raised after the model (if it
            saves) and a record with status ``"failed"`` are written in the run folder.
    """
    import torch
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )

    plan = _validate(config)
    provenance = Provenance.now(argv, script="scripts/train.py")
    torch.set_num_threads(1)
    if config.run_name is not None:
        run_dir = Path(config.out_dir) / config.run_name
        run_dir.mkdir(parents=True)  # _validate checked it is new
    else:
        name = f"{config.env}__{config.algo}__{config.seed}__{time.strftime('%Y%m%d-%H%M%S')}"
        run_dir = _run_dir(Path(config.out_dir), name)
    envs = eval_env = None
    try:
        (run_dir / "command.txt").write_text(provenance.command + "\n")
        (run_dir / "config.yml").write_text(
            yaml.safe_dump(
                {
                    "config": {
                        k: portable_path(v) if isinstance(v, Path) else v
                        for k, v in dataclasses.asdict(config).items()
                    },
                    "hyperparams": plan.hyperparams,
                    "env_kwargs": plan.env_kwargs,
                    "commit": provenance.commit,
                },
                sort_keys=False,
            )
        )
        start_seed = train_seed_start(config.seed)
        # One env: no worker process. Several: one process each, and the evaluation env of the
        # same kind (SB3 warns when the two kinds differ).
        if config.vector_envs is not None:
            envs = make_native_vec_env(config.env, plan.n_envs, start_seed, plan.env_kwargs)
            eval_env = make_native_vec_env(config.env, 1, EVAL_SEED_START, plan.env_kwargs)
        else:
            subproc = plan.n_envs > 1
            envs = make_vec_env(config.env, plan.n_envs, start_seed, plan.env_kwargs, subproc)
            eval_env = make_vec_env(config.env, 1, EVAL_SEED_START, plan.env_kwargs, subproc)
        algo_kwargs = dict(plan.algo_kwargs)
        noise = action_noise(plan.zoo, envs.action_space.shape[0])
        if noise is not None:
            algo_kwargs["action_noise"] = noise
        model = algo_class(config.algo)(
            plan.zoo.get("policy", "MlpPolicy"),
            envs,
            seed=config.seed,
            tensorboard_log=str(run_dir),
            device=config.device,
            verbose=0,
            **algo_kwargs,
        )
    except BaseException:
        _discard(run_dir, envs, eval_env)
        raise
    if config.zero_init and config.env in RESIDUAL_ENV_IDS:
        zero_init_actor(model)
    callbacks: list[BaseCallback] = [
        EvalCallback(
            eval_env,
            n_eval_episodes=config.eval_episodes,
            eval_freq=max(1, plan.eval_freq // plan.n_envs),
            log_path=str(run_dir),
            best_model_save_path=str(run_dir / "best"),
            deterministic=True,
            verbose=0,
        )
    ]
    if config.checkpoints > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(1, plan.timesteps // config.checkpoints // plan.n_envs),
                save_path=str(run_dir / "checkpoints"),
                name_prefix=config.algo,
            )
        )
    timer = update_timer()
    callbacks.append(timer)
    if handle_signals:
        callbacks.append(interrupt_check())
    t0 = time.time()
    status: Status = "failed"  # until learn returns or is interrupted
    with signals_raise_interrupt(enabled=handle_signals):
        try:
            model.learn(
                total_timesteps=plan.timesteps,
                callback=CallbackList(callbacks),
                progress_bar=config.progress_bar,
            )
            status = "finished"
        except KeyboardInterrupt:
            status = "interrupted"
            if handle_signals:  # a second Ctrl-C must not cut the save
                signal.signal(signal.SIGINT, signal.SIG_IGN)
        finally:  # on any other exception too: saved for inspection, marked failed, re-raised
            wall = time.time() - t0
            try:
                model.save(run_dir / "model.zip")
            except Exception as exc:  # a failed run's model may not save: keep its record
                if status != "failed":
                    raise
                print(f"the failed run's model could not be saved: {exc!r}", file=sys.stderr)
            record = RunRecord(
                env_id=config.env,
                algo=config.algo,
                seed=config.seed,
                command=provenance.command,
                timesteps=int(model.num_timesteps),
                wall_time_s=round(wall, 1),
                git_commit=provenance.commit,
                interrupted=status == "interrupted",
                status=status,
                budget=plan.timesteps,
                hyperparams=plan.hyperparams,
                env_kwargs=plan.env_kwargs,
                run_dir=portable_path(run_dir),
                machine=provenance.machine,
                finished_at=time.strftime("%Y-%m-%d %H:%M"),
                update_time_s=round(timer.seconds, 1),
            )
            record.save(run_dir / "record.json")
            close_quietly(envs)
            close_quietly(eval_env)
    interrupted = status == "interrupted"
    if config.ship and interrupted:
        print(
            f"interrupted: the model stays in {run_dir} and models/ is left as it was "
            "(ship a finished run only)",
            file=sys.stderr,
        )
    elif config.ship:
        ship(run_dir, Path(config.models_dir))
    return record


def _discard(run_dir: Path, *vec_envs: Any) -> None:
    """Undo a run that failed before training: close its envs and remove its folder (which
    then holds only what this function's caller wrote)."""
    for vec in vec_envs:
        if vec is not None:
            close_quietly(vec)
    shutil.rmtree(run_dir, ignore_errors=True)
