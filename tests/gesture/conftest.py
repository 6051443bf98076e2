"""What the gesture tests share: the human body the lexicon is written for (tests/conftest.py,
loaded once) and the lexicon's directory."""

from __future__ import annotations

from ..conftest import HUMAN as HUMAN  # re-exported: the gesture tests import them from here
from ..conftest import ROOT as ROOT
from ..conftest import human as human

LEXICON = ROOT / "configs" / "gestures"
