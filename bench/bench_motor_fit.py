"""How the walk's targets were chosen: inversion of the walk program against the normative gait curves.

Not a benchmark: the design step behind ``configs/programs/walk.smp`` (docs/locomotion.md, "The walk"),
kept so the targets can be found again when the model changes. Run:
``.venv/bin/python bench/bench_motor_fit.py --iterations 2000`` (about 15-30 minutes on 2 cores).

It runs the walk program itself (the executor, the kinematic world and its contact events, 12
footfalls on the human model) with its numbers substituted: for every leg pose the program reaches
``in F * cycle tau T / speed / speed`` (:func:`poses`: terminal_stance, swing and heel_strike in
the shipped walk, 16 numbers) its hip, knee and ankle angles, its time (a fraction of the cycle)
and width (log10 tau), and the legs' loop speed. A program with another set of timed leg poses
(a pre-swing target, say) is read and written the same way. The cost is what the validation
measures plus what the world forbids: the mean square difference of every cycle with the normative
curve, penalties when a cycle's correlation falls under the band (0.92 for hip and knee, 0.85 for
the ankle, with a margin on the mean), the spread of cycle durations, toe scuffs (count and
depth), ground penetration beyond 5 mm, and a program that does not finish. Nelder-Mead
(adaptive) from the program's current values. The model sees only targets: the normative curve
enters the cost, never the program.

``--timing W`` adds the gait timing (smhw.motor.gaittiming: double support, opposite foot-off and
contact, foot-off), W per unit of cycle fraction each foot's mean lies outside its band, and
``--ankle-range W`` W per degree the ankle's range of motion lies under 25 deg (both 0 by default:
the cost the shipped walk was fitted with); ``--correlation-weight`` (300) and ``--rms-limit``
(none) weigh the bands harder, ``--start NAME=VALUE`` moves the start (names: :func:`names`),
``--only NAME`` fits a subset (the others stay as started), ``--simplex`` scales the first
simplex's time and tau steps, ``--evaluations N`` stops after N walks and ``--write FILE`` keeps
the best program so far in FILE. The refits tried with them are in bench/RESULTS.md, "Walk refit
with the gait timing" and "Walk with a pre-swing phase (session 10)".
"""

from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from smhw.model.config import load_body
from smhw.motor import gait, gaittiming
from smhw.motor.parser import parse_program
from smhw.motor.study import legs, timing
from smhw.motor.walk import prepare, run_program

ROOT = Path(__file__).resolve().parents[1]
WALK = ROOT / "configs" / "programs" / "walk.smp"
REACH = r"reach \w+ (\w+) in (\S+) \* cycle tau (\S+) / speed / speed"
"""A fitted reach: its pose, its time (a fraction of the cycle) and its width tau (s^2 at speed 1)."""
POSE = r"pose {name}: hip_flex = (\S+) deg, knee_flex = (\S+) deg, ankle_flex = (\S+) deg"
TIMING = r"(?<!\w){name} in (\S+) \* cycle tau (\S+) / speed / speed"
"""A pose's reach timing (not matching a longer name: ``swing`` is not ``pre_swing``)."""
QUICK = r"param quick = (\S+) \* speed"


def poses(text: str) -> tuple[str, ...]:
    """The fitted poses: those the program reaches ``in F * cycle tau T / speed / speed``, in the
    order the program declares them (terminal_stance, pre_swing, swing, heel_strike in the walk).
    Every reach of one pose must have the same time and tau: one number each to fit."""
    found: dict[str, tuple[str, str]] = {}
    for name, when, tau in re.findall(REACH, text):
        if found.setdefault(name, (when, tau)) != (when, tau):
            raise SystemExit(f"pose {name!r} is reached with two timings: {found[name]} and {(when, tau)}")
    declared = [m.group(1) for m in re.finditer(r"^pose (\w+):", text, re.MULTILINE)]
    missing = [n for n in found if not re.search(POSE.format(name=n), text)]
    if missing:
        raise SystemExit(
            f"fitted poses without 'hip_flex = .. deg, knee_flex = .. deg, ankle_flex = .. deg': {missing}"
        )
    return tuple(n for n in declared if n in found)


