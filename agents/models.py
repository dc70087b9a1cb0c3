"""Loading trained SB3 models and telling what they were trained on.

SB3 zips contain pickled Python objects: load only files you trust.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

from agents.hyperparameters import ALGOS, ENV_IDS, algo_class
from agents.reporting import ROOT
from agents.runs import RunRecord

#: The repository's shipped models (read by the demo and the reports).
MODELS_DIR = ROOT / "models"


def parse_model_name(path: Path) -> tuple[str, str]:
    """``(env_id, algo)`` of a model zip, from the ``.json`` record beside it or, without one,
    from its name ``{env_id}__{algo}[__{variant}].zip`` (or ``model.zip`` in a run folder with
    ``record.json``).

    Raises:
        ValueError: if a record is there but empty or malformed, or neither tells a known env
            id and algorithm.
    """
    path = Path(path)
    for record in (path.with_suffix(".json"), path.parent / "record.json"):
        if record.is_file() and (record.name != "record.json" or path.name == "model.zip"):
            data = RunRecord.load(record)
            if data.env_id not in ENV_IDS or data.algo not in ALGOS:
                raise ValueError(
                    f"record {record} names env {data.env_id!r} and algo {data.algo!r}; known "
                    f"envs {list(ENV_IDS)}, algos {list(ALGOS)}"
                )
            return data.env_id, data.algo
    parts = path.stem.split("__")  # {env_id}__{algo}[__{variant}] (agents.shipping)
    if len(parts) in (2, 3):
        env_id, algo = parts[0], parts[1]
        if env_id in ENV_IDS and algo in ALGOS:
            return env_id, algo
    raise ValueError(
        f"cannot tell what {path} was trained on: name it {{env_id}}__{{algo}}.zip with env_id in "
        f"{list(ENV_IDS)} and algo in {list(ALGOS)}, or keep its .json record beside it"
    )


def load_model(path: Path, algo: str | None = None) -> Any:
    """Load an SB3 model zip on the CPU.

    Raises:
        ValueError: for a missing file, a file that is not a zip, a malformed record, or one SB3
            cannot read.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"model file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"model file {path} is not an SB3 zip (corrupt or not a model)")
    if algo is None:
        _, algo = parse_model_name(path)
    try:
        return algo_class(algo).load(path, device="cpu")
    except Exception as exc:  # SB3 raises many kinds for a damaged archive
        raise ValueError(f"model file {path} could not be loaded as {algo}: {exc}") from exc


def model_record(path: Path) -> dict[str, Any]:
    """The record beside a model zip (``{model}.json``), or ``{}`` without one."""
    record = path.with_suffix(".json")
    return json.loads(record.read_text()) if record.is_file() else {}
