"""Benchmark: the driver's own CPU per control cycle, with the bus taken out.

    .venv/bin/python bench/bench_driver_cpu.py [--cycles 5000] [--repeat 5]

A 6-servo bus is identified on the in-process simulator (so plans, limits and models are real),
then its transport is swapped for one that answers every SYNC_READ at once with a canned healthy
reply train: what remains is smhw's driver, the codecs and the fast path — SYNC_WRITE of 6 goal
positions + SYNC_READ of 6 present positions, the cycle of bench_drivers.py. CPU time
(``time.process_time``, the least of ``--repeat`` runs) per cycle and per SYNC_WRITE alone, for
Dynamixel 2.0 (XL430-W250, SYNC_READ) and Feetech (STS3215); and the same cycle on one bus of the
signer puppet (configs/signer.toml: 11 XL430-W250 answering FAST_SYNC_READ).
"""

from __future__ import annotations

import argparse
import time

from smhw.drivers import ServoBus, open_bus
from smhw.protocol import dxl2, feetech

IDS = list(range(1, 7))
SIGNER_IDS = list(range(1, 12))


class Canned:
    """A transport whose only answer is ``reply``, to each SYNC_READ (instruction 0x82, or
    ``instruction``)."""

    name = "canned"
    baudrate = 1_000_000

    def __init__(self, reply: bytes, instruction_at: int, instruction: int = 0x82) -> None:
        self.reply = reply
        self.at = instruction_at
        self.instruction = instruction
        self.buf = b""
        self.t = 0.0

    def set_baudrate(self, baudrate: int) -> None:
        pass

    def now(self) -> float:
        self.t += 1e-6
        return self.t

    def write(self, data: bytes) -> None:
        if data[self.at] == self.instruction:
            self.buf = self.reply

    def read(self, n: int, deadline: float) -> bytes:
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def reset_input(self) -> None:
        self.buf = b""

    def close(self) -> None:
        pass


def measure(bus: ServoBus, ids: list[int], cycles: int, repeat: int) -> tuple[float, float]:
    """CPU µs per cycle and per SYNC_WRITE alone: the least of ``repeat`` runs (a shared host only
    ever adds time)."""
    goals = dict.fromkeys(ids, 2048)
    for _ in range(300):
        bus.sync_write("goal_position", goals)
        assert not bus.sync_read("present_position", ids).failures
    cycle = write = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        for _ in range(cycles):
            bus.sync_write("goal_position", goals)
            bus.sync_read("present_position", ids)
        cycle = min(cycle, (time.process_time() - t0) / cycles)
        t0 = time.process_time()
        for _ in range(cycles):
            bus.sync_write("goal_position", goals)
        write = min(write, (time.process_time() - t0) / cycles)
    return cycle * 1e6, write * 1e6


def canned_bus(
    model: str,
    reply: bytes,
    instruction_at: int,
    ids: list[int] = IDS,
    instruction: int = 0x82,
    **options: str,
) -> ServoBus:
    url = "sim://?" + "&".join(f"servo={i}:{model}" for i in ids)
    bus = open_bus(url, **options)
    for i in ids:
        bus.ping(i)
    bus.sync_write("goal_position", dict.fromkeys(ids, 2048))
    bus.sync_read("present_position", ids)
    canned = Canned(reply, instruction_at, instruction)
    bus.port.transport = canned
    bus.transport = canned
    return bus


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=5, help="runs of --cycles each; the least is shown")
    args = ap.parse_args()
    dxl = b"".join(dxl2.encode_status(i, 0, (2048 + i).to_bytes(4, "little")) for i in IDS)
    sts = b"".join(feetech.encode_status(i, 0, (2048 + i).to_bytes(2, "little")) for i in IDS)
    fast = dxl2.encode_fast_status([(0, i, (2048 + i).to_bytes(4, "little")) for i in SIGNER_IDS])
    print("| bus | CPU per cycle (µs) | of which SYNC_WRITE (µs) |")
    print("|---|---:|---:|")
    for name, bus, ids in (
        ("6 x XL430-W250, SYNC_READ", canned_bus("xl430-w250", dxl, 7, fast_sync_read="off"), IDS),
        ("6 x STS3215", canned_bus("sts3215", sts, 4), IDS),
        (
            "11 x XL430-W250, FAST_SYNC_READ (a signer bus)",
            canned_bus("xl430-w250", fast, 7, SIGNER_IDS, 0x8A, fast_sync_read="on"),
            SIGNER_IDS,
        ),
    ):
        cycle, write = measure(bus, ids, args.cycles, args.repeat)
        print(f"| {name} | {cycle:.1f} | {write:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
