"""Shipping a finished run: its model, record and learning curve copied into ``models/``, a
model already there moved to ``models/archive/`` first, named after the time it was trained."""

from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Any

from agents.runs import RunRecord

#: Where ``--ship`` copies a model by default: ``models/`` in the folder the command runs in
#: (the repository's own when run from its root, as the README's commands are).
SHIP_DIR = Path("models")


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

    Returns:
        The shipped model's path.

    Raises:
        ValueError: if the run folder has no model or record.
    """
    run_dir = Path(run_dir)
    record = RunRecord.load(run_dir / "record.json")
    if not (run_dir / "model.zip").is_file():
        raise ValueError(f"run folder {run_dir} has no model.zip to ship")
    models_dir.mkdir(parents=True, exist_ok=True)
    stem = shipped_name(record.env_id, record.algo, record.env_kwargs)
    target = models_dir / f"{stem}.zip"
    suffixes = (".zip", ".json", ".evaluations.npz")
    if target.exists():
        archive = models_dir / "archive"
        archive.mkdir(exist_ok=True)
        name = _free_name(archive, f"{stem}__{_archive_tag(models_dir / f'{stem}.json', target)}")
        for suffix in suffixes:
            old = models_dir / f"{stem}{suffix}"
            if old.exists():
                shutil.move(old, archive / f"{name}{suffix}")
    shutil.copy2(run_dir / "model.zip", target)
    shutil.copy2(run_dir / "record.json", models_dir / f"{stem}.json")
    if (run_dir / "evaluations.npz").is_file():
        shutil.copy2(run_dir / "evaluations.npz", models_dir / f"{stem}.evaluations.npz")
    return target


def _archive_tag(record: Path, model: Path) -> str:
    """When the shipped model ``model`` was trained, as ``YYYYmmdd-HHMM[SS]``: its record's
    ``finished_at``, else (no record, or one without the time) the zip's modification time."""
    try:
        finished = RunRecord.load(record).finished_at
        return time.strftime("%Y%m%d-%H%M", time.strptime(finished, "%Y-%m-%d %H:%M"))
    except ValueError:  # no record, a malformed one, or no finished_at in it
        return time.strftime("%Y%m%d-%H%M%S", time.localtime(model.stat().st_mtime))


def _free_name(folder: Path, stem: str) -> str:
    """``stem``, or ``stem-2``, ``stem-3``, ..., the first that no file in ``folder`` starts
    with followed by a dot (an archived model never replaces another)."""
    names = [p.name for p in folder.iterdir()]
    for name in (stem, *(f"{stem}-{k}" for k in range(2, 10_000))):
        if not any(n.startswith(name + ".") for n in names):
            return name
    raise RuntimeError(f"no free name for {stem} in {folder}")
