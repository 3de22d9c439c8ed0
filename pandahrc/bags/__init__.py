"""Recording and replaying experiments as rosbag2-compatible MCAP (no rosbag2 on PyPI).

Files are what ``ros2 bag record`` (rosbag2_storage_mcap, Jazzy) writes, so ``ros2 bag
info/play`` and Foxglove open them: profile ``ros2``, ``cdr`` messages holding the bytes exactly
as they came off DDS, ``ros2msg`` schemas with the full definition, ``offered_qos_profiles``
per channel, zstd chunks, a summary, the ``rosbag2`` metadata record and, for bag
directories, ``metadata.yaml`` (BagMetadata version 9).

Modules (one concept each):

- :mod:`~pandahrc.bags.types`     type string <-> message class
- :mod:`~pandahrc.bags.schema`    full ``ros2msg`` definition text of a type
- :mod:`~pandahrc.bags.qos`       QoS <-> rosbag2 YAML; recording / playback QoS choice
- :mod:`~pandahrc.bags.metadata`  rosbag2 BagMetadata (``metadata.yaml``)
- :mod:`~pandahrc.bags.writer`    :class:`BagWriter`, non-blocking writer thread
- :mod:`~pandahrc.bags.recorder`  :class:`Recorder` node (composable) and standalone :func:`record`
- :mod:`~pandahrc.bags.reader`    :class:`BagReader`, incl. recovery of files without summary
- :mod:`~pandahrc.bags.player`    :class:`Player` node and standalone :func:`play`
- :mod:`~pandahrc.bags.info`      :func:`bag_info` (summary-based, fast)
- :mod:`~pandahrc.bags.errors`    :class:`BagError` (one-line messages)
"""

from pandahrc.bags.errors import BagError
from pandahrc.bags.info import BagInfo, bag_info, format_info
from pandahrc.bags.player import Player, PlayStats, play
from pandahrc.bags.reader import BagReader, RawMessage, TopicInfo
from pandahrc.bags.recorder import Recorder, RecordStats, record
from pandahrc.bags.writer import BagWriter, WriteStats

__all__ = [
    "BagError",
    "BagInfo",
    "BagReader",
    "BagWriter",
    "PlayStats",
    "Player",
    "RawMessage",
    "RecordStats",
    "Recorder",
    "TopicInfo",
    "WriteStats",
    "bag_info",
    "format_info",
    "play",
    "record",
]
