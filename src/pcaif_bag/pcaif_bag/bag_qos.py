"""The QoS of a bag's connections: what a recorder stores of a publisher's offered profile
(rclpy ``QoSProfile`` -> rosbags ``Qos``, as rosbag2 writes it) and what a replay offers from it
(rosbags ``Qos`` -> rclpy ``QoSProfile``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from pcaif_bag.typesupport import NS_PER_S

if TYPE_CHECKING:  # rclpy only where a bag meets a live graph (info and export run without it)
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile

__all__ = ["qos_from_rosbags", "qos_to_rosbags"]

_INFINITE_NS = 2**63 - 1


def _ns_to_time(ns: int) -> QosTime:
    ns = int(ns)
    if ns >= _INFINITE_NS or ns < 0:
        return QosTime(9223372036, 854775807)  # RMW_DURATION_INFINITE, as rosbag2 writes it
    return QosTime(*divmod(ns, NS_PER_S))


def _time_to_ns(t: QosTime) -> int:
    ns = int(t.sec) * NS_PER_S + int(t.nsec)
    return min(ns, _INFINITE_NS)


def qos_to_rosbags(profile: QoSProfile) -> Qos:
    """rclpy ``QoSProfile`` (as offered by a publisher) -> rosbags ``Qos``."""
    def enum(cls: Any, value: int) -> Any:
        try:
            return cls(int(value))
        except ValueError:
            return cls.UNKNOWN

    return Qos(
        enum(QosHistory, profile.history),
        int(profile.depth),
        enum(QosReliability, profile.reliability),
        enum(QosDurability, profile.durability),
        _ns_to_time(profile.deadline.nanoseconds),
        _ns_to_time(profile.lifespan.nanoseconds),
        enum(QosLiveliness, profile.liveliness),
        _ns_to_time(profile.liveliness_lease_duration.nanoseconds),
        bool(profile.avoid_ros_namespace_conventions),
    )


def qos_from_rosbags(qos: Qos, min_depth: int = 0) -> QoSProfile:
    """rosbags ``Qos`` (a recorded offered profile) -> rclpy ``QoSProfile`` for a publisher.
    Unknown / system-default policies become reliable, volatile, keep-last; the depth is at least
    ``min_depth`` (a replay publishes faster than the original, so it keeps more)."""
    from rclpy.duration import (
        Duration,  # lazy: ROS only where the bag meets a live graph; info/export run without
    )
    from rclpy.qos import (  # lazy: ROS only where the bag meets a live graph; info/export run without
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    def pick(cls: Any, value: Any, default: Any) -> Any:
        v = int(value.value)
        try:
            p = cls(v)
        except ValueError:
            return default
        return default if p.name in ("UNKNOWN", "SYSTEM_DEFAULT", "BEST_AVAILABLE") else p

    def dur(t: QosTime) -> Duration:
        ns = _time_to_ns(t)
        return Duration(nanoseconds=0) if ns >= _INFINITE_NS else Duration(nanoseconds=ns)

    history = pick(HistoryPolicy, qos.history, HistoryPolicy.KEEP_LAST)
    depth = max(int(qos.depth), int(min_depth), 1)
    return QoSProfile(
        history=history,
        depth=depth,
        reliability=pick(ReliabilityPolicy, qos.reliability, ReliabilityPolicy.RELIABLE),
        durability=pick(DurabilityPolicy, qos.durability, DurabilityPolicy.VOLATILE),
        deadline=dur(qos.deadline),
        lifespan=dur(qos.lifespan),
        liveliness=pick(LivelinessPolicy, qos.liveliness, LivelinessPolicy.AUTOMATIC),
        liveliness_lease_duration=dur(qos.liveliness_lease_duration),
    )
