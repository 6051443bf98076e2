"""The simulator's own cost in the signer show, without the runtime, the model or the driver.

    .venv/bin/python bench/bench_sim_replay.py [--show arm] [--seconds 30] [--repeat 3] [--save F | --load F]

Runs ``configs/signer.toml``'s show on the in-process simulator once (as ``bench_runtime_sim.py``
does) and records every call the host side makes on the simulated buses (``SimBus.transmit``,
``take``, ``arrival_of``, ``discard``, ...), with its arguments, the bus clock and the result. The
calls are then replayed into fresh buses built the same way, ``--repeat`` times: only simulator
code runs, every result must equal the recorded one (bytes, times), and the best CPU time per
replay is reported, split by what the host sent (0x8a: Fast Sync Read, 0x83: Sync Write; in
shares of the wall time). ``--save`` keeps the recording and ``--load``
replays one made earlier, e.g. by another version of the simulator (put its package tree first on
``PYTHONPATH`` when recording): a mismatch then shows where the two versions differ on the wire.
``--show arm`` plays the test arm's one-minute show of ``bench_runtime_arm.py`` instead (4 servos on
one bus; ``--seconds`` up to its 60 s).
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from smhw.runtime import Session, load_puppet, simulated_buses
from smhw.runtime.demo import demo_targets
from smhw.sim import SimBus

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_runtime_arm import ARM
from bench_runtime_arm import targets as arm_targets
from bench_runtime_sim import SIGNER, repeated

HOST_CALLS = ("transmit", "take", "arrival_of", "discard", "next_delivery", "sync", "advance", "set_baudrate")
Call = tuple[int, str, tuple[Any, ...], float, Any]
"""(bus index, method, arguments, bus clock before the call, result)."""


SHOWS = {"signer": SIGNER, "arm": ARM}
"""The puppet config of each show."""


def buses(show: str = "signer") -> list[SimBus]:
    """Fresh simulated buses of the show's puppet, as the runtime builds them."""
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["SMHW_CONFIG_DIR"] = tmp
        return list(simulated_buses(load_puppet(SHOWS[show])).values())


def record(seconds: float, show: str = "signer") -> tuple[list[Call], int]:
    """The host's calls on the buses during the show, and the number of control cycles."""
    calls: list[Call] = []
    index: dict[int, int] = {}
    originals = {name: getattr(SimBus, name) for name in HOST_CALLS}

    def recorder(name: str) -> Any:
        original = originals[name]

        def call(bus: SimBus, *args: Any) -> Any:
            now = bus.clock.now()
            result = original(bus, *args)
            calls.append((index.setdefault(id(bus), len(index)), name, args, now, result))
            return result

        return call

    for name in HOST_CALLS:
        setattr(SimBus, name, recorder(name))
    try:
        with tempfile.TemporaryDirectory() as tmp:
            os.environ["SMHW_CONFIG_DIR"] = tmp
            puppet = load_puppet(SHOWS[show])
            sims = simulated_buses(puppet)
            session = Session(puppet, sims)
            try:
                session.start()
                session.run(
                    arm_targets() if show == "arm" else repeated(demo_targets(puppet, SIGNER), seconds),
                    duration=seconds,
                    record=Path(tmp) / "s.csv",
                )
            finally:
                session.close()
            cycles = session.result(0.0).timing.cycles
    finally:
        for name, original in originals.items():
            setattr(SimBus, name, original)
    return calls, cycles


def replay(calls: list[Call], on: list[SimBus]) -> tuple[float, dict[str, float], int]:
    """CPU seconds of one replay into ``on``, the wall time by kind of call, and the mismatches."""
    by_kind: dict[str, float] = defaultdict(float)
    mismatches = 0
    clock = time.perf_counter
    cpu = time.process_time()
    for k, name, args, now, result in calls:
        bus = on[k]
        bus.clock.advance_to(now)  # type: ignore[attr-defined]  # the virtual clock
        t0 = clock()
        got = getattr(bus, name)(*args)
        kind = f"{name} 0x{args[0][7]:02x}" if name == "transmit" and len(args[0]) > 7 else name
        by_kind[kind] += clock() - t0
        if got != result:
            mismatches += 1
    return time.process_time() - cpu, by_kind, mismatches


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--show", choices=sorted(SHOWS), default="signer", help="whose show (default: signer)")
    ap.add_argument("--seconds", type=float, default=30.0, help="show length (s of virtual time)")
    ap.add_argument("--repeat", type=int, default=3, help="replays (the best counts)")
    ap.add_argument("--save", type=Path, help="keep the recording in this file")
    ap.add_argument("--load", type=Path, help="replay this recording instead of making one")
    args = ap.parse_args()
    show = args.show
    if args.load:
        calls, cycles, *kept = pickle.loads(args.load.read_bytes())
        show = kept[0] if kept else "signer"  # (recordings made before --show are the signer's)
    else:
        calls, cycles = record(args.seconds, show)
        if args.save:
            args.save.write_bytes(pickle.dumps((calls, cycles, show)))
    sets = [buses(show) for _ in range(args.repeat)]
    runs = [replay(calls, on) for on in sets]
    cpu, by_kind, mismatches = min(runs, key=lambda r: r[0])
    head = f"{len(calls)} host calls over {cycles} control cycles"
    print(f"{head}, {args.repeat} replays: {mismatches} mismatches")
    print(f"simulator CPU: {cpu:.3f} s = {1e6 * cpu / cycles:.0f} us per cycle (best replay), of which")
    wall = sum(by_kind.values())
    for kind, seconds in sorted(by_kind.items(), key=lambda kv: -kv[1])[:6]:  # wall-time shares of the CPU
        print(f"  {kind:16s} {1e6 * cpu * seconds / wall / cycles:6.1f} us per cycle")
    return 1 if any(r[2] for r in runs) else 0


if __name__ == "__main__":
    sys.exit(main())
