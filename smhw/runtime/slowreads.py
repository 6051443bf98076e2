"""The slow registers: voltage and temperature, and torque enable, read every ``slow_every`` cycles.

They feed the watchdog's overheating, input-voltage and torque-off checks, which need no news every
cycle, so they are read in chunks (:func:`slow_schedule`: as many servos as one read can cover in
:data:`SLOW_BUDGET` of the period on the wire), one chunk falling due per slow cycle
(:func:`due_slot`). Where the bus reads different registers from different servos in one
transaction (Dynamixel's BULK_READ) and the chunk's registers follow Present Position closely
(X series: voltage and temperature, 144-146, after position at 132), the chunk is folded into
that cycle's position read (:func:`fold_runs`): no second transaction, so no second USB latency.
Any other chunk that falls due waits in its bus's :class:`SlowQueue` for a cycle with time for
it. The reads themselves are the session's (``Session._read``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

from smhw.drivers import UnsupportedError
from smhw.runtime.buses import Link, wire_time
from smhw.runtime.config import Puppet
from smhw.servos import ServoModel

Slot = tuple[tuple[str, ...], frozenset[int]]
"""One slow read: the registers (a contiguous run) and the servo IDs."""

SLOW_BUDGET = 0.2
"""Share of a cycle's period one slow read may take on the wire."""
SLOW_GUARD = 0.1
"""Share of the period a cycle must still have to spare after a slow read and the rest of its work
(both their recent medians) for the read to run in it."""
FOLD_MAX = 16
"""Longest run of bytes, from Present Position on, that a folded slow read asks of one servo."""
SLOW_HISTORY = 16
"""How many recent slow reads of a bus (and cycles) those medians are taken over."""


def slow_slots(groups: Sequence[tuple[str, ...]], ids: Sequence[int], size: int) -> list[Slot]:
    """The slow reads of one bus as (registers, servo IDs) slots of at most ``size`` servos, one
    slot per slow cycle (:func:`due_slot` spreads them over the ``slow_every`` window)."""
    if not groups or not ids:
        return []
    size = max(1, size)
    parts = [frozenset(ids[j : j + size]) for j in range(0, len(ids), size)]
    return [(names, part) for names in groups for part in parts]


def slow_schedule(puppet: Puppet, link: Link, period: float) -> list[Slot]:
    """The bus's slow reads as slots (:func:`slow_slots`) of as many servos as one read can cover
    in at most :data:`SLOW_BUDGET` of the period on the wire (at least 1).

    Why: a slow read of every servo at once is a whole extra group transaction in one cycle (4
    Dynamixels' voltage and temperature: ~0.75 ms at 1 Mbps, more than a 500 Hz cycle's slack), so
    it is split into chunks that fit. Each servo is still read once per ``slow_every`` cycles when
    the window has a cycle for every chunk; when it has not (a fast loop, a long chain, a small
    ``slow_every``), the schedule takes longer rather than make a cycle late.
    """
    groups = slow_groups(puppet, link)
    if not groups or not link.servos:
        return slow_slots(groups, link.ids, 1)
    model = puppet.servos[link.servos[0]].model
    data = max(sum(model.register(name).size for name in names) for names in groups)
    budget = SLOW_BUDGET * period
    n = 1
    try:
        while n < len(link.servos):
            wire = wire_time(puppet, link, link.bus.group_read_bytes(n + 1, data), n + 1)
            if wire > budget:
                break
            n += 1
    except UnsupportedError:  # a plugin driver that does not say: one servo at a time
        n = 1
    return slow_slots(groups, link.ids, n)


def slow_groups(puppet: Puppet, link: Link) -> list[tuple[str, ...]]:
    """Slow registers of a bus, as runs that one sync read can fetch: (voltage, temperature), torque."""
    model = puppet.servos[link.servos[0]].model
    groups: list[tuple[str, ...]] = []
    power = [model.role("present_voltage"), model.role("present_temperature")]
    regs = [r for r in power if r is not None]
    if len(regs) == 2 and regs[0].address + regs[0].size == regs[1].address:
        groups.append((regs[0].name, regs[1].name))
    else:
        groups += [(r.name,) for r in regs]
    torque = model.role("torque_enable")
    if torque is not None:
        groups.append((torque.name,))
    return groups


