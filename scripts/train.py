"""Train an SB3 agent on a ThrowArm env: a residual over the baseline, or from scratch.

    python scripts/train.py --env ThrowArmReleaseResidual-v0            # SAC, realistic preset
    python scripts/train.py --env ThrowArmResidual-v0 --algo td3
    python scripts/train.py --env ThrowArm-v0 --timesteps 200000        # from scratch

Writes TensorBoard logs, checkpoints and held-out evaluations to ``logs/{run_name}/`` and the
final model to ``models/{env_id}__{algo}.zip`` with a ``.json`` record of the command, seed and
hyperparameters beside it. Ctrl-C saves the model before exiting.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shlex
import shutil
import signal
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]


@dataclasses.dataclass
class Args:
    env: str = "ThrowArmReleaseResidual-v0"
    """env id: ThrowArmResidual-v0 (per-step torque residual), ThrowArmReleaseResidual-v0
    (per-throw release residual) or ThrowArm-v0 (no base policy: from scratch)"""
    algo: str = "sac"
    """sac, ppo or td3"""
    preset: str = "realistic"
    """perturbation preset of the env: nominal, realistic or hard"""
    env_kwargs: str = ""
    """extra env keyword arguments over the hyperparameter file's, as key=value,key=value
    (values read as YAML), e.g. tracking_weight=1e-4,residual_scale=0.03"""
    seed: int = 0
    """seed of the agent and of the training envs (held-out evaluation seeds are separate)"""
    timesteps: int = 0
    """env steps to train for; 0 takes n_timesteps from the hyperparameter file"""
    n_envs: int = 0
    """parallel env processes; 0 takes n_envs from the hyperparameter file"""
    hyperparams: str = ""
    """RL Zoo-format YAML; empty means hyperparams/{algo}.yml"""
    log_dir: str = str(ROOT / "logs")
    """where runs write TensorBoard logs, checkpoints and evaluations"""
    models_dir: str = str(ROOT / "models")
    """where the final model {env_id}__{algo}.zip is saved"""
    eval_freq: int = 0
    """env steps between held-out evaluations; 0 means 1/20 of the run"""
    eval_episodes: int = 50
    """episodes per held-out evaluation"""
    checkpoints: int = 5
    """number of checkpoints kept over the run"""
    zero_init: bool = True
    """start residual agents at the baseline: zero the actor's output layer"""
    progress_bar: bool = True
    """show a progress bar"""
    device: str = "cpu"
    """torch device"""


def parse_args(argv: list[str] | None = None) -> Args:
    """``--help`` is built from the dataclass: each field's docstring is its help text."""
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    docs = _field_docs(Args)
    for field in dataclasses.fields(Args):
        flag = "--" + field.name.replace("_", "-")
        if field.type in ("bool", bool):
            parser.add_argument(
                flag,
                action=argparse.BooleanOptionalAction,
                default=field.default,
                help=docs.get(field.name, ""),
            )
        else:
            kind = int if field.type in ("int", int) else str
            parser.add_argument(
                flag, type=kind, default=field.default, help=docs.get(field.name, "")
            )
    return Args(**vars(parser.parse_args(argv)))


def _field_docs(cls: type) -> dict[str, str]:
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(cls))
    body = tree.body[0].body
    docs = {}
    for node, nxt in zip(body, body[1:], strict=False):
        if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr):
            docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return docs


