"""The graph's ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, the ROS convention) in real
time: one :class:`DiagnosticsOut` per node, one status name per node (``"<node>: step
deadlines"``), level OK or WARN (a missed step), key-value pairs of the step's numbers."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from pcaif_ros.writer import Writer

__all__ = ["DiagnosticsOut", "HARDWARE_ID"]

HARDWARE_ID = "pcaif"


class DiagnosticsOut:
    """Publishes the statuses of one node's step deadlines on a writer of ``/diagnostics``."""

    def __init__(self, writer: Writer, node: str) -> None:
        self.writer = writer
        self.name = f"{node}: step deadlines"

    def publish(self, stamp_ns: int, message: str, values: Mapping[str, Any], warn: bool = False) -> None:
        """One status (WARN when ``warn``: a missed step) stamped ``stamp_ns`` (the system clock)."""
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        msg.status = [DiagnosticStatus(level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK, name=self.name,
                                       message=message, hardware_id=HARDWARE_ID,
                                       values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])]
        self.writer.publish(msg)
