"""The ``--qos-*`` options of ``ros2 topic pub`` (ros2topic.api.add_qos_arguments): a preset
profile and overrides of its policies, by rclpy's short keys."""

from __future__ import annotations

import argparse
import copy

from rclpy.duration import Duration
from rclpy.qos import (
    QoSDurabilityPolicy,
    QoSHistoryPolicy,
    QoSLivelinessPolicy,
    QoSPresetProfiles,
    QoSProfile,
    QoSReliabilityPolicy,
)

__all__ = ["add_qos_arguments", "qos_profile_from_args"]


def add_qos_arguments(parser: argparse.ArgumentParser, verb: str, default_profile: str) -> None:
    parser.add_argument("--qos-profile", choices=QoSPresetProfiles.short_keys(), default=default_profile,
                        help=f"Quality of service preset profile to {verb} with (default: {default_profile})")
    parser.add_argument("--qos-depth", metavar="N", type=int,
                        help=f"Queue size setting to {verb} with (overrides depth value of --qos-profile option)")
    parser.add_argument("--qos-history", choices=QoSHistoryPolicy.short_keys(),
                        help=f"History of samples setting to {verb} with (overrides --qos-profile)")
    parser.add_argument("--qos-reliability", choices=QoSReliabilityPolicy.short_keys(),
                        help=f"Quality of service reliability setting to {verb} with (overrides --qos-profile)")
    parser.add_argument("--qos-durability", choices=QoSDurabilityPolicy.short_keys(),
                        help=f"Quality of service durability setting to {verb} with (overrides --qos-profile)")
    parser.add_argument("--qos-liveliness", choices=QoSLivelinessPolicy.short_keys(),
                        help=f"Quality of service liveliness setting to {verb} with (overrides --qos-profile)")
    parser.add_argument("--qos-liveliness-lease-duration-seconds", type=float,
                        help=f"Quality of service liveliness lease duration setting to {verb} with")


def qos_profile_from_args(args: argparse.Namespace) -> QoSProfile:
    """The preset of ``--qos-profile`` (a copy) with the overrides applied, as ros2topic does."""

    profile: QoSProfile = copy.copy(QoSPresetProfiles.get_from_short_key(args.qos_profile))
    if args.qos_history:
        profile.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_durability:
        profile.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_reliability:
        profile.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_liveliness:
        profile.liveliness = QoSLivelinessPolicy.get_from_short_key(args.qos_liveliness)
    lease = args.qos_liveliness_lease_duration_seconds
    if lease and lease >= 0:
        profile.liveliness_lease_duration = Duration(seconds=lease)
    if args.qos_depth and args.qos_depth >= 0:
        profile.depth = args.qos_depth
    elif profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 0:
        profile.depth = 1
    return profile
