"""Shared fixtures: the human body (``human``, from tests/conftest.py) and the small test bodies
beside this file."""

from __future__ import annotations

from pathlib import Path

import pytest

from smhw.model.chains import Body
from smhw.model.config import load_body

from ..conftest import HUMAN as HUMAN  # re-exported: the model tests import it from here

CONFIGS = Path(__file__).resolve().parent / "configs"


@pytest.fixture(scope="session")
def torso_arm() -> Body:
    return load_body(CONFIGS / "torso_arm.toml")
