"""What a bag holds, counted from its MCAP file, and a check of its ``metadata.yaml``.

:func:`scan_bag` walks the bag's MCAP file once (streaming, see :mod:`.stream`),
so it describes a bag cut short as well as a finished one: topics with
type, QoS, type hash, message count, first and last receive time and rate,
the file size, chunk compression, and whether the file is complete (has its
summary section). :func:`metadata_problems` checks a ``metadata.yaml``
mapping against the rosbag2 Jazzy format (metadata version 9, as
``rosbag2_storage``'s ``yaml.hpp`` and ``qos.cpp`` decode it).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hyst_recorder.bag.reader import mcap_files, read_metadata, yaml_error_text
from hyst_recorder.bag.stream import BagError, McapScan, ends_with_magic


@dataclass
class TopicStats:
    """One topic as found in the MCAP file.

    Attributes
    ----------
    name, type, serialization_format : str
        Topic, message type, message encoding.
    type_hash : str
        ``topic_type_hash`` of the channel (``RIHS01_...``), "" when absent.
    qos : list of dict
        The channel's ``offered_qos_profiles``.
    count : int
        Messages.
    first_ns, last_ns : int
        Receive time of the first and last message, ns (0 without messages).
    """

    name: str
    type: str
    serialization_format: str
    type_hash: str
    qos: list
    count: int = 0
    first_ns: int = 0
    last_ns: int = 0

    @property
    def rate_hz(self) -> float:
        """Mean message rate over the topic's own span, Hz (nan for < 2 messages)."""
        span = self.last_ns - self.first_ns
        return (self.count - 1) / (span * 1e-9) if self.count > 1 and span > 0 else float("nan")


@dataclass
class BagStats:
    """A bag as found in its MCAP file.

    Attributes
    ----------
    bag : str
        The bag folder (or file).
    files : list of (str, int)
        MCAP files and their sizes in bytes.
    complete : bool
        Every file ends with its summary section and closing magic.
    readable_bytes : int
        Bytes up to the end of the last complete record (all files).
    compression : list of str
        Chunk compressions used.
    chunks : int
        Chunk records read.
    profile, library : str
        From the MCAP header.
    topics : dict of str to TopicStats
        In the order their channels appear.
    metadata : dict or None
        The ``metadata.yaml`` mapping, None when the bag has none.
    """

    bag: str
    files: list = field(default_factory=list)
    complete: bool = True
    readable_bytes: int = 0
    compression: list = field(default_factory=list)
    chunks: int = 0
    profile: str = ""
    library: str = ""
    topics: dict = field(default_factory=dict)
    metadata: dict | None = None

    @property
    def message_count(self) -> int:
        """Messages in all topics."""
        return sum(t.count for t in self.topics.values())

    @property
    def start_ns(self) -> int:
        """Earliest receive time, ns (0 for an empty bag)."""
        firsts = [t.first_ns for t in self.topics.values() if t.count]
        return min(firsts) if firsts else 0

    @property
    def end_ns(self) -> int:
        """Latest receive time, ns (0 for an empty bag)."""
        lasts = [t.last_ns for t in self.topics.values() if t.count]
        return max(lasts) if lasts else 0

    @property
    def size_bytes(self) -> int:
        """Storage size of the MCAP files, bytes."""
        return sum(size for _, size in self.files)

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping for ``--json`` (rates included)."""
        out = asdict(self)
        out["topics"] = [dict(asdict(t), rate_hz=t.rate_hz) for t in self.topics.values()]
        out.update(message_count=self.message_count, start_ns=self.start_ns,
                   end_ns=self.end_ns, duration_ns=self.end_ns - self.start_ns,
                   size_bytes=self.size_bytes)
        return out


def scan_bag(bag: Path | str) -> BagStats:
    """Count what the bag's MCAP files hold (one streaming pass per file)."""
    bag = Path(bag)
    stats = BagStats(str(bag))
    compression: set[str] = set()
    for path in mcap_files(bag):
        stats.files.append((path.name, path.stat().st_size))
        scan = McapScan(path)
        topics = stats.topics
        by_channel: dict[int, TopicStats] = {}
        for ch, _, log, _, _ in scan.messages():
            t = by_channel.get(ch)
            if t is None:
                t = by_channel[ch] = _topic(scan, ch, topics)
            if t.count == 0:
                t.first_ns = t.last_ns = log
            elif log < t.first_ns:
                t.first_ns = log
            elif log > t.last_ns:
                t.last_ns = log
            t.count += 1
        for ch in scan.channels:
            if ch not in by_channel:
                _topic(scan, ch, topics)
        stats.complete = stats.complete and scan.complete and ends_with_magic(path)
        stats.readable_bytes += scan.bytes_read
        stats.chunks += scan.chunks
        compression |= scan.compressions
        if scan.header is not None:
            stats.profile, stats.library = scan.header.profile, scan.header.library
    stats.compression = sorted(compression)
    if bag.is_dir() and (bag / "metadata.yaml").exists():
        stats.metadata = read_metadata(bag)
    return stats


