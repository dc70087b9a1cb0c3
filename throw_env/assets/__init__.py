"""The MJCF of the throwing arm. ``MODEL_PATH`` is its absolute path."""

from pathlib import Path

MODEL_PATH = Path(__file__).resolve().parent / "throw_arm.xml"
