"""The garbage-collection pacer: off during a real-time show, collecting only in a cycle's slack,
and the interpreter's own setting restored afterwards."""

from __future__ import annotations

import gc
import weakref

from smhw.runtime.gcpause import GcPacer


class Node:
    me: object


def test_collects_only_in_slack_and_restores_the_collector() -> None:
    assert gc.isenabled()
    pacer = GcPacer(True, min_slack=1e-3, middle_every=2)
    pacer.begin()
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        pacer.idle(0.5e-3)  # not enough time left: nothing
        assert pacer.collections == 0
        node = Node()
        node.me = node  # a reference cycle only the collector can free
        ref = weakref.ref(node)
        del node
        assert ref() is not None  # the collector is off: the cycle stays
        pacer.idle(2e-3)
        assert pacer.collections == 1 and ref() is None
        pacer.idle(2e-3)
        assert pacer.collections == 2
    finally:
        pacer.end()
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_a_disabled_pacer_changes_nothing() -> None:
    pacer = GcPacer(False)
    pacer.begin()
    pacer.idle(1.0)
    assert gc.isenabled() and pacer.collections == 0 and gc.get_freeze_count() == 0
    pacer.end()


def test_a_collector_the_caller_switched_off_stays_off() -> None:
    gc.disable()
    try:
        pacer = GcPacer(True)
        pacer.begin()
        pacer.end()
        assert not gc.isenabled()
    finally:
        gc.enable()
