"""rosbag2 ``BagMetadata`` (version 9, Jazzy): the ``metadata.yaml`` of a bag directory and the
``serialized_metadata`` entry of the MCAP ``rosbag2`` Metadata record.

Layout and key order follow rosbag2's ``YAML::convert<BagMetadata>::encode``; in version 9 the
``offered_qos_profiles`` of a topic is a YAML sequence (not a string as in version 8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

VERSION = 9
STORAGE_IDENTIFIER = "mcap"
ROS_DISTRO = "jazzy"
#: name and key of the Metadata record rosbag2_storage_mcap writes
MCAP_METADATA_NAME = "rosbag2"
MCAP_METADATA_KEY = "serialized_metadata"


@dataclass(frozen=True)
class TopicEntry:
    """One topic of a bag: what ``topics_with_message_count`` holds."""

    name: str
    type: str
    offered_qos_profiles: str  # the channel-metadata YAML string
    type_description_hash: str
    message_count: int


@dataclass(frozen=True)
class FileEntry:
    """One storage file of a bag (``files``)."""

    path: str  # relative to the bag directory
    starting_time_ns: int
    duration_ns: int
    message_count: int


def bag_metadata(topics: Sequence[TopicEntry], files: Sequence[FileEntry]) -> dict[str, Any]:
    """The BagMetadata mapping (the part under ``rosbag2_bagfile_information``)."""
    start = min((f.starting_time_ns for f in files if f.message_count), default=0)
    end = max((f.starting_time_ns + f.duration_ns for f in files if f.message_count), default=0)
    return {
        "version": VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.message_count for f in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": yaml.safe_load(t.offered_qos_profiles or "[]") or [],
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.starting_time_ns},
                "duration": {"nanoseconds": f.duration_ns},
                "message_count": f.message_count,
            }
            for f in files
        ],
        "custom_data": {},  # rosbag2 writes an empty map (a null would not decode as a map)
        "ros_distro": ROS_DISTRO,
    }


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


def serialized_metadata(metadata: dict[str, Any]) -> str:
    """The text stored under ``serialized_metadata`` in the MCAP ``rosbag2`` Metadata record."""
    return _dump(metadata)


def write_metadata_yaml(directory: Path, metadata: dict[str, Any]) -> Path:
    """Write ``<directory>/metadata.yaml`` atomically (temp file + rename); returns its path."""
    path = directory / "metadata.yaml"
    tmp = directory / ".metadata.yaml.tmp"
    tmp.write_text(_dump({"rosbag2_bagfile_information": metadata}), encoding="utf-8")
    tmp.replace(path)
    return path


def read_metadata_yaml(directory: Path) -> dict[str, Any] | None:
    """The BagMetadata mapping of a bag directory, or ``None`` when there is no usable file."""
    path = directory / "metadata.yaml"
    if not path.is_file():
        return None
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("rosbag2_bagfile_information"), dict):
        return None
    return data["rosbag2_bagfile_information"]
