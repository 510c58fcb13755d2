"""rosbag2-compatible MCAP bag writer (no rclpy).

A bag is a directory, as rosbag2 lays it out::

    <bag>/<bag>_0.mcap      MCAP, profile "ros2": ros2msg schemas, CDR messages
    <bag>/metadata.yaml     rosbag2 metadata (version 9), written at close

The MCAP file is chunked (zstd or lz4) and the chunk in progress is closed and
flushed to the operating system whenever it holds ``chunk_size_bytes`` of messages or
``flush_period_s`` has passed since the last flush. A recorder killed at any moment
(even SIGKILL) therefore leaves a file whose complete chunks are all readable with a
streaming MCAP reader (``mcap.reader.NonSeekingReader``, ``ecolc_bag.bag_reader``);
only the summary section, the footer and ``metadata.yaml`` are missing, and
``ecolc_bag.recover`` rewrites such a file into a complete bag. ``flush()`` does not
fsync: the data survives a killed process, not a power cut (``fsync=True`` for that).

At close the writer also stores the rosbag2 metadata inside the MCAP file (a Metadata
record named ``rosbag2`` whose ``serialized_metadata`` entry is the YAML that rosbag2's
MCAP storage plugin reads), so the ``.mcap`` alone is a complete rosbag2 bag as well.

Times are nanoseconds since the Unix epoch: ``log_time`` is the receive time and
``publish_time`` the publisher's source time (rosbag2's recv/send timestamps).
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import yaml
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer

from . import qos_yaml
from .msgdefs import MessageDefinition, full_definition

METADATA_VERSION = 9  # rosbag2 metadata version of Jazzy
STORAGE_IDENTIFIER = "mcap"
SERIALIZATION_FORMAT = "cdr"
LIBRARY = "ecolc_bag"
_RECORD_OVERHEAD_BYTES = 31  # opcode, length, channel id, sequence, two stamps
_COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                 "none": CompressionType.NONE, "": CompressionType.NONE}


class BagExistsError(FileExistsError):
    """The output directory exists and is not empty."""


@dataclass
class TopicRecord:
    """What the writer knows about one topic (one MCAP channel)."""

    name: str
    type: str
    channel_id: int
    offered_qos_profiles: list = field(default_factory=list)  # version-9 profile dicts
    type_hash: str = ""
    message_count: int = 0


def default_bag_name(now_s: float | None = None) -> str:
    """``rosbag2_YYYY_MM_DD-HH_MM_SS`` in local time, like ``ros2 bag record``."""
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S", time.localtime(now_s))


def mcap_file_name(bag_dir: str | os.PathLike) -> str:
    """``<bag>_0.mcap`` for a bag directory ``.../<bag>``."""
    return f"{Path(bag_dir).name}_0.mcap"


class BagWriter:
    """Write serialized messages into a rosbag2-style MCAP bag directory.

    Thread-safe: every public method takes the writer's lock.

    >>> with BagWriter("/tmp/demo_bag") as bag:               # doctest: +SKIP
    ...     bag.add_topic("/chatter", "std_msgs/msg/String")
    ...     bag.write("/chatter", cdr_bytes)
    """

    def __init__(self, bag_dir: str | os.PathLike, *, compression: str = "zstd",
                 chunk_size_bytes: int = 256 * 1024, flush_period_s: float = 1.0,
                 fsync: bool = False, mcap_name: str | None = None,
                 ros_distro: str = "jazzy",
                 definition_source: Callable[[str], MessageDefinition] = full_definition,
                 clock_ns: Callable[[], int] = time.time_ns):
        if compression not in _COMPRESSIONS:
            raise ValueError(f"compression must be one of zstd, lz4, none; got {compression!r}")
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists() and (not self.bag_dir.is_dir() or any(self.bag_dir.iterdir())):
            raise BagExistsError(f"output bag {self.bag_dir} exists and is not an empty folder")
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.bag_dir / (mcap_name or mcap_file_name(self.bag_dir))
        self.metadata_path = self.bag_dir / "metadata.yaml"
        self.compression = "none" if compression == "" else compression
        self.chunk_size_bytes = int(chunk_size_bytes)
        self.flush_period_s = float(flush_period_s)
        self.fsync = bool(fsync)
        self.ros_distro = ros_distro
        self._definition_source = definition_source
        self._clock_ns = clock_ns
        self._lock = threading.RLock()
        self._topics: dict[str, TopicRecord] = {}
        self._schemas: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._pending_bytes = 0
        self._last_flush_s = time.monotonic()
        self._closed = False
        self._stream = open(self.mcap_path, "wb")
        # The writer's own size-based chunking is disabled: this class decides when a
        # chunk ends, and always flushes the stream right after (see _flush_locked).
        self._writer = Writer(self._stream, chunk_size=2**62,
                              compression=_COMPRESSIONS[compression])
        self._writer.start(profile=Profile.ROS2, library=LIBRARY)
        self._stream.flush()

    # ------------------------------------------------------------------ topics
    def add_topic(self, topic: str, type_name: str, *, offered_qos_profiles=None,
                  type_hash: str = "", definition: MessageDefinition | None = None) -> TopicRecord:
        """Register a topic (idempotent for the same type); returns its record.

        ``definition`` defaults to ``definition_source(type_name)`` (the concatenated
        ``.msg`` text); its lookup errors (``ValueError``, ``DefinitionNotFoundError``)
        propagate so a caller can skip the topic. ``offered_qos_profiles`` is a list of
        version-9 profile dicts (see :mod:`ecolc_bag.qos_yaml`) or their YAML string.
        """
        with self._lock:
            self._check_open()
            known = self._topics.get(topic)
            if known is not None:
                if known.type != type_name:
                    raise ValueError(f"topic {topic} already recorded as {known.type}, "
                                     f"not {type_name}")
                return known
            profiles = qos_yaml.load_profiles(offered_qos_profiles)
            schema_id = self._schemas.get(type_name)
            if schema_id is None:
                definition = definition or self._definition_source(type_name)
                encoding = definition.encoding or SchemaEncoding.ROS2
                schema_id = self._writer.register_schema(
                    name=type_name, encoding=encoding, data=definition.text.encode("utf-8"))
                self._schemas[type_name] = schema_id
            channel_id = self._writer.register_channel(
                topic=topic, message_encoding=MessageEncoding.CDR, schema_id=schema_id,
                metadata={"offered_qos_profiles": qos_yaml.dump_profiles(profiles),
                          "topic_type_hash": type_hash})
            record = TopicRecord(topic, type_name, channel_id, profiles, type_hash)
            self._topics[topic] = record
            return record

    @property
    def topics(self) -> dict[str, TopicRecord]:
        """Registered topics by name (a copy)."""
        with self._lock:
            return dict(self._topics)

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        with self._lock:
            return {name: t.message_count for name, t in self._topics.items()}

    @property
    def message_count(self) -> int:
        with self._lock:
            return sum(t.message_count for t in self._topics.values())

    @property
    def closed(self) -> bool:
        return self._closed

    # ---------------------------------------------------------------- messages
    def write(self, topic: str, data: bytes, log_time_ns: int | None = None,
              publish_time_ns: int | None = None, sequence: int = 0) -> bool:
        """Append one serialized (CDR) message; False (and nothing written) once closed.

        ``log_time_ns`` defaults to ``clock_ns()`` read under the lock, so messages are
        stored in non-decreasing log time when several threads write; ``publish_time_ns``
        defaults to the log time.
        """
        with self._lock:
            if self._closed:
                return False
            record = self._topics.get(topic)
            if record is None:
                raise KeyError(f"topic {topic} was not added to the bag")
            log_ns = self._clock_ns() if log_time_ns is None else int(log_time_ns)
            pub_ns = log_ns if publish_time_ns is None else int(publish_time_ns)
            self._writer.add_message(channel_id=record.channel_id, log_time=log_ns,
                                     data=bytes(data), publish_time=pub_ns,
                                     sequence=int(sequence) & 0xFFFFFFFF)
            record.message_count += 1
            self._start_ns = log_ns if self._start_ns is None else min(self._start_ns, log_ns)
            self._end_ns = log_ns if self._end_ns is None else max(self._end_ns, log_ns)
            self._pending_bytes += len(data) + _RECORD_OVERHEAD_BYTES
            if self._pending_bytes >= self.chunk_size_bytes:
                self._flush_locked()
            else:
                self._flush_if_due_locked()
            return True

    def flush(self) -> None:
        """Close the chunk in progress and hand everything to the operating system."""
        with self._lock:
            if not self._closed:
                self._flush_locked()

    def flush_if_due(self) -> bool:
        """Flush when ``flush_period_s`` has passed since the last flush; True if it did.

        Call it periodically (the recorder does, from a timer) so that a quiet period
        after a burst of messages does not leave them in memory.
        """
        with self._lock:
            return False if self._closed else self._flush_if_due_locked()

    def _flush_if_due_locked(self) -> bool:
        if self._pending_bytes and time.monotonic() - self._last_flush_s >= self.flush_period_s:
            self._flush_locked()
            return True
        return False

    def _flush_locked(self) -> None:
        self._writer.flush()  # finishes the chunk, writes it and its indexes, flushes
        if self.fsync:
            os.fsync(self._stream.fileno())
        self._pending_bytes = 0
        self._last_flush_s = time.monotonic()

    # ------------------------------------------------------------------- close
    def bag_metadata(self) -> dict:
        """The ``rosbag2_bagfile_information`` mapping for the data written so far."""
        with self._lock:
            return build_metadata(
                relative_file=self.mcap_path.name, topics=list(self._topics.values()),
                start_ns=self._start_ns, end_ns=self._end_ns, ros_distro=self.ros_distro)

    def close(self) -> dict:
        """Finish the MCAP file (summary, footer), write ``metadata.yaml``; idempotent.

        Returns the bag metadata mapping (see :meth:`bag_metadata`).
        """
        with self._lock:
            info = self.bag_metadata()
            if self._closed:
                return info
            self._closed = True
            serialized = yaml.safe_dump(info, default_flow_style=False, sort_keys=False)
            self._writer.flush()
            self._writer.add_metadata("rosbag2", {"serialized_metadata": serialized,
                                                  "ROS_DISTRO": self.ros_distro})
            self._writer.finish()
            self._stream.flush()
            if self.fsync:
                os.fsync(self._stream.fileno())
            self._stream.close()
            write_metadata_yaml(self.bag_dir, info)
            return info

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"bag {self.bag_dir} is closed")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def build_metadata(*, relative_file: str, topics: list[TopicRecord], start_ns: int | None,
                   end_ns: int | None, ros_distro: str = "jazzy") -> dict:
    """rosbag2 ``BagMetadata`` (version 9) as a plain mapping (metadata.yaml's content)."""
    count = sum(t.message_count for t in topics)
    start = int(start_ns or 0)
    duration = int(end_ns - start_ns) if (start_ns is not None and end_ns is not None) else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": SERIALIZATION_FORMAT,
                    "offered_qos_profiles": list(t.offered_qos_profiles),
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [relative_file],
        "files": [{
            "path": relative_file,
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": duration},
            "message_count": count,
        }],
        "custom_data": {},
        "ros_distro": ros_distro,
    }


def write_metadata_yaml(bag_dir: str | os.PathLike, info: dict) -> Path:
    """Write ``<bag_dir>/metadata.yaml`` atomically (temp file + rename)."""
    path = Path(bag_dir) / "metadata.yaml"
    tmp = path.with_suffix(".yaml.tmp")
    text = yaml.safe_dump({"rosbag2_bagfile_information": info},
                          default_flow_style=False, sort_keys=False)
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path


def resolve_output(output: str | os.PathLike | None, root: str | os.PathLike = ".") -> Path:
    """The bag directory for an ``--output`` value: as given, or a dated name in ``root``."""
    if output:
        return Path(output).expanduser()
    return Path(root) / default_bag_name()
