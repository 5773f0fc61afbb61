"""Real-time scheduling of a node's process (``pcaif_ros.realtime_scheduling``, the nodes'
``thread_priority``, ``lock_memory`` and ``cpu_affinity``): the request is validated; applied, it
puts every thread of the process under SCHED_FIFO at the priority (threads made before and after);
what the OS refuses comes back as a sentence naming the setting, and nothing is raised. Each
application runs in a child process, so that this test process keeps its own scheduling."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from pcaif_ros.realtime_scheduling import SchedulingRequest, parse_cpus

pytestmark = pytest.mark.unit

CHILD = textwrap.dedent("""
    import json, os, sys, threading
    from pcaif_ros.realtime_scheduling import SchedulingRequest, apply_scheduling
    req = json.loads(sys.argv[1])
    if req.pop("nobody"):
        os.setgroups([]); os.setgid(65534); os.setuid(65534)   # no CAP_SYS_NICE, rtprio limit of the user
    before = threading.Event(); stop = threading.Event()
    t = threading.Thread(target=lambda: (before.set(), stop.wait()), daemon=True); t.start(); before.wait()
    done = apply_scheduling(SchedulingRequest(req["priority"], req["lock_memory"], tuple(req["cpus"])))
    after = []
    t2 = threading.Thread(target=lambda: after.append(os.sched_getscheduler(0))); t2.start(); t2.join()
    def policy(tid):  # None for a thread that ended since the listing (t2's id can outlive its join briefly)
        try:
            return [os.sched_getscheduler(int(tid)), os.sched_getparam(int(tid)).sched_priority]
        except ProcessLookupError:
            return None
    threads = {tid: policy(tid) for tid in os.listdir("/proc/self/task")}
    threads = {tid: v for tid, v in threads.items() if v is not None}
    stop.set(); t.join()
    print(json.dumps({"applied": done.applied, "failed": done.failed, "threads": threads, "made_after": after[0],
                      "cpus": sorted(os.sched_getaffinity(0))}))
""")


def _child(priority: int = 0, lock_memory: bool = False, cpus: tuple[int, ...] = (), nobody: bool = False) -> dict:
    arg = json.dumps({"priority": priority, "lock_memory": lock_memory, "cpus": list(cpus), "nobody": nobody})
    p = subprocess.run([sys.executable, "-c", CHILD, arg], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def _fifo_allowed() -> bool:
    p = subprocess.run(["chrt", "-f", "10", "true"], capture_output=True)
    return p.returncode == 0


def test_the_request_is_validated():
    assert parse_cpus("") == () and parse_cpus(" 1 ") == (1,) and parse_cpus("0, 1") == (0, 1)
    for bad, why in (("a", "comma-separated"), ("0,,1", "comma-separated"), ("-1", "comma-separated"),
                     ("1,1", "twice")):
        with pytest.raises(ValueError, match=why):
            parse_cpus(bad)
    with pytest.raises(ValueError, match="thread_priority: 100 is outside"):
        SchedulingRequest(priority=100)
    assert SchedulingRequest().empty and not SchedulingRequest(priority=1).empty


@pytest.mark.skipif(not _fifo_allowed(), reason="this OS refuses SCHED_FIFO to this user (chrt -f 10 true fails)")
def test_every_thread_runs_fifo_at_the_priority_and_threads_made_later_inherit_it():
    out = _child(priority=10)
    assert out["failed"] == [] and out["applied"] == ["SCHED_FIFO 10"]
    assert len(out["threads"]) >= 2  # the main thread and the one made before
    assert all(v == [os.SCHED_FIFO, 10] for v in out["threads"].values()), out["threads"]
    assert out["made_after"] == os.SCHED_FIFO
    plain = _child()  # priority 0: the OS's default scheduler, untouched
    assert all(v[0] == os.SCHED_OTHER for v in plain["threads"].values()) and plain["applied"] == []


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to become a user without CAP_SYS_NICE")
def test_what_the_os_refuses_is_named_and_the_process_runs_on():
    out = _child(priority=50, nobody=True, cpus=(min(os.sched_getaffinity(0)),))
    assert out["applied"] == [f"CPUs {min(os.sched_getaffinity(0))}"]  # what the OS allows is applied all the same
    assert len(out["failed"]) == 1 and out["failed"][0].startswith("thread_priority 50 (SCHED_FIFO) refused by the OS")
    assert "ulimit -r" in out["failed"][0]
    assert all(v[0] == os.SCHED_OTHER for v in out["threads"].values())
    cpu = max(os.sched_getaffinity(0)) + 64  # no such CPU here
    bad = _child(cpus=(cpu,))
    assert len(bad["failed"]) == 1 and bad["failed"][0].startswith(f"cpu_affinity {cpu} refused by the OS")
    assert bad["cpus"] == sorted(os.sched_getaffinity(0))


def test_the_cpus_and_the_memory_lock_are_applied():
    cpu = min(os.sched_getaffinity(0))
    out = _child(cpus=(cpu,), lock_memory=os.geteuid() == 0)
    assert out["failed"] == [] and out["cpus"] == [cpu]
    assert out["applied"] == [f"CPUs {cpu}"] + ["memory locked"] * (os.geteuid() == 0)
