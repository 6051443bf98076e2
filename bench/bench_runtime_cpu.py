"""Runtime benchmark 4: the runtime's own cost per cycle, with the buses' answers canned.

    .venv/bin/python bench/bench_runtime_cpu.py [--seconds 30]

The signer (configs/signer.toml, 22 servos on 2 buses, a CSV row every cycle) and the test arm
(tests/runtime/configs/arm.toml, 4 servos, no recording) play their shows through
:meth:`Session.run` on the virtual clock, as bench_runtime_sim.py and bench_runtime_arm.py do,
but every group read is answered at once from the simulator's own first answer to the same
request (kept and handed out again), and goal writes go nowhere. What remains is the runtime
and the model: the schedule, slow-read queue, watchdog, joint map, limiter, model steps and the
recording; neither the driver nor the simulator is in the time. Why: the simulator's share of a
full run changes with the simulator's own code, so this is the figure that says what the runtime
costs; compare two trees by running this file with each on ``PYTHONPATH``.

Prints the time per cycle: the least over ``--repeat`` runs (the host is shared), and the median.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench_runtime_arm import ARM
from bench_runtime_arm import targets as arm_targets
from bench_runtime_sim import SIGNER, repeated

from smhw.drivers.results import GroupRead
from smhw.model.targets import Target
from smhw.runtime import Puppet, Session, load_puppet, simulated_buses
from smhw.runtime.demo import demo_targets


def canned(read: Callable[..., GroupRead[Any]]) -> Callable[..., GroupRead[Any]]:
    """``read`` answered once per distinct request, then from memory (a new result each time, as
    the driver gives)."""
    memo: dict[object, GroupRead[Any]] = {}

    def answer(*args: Any) -> GroupRead[Any]:
        key = tuple(_frozen(a) for a in args)
        got = memo.get(key)
        if got is None:
            got = memo[key] = read(*args)
        out: GroupRead[Any] = GroupRead()
        out.update(got)
        return out

    return answer


def _frozen(value: object) -> object:
    """A request as a dict key (concrete types: the check must cost little next to the runtime)."""
    if type(value) is dict:
        return tuple((k, _frozen(v)) for k, v in value.items())
    if type(value) is list or type(value) is tuple:
        return tuple(value)
    return value


def per_cycle(puppet: Puppet, targets: list[Target], seconds: float, record: Path | None) -> float:
    """Seconds of wall time per cycle of one show with canned bus answers."""
    session = Session(puppet, simulated_buses(puppet))
    try:
        session.start()
        for link in session.links:
            bus: Any = link.bus
            bus.sync_read = canned(bus.sync_read)
            bus.group_read = canned(bus.group_read)
            bus.sync_write = lambda register, values: None
        t0 = time.perf_counter()
        session.run(targets, duration=seconds, record=record)
        wall = time.perf_counter() - t0
        result = session.result(wall)
        if result.reason != "finished" or result.faults:  # a shorter show would time less work
            raise SystemExit(f"{puppet.name}: the show ended early ({result.reason}, {result.faults})")
        return wall / result.timing.cycles
    finally:
        session.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="the signer's show length (s)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["SMHW_CONFIG_DIR"] = tmp  # no user calibration
        signer = load_puppet(SIGNER)
        signer_show = repeated(demo_targets(signer, SIGNER), args.seconds)
        shows = [
            ("signer, 22 servos on 2 buses, CSV row", signer, signer_show, args.seconds, Path(tmp) / "s.csv"),
            ("test arm, 4 servos on 1 bus, 60 s, no recording", load_puppet(ARM), arm_targets(), 60.0, None),
        ]
        command = " ".join([".venv/bin/python", "bench/bench_runtime_cpu.py", *sys.argv[1:]])
        print(f"`{command}` (load {os.getloadavg()[0]:.2f})")
        print()
        print("| show | runtime + model per cycle, least (us) | median (us) |")
        print("|---|---:|---:|")
        for name, puppet, targets, seconds, record in shows:
            runs = [per_cycle(puppet, targets, seconds, record) for _ in range(args.repeat)]
            print(f"| {name} | {1e6 * min(runs):.1f} | {1e6 * statistics.median(runs):.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
