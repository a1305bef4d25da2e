"""The real-time loops' scheduling: SCHED_FIFO where permitted, else a stated fallback; the
process's scheduling restored afterwards; no automatic garbage collection inside the loop."""

import gc
import os

import pytest

from nfvs_drake.runs import realtime_scheduling as rs

linux = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no POSIX real-time scheduling here")


@linux
def test_a_refused_fifo_falls_back_and_says_why(monkeypatch):
    def refuse(*_):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    policy = rs.realtime_scheduling(20, os.nice(0))  # the niceness it has: always permitted
    assert policy.policy == "SCHED_OTHER" and "CAP_SYS_NICE" in policy.fallback
    assert "SCHED_OTHER niceness" in policy.describe() and "not permitted" in policy.describe()


@linux
def test_a_refused_niceness_is_said_too(monkeypatch):
    monkeypatch.setattr(os, "sched_setscheduler", lambda *_: (_ for _ in ()).throw(PermissionError(1, "no")))

    def nice(inc):
        if inc:
            raise PermissionError(1, "no")
        return 0
    monkeypatch.setattr(os, "nice", nice)
    policy = rs.realtime_scheduling(20, -5)
    assert policy.policy == "SCHED_OTHER" and "refused too" in policy.fallback


@linux
def test_scheduled_restores_the_callers_scheduling():
    before = os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, os.nice(0)
    with rs.scheduled(rs.CONTROLLER_FIFO_PRIORITY, os.nice(0)) as policy:
        if policy.policy == "SCHED_FIFO":
            assert os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0) == os.SCHED_FIFO
            assert os.sched_getparam(0).sched_priority == rs.CONTROLLER_FIFO_PRIORITY
    assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, os.nice(0)) == before


def test_quiet_gc_switches_the_collector_off_inside_and_restores_it():
    assert gc.isenabled()
    with rs.quiet_gc():
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        before = rs.collect_when_idle.collections
        rs.collect_when_idle(0.0)  # no idle time: nothing
        assert rs.collect_when_idle.collections == before
        rs.collect_when_idle.last = 0.0
        rs.collect_when_idle(0.004)  # idle time left: the young generation
        assert rs.collect_when_idle.collections == before + 1
    assert gc.isenabled() and gc.get_freeze_count() == 0