def offered_qos(scan: McapScan, ch: int) -> list[dict[str, Any]]:
    """The ``offered_qos_profiles`` of a channel, a list of mappings.

    Raises
    ------
    BagError
        When the channel's metadata holds no list of mappings there.
    """
    channel = scan.channels[ch]
    try:
        qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "") or "[]") or []
    except yaml.YAMLError as e:
        raise BagError(f"{scan.path}: channel {channel.topic}: offered_qos_profiles is not "
                       f"valid YAML ({yaml_error_text(e)})") from None
    if not isinstance(qos, list) or not all(isinstance(q, dict) for q in qos):
        raise BagError(f"{scan.path}: channel {channel.topic}: offered_qos_profiles is not "
                       "a list of QoS mappings")
    return qos


def _topic(scan: McapScan, ch: int, topics: dict) -> TopicStats:
    channel = scan.channels[ch]
    if channel.topic in topics:
        return topics[channel.topic]
    qos = offered_qos(scan, ch)
    t = TopicStats(name=channel.topic, type=scan.topic_type(ch)[1],
                   serialization_format=channel.message_encoding,
                   type_hash=channel.metadata.get("topic_type_hash", ""), qos=qos)
    topics[channel.topic] = t
    return t


_QOS_KEYS = {"history": str, "depth": int, "reliability": str, "durability": str,
             "deadline": dict, "lifespan": dict, "liveliness": str,
             "liveliness_lease_duration": dict, "avoid_ros_namespace_conventions": bool}
_POLICIES = {
    "history": {"system_default", "keep_last", "keep_all", "unknown"},
    "reliability": {"system_default", "reliable", "best_effort", "unknown", "best_available"},
    "durability": {"system_default", "transient_local", "volatile", "unknown", "best_available"},
    "liveliness": {"system_default", "automatic", "manual_by_topic", "unknown",
                   "best_available"},
}


def metadata_problems(info: dict[str, Any]) -> list[str]:
    """What keeps ``rosbag2`` (Jazzy) from decoding a ``rosbag2_bagfile_information``.

    The rules are those of ``rosbag2_storage``'s YAML decoder for metadata
    version 9: every key it reads with ``as<T>()``, the QoS profiles as a
    sequence of mappings whose policies are the strings of
    ``rmw_qos_*_policy_from_str``, durations as ``{sec, nsec}``,
    ``type_description_hash`` per topic, ``files`` and ``ros_distro``.

    Returns
    -------
    list of str
        One line per problem; empty when the mapping is valid.
    """
    problems: list[str] = []

    def need(mapping: Any, key: str, kind: type | tuple, where: str) -> Any:
        if not isinstance(mapping, dict) or key not in mapping:
            problems.append(f"{where}: missing '{key}'")
            return None
        value = mapping[key]
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            problems.append(f"{where}.{key}: {value!r} is not {kind}")
            return None
        return value

    if need(info, "version", int, "") not in (None, 9):
        problems.append(f"version {info['version']} is not 9 (Jazzy)")
    need(info, "storage_identifier", str, "")
    need(need(info, "duration", dict, "") or {}, "nanoseconds", int, "duration")
    need(need(info, "starting_time", dict, "") or {}, "nanoseconds_since_epoch", int,
         "starting_time")
    total = need(info, "message_count", int, "")
    topics = need(info, "topics_with_message_count", list, "") or []
    counted = 0
    for i, t in enumerate(topics):
        where = f"topics_with_message_count[{i}]"
        counted += need(t, "message_count", int, where) or 0
        meta = need(t, "topic_metadata", dict, where) or {}
        for key in ("name", "type", "serialization_format", "type_description_hash"):
            need(meta, key, str, f"{where}.topic_metadata")
        for j, q in enumerate(need(meta, "offered_qos_profiles", list,
                                   f"{where}.topic_metadata") or []):
            qw = f"{where}.offered_qos_profiles[{j}]"
            for key, kind in _QOS_KEYS.items():
                value = need(q, key, kind, qw)
                if key in _POLICIES and value is not None and value not in _POLICIES[key]:
                    problems.append(f"{qw}.{key}: {value!r} is not one of {sorted(_POLICIES[key])}")
                if kind is dict and value is not None:
                    need(value, "sec", int, f"{qw}.{key}")
                    need(value, "nsec", int, f"{qw}.{key}")
    if total is not None and counted != total:
        problems.append(f"message_count {total} is not the sum of the topics' counts {counted}")
    need(info, "compression_format", str, "")
    need(info, "compression_mode", str, "")
    paths = need(info, "relative_file_paths", list, "") or []
    files = need(info, "files", list, "") or []
    for i, f in enumerate(files):
        need(f, "path", str, f"files[{i}]")
        need(need(f, "starting_time", dict, f"files[{i}]") or {}, "nanoseconds_since_epoch",
             int, f"files[{i}].starting_time")
        need(need(f, "duration", dict, f"files[{i}]") or {}, "nanoseconds", int,
             f"files[{i}].duration")
        need(f, "message_count", int, f"files[{i}]")
    if [f.get("path") for f in files if isinstance(f, dict)] != paths:
        problems.append("files[].path differ from relative_file_paths")
    if "custom_data" not in info:
        problems.append("missing 'custom_data'")
    elif info["custom_data"] is not None and not (
            isinstance(info["custom_data"], dict)
            and all(isinstance(v, str) for v in info["custom_data"].values())):
        problems.append("custom_data is not a mapping of strings")
    need(info, "ros_distro", str, "")
    return problems