def names(text: str) -> tuple[str, ...]:
    """The fitted numbers' names for ``--start NAME=VALUE`` (in :func:`read`'s order)."""
    ps = poses(text)
    return (
        *(f"{p}.{j}" for p in ps for j in ("hip", "knee", "ankle")),
        *(f"{p}.time" for p in ps),
        *(f"{p}.log_tau" for p in ps),
        "quick",
    )


def read(text: str) -> NDArray[np.float64]:
    """The numbers as the program has them: per fitted pose (:func:`poses`) 3 angles (deg), then
    every pose's time, every pose's log10 tau, and the legs' loop speed (16 numbers for 3 poses,
    21 for 4)."""
    ps = poses(text)
    angles = [float(v) for p in ps for v in re.search(POSE.format(name=p), text).groups()]  # type: ignore[union-attr]
    timing = [re.search(TIMING.format(name=p), text).groups() for p in ps]  # type: ignore[union-attr]
    quick = float(re.search(QUICK, text).group(1))  # type: ignore[union-attr]
    fractions = [float(a) for a, _ in timing]
    taus = [float(np.log10(float(b))) for _, b in timing]
    return np.array([*angles, *fractions, *taus, quick])


def write(text: str, x: NDArray[np.float64]) -> str:
    """The program with the numbers put in (:func:`read`'s order)."""
    ps = poses(text)
    n = len(ps)
    for i, p in enumerate(ps):
        h, k, a = x[3 * i : 3 * i + 3]
        text = re.sub(
            POSE.format(name=p),
            f"pose {p}: hip_flex = {h:.1f} deg, knee_flex = {k:.1f} deg, ankle_flex = {a:.1f} deg",
            text,
        )
        text = re.sub(
            TIMING.format(name=p),
            f"{p} in {x[3 * n + i]:.3f} * cycle tau {10 ** x[4 * n + i]:.2g} / speed / speed",
            text,
        )
    return re.sub(QUICK, f"param quick = {x[5 * n]:.2f} * speed", text)


