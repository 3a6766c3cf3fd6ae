"""A rosbag2 (Jazzy) compatible MCAP bag writer (no rclpy).

The bag is what ``ros2 bag record -s mcap`` makes: a directory ``<name>/``
with ``<name>_0.mcap`` and ``metadata.yaml`` (rosbag2 metadata version 9).

MCAP layout, as ``rosbag2_storage_mcap`` writes it: profile ``ros2``; one
schema per message type (encoding ``ros2msg``, name ``pkg/msg/Type``, data the
full definition from :mod:`.schemas`); one channel per topic with message
encoding ``cdr`` and the metadata keys ``offered_qos_profiles`` (the QoS list
as a YAML string) and ``topic_type_hash`` (``RIHS01_...``); messages with
``log_time`` = receive time and ``publish_time`` = send time; on
:meth:`BagWriter.finish` a ``rosbag2`` metadata record holding
``serialized_metadata`` and the summary section with the chunk and message
indexes and statistics. The file is written by the ``mcap`` package's
:class:`mcap.writer.Writer` with its defaults (every index, statistics,
summary offsets, chunk CRCs), with the well-known names ``mcap-ros2-support``
writes (:mod:`mcap.well_known`: profile ``ros2``, ``ros2msg``, ``cdr``); the
messages are already serialized, so its ``mcap.writer.Writer`` is used, not
``mcap_ros2.writer.Writer``, which serializes. (Issue 18: a project copy of
the writer bought less than 10 % of the composed loop rate; ``make bench``,
docs/PERFORMANCE.md.)

Chunks are small (256 KiB by default) and the file has no user-space
buffer: each record the writer hands over (a finished chunk, then its
message indexes) reaches the operating system in one ``write``, so a writer
that is killed before :meth:`BagWriter.finish` leaves a file whose complete
chunks any streaming MCAP reader still reads (it may end after a chunk,
without or with part of its message indexes: :mod:`.repair`). Chunks are
compressed with zstd: it packs the float vectors of the bench noticeably
better than lz4, rosbag2's own compressed presets (``zstd_fast``,
``zstd_small``) use it, and at the bench's data rate (well under 1 MB/s) its
cost is negligible; every MCAP reader supports both.
"""

from __future__ import annotations

import os
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml
from mcap.well_known import Profile, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from hyst_recorder.bag.schemas import message_definition, type_hash

#: rosbag2 metadata version written (the one of ROS 2 Jazzy).
METADATA_VERSION = 9
#: Default chunk size: about a quarter second of the bench's topics at 1 kHz.
DEFAULT_CHUNK_SIZE = 256 * 1024
_NS_PER_S = 1_000_000_000
#: BagWriter's compression names -> the ``mcap`` writer's chunk compression.
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}
#: Longest bag folder name [bytes of UTF-8]: its files (``<name>_0.mcap.orig``) must
#: stay within the 255 bytes a file name can have.
MAX_BAG_NAME_BYTES = 200


def bag_name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a bag folder (None when it can).

    A bag name is one plain folder name: not empty, not ``.`` or ``..``,
    without ``/`` or NUL, at most :data:`MAX_BAG_NAME_BYTES` bytes.
    """
    if not name:
        return "is empty"
    if name in (".", ".."):
        return "is not a folder name"
    if "/" in name or "\0" in name:
        return "must be one folder name, without '/'"
    size = len(name.encode("utf-8", "surrogateescape"))
    if size > MAX_BAG_NAME_BYTES:
        return f"is {size} bytes long; at most {MAX_BAG_NAME_BYTES}"
    return None


def _policy_name(policy: Any) -> str:
    """rmw's string of a QoS policy enum (``KEEP_LAST`` -> ``keep_last``)."""
    name = getattr(policy, "name", None)
    return name.lower() if isinstance(name, str) else str(policy).lower()


