"""Shipping a finished run: its model, record and learning curve copied into ``models/`` (or,
for an empirical-Bayes sweep run, its fitted prior), what is already there moved to
``models/archive/`` first, named after when it was trained (or the commit it was fitted at)."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Any

from agents.files import portable_path, read_json
from agents.reporting import write_atomically
from agents.runs import RunRecord
from throw_env.errors import ConfigError

#: Where ``--ship`` copies a model by default: ``models/`` in the folder the command runs in
#: (the repository's own when run from its root, as the README's commands are).
SHIP_DIR = Path("models")


#: How a shipped empirical-Bayes prior's file ends, ``{env_id}__{method}.prior.json``; a model's
#: record ends in ``.json`` alone.
PRIOR_SUFFIX = ".prior.json"
#: The env an empirical-Bayes prior is played on (``agents.empirical_bayes``).
PRIOR_ENV_ID = "ThrowArmMatch-v0"

#: The env keyword arguments that make a model of the same env and algorithm another policy
#: (a match model's task and base), with the value that needs no mention in its name.
_VARIANTS = {"task": "throw", "base": "static"}


def shipped_name(env_id: str, algo: str, env_kwargs: dict[str, Any] | None = None) -> str:
    """``{env_id}__{algo}``, then ``__{variant}`` for a model whose ``env_kwargs`` make it
    another policy of the same env (a match model's non-default ``task`` and ``base``, e.g.
    ``ThrowArmMatch-v0__sac__basket-newton``): two such models never share a file."""
    kwargs = env_kwargs or {}
    variant = [
        str(kwargs[key])
        for key, default in _VARIANTS.items()
        if kwargs.get(key, default) != default
    ]
    return f"{env_id}__{algo}" + (f"__{'-'.join(variant)}" if variant else "")


def ship(run_dir: Path, models_dir: Path = SHIP_DIR) -> Path:
    """Copy a finished run's model, record and learning curve into ``models_dir`` as
    ``{name}.zip`` / ``.json`` / ``.evaluations.npz`` (:func:`shipped_name`). A model already there, with its
    files, moves to ``models_dir/archive/`` first, as ``{env}__{algo}__{time}`` with the time
    its training finished (its record's ``finished_at``; the zip's modification time only
    without a readable record), ``-2``, ``-3``, ... when that name is taken: nothing is lost.

    A run folder with an empirical-Bayes prior in it ships that instead (:func:`ship_prior`).

    Returns:
        The shipped model's (or prior's) path.

    Raises:
        ConfigError: if the run folder has no model or record (or prior), or its record says
            the run did not finish.
        ValueError: for a record that cannot be read.
    """
    # imported here: it loads the match envs and the sweep, which training need not
    from agents.empirical_bayes import PRIOR_FILE

    run_dir = Path(run_dir)
    if (run_dir / PRIOR_FILE).is_file():
        return ship_prior(run_dir, models_dir)
    if not (run_dir / "record.json").is_file():
        raise ConfigError(
            f"run folder {portable_path(run_dir)} has neither record.json (a training run's) nor "
            f"{PRIOR_FILE} (an empirical-Bayes sweep run's): nothing to ship"
        )
    record = RunRecord.load(run_dir / "record.json")
    if not record.finished:  # a run cut short or crashed never ships as if it had finished
        raise ConfigError(
            f"run folder {portable_path(run_dir)} is {record.status!r}: ship a finished run only"
        )
    if not (run_dir / "model.zip").is_file():
        raise ConfigError(f"run folder {portable_path(run_dir)} has no model.zip to ship")
    models_dir.mkdir(parents=True, exist_ok=True)
    stem = shipped_name(record.env_id, record.algo, record.env_kwargs)
    target = models_dir / f"{stem}.zip"
    if target.exists():
        tag = _archive_tag(models_dir / f"{stem}.json", target)
        _archive(models_dir, stem, tag, (".zip", ".json", ".evaluations.npz"))
    shutil.copy2(run_dir / "model.zip", target)
    shutil.copy2(run_dir / "record.json", models_dir / f"{stem}.json")
    if (run_dir / "evaluations.npz").is_file():
        shutil.copy2(run_dir / "evaluations.npz", models_dir / f"{stem}.evaluations.npz")
    return target


def ship_prior(run_dir: Path, models_dir: Path = SHIP_DIR) -> Path:
    """Copy a finished empirical-Bayes sweep run's prior into ``models_dir`` as
    ``ThrowArmMatch-v0__{method}.prior.json`` (:data:`PRIOR_SUFFIX`): the prior as the run
    fitted it, with ``run`` added from its ``done.json`` (the run folder relative to the
    repository, method, seed, commit and fit seconds). A prior already there moves to
    ``models_dir/archive/`` first, as ``{name}__{its commit}`` (``-2``, ``-3``, ... when that is
    taken): nothing is lost. ``agents.empirical_bayes.load_prior`` reads the shipped file.

    Returns:
        The shipped prior's path.

    Raises:
        ConfigError: for a run that has not finished (no ``done.json``: its evaluation is not
            written), or whose ``done.json`` or prior is not one.
    """
    from agents.empirical_bayes import PRIOR_FILE, prior_components

    run_dir = Path(run_dir)
    done_path = run_dir / "done.json"
    if not done_path.is_file():
        raise ConfigError(
            f"run folder {portable_path(run_dir)} has no done.json: ship a finished sweep run "
            "only (resume its sweep to finish it)"
        )
    done = read_json(done_path, "sweep run record")
    method = done.get("method") if isinstance(done, dict) else None
    if not isinstance(method, str) or not method:
        raise ConfigError(
            f"{portable_path(done_path)} names no method ({method!r}): it is not a sweep run's "
            "done.json as agents.sweep writes it"
        )
    record = read_json(run_dir / PRIOR_FILE, "empirical-Bayes prior")
    prior_components(record, run_dir / PRIOR_FILE)  # refuses a file that is not a prior
    record["run"] = {
        "folder": portable_path(run_dir),
        **{key: done.get(key) for key in ("method", "seed", "commit", "train_seconds")},
    }
    stem = f"{PRIOR_ENV_ID}__{method}"
    target = Path(models_dir) / f"{stem}{PRIOR_SUFFIX}"
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.exists():
        try:
            tag = str(read_json(target, "shipped prior")["run"]["commit"])
        except (ConfigError, KeyError, TypeError):  # not a shipped prior's record
            tag = _modified(target)
        _archive(target.parent, stem, tag, (PRIOR_SUFFIX,))
    write_atomically(target, json.dumps(record, indent=1))
    return target


def _archive_tag(record: Path, model: Path) -> str:
    """When the shipped model ``model`` was trained, as ``YYYYmmdd-HHMM[SS]``: its record's
    ``finished_at``, else (no record, or one without the time) the zip's modification time."""
    try:
        finished = RunRecord.load(record).finished_at
        return time.strftime("%Y%m%d-%H%M", time.strptime(finished, "%Y-%m-%d %H:%M"))
    except ValueError:  # no record, a malformed one, or no finished_at in it
        return _modified(model)


