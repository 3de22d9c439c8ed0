"""Keep DDS on this machine.

Every entry point (CLI, node ``main``, tests) calls :func:`configure_dds_environment` before
``rclpy.init``: it sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (unicast discovery on
127.0.0.1 plus shared memory) and the Fast DDS RMW unless the user already chose them.
"""

from __future__ import annotations

import os

DEFAULTS = {
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
    "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
}


def configure_dds_environment(domain_id: int | None = None) -> dict[str, str]:
    """Set the localhost-only defaults (never overriding the user); returns what is in force."""
    for key, value in DEFAULTS.items():
        os.environ.setdefault(key, value)
    if domain_id is not None:
        os.environ.setdefault("ROS_DOMAIN_ID", str(domain_id))
    return {k: os.environ[k] for k in (*DEFAULTS, "ROS_DOMAIN_ID") if k in os.environ}
