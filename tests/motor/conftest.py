"""Shared paths: the human body config (its body is the ``human`` fixture of tests/conftest.py),
the biped puppet's body and the shipped walk program."""

from __future__ import annotations

from ..conftest import HUMAN as HUMAN  # re-exported: the motor tests import them from here
from ..conftest import ROOT as ROOT

BIPED = ROOT / "configs" / "biped.toml"
WALK = ROOT / "configs" / "programs" / "walk.smp"
