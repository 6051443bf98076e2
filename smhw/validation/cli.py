"""``smhw validate``: the motor-law studies of docs/validation.md on a body config."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    from smhw.gesture.cli import DEFAULT_CONFIG

    p = sub.add_parser(
        "validate",
        help="check generated motion against human motor laws (report.json + figures)",
        description="Run the validation studies (pointing speed profiles, two-thirds power law, "
        "concatenation, Fitts' law, isochrony) on a body and write DIR/report.json and PNG figures.",
    )
    p.add_argument(
        "--config",
        metavar="CONFIG",
        help=f"body config: a file or a bundled name (default: {DEFAULT_CONFIG} "
        "if it exists, else the bundled human model)",
    )
    p.add_argument(
        "-o", "--output", required=True, metavar="DIR", help="directory for report.json and figures"
    )
    p.add_argument("--study", action="append", metavar="NAME", help="run only this study (repeatable)")
    p.add_argument("--no-figures", action="store_true", help="numbers only")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from smhw.gesture.cli import config_path
    from smhw.validation.runner import run_validation

    report = run_validation(
        config_path(args.config),
        args.output,
        only=args.study,
        figures=not args.no_figures,
        progress=lambda line: print(f"  {line}", file=sys.stderr),
    )
    for name in report["studies"]:
        entry = report[name]
        band = ", ".join(f"{k} {v}" for k, v in entry["band"].items())
        print(f"{name:14s} {'pass' if entry['passed'] else 'FAIL'}   band: {band}")
    print(f"{args.output}/report.json: {'all studies pass' if report['passed'] else 'some studies FAIL'}")
    return 0 if report["passed"] else 1
