"""Runtime benchmark 3: the test arm's one-minute show on the in-process simulator.

    .venv/bin/python bench/bench_runtime_arm.py

Issue 5: on the virtual clock "a one-minute show runs in well under a second in tests". The arm of
tests/runtime/configs/arm.toml (4 Dynamixel X servos on one bus, one coupled, 100 Hz) follows 90
targets for 60 s of virtual time (the show of tests/runtime/test_loop.py's one-minute test)
through the whole runtime (start-up checks excluded from the time: they are the same for any
length). Prints the wall time of the show without and with a CSV recording.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from smhw.model.targets import Target
from smhw.runtime import Session, load_puppet, simulated_buses

ARM = Path(__file__).resolve().parents[1] / "tests" / "runtime" / "configs" / "arm.toml"


def targets() -> list[Target]:
    out = []
    for i in range(60):
        x = 0.25 if i % 2 else 0.15
        out.append(Target("arm", 0.5 + i, position=(x, 0.0, -0.5 + 0.05 * (i % 3))))
        if i % 2 == 0:
            out.append(Target("grip", 0.5 + i, angles={"a": 0.8 * (i % 4 == 0), "b": 0.4}))
    return out


def main() -> None:
    os.environ["SMHW_CONFIG_DIR"] = tempfile.mkdtemp()  # no user calibration
    arm = load_puppet(ARM)
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for record in (None, Path(tmp) / "arm.csv"):
            session = Session(arm, simulated_buses(arm))
            session.start()
            t0 = time.perf_counter()
            session.run(targets(), duration=60.0, record=record)
            walls.append(time.perf_counter() - t0)
            session.close()
    print(f"arm, 60 s show: {walls[0]:.2f} s of wall time without a recording, {walls[1]:.2f} s with one")


if __name__ == "__main__":
    main()
