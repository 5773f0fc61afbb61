"""The machine-wide lease of a graph's namespace in a ROS domain: one runner at a time holds it, a
second is told who holds it, and it is free again when the holder lets go or ends (even killed)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

from pcaif_graph.namespace_lease import lease_namespace

from ros_domains import domain_id

TRY = ("import sys; from pcaif_graph.namespace_lease import lease_namespace; "
       "r = lease_namespace(int(sys.argv[1]), sys.argv[2]); print(r if isinstance(r, str) else 'leased')")


def _try(dom: int, ns: str) -> str:
    return subprocess.run([sys.executable, "-c", TRY, str(dom), ns], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_one_runner_holds_a_namespace_and_the_next_is_told_who():
    dom = domain_id()
    lease = lease_namespace(dom, "/pcaif")
    assert not isinstance(lease, str), lease
    try:
        assert _try(dom, "/pcaif") == f"pcaif graph run, pid {os.getpid()} on this machine holds it"
        assert _try(dom, "/other") == "leased"  # another namespace, or another domain, is another lease
        assert _try(domain_id(), "/pcaif") == "leased"
    finally:
        lease.release()
    assert _try(dom, "/pcaif") == "leased"


def test_a_killed_holder_leaves_the_namespace_free():
    dom = domain_id()
    holder = subprocess.Popen([sys.executable, "-c", TRY + "; sys.stdout.flush(); sys.stdin.read()", str(dom), "/pcaif"],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "leased"
        assert _try(dom, "/pcaif") == f"pcaif graph run, pid {holder.pid} on this machine holds it"
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(10)
    assert _try(dom, "/pcaif") == "leased"