class Recent:
    """What a recurring step took lately: the median of the last :data:`SLOW_HISTORY`."""

    def __init__(self) -> None:
        self._took: deque[float] = deque(maxlen=SLOW_HISTORY)

    def add(self, seconds: float) -> None:
        self._took.append(seconds)

    def expected(self) -> float:
        """s (0 until something has been timed)."""
        if not self._took:
            return 0.0
        return sorted(self._took)[len(self._took) // 2]


class SlowQueue:
    """One bus's slow reads that came due and wait for a cycle with time for them.

    Why: a slow read is a second transaction in its cycle (on a USB adapter or a pty, a second
    round trip of ~0.5 ms). It runs right after the position read, when the wire is free, but only
    if the time left before the next deadline covers what such reads and the rest of a cycle took
    lately (medians) and :data:`SLOW_GUARD` of the period: a cycle whose read ran long is not
    pushed into an overrun. A read that has waited ``patience`` cycles runs anyway, so the
    watchdog's slow checks keep a bounded delay.
    """

    def __init__(self, patience: int) -> None:
        self.patience = max(1, patience)
        self.due: deque[tuple[int, int]] = deque()
        """(slot, cycle it came due), oldest first."""
        self.cost = Recent()
        self.postponed = 0
        """Cycles in which a waiting read did not fit."""

    def add(self, slot: int, k: int) -> None:
        if all(s != slot for s, _ in self.due):
            self.due.append((slot, k))

    def next(self, k: int, left: float) -> int | None:
        """The slot to read now with ``left`` s to spare in this cycle, or None (wait)."""
        if not self.due:
            return None
        slot, since = self.due[0]
        if k - since >= self.patience or left >= self.cost.expected():
            self.due.popleft()
            return slot
        self.postponed += 1
        return None


def due_slot(k: int, every: int, slots: int) -> int | None:
    """The slot that falls due in cycle ``k`` when ``slots`` slots share each window of ``every``
    cycles (None: none this cycle); with more slots than cycles, one every cycle."""
    if slots == 0:
        return None
    if every < slots:
        return k % slots
    for g in range(slots):
        if k % every == (g * every) // slots:
            return g
    return None


def fold_run(model: ServoModel, names: Sequence[str], position: str) -> tuple[str, ...] | None:
    """The contiguous run of registers from ``position`` through the last of ``names`` (all of
    them in it), if there is one of at most :data:`FOLD_MAX` bytes; else None."""
    if position not in model.registers or any(n not in model.registers for n in names):
        return None  # a model on a mixed bus without these registers: read apart, as before
    start = model.register(position)
    wanted = [model.register(n) for n in names]
    end = max(r.address + r.size for r in wanted)
    if min(r.address for r in wanted) < start.address or end - start.address > FOLD_MAX:
        return None
    by_address = {r.address: r for r in model.registers.values()}
    run = []
    at = start.address
    while at < end:
        reg = by_address.get(at)
        if reg is None:  # a gap in the table: not one run
            return None
        run.append(reg.name)
        at += reg.size
    return tuple(run) if at == end else None


def fold_runs(
    puppet: Puppet, link: Link, slots: Sequence[Slot], position: str
) -> list[tuple[str, ...] | None]:
    """Per slot, the run a folded read asks of the slot's servos (None: that slot is read apart).

    Only on a bus whose mixed group read is one transaction (``BULK_IN_ONE``), and only where every
    model on the bus has the same run at the same addresses."""
    if not link.bus.BULK_IN_ONE or not link.servos:
        return [None] * len(slots)
    models = list({puppet.servos[i].model.name: puppet.servos[i].model for i in link.servos}.values())
    out: list[tuple[str, ...] | None] = []
    for names, _ in slots:
        run = fold_run(models[0], names, position)
        for m in models[1:]:
            if run is None or fold_run(m, names, position) != run:
                run = None
                break
            if any(m.register(n).address != models[0].register(n).address for n in run):
                run = None
                break
        out.append(run)
    return out
