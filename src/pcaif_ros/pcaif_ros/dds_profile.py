"""The Fast DDS profile the graph's processes run with: a writer heartbeat every 0.1 s instead of
Fast DDS's 3 s. A reliable reader acknowledges, and asks for what it missed, only when a heartbeat
comes: with 3 s, a sample dropped on a loaded machine reaches its reader seconds late, and a node
that waits at shutdown for its readers to acknowledge (``node_base.flush_publishers``) waits up to
3 s. Everything else (history, reliability, durability) stays what the ROS QoS of each endpoint
says; Fast DDS reads the file named by ``FASTRTPS_DEFAULT_PROFILES_FILE``."""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

__all__ = ["PROFILE_ENV", "HEARTBEAT_PERIOD_NS", "PROFILE_XML", "with_dds_profile"]

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
HEARTBEAT_PERIOD_NS = 100_000_000
PROFILE_XML = f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- written by pcaif_ros.dds_profile: the default writer of every participant of the graph -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="pcaif_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>{HEARTBEAT_PERIOD_NS}</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""


def with_dds_profile(env: MutableMapping[str, str], directory: str | os.PathLike[str]) -> MutableMapping[str, str]:
    """Write the profile into ``directory`` and name it in ``env``; a profile the user set already
    (``FASTRTPS_DEFAULT_PROFILES_FILE``) is left as it is. Returns ``env``."""
    if env.get(PROFILE_ENV):
        return env
    path = Path(directory) / "fastdds_profile.xml"
    tmp = path.with_suffix(".xml.tmp")
    tmp.write_text(PROFILE_XML)
    os.replace(tmp, path)
    env[PROFILE_ENV] = str(path)
    return env
