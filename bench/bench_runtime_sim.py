"""Runtime benchmark 2: the signer puppet on the in-process simulator, on the virtual clock.

    .venv/bin/python bench/bench_runtime_sim.py [--seconds 30] [--rate 100]

``configs/signer.toml`` (22 Dynamixel X servos on two buses) plays a gesture-language show (the
demo's utterance, repeated) through the whole runtime: start-up checks, the ramp in, the show at
``--rate`` with the model at 1 kHz in between, the ramp to rest, torque off; every cycle a
SYNC_READ and a SYNC_WRITE per bus through the real driver and ``dynamixel_sdk`` into the
simulated servos' firmware and physics, a CSV row. Target (issue 5): at least 100x real time
(simulated seconds per wall second of the run).

The speed is that of a run with nothing timed. A second run of the same show splits its wall
time by timing the calls at two boundaries: the
simulator (every call by which the host's bytes enter or leave a simulated wire: packet
decoding, the servos' firmware and physics, the replies and their delivery) and the bus calls
(driver + SDK + simulator); what remains is the runtime and the model, and the timing wrappers'
own cost (a few us per call). Prints a markdown table for bench/RESULTS.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from smhw.model.targets import Target
from smhw.runtime import PlayResult, Session, load_puppet, simulated_buses
from smhw.runtime.demo import demo_targets

REPO = Path(__file__).resolve().parents[1]
SIGNER = REPO / "configs" / "signer.toml"


class Stopwatch:
    """Accumulates the time spent inside wrapped calls (not re-entrant: outermost call only)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0
        self._depth = 0

    def wrap(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            self._depth += 1
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self._depth -= 1
                if self._depth == 0:
                    self.seconds += time.perf_counter() - t0
                    self.calls += 1

        return timed


def repeated(targets: list[Target], seconds: float) -> list[Target]:
    """The utterance again and again until ``seconds``."""
    span = max(t.t + t.hold for t in targets) + 0.6
    out: list[Target] = []
    k = 0
    while k * span < seconds:
        out += [
            Target(t.chain, t.t + k * span, t.position, t.orientation, t.angles, t.tau, t.K, t.hold)
            for t in targets
        ]
        k += 1
    return [t for t in out if t.t < seconds]


def row(what: str, target: str, measured: str) -> None:
    print(f"| {what} | {target} | {measured} |")


def play_once(
    targets: list[Target], seconds: float, rate: float | None, folder: str, timed: bool
) -> tuple[PlayResult, float, Stopwatch, Stopwatch]:
    """One run of the show: its result, wall time, and (if ``timed``) the two boundaries' times."""
    puppet = load_puppet(SIGNER)
    sims = simulated_buses(puppet)
    sim_watch, bus_watch = Stopwatch(), Stopwatch()
    session = Session(puppet, sims, rate=rate)
    if timed:
        for sim in sims.values():  # every way the host's bytes enter or leave a simulated wire
            for name in ("transmit", "arrival_of", "take", "discard"):
                setattr(sim, name, sim_watch.wrap(getattr(sim, name)))
        for link in session.links:
            for name in ("sync_read", "group_read", "sync_write", "hardware_errors", "torque_off", "read"):
                setattr(link.bus, name, bus_watch.wrap(getattr(link.bus, name)))
    try:
        session.start()
        sim_watch.seconds = bus_watch.seconds = 0.0  # the run only, not the start-up
        t0 = time.perf_counter()
        session.run(targets, duration=seconds, record=Path(folder) / "show.csv")
        wall = time.perf_counter() - t0
    finally:
        session.close()
    return session.result(wall), wall, sim_watch, bus_watch


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="show length (s of virtual time)")
    ap.add_argument("--rate", type=float, default=None, help="bus cycle rate (default: the config's)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["SMHW_CONFIG_DIR"] = tmp
        puppet = load_puppet(SIGNER)
        targets = repeated(demo_targets(puppet, SIGNER), args.seconds)
        # the speed from a run with nothing timed; the split from a second run with the wrappers
        result, wall, _, _ = play_once(targets, args.seconds, args.rate, tmp, timed=False)
        _, timed_wall, sim_watch, bus_watch = play_once(targets, args.seconds, args.rate, tmp, timed=True)
    t = result.timing
    virtual = t.cycles * t.period
    runtime = timed_wall - bus_watch.seconds
    driver = bus_watch.seconds - sim_watch.seconds
    load = os.getloadavg()
    print(f"### Signer on the in-process simulator (Python {platform.python_version()}, load {load[0]:.2f})")
    print()
    print(f"`{' '.join(['.venv/bin/python', 'bench/bench_runtime_sim.py', *sys.argv[1:]])}`")
    print()
    print("| What | Target | Measured |")
    print("|---|---|---|")
    row(
        f"{len(puppet.servos)} servos on {len(puppet.buses)} buses, {len(targets)} targets: "
        f"{t.cycles} cycles at {1 / t.period:g} Hz = {virtual:.1f} s of virtual time",
        "-",
        f"{wall:.2f} s of wall time",
    )
    row("speed: virtual seconds per wall second", ">= 100x", f"{virtual / wall:.1f}x")
    share = sim_watch.seconds / timed_wall
    row(
        f"a second run with the boundaries timed: {timed_wall:.2f} s; in the simulator (packets, "
        "servo firmware and physics)",
        "-",
        f"{sim_watch.seconds:.2f} s ({share:.0%})",
    )
    row("same run: in the driver and dynamixel_sdk", "-", f"{driver:.2f} s ({driver / timed_wall:.0%})")
    row(
        "same run: in the runtime and the model (schedule, model, joint map, limits, watchdog, CSV; "
        "and the timing wrappers)",
        "-",
        f"{runtime:.2f} s ({runtime / timed_wall:.0%}), {1e6 * runtime / t.cycles:.0f} us per cycle",
    )
    row("speed the runtime and the model alone would allow", "-", f"{virtual / runtime:.0f}x")
    row("overruns, faults, clamped goals", "-", f"{t.overruns}, {len(result.faults)}, {result.clamps}")
    print()
    print(f"stop: {result.reason}, {result.policy}; rows {result.rows}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
