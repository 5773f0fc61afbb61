"""The graph stops in order: the nodes first, the recorder (``stop_last``) after they have exited,
so that what a stopping node still had in flight reaches the bag."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from pcaif_graph.processes import GraphProcesses

CHILD = """
import signal, sys, time
out = sys.argv[1]
def stop(signum, frame):
    with open(out, "w") as f:
        f.write(repr(time.time()))
    time.sleep(float(sys.argv[2]))  # a node flushing its last messages
    with open(out, "a") as f:
        f.write(" " + repr(time.time()))
    sys.exit(0)
signal.signal(signal.SIGINT, stop)
open(out + ".ready", "w").close()
while True:
    time.sleep(0.05)
"""


def _times(path: Path) -> tuple[float, float]:
    got, left = path.read_text().split()
    return float(got), float(left)


def test_the_recorder_is_stopped_after_every_node_has_exited(tmp_path):
    procs = GraphProcesses({}, log_dir=tmp_path / "logs", prefer_install=False)
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    files = {name: tmp_path / f"{name}.times" for name in ("node_a", "node_b", "recorder")}
    for name in ("recorder", "node_a", "node_b"):  # the recorder started first, as in the graph
        procs.start_process(name, [sys.executable, str(script), str(files[name]), "0.5" if name == "node_b" else "0"],
                            stop_last=name == "recorder")
    deadline = time.monotonic() + 30
    while not all(Path(str(f) + ".ready").exists() for f in files.values()):
        assert time.monotonic() < deadline, "the child processes did not start"
        time.sleep(0.05)
    codes = procs.stop(timeout=10, last_timeout=10)
    assert codes == {"recorder": 0, "node_a": 0, "node_b": 0}
    recorder_signalled, _ = _times(files["recorder"])
    for node in ("node_a", "node_b"):
        _, node_exited = _times(files[node])
        assert node_exited <= recorder_signalled, f"the recorder was stopped before {node} had finished"
