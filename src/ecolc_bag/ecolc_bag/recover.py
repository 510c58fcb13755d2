"""Make a complete bag out of one whose recorder was killed (no rclpy).

A recorder that is killed (SIGKILL, power loss of the process, OOM) leaves
``<bag>/<bag>_0.mcap`` without its summary and footer, and no ``metadata.yaml``.
Streaming MCAP readers read such a file up to its last complete chunk, but readers
that need the footer (``rosbags``, ``ros2 bag``, indexed Foxglove access) refuse it.
``recover`` reads every complete chunk (the cut or corrupt tail is dropped) and
rewrites a complete MCAP file plus ``metadata.yaml``:

    python -m ecolc_bag.recover runs/demo/bag            # in place; keeps <file>.truncated
    python -m ecolc_bag.recover runs/demo/bag -o fixed   # into a new bag directory

Schemas, channels (with their QoS and type-hash metadata), messages, log and publish
times and sequence numbers are kept. A complete bag with a metadata.yaml is left as is.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from mcap.records import Channel, Message, Schema

from ecolc_common.cli import debug_requested, entry_point, print_user_error

from .bag_reader import BagReader, ScanState, find_mcap_files, iter_records
from .bag_writer import BagWriter
from .msgdefs import MessageDefinition


@dataclass
class RecoverReport:
    """Outcome of :func:`recover`."""

    bag_dir: Path
    message_count: int
    counts: dict[str, int]
    was_complete: bool
    stop_reason: str
    backup: Path | None = None


def _copy_into(src_mcap: Path, writer: BagWriter) -> tuple[ScanState, int]:
    schemas: dict[int, Schema] = {}
    topics: dict[int, str] = {}
    state = ScanState()
    copied = 0
    for record in iter_records(src_mcap, state):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            schema = schemas.get(record.schema_id)
            if schema is None:
                continue
            writer.add_topic(
                record.topic, schema.name,
                offered_qos_profiles=record.metadata.get("offered_qos_profiles", ""),
                type_hash=record.metadata.get("topic_type_hash", ""),
                definition=MessageDefinition(schema.encoding,
                                             schema.data.decode("utf-8", errors="replace")))
            topics[record.id] = record.topic
        elif isinstance(record, Message) and record.channel_id in topics:
            writer.write(topics[record.channel_id], record.data, record.log_time,
                         record.publish_time, record.sequence)
            copied += 1
    return state, copied


def recover(bag: str | Path, output: str | Path | None = None,
            compression: str = "zstd") -> RecoverReport:
    """Rewrite the readable part of ``bag`` (directory or .mcap) as a complete bag.

    Without ``output`` the bag directory is repaired in place: the cut file is kept
    as ``<name>.mcap.truncated`` and a complete ``<name>.mcap`` and ``metadata.yaml``
    are written next to it. With ``output`` a new bag directory is created.
    """
    bag = Path(bag)
    sources = find_mcap_files(bag)
    if len(sources) != 1:
        raise ValueError(f"recover handles single-file bags; {bag} has {len(sources)} files")
    src = sources[0]
    bag_dir = bag if bag.is_dir() else bag.parent
    if output is None and bag.is_dir() and (bag / "metadata.yaml").is_file():
        info = BagReader(bag).info()
        if info.complete:
            return RecoverReport(bag_dir, info.message_count,
                                 {t: i.message_count for t, i in info.topics.items()},
                                 True, "")
    if output is not None:
        out_dir = Path(output)
        writer = BagWriter(out_dir, compression=compression, chunk_size_bytes=4 << 20,
                           flush_period_s=3600.0)
        state, _ = _copy_into(src, writer)
        writer.close()
        return RecoverReport(out_dir, writer.message_count, writer.counts, state.complete,
                             state.stop_reason)
    with tempfile.TemporaryDirectory(prefix=".recover-", dir=bag_dir) as tmp:
        tmp_bag = Path(tmp) / "bag"
        name = src.name
        writer = BagWriter(tmp_bag, compression=compression, chunk_size_bytes=4 << 20,
                           flush_period_s=3600.0, mcap_name=name)
        state, _ = _copy_into(src, writer)
        writer.close()
        backup = src.with_name(src.name + ".truncated")
        src.replace(backup)
        shutil.move(str(tmp_bag / name), str(bag_dir / name))
        shutil.move(str(tmp_bag / "metadata.yaml"), str(bag_dir / "metadata.yaml"))
    return RecoverReport(bag_dir, writer.message_count, writer.counts, state.complete,
                         state.stop_reason, backup)


@entry_point
def main(argv: Sequence[str] | None = None) -> int:
    """CLI: ``python -m ecolc_bag.recover BAG [-o OUTPUT]``."""
    parser = argparse.ArgumentParser(prog="recover", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", help="bag directory or .mcap file to repair")
    parser.add_argument("-o", "--output", help="write a new bag directory instead of in place")
    parser.add_argument("--compression", default="zstd", choices=["zstd", "lz4", "none"])
    args = parser.parse_args(argv)
    try:
        report = recover(args.bag, args.output, args.compression)
    except (OSError, ValueError) as exc:
        if debug_requested():
            raise
        return print_user_error(exc)
    if report.was_complete:
        print(f"{report.bag_dir}: already complete ({report.message_count} messages)")
        return 0
    print(f"{report.bag_dir}: recovered {report.message_count} messages "
          f"({report.stop_reason or 'no damage found'})")
    if report.backup:
        print(f"original kept as {report.backup}")
    for topic, count in sorted(report.counts.items()):
        print(f"  {topic}: {count}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