def cost(
    x: NDArray[np.float64],
    text: str,
    steps: int = 12,
    timing_weight: float = 0.0,
    ankle_weight: float = 0.0,
    correlation_weight: float = 300.0,
    rms_limit: float = math.inf,
) -> float:
    body = load_body(ROOT / "configs" / "human.toml")
    try:
        compiled, world = prepare(parse_program(write(text, x), "fit.smp"), body, params={"steps": steps})
        result = run_program(compiled, world, max_time=steps * 1.2 + 5)
        analyses = legs(result)
        timings = timing(result)
    except Exception:  # a pose outside the limits, too few cycles: far from any answer
        return 1e5
    total = 0.0
    for a in analyses:
        total += 2000 * max(0, 4 - len(a.cycles))
        for j in gait.JOINTS:
            norm = gait.normative_curve(j)
            total += float(np.mean([gait.rms(c, norm) ** 2 for c in a.curves[j]]))
            band = 0.92 if j != "ankle" else 0.85
            total += correlation_weight * max(0.0, band - a.fits[j].worst_cycle_correlation)
            total += correlation_weight * max(0.0, band + 0.03 - a.fits[j].correlation)
            if j != "ankle" and math.isfinite(rms_limit):
                total += correlation_weight * max(0.0, a.fits[j].rms_deg - rms_limit)
        total += 1e4 * float(np.var([b - s for s, b in a.cycles]))
        total += ankle_weight * max(
            0.0, gait.BANDS["ankle"]["min_range_of_motion_deg"] - a.fits["ankle"].range_of_motion_deg
        )
    for t in timings:
        for m, (lo, hi) in gaittiming.BANDS.items():
            v = t.mean(m)
            total += timing_weight * (1.0 if np.isnan(v) else max(0.0, lo - v) + max(0.0, v - hi))
    total += 30 * sum(1 for e in result.events if e.kind == "collision") + 2e4 * world.max_scuff
    total += 3e4 * max(0.0, world.max_penetration - 0.005)
    return total + (0.0 if result.finished else 3000.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=2000)
    ap.add_argument(
        "--evaluations", type=int, default=None, help="stop after this many walks (cost evaluations)"
    )
    ap.add_argument("--program", default=str(WALK))
    ap.add_argument(
        "--write", metavar="FILE", help="write the best program so far to FILE (each time it improves)"
    )
    ap.add_argument(
        "--timing", type=float, default=0.0, help="weight of the gait timing's distance to its bands"
    )
    ap.add_argument(
        "--ankle-range", type=float, default=0.0, help="weight per deg of ankle range under 25 deg"
    )
    ap.add_argument(
        "--correlation-weight", type=float, default=300.0, help="weight of the correlation penalties"
    )
    ap.add_argument(
        "--rms-limit", type=float, default=math.inf, help="penalise hip and knee RMS above this (deg)"
    )
    ap.add_argument(
        "--start",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="start value of one number (names: POSE.hip|knee|ankle, POSE.time, POSE.log_tau, quick)",
    )
    ap.add_argument(
        "--simplex", type=float, default=1.0, help="scale of the first simplex's time and tau steps"
    )
    ap.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="NAME",
        help="fit only these numbers (repeatable; the others keep their start values)",
    )
    args = ap.parse_args()
    weights = (args.timing, args.ankle_range, args.correlation_weight, args.rms_limit)
    text = Path(args.program).read_text()
    x0 = read(text)
    known = names(text)
    for item in args.start:
        name, value = item.split("=")
        if name not in known:
            raise SystemExit(f"--start {item}: unknown number {name!r}; this program's: {', '.join(known)}")
        x0[known.index(name)] = float(value)
    unknown = [o for o in args.only if o not in known]
    if unknown:
        raise SystemExit(f"--only {unknown[0]}: unknown number; this program's: {', '.join(known)}")
    free = [known.index(o) for o in args.only] if args.only else list(range(len(x0)))
    n = len(poses(text))
    step = np.array([*[2, 3, 3] * n, *[0.02 * args.simplex] * n, *[0.1 * args.simplex] * n, 0.1])[free]
    y0 = x0[free]
    simplex = np.array([y0] + [y0 + np.eye(len(y0))[i] * step[i] for i in range(len(y0))])
    best = [math.inf]

    def full(y: NDArray[np.float64]) -> NDArray[np.float64]:
        x = x0.copy()
        x[free] = y
        return x

    def scored(y: NDArray[np.float64]) -> float:
        x = full(y)
        c = cost(x, text, 12, *weights)
        if c < best[0]:
            best[0] = c
            print(f"cost {c:.1f}: {json.dumps([round(float(v), 4) for v in x])}", flush=True)
            if args.write:
                Path(args.write).write_text(write(text, x))
        return c

    print(f"start: {len(y0)} of {len(x0)} numbers ({', '.join(known[i] for i in free)})", flush=True)
    options = {"maxiter": args.iterations, "initial_simplex": simplex, "adaptive": True, "xatol": 1e-3}
    if args.evaluations:
        options["maxfev"] = args.evaluations
    r = minimize(scored, y0, method="Nelder-Mead", options={**options, "fatol": 0.05})
    x = full(r.x)
    print(f"best: cost {r.fun:.1f} after {r.nfev} walks: {json.dumps([round(float(v), 4) for v in x])}")
    fitted = poses(text)
    for line in write(text, x).splitlines():
        if (
            line.startswith(tuple(f"pose {p}:" for p in fitted))
            or line.startswith("param quick")
            or (" * cycle tau " in line)
        ):
            print(line)


if __name__ == "__main__":
    main()
