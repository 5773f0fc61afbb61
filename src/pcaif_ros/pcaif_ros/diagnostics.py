"""The graph's ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, the ROS convention) in real
time: one :class:`DiagnosticsOut` per node, one status name per node (``"<node>: step
deadlines"``), level OK or WARN (a missed step), key-value pairs of the step's numbers. The
message is made once and refilled (the arm sends one every step, on the steps' critical path)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from pcaif_ros.writer import Writer

__all__ = ["DiagnosticsOut", "HARDWARE_ID"]

HARDWARE_ID = "pcaif"


class DiagnosticsOut:
    """Publishes the statuses of one node's step deadlines on a writer of ``/diagnostics``, with
    the values of ``keys`` (in that order)."""

    def __init__(self, writer: Writer, node: str, keys: Sequence[str]) -> None:
        self.writer = writer
        self.name = f"{node}: step deadlines"
        self.keys = tuple(keys)
        self.values = [KeyValue(key=k, value="") for k in self.keys]
        self.status = DiagnosticStatus(name=self.name, hardware_id=HARDWARE_ID, values=self.values)
        self.msg = DiagnosticArray(status=[self.status])

    def publish(self, stamp_ns: int, message: str, values: Mapping[str, Any], warn: bool = False) -> None:
        """One status (WARN when ``warn``: a missed step) stamped ``stamp_ns`` (the system clock);
        ``values``: one per key (KeyError otherwise)."""
        if not self.writer.heard:
            return
        self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self.status.level = DiagnosticStatus.WARN if warn else DiagnosticStatus.OK
        self.status.message = message
        for kv, key in zip(self.values, self.keys):
            kv.value = str(values[key])
        self.writer.publish(self.msg)
