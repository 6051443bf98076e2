"""Real-time priority for a show on hardware (runtime.priority, smhw play --priority), over ptys."""

from __future__ import annotations

import os
import subprocess
import threading
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import pytest
from rich.console import Console

from smhw.errors import ConfigError
from smhw.model.targets import load_targets
from smhw.runtime import CycleInfo, Session, load_puppet, simulated_buses
from smhw.runtime.summary import print_summary

from ..core.test_realtime import needs_rt, unprivileged
from .conftest import ARM, REACH, SMHW, Servers, play_session, run_show, sims_for, two_bus_arm

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no SCHED_FIFO on this OS")


class SchedulingSeen:
    """A cycle hook: the scheduling of the loop thread and of every bus thread, each show cycle."""

    columns: Sequence[str] = ()

    def __init__(self) -> None:
        self.seen: set[tuple[str, int, int]] = set()

    def __call__(self, cycle: CycleInfo) -> Sequence[float]:
        threads = [("loop", threading.get_native_id())]
        threads += [("bus", tid) for tid in cycle.session.lockstep.thread_ids()]
        for role, tid in threads:
            self.seen.add((role, os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority))
        return []


@needs_rt
def test_the_loop_and_every_bus_thread_run_fifo_during_the_show_and_normal_after(
    tmp_path: Path, serve: Servers
) -> None:
    config = two_bus_arm(tmp_path)
    main = serve("--servo", "1=xl430-w250", "--servo", "2=xl430-w250", "--baud", "1000000")
    b = serve("--servo", "3=xl330-m288", "--servo", "4=xl330-m288", "--baud", "1000000")
    puppet = load_puppet(config)
    session = Session(puppet, {"main": f"dynamixel://{main}", "b": f"dynamixel://{b}"}, priority=30)
    buses = session.lockstep.thread_ids()
    assert len(buses) == 2  # one worker thread per bus
    hook = SchedulingSeen()
    try:
        session.start()
        session.run(load_targets(REACH, puppet.body), duration=0.3, hooks=[hook])
        after = [os.sched_getscheduler(tid) for tid in [threading.get_native_id(), *buses]]
    finally:
        session.close()
    result = session.result(0.0)
    assert result.reason == "finished" and not result.faults
    assert hook.seen == {("loop", os.SCHED_FIFO, 30), ("bus", os.SCHED_FIFO, 30)}
    assert result.priority == 30 and result.priority_refused is None
    assert after == [os.SCHED_OTHER] * 3  # given back at the end of the run, bus threads included


def test_the_config_asks_for_it_and_a_priority_out_of_range_is_an_error(tmp_path: Path) -> None:
    config = tmp_path / "arm.toml"
    config.write_text(ARM.read_text().replace("slow_every = 5", "slow_every = 5\npriority = 40"))
    assert load_puppet(config).runtime.priority == 40
    config.write_text(ARM.read_text().replace("slow_every = 5", "slow_every = 5\npriority = 100"))
    with pytest.raises(ConfigError, match=r"runtime\.priority") as err:
        load_puppet(config)
    assert "99" in str(err.value)
    sims, _ = sims_for(load_puppet(ARM))
    with pytest.raises(ConfigError, match=r"^priority: ") as err:
        Session(load_puppet(ARM), sims, priority=-1)
    assert "1..99" in str(err.value)


def test_on_the_virtual_clock_the_priority_is_not_used(tmp_path: Path) -> None:
    arm = load_puppet(ARM)
    sims, _ = sims_for(arm)
    hook = SchedulingSeen()
    _, result = run_show(arm, load_targets(REACH, arm.body), sims, duration=0.2, hooks=[hook])
    assert {policy for _, policy, _ in hook.seen} == {os.SCHED_OTHER}
    assert result.priority == 0 and result.priority_refused is None