def _parse_kwargs(text: str) -> dict:
    """``"a=1,b=x"`` -> ``{"a": 1, "b": "x"}`` (values read as YAML)."""
    import yaml

    out = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--env-kwargs item {item!r}: expected key=value")
        try:
            out[key.strip()] = float(value) if not value.strip().isdigit() else int(value)
        except ValueError:  # not a number (YAML 1.1 would read "1e-4" as a string)
            out[key.strip()] = yaml.safe_load(value)
    return out


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback

    import throw_env  # noqa: F401
    from agents import training
    from baselines.evaluation import EVAL_SEED_START

    if args.env not in training.ENV_IDS:
        sys.exit(f"--env {args.env!r}: valid envs are {list(training.ENV_IDS)}")
    try:
        cls = training.algo_class(args.algo)
        hp = training.load_hyperparams(
            args.algo, args.env, Path(args.hyperparams) if args.hyperparams else None
        )
        start_seed = training.train_seeds(args.seed)
    except ValueError as exc:
        sys.exit(str(exc))
    zoo, algo_kwargs = training.split_hyperparams(hp)
    timesteps = args.timesteps or int(float(zoo.get("n_timesteps", 100_000)))
    n_envs = args.n_envs or int(zoo.get("n_envs", 1))
    try:
        extra = _parse_kwargs(args.env_kwargs)
    except ValueError as exc:
        sys.exit(str(exc))
    env_kwargs = {**dict(zoo.get("env_kwargs") or {}), **extra, "preset": args.preset}
    torch.set_num_threads(1)

    run_name = f"{args.env}__{args.algo}__{args.seed}__{int(time.time())}"
    run_dir = Path(args.log_dir) / run_name
    run_dir.mkdir(parents=True, exist_ok=True)
    models_dir = Path(args.models_dir)
    models_dir.mkdir(parents=True, exist_ok=True)
    model_path = models_dir / f"{args.env}__{args.algo}.zip"

    envs = training.make_vec_env(args.env, n_envs, start_seed, env_kwargs, subproc=True)
    eval_env = training.make_vec_env(args.env, 1, EVAL_SEED_START, env_kwargs, subproc=True)
    noise = training.action_noise(zoo, envs.action_space.shape[0])
    if noise is not None:
        algo_kwargs["action_noise"] = noise
    model = cls(
        zoo.get("policy", "MlpPolicy"),
        envs,
        seed=args.seed,
        tensorboard_log=str(run_dir),
        device=args.device,
        verbose=0,
        **algo_kwargs,
    )
    if args.zero_init and args.env != "ThrowArm-v0":
        training.zero_init_actor(model)
    eval_freq = max(1, (args.eval_freq or timesteps // 20) // n_envs)
    callbacks = CallbackList(
        [
            CheckpointCallback(
                save_freq=max(1, timesteps // max(1, args.checkpoints) // n_envs),
                save_path=str(run_dir / "checkpoints"),
                name_prefix=args.algo,
            ),
            EvalCallback(
                eval_env,
                n_eval_episodes=args.eval_episodes,
                eval_freq=eval_freq,
                log_path=str(run_dir),
                best_model_save_path=str(run_dir / "best"),
                deterministic=True,
                verbose=0,
            ),
        ]
    )
    command = "python scripts/train.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])
    )
    (run_dir / "config.yml").write_text(
        f"command: {command}\nargs: {dataclasses.asdict(args)}\nhyperparams: {hp}\n"
    )
    print(f"run {run_name}: {timesteps} steps, {n_envs} envs, logs in {run_dir}")
    # Ctrl-C, and a `kill` (SIGTERM), stop training and save the model. Installed explicitly:
    # a job started in the background inherits SIGINT ignored.
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    commit = training.git_commit()  # the code this run starts from
    t0 = time.time()
    interrupted = False
    try:
        model.learn(total_timesteps=timesteps, callback=callbacks, progress_bar=args.progress_bar)
    except KeyboardInterrupt:
        interrupted = True
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the save
        print("\ninterrupted: saving the model before exiting", flush=True)
    finally:
        wall = time.time() - t0
        model.save(model_path)
        model.save(run_dir / "final_model.zip")
        training.RunRecord(
            env_id=args.env,
            algo=args.algo,
            seed=args.seed,
            command=command,
            timesteps=int(model.num_timesteps),
            wall_time_s=round(wall, 1),
            git_commit=commit,
            interrupted=interrupted,
            hyperparams=hp,
            run_dir=str(run_dir),
        ).save(model_path.with_suffix(".json"))
        envs.close()
        eval_env.close()
        # The held-out learning curve travels with the model (logs/ is not committed).
        curve = run_dir / "evaluations.npz"
        if curve.exists():
            shutil.copy(curve, model_path.with_suffix(".evaluations.npz"))
    print(f"saved {model_path} after {model.num_timesteps} steps in {wall:.0f} s")
    return 130 if interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
