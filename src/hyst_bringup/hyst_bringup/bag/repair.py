"""Repair of a bag cut short: a complete MCAP file from its readable chunks.

A recorder that is killed leaves an MCAP file without its summary section
and indexes, and no ``metadata.yaml``; seeking readers (``ros2 bag info``,
``rosbags``) refuse it, streaming ones read its complete chunks.
:func:`repair_bag` rewrites it like ``ros2 bag reindex`` would: every message
of the complete records (schemas and channel metadata as they were,
message times and sequence numbers kept) goes into a new MCAP file written
by :class:`~hyst_bringup.bag.writer.BagWriter`, with summary, indexes and a
``metadata.yaml`` holding the real counts. The original file is kept as
``<file>.orig``.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from hyst_bringup.bag.reader import mcap_files, read_metadata
from hyst_bringup.bag.stream import McapScan, ends_with_magic
from hyst_bringup.bag.writer import BagWriter, TopicInfo

#: Suffix of the original file kept by a repair.
ORIGINAL_SUFFIX = ".orig"


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair_bag` did.

    Attributes
    ----------
    bag : Path
        The bag folder.
    repaired : bool
        False when the bag was complete and nothing was written.
    messages : int
        Messages in the repaired file.
    dropped_bytes : int
        Bytes of the original after its last complete record (the chunk in
        progress when the writer died).
    original : Path or None
        Where the original file was kept.
    """

    bag: Path
    repaired: bool
    messages: int
    dropped_bytes: int
    original: Path | None


def needs_repair(bag: Path | str) -> bool:
    """True when the bag has no ``metadata.yaml`` or its MCAP file is not complete."""
    bag = Path(bag)
    return not (bag / "metadata.yaml").is_file() or not all(
        ends_with_magic(p) for p in mcap_files(bag))


def repair_bag(bag: Path | str, force: bool = False) -> RepairReport:
    """Rewrite a bag cut short into a complete one (see the module docstring).

    Parameters
    ----------
    bag : pathlib.Path or str
        The bag folder, holding one MCAP file.
    force : bool, optional
        Rewrite also a bag that looks complete.

    Raises
    ------
    FileExistsError
        When ``<file>.orig`` exists already (an earlier repair).
    ValueError
        When the bag holds more than one MCAP file.
    """
    bag = Path(bag)
    files = mcap_files(bag)
    if len(files) != 1:
        raise ValueError(f"bag {bag} holds {len(files)} MCAP files; the repair takes one")
    (path,) = files
    if not force and not needs_repair(bag):
        return RepairReport(bag, False, 0, 0, None)
    original = path.with_name(path.name + ORIGINAL_SUFFIX)
    if original.exists():
        raise FileExistsError(f"{original} exists (an earlier repair); move it away first")
    custom: dict[str, str] = {}
    if (bag / "metadata.yaml").is_file():
        custom = dict(read_metadata(bag).get("custom_data") or {})
    work = bag.parent / f".{bag.name}.repair"
    shutil.rmtree(work, ignore_errors=True)
    scan = McapScan(path)
    writer = BagWriter(work / bag.name, custom_data=custom, file_name=path.name)
    writer.open()
    added: set[int] = set()
    try:
        for ch, seq, log, pub, data in scan.messages():
            if ch not in added:
                _add_channel(writer, scan, ch)
                added.add(ch)
            writer.write(scan.channels[ch].topic, bytes(data), log, pub, seq)
        for ch in scan.channels:
            if ch not in added:
                _add_channel(writer, scan, ch)
        dropped = path.stat().st_size - scan.bytes_read if not scan.complete else 0
        writer.set_custom_data("hyst.repaired_from", original.name)
        writer.set_custom_data("hyst.repair_dropped_bytes", dropped)
    finally:
        writer.finish()
    path.rename(original)
    writer.mcap_path.rename(path)
    writer.metadata_path.replace(bag / "metadata.yaml")
    shutil.rmtree(work, ignore_errors=True)
    return RepairReport(bag, True, writer.message_count, dropped, original)


def _add_channel(writer: BagWriter, scan: McapScan, ch: int) -> None:
    channel = scan.channels[ch]
    schema = scan.schemas.get(channel.schema_id)
    topic = TopicInfo(channel.topic, schema.name if schema else "",
                      channel.metadata.get("offered_qos_profiles", ""), channel.message_encoding)
    writer.add_topic(topic, definition=schema.data if schema else None,
                     topic_type_hash=channel.metadata.get("topic_type_hash", ""))
