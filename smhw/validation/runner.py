"""Run the validation studies on a body and write DIR/report.json with the figures beside it.

:data:`STUDIES` is the list ``smhw validate`` runs, in order; a study is added by appending a
:class:`~smhw.validation.base.Study` (see docs/validation.md).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smhw import __version__
from smhw.bundled import resolve_config
from smhw.errors import ConfigError
from smhw.fileio import atomic_write_text
from smhw.model.config import load_body
from smhw.motor import study as gait
from smhw.validation import concatenation, fitts, isochrony, power_law, reach
from smhw.validation.base import Study, StudyContext, arm_unfit, skip_reason

STUDIES: list[Study] = [
    Study("reach", "pointing gestures: speed-profile shape", reach.run, arm_unfit),
    Study("power_law", "curved movements: two-thirds power law", power_law.run, arm_unfit),
    Study("concatenation", "three primitives appended", concatenation.run, arm_unfit),
    Study("fitts", "Fitts' law", fitts.run, arm_unfit),
    Study("isochrony", "isochrony", isochrony.run, arm_unfit),
    Study("gait", "walking: hip, knee and ankle against the normative gait curves", gait.run),
]
NULL_NOTE = "null: not a finite number (NaN or infinity, which JSON cannot hold) at "


def check_studies(only: str | Sequence[str] | None, key: str = "only") -> list[str]:
    """The study names asked for (a single name is one study); an unknown one is an error under
    ``key`` (``only`` in Python, ``--study`` on the command line) listing the studies."""
    names = [s.name for s in STUDIES]
    wanted = [] if only is None else [only] if isinstance(only, str) else list(only)
    unknown = [n for n in wanted if n not in names]
    if unknown:
        listed = ", ".join(repr(n) for n in unknown)
        raise ConfigError(
            f"unknown {'study' if len(unknown) == 1 else 'studies'} {listed}; there are {', '.join(names)}",
            key=key,
        )
    return wanted


def run_validation(
    config: str | Path,
    out: str | Path,
    *,
    only: str | Sequence[str] | None = None,
    figures: bool = True,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the studies (all, or those named in ``only``: one name or several) and write
    ``out/report.json``; returns the report."""
    wanted = check_studies(only, key="only")
    chosen = [s for s in STUDIES if s.name in wanted] if wanted else list(STUDIES)
    out_dir = Path(out)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = exc.strerror or exc
        raise ConfigError(f"cannot create the output directory: {reason}", file=out_dir) from None
    config = resolve_config(config)
    body = load_body(config)
    ctx = StudyContext(body, out_dir, str(config), figures)
    report: dict[str, Any] = {
        "smhw": __version__,
        "config": str(config),
        "body": body.name,
        "studies": [s.name for s in chosen],
    }
    for study in chosen:
        t0 = time.perf_counter()
        result = study.skipped(body) or study.run(ctx)
        entry = result.as_json()
        nulls: list[str] = []
        entry = _finite(entry, "", nulls)
        if nulls:
            entry["notes"] = [*entry["notes"], NULL_NOTE + ", ".join(nulls)]
        entry["title"] = study.title
        entry["seconds"] = round(time.perf_counter() - t0, 2)
        report[study.name] = entry
        if progress is not None:
            progress(f"{study.name}: {status(entry)} ({entry['seconds']} s)")
    report["passed"] = all(report[s.name]["passed"] for s in chosen)
    _write_json(out_dir / "report.json", report)
    return report


def status(entry: dict[str, Any]) -> str:
    """ "pass", "FAIL" or "skipped (why)" for a study's entry in report.json."""
    why = skip_reason(entry)
    if why is not None:
        return f"skipped ({why})"
    return "pass" if entry["passed"] else "FAIL"


def _finite(value: Any, where: str, nulls: list[str]) -> Any:
    """``value`` with every float that is not finite replaced by None (JSON's null), their paths
    added to ``nulls`` (``conditions[*].movement_time_s`` once for a whole list of conditions)."""
    if isinstance(value, dict):
        return {k: _finite(v, f"{where}.{k}" if where else str(k), nulls) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v, f"{where}[*]", nulls) for v in value]
    if isinstance(value, float | np.floating) and not math.isfinite(float(value)):
        if where not in nulls:
            nulls.append(where)
        return None
    return value


def _write_json(path: Path, data: dict[str, Any]) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, default=float, allow_nan=False) + "\n")