def _modified(path: Path) -> str:
    """``path``'s modification time, ``YYYYmmdd-HHMMSS``."""
    return time.strftime("%Y%m%d-%H%M%S", time.localtime(path.stat().st_mtime))


def _archive(models_dir: Path, stem: str, tag: str, suffixes: tuple[str, ...]) -> None:
    """Move the shipped ``{stem}{suffix}`` files of ``models_dir`` to ``models_dir/archive/``
    as ``{stem}__{tag}{suffix}`` (:func:`_free_name`: never over another)."""
    archive = models_dir / "archive"
    archive.mkdir(exist_ok=True)
    name = _free_name(archive, f"{stem}__{tag}")
    for suffix in suffixes:
        old = models_dir / f"{stem}{suffix}"
        if old.exists():
            shutil.move(old, archive / f"{name}{suffix}")


def _free_name(folder: Path, stem: str) -> str:
    """``stem``, or ``stem-2``, ``stem-3``, ..., the first that no file in ``folder`` starts
    with followed by a dot (an archived model never replaces another)."""
    names = [p.name for p in folder.iterdir()]
    for name in (stem, *(f"{stem}-{k}" for k in range(2, 10_000))):
        if not any(n.startswith(name + ".") for n in names):
            return name
    raise RuntimeError(f"no free name for {stem} in {folder}")
