"""Reading the bench's bags back (no rclpy).

Messages are read with the streaming (non-seeking) scan of :mod:`.stream` in
file order, which for a bag of the :class:`~hyst_bringup.bag.writer.BagWriter`
is receive order, and decoded with ``mcap_ros2``. The scan needs no summary
section, so a bag whose writer was killed before ``finish()`` still
yields every message of its complete chunks (a warning names the file).

:func:`read_channel_vectors` turns a ``JointState``-as-channel-vector topic
(see :mod:`hyst_interfaces.topics`) into arrays for analysis.
"""

from __future__ import annotations

import struct
import warnings
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np
import yaml
from mcap.exceptions import McapError
from mcap_ros2.decoder import DecoderFactory

from hyst_bringup.bag.stream import McapScan

_NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class BagMessage:
    """One recorded message.

    Attributes
    ----------
    topic : str
        Topic name.
    type : str
        Message type, ``pkg/msg/Type``.
    log_time_ns : int
        Receive time, ns (the recorder's clock).
    publish_time_ns : int
        Send time, ns (the publisher's source timestamp).
    message : object
        The decoded message (an ``mcap_ros2`` dynamic message: fields as
        attributes, e.g. ``message.header.stamp.sec``).
    """

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    message: Any


def read_metadata(bag_dir: Path | str) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag's ``metadata.yaml``.

    Raises
    ------
    FileNotFoundError
        When the bag has no ``metadata.yaml`` (its writer did not finish).
    """
    path = Path(bag_dir) / "metadata.yaml"
    with open(path, encoding="utf-8") as f:
        # libyaml's safe loader when the wheel has it (every read of a topic checks
        # the metadata: a tenth of the pure-Python parse)
        doc = yaml.load(f, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    if not isinstance(doc, dict) or "rosbag2_bagfile_information" not in doc:
        raise ValueError(f"{path} is not rosbag2 metadata (no rosbag2_bagfile_information)")
    return doc["rosbag2_bagfile_information"]


def mcap_files(bag: Path | str) -> list[Path]:
    """The MCAP files of a bag: those named by ``metadata.yaml``, else ``*.mcap``.

    ``bag`` may also be one ``.mcap`` file.
    """
    bag = Path(bag)
    if bag.is_file():
        return [bag]
    if not bag.is_dir():
        raise FileNotFoundError(f"no bag at {bag}")
    if (bag / "metadata.yaml").is_file():
        files = [bag / p for p in read_metadata(bag).get("relative_file_paths", [])]
        if files and all(f.is_file() for f in files):
            return files
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"bag {bag} holds no .mcap file")
    return files


def read_messages(bag_dir: Path | str, topics: Iterable[str] | None = None
                  ) -> Iterator[BagMessage]:
    """Iterate over the decoded messages of a bag, in file (receive) order.

    Parameters
    ----------
    bag_dir : pathlib.Path or str
        The bag directory (or one ``.mcap`` file).
    topics : iterable of str, optional
        Only these topics; all when None. Messages of other topics are
        skipped before decoding.

    Yields
    ------
    BagMessage
    """
    wanted = None if topics is None else set(topics)
    factory = DecoderFactory()
    for path in mcap_files(bag_dir):
        scan = McapScan(path)
        decoders: dict[int, Any] = {}
        n = 0
        for ch, _, log, pub, data in scan.messages(wanted):
            decode = decoders.get(ch)
            if decode is None:
                channel = scan.channels[ch]
                decode = factory.decoder_for(channel.message_encoding,
                                             scan.schemas.get(channel.schema_id))
                if decode is None:
                    raise McapError(f"{path}: no decoder for channel {channel.topic} "
                                    f"({channel.message_encoding})")
                decoders[ch] = decode
            n += 1
            topic, type_name = scan.topic_type(ch)
            yield BagMessage(topic, type_name, log, pub, decode(bytes(data)))
        if not scan.complete:
            warnings.warn(f"{path} ends early after {n} messages (its writer did not "
                          "finish)", RuntimeWarning, stacklevel=2)


@dataclass(frozen=True)
class RawMessage:
    """One recorded message, still serialized.

    Attributes
    ----------
    topic, type : str
        Topic name and message type (``pkg/msg/Type``).
    log_time_ns, publish_time_ns : int
        Receive and send time, ns.
    sequence : int
        The publisher's sequence number as recorded (0 when unknown).
    data : bytes
        The serialized (CDR) message.
    """

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


def iter_raw_messages(bag_dir: Path | str, topics: Iterable[str] | None = None, *,
                      stacklevel: int = 2) -> Iterator[RawMessage]:
    """Iterate over the serialized messages of a bag, in file (receive) order.

    The fast counterpart of :func:`read_messages` (no decoding; see
    :mod:`.stream`). A file cut short (its writer killed) yields the
    messages of its complete chunks, with a ``RuntimeWarning`` naming it.
    """
    wanted = None if topics is None else set(topics)
    for path in mcap_files(bag_dir):
        scan = McapScan(path)
        n = 0
        for ch, seq, log, pub, data in scan.messages(wanted):
            topic, type_name = scan.topic_type(ch)
            n += 1
            yield RawMessage(topic, type_name, log, pub, seq, bytes(data))
        if not scan.complete:
            warnings.warn(f"{path} ends early after {n} messages (its writer did not "
                          "finish)", RuntimeWarning, stacklevel=stacklevel)


@dataclass(frozen=True, eq=False)
class ChannelVectors:
    """A channel-vector topic as arrays (read-only).

    Attributes
    ----------
    topic : str
        Topic name.
    t_ns : numpy.ndarray of int64, shape (n,)
        Sample times, ns (the messages' ``header.stamp``).
    names : tuple of str
        Channel names, in column order.
    values : numpy.ndarray of float64, shape (n, n_channels)
        Channel values in SI units (the messages' ``position``).
    """

    topic: str
    t_ns: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray

    @property
    def t_s(self) -> np.ndarray:
        """Sample times, s."""
        return self.t_ns * 1e-9

    def column(self, name: str) -> np.ndarray:
        """Values of one channel, shape (n,).

        Raises
        ------
        KeyError
            Naming the channels the topic has.
        """
        try:
            i = self.names.index(name)
        except ValueError:
            raise KeyError(f"{self.topic} has no channel '{name}'; "
                           f"channels: {', '.join(self.names)}") from None
        return self.values[:, i]

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


def read_channel_vectors(bag_dir: Path | str, topic: str) -> ChannelVectors:
    """Read a ``JointState`` channel-vector topic into arrays.

    Raises
    ------
    ValueError
        When the channel names change within the topic, or a message's
        ``position`` does not match its ``name`` list.
    """
    return read_channel_vector_topics(bag_dir, [topic])[topic]


#: Recently read topics: (files with size and mtime, topic) -> ChannelVectors.
#: The arrays are read-only, so callers share them safely.
_CACHE: OrderedDict[tuple, ChannelVectors] = OrderedDict()
_CACHE_ENTRIES = 16


def _files_key(bag_dir: Path | str) -> tuple:
    out = []
    for p in mcap_files(bag_dir):
        st = p.stat()
        out.append((str(p.resolve()), st.st_size, st.st_mtime_ns))
    return tuple(out)


def read_channel_vector_topics(bag_dir: Path | str, topics: Iterable[str]
                               ) -> dict[str, ChannelVectors]:
    """Read several channel-vector topics in one pass over the bag.

    The last few topics read are kept (keyed by the files' size and
    modification time, so a changed bag is read again); analysing a bag
    reads each topic once.
    """
    key = _files_key(bag_dir)
    wanted = list(dict.fromkeys(topics))
    out = {t: _CACHE[(key, t)] for t in wanted if (key, t) in _CACHE}
    missing = [t for t in wanted if t not in out]
    if missing:
        payload = {t: bytearray() for t in missing}
        lengths: dict[str, list[int]] = {t: [] for t in missing}
        for m in iter_raw_messages(bag_dir, missing, stacklevel=4):
            payload[m.topic] += m.data
            lengths[m.topic].append(len(m.data))
        for t in missing:
            fast = _decode_uniform_joint_states(payload[t], lengths[t])
            payload[t] = bytearray()
            if fast is None:
                vec = _decode_each(bag_dir, t)
            else:
                t_ns, names, values = fast
                t_ns.flags.writeable = False
                values.flags.writeable = False
                vec = ChannelVectors(t, t_ns, names, values)
            out[t] = _CACHE[(key, t)] = vec
            while len(_CACHE) > _CACHE_ENTRIES:
                _CACHE.popitem(last=False)
    for t in wanted:
        _CACHE.move_to_end((key, t))
    return {t: out[t] for t in wanted}


def _decode_each(bag_dir: Path | str, topic: str) -> ChannelVectors:
    """Message-by-message decoding (any JointState layout)."""
    stamps: list[int] = []
    rows: list[Any] = []
    names: tuple[str, ...] | None = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # warned once by the fast pass
        for m in read_messages(bag_dir, [topic]):
            msg = m.message
            if names is None:
                names = tuple(msg.name)
            elif len(msg.name) != len(names) or tuple(msg.name) != names:
                raise ValueError(f"{topic}: channels change at message {len(rows)}: "
                                 f"{tuple(msg.name)} after {names}")
            if len(msg.position) != len(names):
                raise ValueError(f"{topic}: message {len(rows)} has {len(msg.position)} "
                                 f"positions for {len(names)} channels")
            stamps.append(msg.header.stamp.sec * _NS_PER_S + msg.header.stamp.nanosec)
            rows.append(msg.position)
    names = names or ()
    t_ns = np.array(stamps, dtype=np.int64)
    values = (np.array(rows, dtype=np.float64).reshape(len(rows), len(names)))
    t_ns.flags.writeable = False
    values.flags.writeable = False
    return ChannelVectors(topic, t_ns, names, values)


_CDR_LE = b"\x00\x01"
_BLOCK_ROWS = 65536


def _align(p: int, n: int) -> int:
    """Offset ``p`` (from the message start, 4-byte encapsulation header
    included) aligned to ``n`` bytes of the CDR payload."""
    return 4 + ((p - 4 + n - 1) & ~(n - 1))


def joint_state_layout(data: bytes | memoryview
                       ) -> tuple[tuple[str, ...], int, int, list[tuple[int, int]]] | None:
    """Channel names and where the ``position`` values sit in a serialized JointState.

    Parameters
    ----------
    data : bytes
        One ``sensor_msgs/msg/JointState`` in little-endian CDR, with its
        4-byte encapsulation header.

    Returns
    -------
    tuple or None
        ``(names, offset, n, fixed)``: the ``name`` list, the byte offset of
        ``position[0]``, the number of positions, and the byte ranges
        ``(start, end)`` that hold the layout (encapsulation, ``frame_id``,
        names, sequence lengths; not the stamp, the values or the alignment
        padding, which Fast-CDR leaves uninitialised). None when the message
        is not little-endian CDR, ``position`` and ``name`` differ in length,
        or ``velocity`` or ``effort`` are not empty (the channel-vector use).
    """
    if bytes(data[:2]) != _CDR_LE:
        return None
    try:
        fixed = [(0, 4)]
        p = 12                                   # after header.stamp (int32 sec, uint32 nanosec)
        (flen,) = struct.unpack_from("<I", data, p)
        fixed.append((p, p + 4 + flen))          # header.frame_id
        p += 4 + flen
        p = _align(p, 4)
        (count,) = struct.unpack_from("<I", data, p)
        fixed.append((p, p + 4))
        p += 4
        names = []
        for _ in range(count):
            p = _align(p, 4)
            (slen,) = struct.unpack_from("<I", data, p)
            fixed.append((p, p + 4 + slen))
            names.append(bytes(data[p + 4:p + 4 + slen - 1]).decode("utf-8"))
            p += 4 + slen
        p = _align(p, 4)
        (n,) = struct.unpack_from("<I", data, p)
        fixed.append((p, p + 4))
        p += 4
        if n:
            p = _align(p, 8)
        offset = p
        p += 8 * n
        for _ in ("velocity", "effort"):
            p = _align(p, 4)
            (m,) = struct.unpack_from("<I", data, p)
            if m:
                return None
            fixed.append((p, p + 4))
            p += 4
        if n != count:
            return None
        return tuple(names), offset, n, fixed
    except (struct.error, UnicodeDecodeError):
        return None


def _decode_uniform_joint_states(payload: bytearray, lengths: list[int]
                                 ) -> tuple[np.ndarray, tuple[str, ...], np.ndarray] | None:
    """Decode JointStates that all share one layout (same bytes but stamp and
    positions), vectorised; None when they do not."""
    n_msgs = len(lengths)
    if n_msgs == 0:
        return np.zeros(0, np.int64), (), np.zeros((0, 0))
    size = lengths[0]
    if any(length != size for length in lengths):
        return None
    rows = np.frombuffer(payload, dtype=np.uint8).reshape(n_msgs, size)
    layout = joint_state_layout(rows[0].tobytes())
    if layout is None:
        return None
    names, offset, n, fixed = layout
    end = offset + 8 * n
    mask = np.zeros(size, dtype=bool)
    for a, b in fixed:
        mask[a:b] = True
    columns = np.flatnonzero(mask)
    reference = rows[0, columns]
    for a in range(0, n_msgs, _BLOCK_ROWS):  # the layout bytes of every message as the first
        if not (rows[a:a + _BLOCK_ROWS, columns] == reference).all():
            return None
    sec = np.ascontiguousarray(rows[:, 4:8]).view("<i4").ravel().astype(np.int64)
    nsec = np.ascontiguousarray(rows[:, 8:12]).view("<u4").ravel().astype(np.int64)
    values = np.ascontiguousarray(rows[:, offset:end]).view("<f8").astype(np.float64, copy=False)
    return sec * _NS_PER_S + nsec, names, values.reshape(n_msgs, n)