def test_smhw_play_takes_priority_and_the_summary_says_what_the_loop_ran_at(
    tmp_path: Path, serve: Servers
) -> None:
    pty = serve("--servo", "1=xl430-w250", "--servo", "2=xl430-w250", "--servo", "3=xl330-m288",
                "--servo", "4=xl330-m288", "--baud", "1000000")  # fmt: skip
    r = subprocess.run(
        [SMHW, "play", str(REACH), "--config", str(ARM), "--bus", f"dynamixel://{pty}", "--duration", "0.3",
         "--quiet", "--priority", "20"],
        capture_output=True, text=True, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    said = " ".join(r.stdout.split())  # the summary wraps at 80 columns wherever its numbers end
    if "not permitted" in said:  # no right to it here: said, and the show still ran
        assert "the show ran with the normal scheduler" in said
    else:
        assert "real-time priority 20 (SCHED_FIFO)" in said
    bad = subprocess.run(
        [SMHW, "play", str(REACH), "--config", str(ARM), "--bus", "sim", "--priority", "120"],
        capture_output=True, text=True, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert bad.returncode != 0 and "--priority" in bad.stderr and "1..99" in bad.stderr


def test_a_refused_priority_is_a_warning_in_the_summary() -> None:
    arm = load_puppet(ARM)
    sims, _ = sims_for(arm)
    _, result = run_show(arm, load_targets(REACH, arm.body), sims, duration=0.2)
    refused = "real-time priority 20 not permitted: run as root, or give your user a real-time limit"
    console = Console(record=True, width=200)
    print_summary(replace(result, priority_refused=refused), console)
    text = console.export_text()
    assert f"warning: {refused}; the show ran with the normal scheduler" in text
    assert "SCHED_FIFO" not in text


@needs_rt
def test_smhw_sim_serve_priority_serves_at_that_priority(serve: Servers) -> None:
    pty = serve("--servo", "1=xl430-w250", "--priority", "25")
    proc = serve.procs[pty]
    assert os.sched_getscheduler(proc.pid) == os.SCHED_FIFO
    assert os.sched_getparam(proc.pid).sched_priority == 25


def test_a_show_whose_priority_is_refused_runs_with_the_normal_scheduler_and_says_so(
    tmp_path: Path, serve: Servers
) -> None:
    """The port is opened as the test's user; the show runs as a user the kernel refuses."""
    pty = serve("--servo", "1=xl430-w250", "--servo", "2=xl430-w250", "--servo", "3=xl330-m288",
                "--servo", "4=xl330-m288", "--baud", "1000000")  # fmt: skip
    arm = load_puppet(ARM)
    targets = load_targets(REACH, arm.body)
    session = Session(arm, {"main": f"dynamixel://{pty}"}, priority=20)

    def work() -> str:
        result = play_session(session, targets, duration=0.3)
        return f"{result.reason}|{result.priority}|{result.priority_refused}"

    try:
        reason, priority, refused = unprivileged(work).split("|")
    finally:
        session.close()
    assert (reason, priority) == ("finished", "0")
    assert refused.startswith("real-time priority 20 not permitted: run as root, or give your user")


def test_a_show_on_hardware_missing_many_deadlines_is_told_about_the_priority() -> None:
    arm = load_puppet(ARM)
    sims, _ = sims_for(arm)
    _, result = run_show(arm, load_targets(REACH, arm.body), sims, duration=0.2)
    busy = replace(result.timing, cycles=1000, overruns=25)  # 2.5 %: a host with other work
    quiet = replace(result.timing, cycles=1000, overruns=5)

    def text(**changes: object) -> str:
        console = Console(record=True, width=300)
        print_summary(replace(result, **changes), console)  # type: ignore[arg-type]
        return console.export_text()

    hint = "2.5 % of the deadlines were missed; if other programs want the CPU, --priority 50"
    assert hint in text(virtual=False, timing=busy)
    assert "--priority" not in text(virtual=False, timing=quiet)  # 0.5 %: nothing to say
    assert "--priority" not in text(virtual=False, timing=busy, priority=50)  # already asked for
    assert "--priority" not in text(virtual=True, timing=busy)  # the virtual clock's timing
    refused = "real-time priority 50 not permitted: run as root"
    assert "--priority 50 (runtime" not in text(virtual=False, timing=busy, priority_refused=refused)


def test_deadlines_missed_by_retries_point_at_the_bus_not_the_cpu() -> None:
    """Overruns that come with as many retried exchanges are the bus waiting out reply timeouts (a
    noisy cable): the hint names the cable, not --priority. The summary also counts the deadlines
    skipped, and a run stopped in the ramp in says so rather than 't = 0.00 s'."""
    arm = load_puppet(ARM)
    sims, _ = sims_for(arm)
    _, result = run_show(arm, load_targets(REACH, arm.body), sims, duration=0.2)
    busy = replace(result.timing, cycles=1000, overruns=25, skipped=40)
    noisy = tuple(replace(s, retries=5) for s in result.servos)  # 20 exchanges retried, 25 overruns

    def text(**changes: object) -> str:
        console = Console(record=True, width=300)
        print_summary(replace(result, **changes), console)  # type: ignore[arg-type]
        return console.export_text()

    out = text(virtual=False, timing=busy, servos=noisy, exchanges_retried=20)
    assert "2.5 % of the deadlines were missed, and exchanges were tried again 20 times" in out
    assert "check the cable" in out and "--priority" not in out
    assert "overruns 25 (2.50 %, 40 deadlines skipped)" in out
    assert "--priority 50" in text(virtual=False, timing=busy)  # no retries: the host
    assert "deadlines skipped" not in text()
    early = text(show_started=False, reason="interrupted")
    assert f"interrupted during the ramp in, before the show ({result.duration:.2f} s) began" in early


def test_the_servo_table_fits_an_80_column_terminal() -> None:
    """Piped output and a default terminal are 80 columns: every servo's bus:id and figures must
    be there whole (the table used to cut 'right:1' to 'right…' and its headers to 'tracki…')."""
    signer = load_puppet(ARM.parents[3] / "configs" / "signer.toml")
    sims = simulated_buses(signer, faults="unplug@3:0.5s")
    _, result = run_show(signer, [], sims, duration=0.6)
    console = Console(record=True, width=80)
    print_summary(result, console)
    text = console.export_text()
    assert "…" not in text, text
    for s in result.servos:
        assert f"{s.bus}:{s.id}" in text
    assert "no reply" in text  # the fault column is there when a servo failed
