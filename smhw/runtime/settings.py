"""Servo settings the runtime brings to the config's values before torque is enabled.

Why: a factory-fresh Dynamixel waits 500 µs (Return Delay Time 250 x 2 µs) before every reply, so
a 4-servo SYNC_READ at 1 Mbps takes about 1.7 ms instead of 0.8 ms and a 500 Hz loop cannot
keep its period. LeRobot sets it to 0 on every connection; smhw does the same by default
(``return_delay`` in a bus's config section, seconds; ``return_delay = "keep"`` leaves the
servos' own setting). Only a value that differs is written, so the EEPROM is not rewritten at every
start. A servo whose torque is already on (left holding by an earlier run) is not touched: its
EEPROM cannot be written without letting go of the pose, so it gets a warning instead.
"""

from __future__ import annotations

import logging

from smhw.runtime.checks import CheckContext, Finding

log = logging.getLogger(__name__)


def apply_return_delay(ctx: CheckContext) -> list[Finding]:
    """Write each bus's ``return_delay`` to its servos where it differs; returns warnings."""
    puppet = ctx.puppet
    findings: list[Finding] = []
    for link in ctx.links:
        wanted = puppet.buses[link.name].return_delay
        if wanted == "keep":
            continue
        for i in link.servos:
            s = puppet.servos[i]
            reg = s.model.role("return_delay_time")
            torque = s.model.role("torque_enable")
            if reg is None or reg.scale is None:
                continue
            raw = round(wanted / reg.scale)
            current = ctx.read(s, reg.name)
            if current == raw:
                continue
            if torque is not None and ctx.read(s, torque.name):
                findings.append(
                    Finding(
                        "warning",
                        s.name,
                        f"{s.label}: Return Delay Time is {current * reg.scale * 1e6:.0f} µs, not "
                        f"{wanted * 1e6:.0f} µs, and torque is on, so it was left (turn torque off and "
                        "start again to set it)",
                    )
                )
                continue
            ctx.write(s, reg.name, raw)
            log.info(
                "%s: Return Delay Time %.0f -> %.0f µs",
                s.label,
                current * reg.scale * 1e6,
                raw * reg.scale * 1e6,
            )
    return findings
