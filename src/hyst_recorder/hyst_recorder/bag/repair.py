"""Repair of a bag cut short: a complete MCAP file from its readable chunks.

A recorder that is killed leaves an MCAP file without its summary section
and indexes, and no ``metadata.yaml``; seeking readers (``ros2 bag info``,
``rosbags``) refuse it, streaming ones read its complete chunks. (The
``mcap`` writer writes a chunk and then its message indexes, two writes: the
file may end after a complete chunk, without or with part of its indexes;
the walk stops at the first record cut short either way.)
:func:`repair_bag` rewrites it like ``ros2 bag reindex`` would: every message
of the complete records (schemas and channel metadata as they were,
message times and sequence numbers kept) goes into a new MCAP file written
by :class:`~hyst_recorder.bag.writer.BagWriter`, with summary, indexes and a
``metadata.yaml`` holding the real counts.

The repair writes only inside the bag folder: the new files go into a work
folder there (``.repair``) and are swapped in only once they are complete;
every file they replace is kept, the MCAP file as ``<file>.orig`` and
``metadata.yaml`` as ``metadata.yaml.orig``. A repair that fails leaves the
bag as it was.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from hyst_recorder.bag.info import offered_qos
from hyst_recorder.bag.reader import mcap_files, read_metadata
from hyst_recorder.bag.stream import BagError, McapScan, ends_with_magic
from hyst_recorder.bag.writer import BagWriter, TopicInfo

#: Suffix of the original files kept by a repair.
ORIGINAL_SUFFIX = ".orig"
#: The repair's work folder, inside the bag folder.
WORK_DIR = ".repair"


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
        Bytes of the original after its last complete record (part of the
        record being written when the writer died: a chunk, or the message
        indexes of the last complete chunk).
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
    return not (bag / "metadata.yaml").exists() or not all(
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
    BagError
        When ``bag`` is not a bag folder (a ``.mcap`` file is refused: the
        repair writes ``metadata.yaml`` beside it), holds more than one MCAP
        file, or cannot be read (see :func:`~hyst_recorder.bag.reader.mcap_files`).
    FileExistsError
        When a ``.orig`` file of an earlier repair exists.
    """
    bag = Path(bag)
    if not bag.is_dir():
        raise BagError(f"--repair takes a bag folder; {bag} is not one"
                       + (f" (its folder: {bag.parent})" if bag.exists() else ""))
    files = mcap_files(bag)
    if len(files) != 1:
        raise BagError(f"bag {bag} holds {len(files)} MCAP files; the repair takes one")
    (path,) = files
    if not force and not needs_repair(bag):
        return RepairReport(bag, False, 0, 0, None)
    metadata = bag / "metadata.yaml"
    original = path.with_name(path.name + ORIGINAL_SUFFIX)
    kept_metadata = metadata.with_name(metadata.name + ORIGINAL_SUFFIX)
    for p in (original, kept_metadata):
        if p.exists():
            raise FileExistsError(f"{p} exists (an earlier repair); move it away first")
    custom: dict[str, str] = {}
    if metadata.exists():
        data = read_metadata(bag).get("custom_data") or {}
        if not isinstance(data, dict):
            raise BagError(f"{metadata}: custom_data is not a mapping")
        custom = {str(k): str(v) for k, v in data.items()}
    work = bag / WORK_DIR
    if work.is_symlink() or (work.exists() and not work.is_dir()):
        raise BagError(f"{work} is in the way of the repair's work folder; move it away")
    shutil.rmtree(work, ignore_errors=True)
    scan = McapScan(path)
    writer = BagWriter(work / bag.name, custom_data=custom, file_name=path.name)
    try:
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
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    # every new file is complete: swap them in, keeping each original
    path.rename(original)
    writer.mcap_path.rename(path)
    if metadata.exists():
        metadata.rename(kept_metadata)
    writer.metadata_path.rename(metadata)
    shutil.rmtree(work, ignore_errors=True)
    return RepairReport(bag, True, writer.message_count, dropped, original)


def _add_channel(writer: BagWriter, scan: McapScan, ch: int) -> None:
    channel = scan.channels[ch]
    schema = scan.schemas.get(channel.schema_id)
    offered_qos(scan, ch)  # QoS the writer's metadata.yaml can take, or a BagError
    try:
        topic = TopicInfo(channel.topic, schema.name if schema else "",
                          channel.metadata.get("offered_qos_profiles", ""),
                          channel.message_encoding)
        writer.add_topic(topic, definition=schema.data if schema else None,
                         topic_type_hash=channel.metadata.get("topic_type_hash", ""))
    except ValueError as e:  # a channel the bag format does not allow
        raise BagError(f"{scan.path}: channel {ch} cannot be rewritten: {e}") from None
