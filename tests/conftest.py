"""Shared fixtures. Rendering is headless: MUJOCO_GL must be set before mujoco is imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import pytest  # noqa: E402

from throw_env.assets import MODEL_PATH  # noqa: E402


@pytest.fixture(scope="session")
def mjmodel() -> mujoco.MjModel:
    """The shipped nominal MJCF, compiled."""
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))