def _duration(d: Any) -> dict[str, int]:
    ns = int(getattr(d, "nanoseconds", d))
    return {"sec": ns // _NS_PER_S, "nsec": ns % _NS_PER_S}


def qos_dict(profile: Any) -> dict[str, Any]:
    """One QoS profile as rosbag2 serialises it (metadata version 9).

    Parameters
    ----------
    profile : rclpy.qos.QoSProfile or mapping
        An rclpy profile (read by attribute, so this module needs no rclpy),
        e.g. the profile of the recorder's subscription or the
        ``qos_profile`` of a ``TopicEndpointInfo``; a mapping is taken as it is.

    Returns
    -------
    dict
        ``history``, ``depth``, ``reliability``, ``durability``, ``deadline``,
        ``lifespan``, ``liveliness``, ``liveliness_lease_duration``,
        ``avoid_ros_namespace_conventions``; durations as ``{sec, nsec}``.
    """
    if isinstance(profile, Mapping):
        return dict(profile)
    return {
        "history": _policy_name(profile.history),
        "depth": int(profile.depth),
        "reliability": _policy_name(profile.reliability),
        "durability": _policy_name(profile.durability),
        "deadline": _duration(profile.deadline),
        "lifespan": _duration(profile.lifespan),
        "liveliness": _policy_name(profile.liveliness),
        "liveliness_lease_duration": _duration(profile.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def qos_yaml(qos: Any) -> str:
    """The ``offered_qos_profiles`` YAML string of one profile or a sequence of them.

    ``qos`` may be a ready YAML string (returned unchanged), one rclpy profile
    or mapping, or a sequence of them (see :func:`qos_dict`).
    """
    if isinstance(qos, str):
        return qos
    if isinstance(qos, Mapping) or hasattr(qos, "history"):
        qos = (qos,)
    profiles = [qos_dict(p) for p in qos]
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False).rstrip("\n")


@dataclass(frozen=True)
class TopicInfo:
    """A topic of the bag.

    Attributes
    ----------
    name : str
        Topic name, e.g. ``/bench/sensors``.
    type : str
        Message type, ``pkg/msg/Type``.
    qos : str
        The offered QoS profiles as a YAML string. The constructor also
        accepts an rclpy ``QoSProfile``, a mapping, or a sequence of them, and
        converts it (see :func:`qos_yaml`).
    serialization_format : str
        Message encoding, ``cdr`` for ROS 2.
    """

    name: str
    type: str
    qos: Any = ()
    serialization_format: str = "cdr"

    def __post_init__(self) -> None:
        if not self.name.startswith("/"):
            raise ValueError(f"topic name '{self.name}' is not absolute (starts with '/')")
        if self.type.count("/") != 2 or "/msg/" not in self.type:
            raise ValueError(f"topic {self.name}: type '{self.type}' is not pkg/msg/Type")
        object.__setattr__(self, "qos", qos_yaml(self.qos))


class BagWriter:
    """Writes one rosbag2 bag directory with a single MCAP file.

    Lifecycle: ``BagWriter(dir)`` -> :meth:`open` -> :meth:`add_topic` ... ->
    :meth:`write` ... -> :meth:`finish`. As a context manager it opens on
    entry and finishes on exit, also when the block raised.

    Parameters
    ----------
    bag_dir : pathlib.Path
        The bag directory to create; the MCAP file is ``<name>_0.mcap`` with
        ``name`` the directory's name, as ``ros2 bag record`` names it.
    chunk_size : int, optional
        Uncompressed chunk size in bytes; a killed writer loses at most the
        chunk in progress.
    compression : {"zstd", "lz4", "none"}, optional
        Chunk compression (lz4 needs the ``lz4`` package: without it
        :meth:`open` raises ``mcap``'s ``UnsupportedCompressionError``).
    custom_data : mapping of str to str, optional
        rosbag2 ``custom_data`` of ``metadata.yaml``; see :meth:`set_custom_data`.
    ros_distro : str, optional
        ``ros_distro`` of ``metadata.yaml``; default ``$ROS_DISTRO`` or ``jazzy``.
    file_name : str, optional
        Name of the MCAP file; default ``<name>_0.mcap``.
    """

    def __init__(self, bag_dir: Path | str, *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "zstd", custom_data: Mapping[str, str] | None = None,
                 ros_distro: str | None = None, file_name: str | None = None) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f"compression '{compression}' is not one of {sorted(_COMPRESSION)}")
        if chunk_size < 1024:
            raise ValueError(f"chunk_size {chunk_size} B is below 1024 B")
        self.bag_dir = Path(bag_dir)
        self.mcap_path = self.bag_dir / (file_name or f"{self.bag_dir.name}_0.mcap")
        self.metadata_path = self.bag_dir / "metadata.yaml"
        self._chunk_size = int(chunk_size)
        self._compression = compression
        self._custom = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._distro = ros_distro or os.environ.get("ROS_DISTRO") or "jazzy"
        self._file: Any = None
        self._mcap: Writer | None = None
        self._state = "new"  # new -> open -> finished
        self._topics: dict[str, TopicInfo] = {}
        self._channel: dict[str, int] = {}
        self._schema: dict[str, int] = {}
        self._count: dict[str, int] = {}
        self._hash: dict[str, str] = {}
        self._t_min = 0
        self._t_max = 0
        self._n = 0

    # -- lifecycle -------------------------------------------------------------
    def open(self) -> "BagWriter":
        """Create the bag directory and start the MCAP file.

        Raises
        ------
        FileExistsError
            When ``bag_dir`` exists and is not an empty directory.
        RuntimeError
            When called twice.
        """
        if self._state != "new":
            raise RuntimeError(f"bag {self.bag_dir} is already {self._state}")
        if self.bag_dir.exists():
            if not self.bag_dir.is_dir():
                raise FileExistsError(f"bag path {self.bag_dir} exists and is not a directory")
            if any(self.bag_dir.iterdir()):
                raise FileExistsError(
                    f"bag directory {self.bag_dir} exists and is not empty; "
                    "choose another run name or remove it")
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        self._file = _UnbufferedFile(self.mcap_path)
        self._state = "open"
        try:
            self._mcap = Writer(self._file, chunk_size=self._chunk_size,
                                compression=_COMPRESSION[self._compression])
            self._mcap.start(profile=Profile.ROS2, library=f"hyst_recorder {LIBRARY_IDENTIFIER}")
        except BaseException:
            # interrupted (SIGINT) before the header was written: still close
            # the file and describe the bag
            self.finish()
            raise
        return self

    def __enter__(self) -> "BagWriter":
        if self._state == "new":
            self.open()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.finish()

    def _require_open(self) -> Writer:
        if self._state != "open" or self._mcap is None:
            raise RuntimeError(f"bag {self.bag_dir} is {self._state}, not open")
        return self._mcap

    # -- content ----------------------------------------------------------------
    def add_topic(self, topic: TopicInfo, *, definition: bytes | None = None,
                  topic_type_hash: str | None = None) -> None:
        """Register a topic (its schema once per type, then its channel).

        Adding the same :class:`TopicInfo` again does nothing; another one
        under a known name raises ``ValueError``.

        Parameters
        ----------
        topic : TopicInfo
            The topic.
        definition : bytes, optional
            The ``ros2msg`` schema data of the type (used the first time the
            type is added); default the installed definition
            (:func:`~hyst_recorder.bag.schemas.message_definition`). The
            repair passes the schema of the file it rewrites.
        topic_type_hash : str, optional
            ``RIHS01_...`` hash of the type; default the installed one.
        """
        mcap = self._require_open()
        known = self._topics.get(topic.name)
        if known is not None:
            if known != topic:
                raise ValueError(f"topic {topic.name} is already in the bag as {known}")
            return
        schema_id = self._schema.get(topic.type)
        if schema_id is None:
            data = (definition if definition is not None
                    else message_definition(topic.type).encode("utf-8"))
            schema_id = mcap.register_schema(name=topic.type, encoding=SchemaEncoding.ROS2,
                                             data=data)
            self._schema[topic.type] = schema_id
        digest = type_hash(topic.type) if topic_type_hash is None else topic_type_hash
        self._hash[topic.name] = digest
        self._channel[topic.name] = mcap.register_channel(
            topic=topic.name, message_encoding=topic.serialization_format,
            schema_id=schema_id,
            metadata={"offered_qos_profiles": topic.qos, "topic_type_hash": digest})
        self._topics[topic.name] = topic
        self._count[topic.name] = 0

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int,
              sequence: int = 0) -> None:
        """Append one serialized (CDR) message.

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        data : bytes
            The serialized message.
        log_time_ns : int
            Receive time, ns (rosbag2's ``recv_timestamp``).
        publish_time_ns : int
            Send time, ns (rosbag2's ``send_timestamp``).
        sequence : int, optional
            Publisher's sequence number, when known.
        """
        if self._state != "open":
            self._require_open()
        try:
            channel = self._channel[topic]
        except KeyError:
            raise KeyError(f"topic {topic} was not added to bag {self.bag_dir}") from None
        self._mcap.add_message(channel, log_time_ns, data, publish_time_ns, sequence)
        self._count[topic] += 1
        if self._n == 0:
            self._t_min = self._t_max = log_time_ns
        elif log_time_ns < self._t_min:
            self._t_min = log_time_ns
        elif log_time_ns > self._t_max:
            self._t_max = log_time_ns
        self._n += 1

    def set_custom_data(self, key: str, value: Any) -> None:
        """Set one ``custom_data`` entry of ``metadata.yaml`` (value kept as text)."""
        if self._state == "finished":
            raise RuntimeError(f"bag {self.bag_dir} is finished")
        self._custom[str(key)] = str(value)

    # -- state ------------------------------------------------------------------
    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`finish`."""
        return self._state == "open"

    @property
    def finished(self) -> bool:
        """True once :meth:`finish` ran."""
        return self._state == "finished"

    @property
    def counts(self) -> Mapping[str, int]:
        """Messages written per topic (a read-only live view)."""
        return types.MappingProxyType(self._count)

    @property
    def message_count(self) -> int:
        """Messages written in total."""
        return self._n

    # -- end --------------------------------------------------------------------
    def metadata(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` mapping of the bag as written so far."""
        start = self._t_min if self._n else 0
        duration = self._t_max - self._t_min if self._n else 0
        topics = [{
            "topic_metadata": {
                "name": t.name,
                "type": t.type,
                "serialization_format": t.serialization_format,
                "offered_qos_profiles": yaml.safe_load(t.qos) or [],
                "type_description_hash": self._hash[t.name],
            },
            "message_count": self._count[t.name],
        } for t in self._topics.values()]
        name = self.mcap_path.name
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self._n,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name,
                       "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration},
                       "message_count": self._n}],
            "custom_data": dict(self._custom) or None,
            "ros_distro": self._distro,
        }

    def finish(self) -> None:
        """Close the MCAP file (summary, indexes) and write ``metadata.yaml``.

        Idempotent. ``metadata.yaml`` is written even when closing the MCAP
        file fails (the error is raised afterwards), so a bag whose recording
        ended by an exception is still described. Does nothing before
        :meth:`open`.
        """
        if self._state != "open":
            return
        self._state = "finished"
        info = self.metadata()
        try:
            try:
                if self._mcap is not None:
                    self._mcap.add_metadata("rosbag2", {"serialized_metadata": _dump(info)})
                    self._mcap.finish()
            finally:
                self._file.close()
        finally:
            tmp = self.metadata_path.with_suffix(".yaml.tmp")
            try:
                tmp.write_text(_dump({"rosbag2_bagfile_information": info}), encoding="utf-8")
                tmp.replace(self.metadata_path)
            except BaseException:
                # a full disk or a read-only folder: no half-written metadata left behind
                tmp.unlink(missing_ok=True)
                raise


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


class _UnbufferedFile:
    """A write-only file without a user-space buffer.

    The ``mcap`` writer hands over whole records (the header, a finished
    chunk, its message indexes, the summary), so each reaches the operating
    system in one ``write`` and survives the death of the writing process.
    (Not an ``io.RawIOBase``: the ``mcap`` writer would wrap one in a
    ``BufferedWriter``, whose buffer a killed process loses.)
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
