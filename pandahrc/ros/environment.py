"""Keep DDS on this machine.

Every entry point (CLI, node ``main``, tests) calls :func:`configure_dds_environment` before
``rclpy.init``. It chooses the Fast DDS RMW unless the user chose one, and binds DDS to the
loopback interface with the profile shipped in this package (:data:`LOOPBACK_PROFILE`: shared
memory and UDPv4 on 127.0.0.1 only, unicast discovery to 127.0.0.1), loaded through
``FASTRTPS_DEFAULT_PROFILES_FILE``.

The profile is left out when the user gives a Fast DDS profile of their own
(``FASTRTPS_DEFAULT_PROFILES_FILE`` / ``FASTDDS_DEFAULT_PROFILES_FILE``), another RMW, or a
discovery range other than ``LOCALHOST`` (``SUBNET``, ``OFF``, ``SYSTEM_DEFAULT``: they asked
for something else); then ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to ``LOCALHOST`` as
before. With the profile the range is ``SYSTEM_DEFAULT``: the profile already discovers only on
127.0.0.1, and rmw_fastrtps's own ``LOCALHOST`` setting would add a discovery locator that
listens on every interface.

Short-lived tools (``pandahrc topic``, ``service``, ``param``, ``sim``:
:func:`pandahrc.cli.ros_context.cli_node`) join with ``shared_memory=False``: the same profile
without its shared-memory transport (:func:`udp_only_profile`). A participant that joins while
the realtime chain runs can hold the running nodes' shared-memory writes for about a third of a
second, 333 cycles (``doc/realtime.md``, "A node joining the domain"). The nodes keep shared
memory among themselves; ``pandahrc bag record --no-shared-memory`` joins as the tools do.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

LOOPBACK_PROFILE = Path(__file__).with_name("fastdds_loopback.xml")
FASTDDS_RMW = "rmw_fastrtps_cpp"
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
REPORTED = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION", "ROS_DOMAIN_ID", *PROFILE_VARIABLES)


def udp_only_profile() -> Path:
    """:data:`LOOPBACK_PROFILE` without its shared-memory transport (UDPv4 on 127.0.0.1 only),
    written once to the temporary directory."""
    text = LOOPBACK_PROFILE.read_text()
    shm = "          <transport_id>pandahrc_shm</transport_id>\n"
    if shm not in text:
        raise RuntimeError(f"{LOOPBACK_PROFILE}: no shared-memory transport line to leave out")
    path = Path(tempfile.gettempdir()) / f"pandahrc_fastdds_udp_only_{os.getuid()}.xml"
    wanted = text.replace(shm, "")
    if not path.is_file() or path.read_text() != wanted:
        temporary = path.with_suffix(f".{os.getpid()}.tmp")
        temporary.write_text(wanted)
        temporary.replace(path)  # atomic: a process reading it never sees half a file
    return path


def uses_loopback_profile(environ: os._Environ[str] | dict[str, str] | None = None) -> bool:
    """Whether the environment (``os.environ`` by default) is bound to loopback by one of our
    profiles (with or without shared memory)."""
    env = os.environ if environ is None else environ
    chosen = env.get("FASTRTPS_DEFAULT_PROFILES_FILE")
    return chosen == str(LOOPBACK_PROFILE) or (
        chosen is not None and Path(chosen).name.startswith("pandahrc_fastdds_udp_only")
    )


def configure_dds_environment(domain_id: int | None = None, shared_memory: bool = True) -> dict[str, str]:
    """Set the loopback-only defaults (never overriding the user's choice); returns what is in force.

    ``shared_memory=False`` chooses :func:`udp_only_profile` where the shipped profile applies."""
    env = os.environ
    env.setdefault("RMW_IMPLEMENTATION", FASTDDS_RMW)
    ours = uses_loopback_profile()  # chosen here before (the range is then ours too)
    own_profile = any(env.get(v) for v in PROFILE_VARIABLES) and not ours
    discovery = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST").upper()
    applies = ours or discovery in ("LOCALHOST", "")
    if env["RMW_IMPLEMENTATION"] == FASTDDS_RMW and not own_profile and applies:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(LOOPBACK_PROFILE if shared_memory else udp_only_profile())
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    elif not uses_loopback_profile():
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        env.setdefault("ROS_DOMAIN_ID", str(domain_id))
    return {k: env[k] for k in REPORTED if k in env}
