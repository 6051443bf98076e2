"""``smhw.model`` exports its API (loaded on first use, so importing the package stays light)."""

from __future__ import annotations

import subprocess
import sys

import smhw.model
from smhw.model import controller, targets


def test_the_api_is_importable_from_the_package() -> None:
    from smhw.model import Controller, ModelError, Target, UnreachableTargetWarning, load_body

    assert Controller is controller.Controller and Target is targets.Target
    assert (
        ModelError is controller.ModelError
        and UnreachableTargetWarning is controller.UnreachableTargetWarning
    )
    assert callable(load_body)
    assert sorted(smhw.model.__all__) == sorted(smhw.model._HOMES)
    for name in smhw.model.__all__:
        assert getattr(smhw.model, name) is not None, name
    assert set(smhw.model.__all__) <= set(dir(smhw.model))


def test_importing_the_package_does_not_load_the_kernel() -> None:
    code = "import sys, smhw.model; print('smhw.model.kernel' in sys.modules, 'numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd="/")
    assert out.stdout.split() == ["False", "False"]


def test_an_unknown_name_is_an_attribute_error() -> None:
    try:
        smhw.model.Controler  # type: ignore[attr-defined]  # noqa: B018
    except AttributeError as exc:
        assert "Controler" in str(exc)
    else:
        raise AssertionError("no AttributeError")
