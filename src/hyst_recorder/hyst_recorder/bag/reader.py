"""Reading the bench's bags back (no rclpy).

Messages are read with the streaming (non-seeking) scan of :mod:`.stream` in
file order, which for a bag of the :class:`~hyst_recorder.bag.writer.BagWriter`
is receive order, and decoded with ``mcap_ros2``. The scan needs no summary
section, so a bag whose writer was killed before ``finish()`` still
yields every message of its complete chunks (a warning names the file).

:func:`read_channel_vectors` turns a ``JointState``-as-channel-vector topic
(see :mod:`hyst_common.topics`) into arrays for analysis.
"""

from __future__ import annotations

import copy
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

from hyst_recorder.bag.stream import BagError, McapScan, regular_file
from hyst_common import topics
from hyst_common.joint_state_cdr import decode_uniform_joint_states
from hyst_common.params import shown

_NS_PER_S = 1_000_000_000
#: Largest YAML file of a bag read (``metadata.yaml``, ``params.yaml``) [bytes].
MAX_YAML_BYTES = 16 * 1024 * 1024
#: What ``mcap_ros2`` raises on a schema or message it cannot decode.
_DECODE_ERRORS = (McapError, struct.error, ValueError, RuntimeError, IndexError,
                  NotImplementedError, UnicodeDecodeError)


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


def yaml_error_text(error: Exception) -> str:
    """One line saying why YAML text did not load (the problem and where)."""
    problem = getattr(error, "problem", None)
    mark = getattr(error, "problem_mark", None)
    if problem and mark is not None:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return " ".join(str(error).split())


def read_yaml_file(path: Path | str) -> Any:
    """The YAML document of one file of a bag (``metadata.yaml``, ``params.yaml``).

    Raises
    ------
    BagError
        When the file is not a regular file, is larger than
        :data:`MAX_YAML_BYTES`, is not UTF-8 or not valid YAML.
    """
    path = Path(path)
    st = regular_file(path)
    if st.st_size > MAX_YAML_BYTES:
        raise BagError(f"{path} is larger than {MAX_YAML_BYTES} bytes")
    key = (str(path.resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    if key in _YAML_CACHE:
        _YAML_CACHE.move_to_end(key)
        return copy.deepcopy(_YAML_CACHE[key])
    try:
        with open(path, encoding="utf-8") as f:
            # libyaml's safe loader when the wheel has it: much faster than the pure-Python parse
            doc = yaml.load(f, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except UnicodeDecodeError as e:
        raise BagError(f"{path} is not UTF-8 text: {e.reason} at byte {e.start}") from None
    except (yaml.YAMLError, ValueError) as e:  # ValueError: an integer beyond Python's limit
        raise BagError(f"{path} is not valid YAML: {yaml_error_text(e)}") from None
    _YAML_CACHE[key] = doc
    if len(_YAML_CACHE) > _YAML_CACHE_ENTRIES:
        _YAML_CACHE.popitem(last=False)
    return copy.deepcopy(doc)


#: Recently parsed YAML files: (path, inode, size, mtime) -> document. A bag's
#: ``metadata.yaml`` and ``params.yaml`` are parsed once per analysis however
#: many readers ask; callers get copies, so they may change them.
_YAML_CACHE: OrderedDict[tuple, Any] = OrderedDict()
_YAML_CACHE_ENTRIES = 32


def bag_file(bag: Path | str, name: str) -> Path:
    """``bag / name``, a file of the bag folder that does not lead outside it.

    Raises
    ------
    BagError
        When ``name`` (or a symbolic link on the way) leads outside ``bag``.
    """
    bag = Path(bag)
    path = bag / name
    if Path(name).is_absolute() or not path.resolve().is_relative_to(bag.resolve()):
        raise BagError(f"{path} leads outside the bag folder {bag}")
    return path


def read_metadata(bag_dir: Path | str) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a bag's ``metadata.yaml``.

    Raises
    ------
    BagError
        When the bag has no ``metadata.yaml`` (its writer did not finish), or
        it is no rosbag2 metadata (see :func:`read_yaml_file`).
    """
    path = bag_file(bag_dir, "metadata.yaml")
    doc = read_yaml_file(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("rosbag2_bagfile_information"),
                                                   dict):
        raise BagError(f"{path} is not rosbag2 metadata (no rosbag2_bagfile_information "
                       "mapping)")
    return doc["rosbag2_bagfile_information"]


def _inside(bag: Path, name: Any, where: str) -> Path:
    """``bag / name`` for a file name of ``metadata.yaml`` that stays inside ``bag``."""
    if not isinstance(name, str) or not name:
        raise BagError(f"{bag / 'metadata.yaml'}: {where} = {shown(name)} is not a file name")
    try:
        return bag_file(bag, name)
    except BagError:
        raise BagError(f"{bag / 'metadata.yaml'}: {where} = {shown(name)} is outside the bag "
                       f"folder {bag}") from None


def mcap_files(bag: Path | str) -> list[Path]:
    """The MCAP files of a bag: those named by ``metadata.yaml``, else ``*.mcap``.

    ``bag`` may also be one ``.mcap`` file. Every file is a regular file
    inside the bag folder (a name of ``metadata.yaml`` that leads outside it,
    by ``..``, an absolute path or a symbolic link, is refused).

    Raises
    ------
    BagError
        No bag at ``bag``, a file name that leaves the folder, a file that is
        not a regular file, or no ``.mcap`` file.
    """
    bag = Path(bag)
    if not bag.is_dir():
        if not bag.exists():
            raise BagError(f"no bag at {bag}")
        regular_file(bag)
        return [bag]
    if (bag / "metadata.yaml").exists():
        paths = read_metadata(bag).get("relative_file_paths", [])
        if not isinstance(paths, list):
            raise BagError(f"{bag / 'metadata.yaml'}: relative_file_paths is not a list")
        files = [_inside(bag, p, f"relative_file_paths[{i}]") for i, p in enumerate(paths)]
        if files and all(f.exists() for f in files):
            for f in files:
                regular_file(f)
            return files
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise BagError(f"bag {bag} holds no .mcap file")
    for f in files:
        regular_file(bag_file(bag, f.name))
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
            topic, type_name = scan.topic_type(ch)
            if decode is None:
                channel = scan.channels[ch]
                try:
                    decode = factory.decoder_for(channel.message_encoding,
                                                 scan.schemas.get(channel.schema_id))
                except _DECODE_ERRORS as e:
                    raise BagError(f"{path}: the schema of {topic} ({type_name}) does not "
                                   f"parse: {e}") from None
                if decode is None:
                    raise BagError(f"{path}: no decoder for channel {channel.topic} "
                                   f"({channel.message_encoding})")
                decoders[ch] = decode
            n += 1
            try:
                message = decode(bytes(data))
            except _DECODE_ERRORS as e:
                raise BagError(f"{path}: message {n} of {topic} ({type_name}) does not "
                               f"decode: {e or type(e).__name__}") from None
            yield BagMessage(topic, type_name, log, pub, message)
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
    stray : int
        Messages of the topic left out of the arrays: their channel names,
        or the number of their values, differ from those of most of the
        topic's messages (e.g. a command of another publisher).
    """

    topic: str
    t_ns: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    stray: int = 0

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

    The arrays hold the messages with the topic's main layout, the channel
    names most of its messages have (one value per name); the others are
    counted in :attr:`ChannelVectors.stray`, with a ``RuntimeWarning``.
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
            fast = decode_uniform_joint_states(payload[t], lengths[t])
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
    """Message-by-message decoding (any JointState layout); the main layout's
    messages go into the arrays, the others are counted as stray."""
    decoded: list[tuple[tuple[str, ...], int, Any]] = []
    layouts: dict[tuple[str, ...], int] = {}
    malformed = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # warned once by the fast pass
        for m in read_messages(bag_dir, [topic]):
            msg = m.message
            names = tuple(msg.name)
            if len(msg.position) != len(names):
                malformed += 1
                continue
            layouts[names] = layouts.get(names, 0) + 1
            decoded.append((names, msg.header.stamp.sec * _NS_PER_S + msg.header.stamp.nanosec,
                            msg.position))
    # the main layout: the most frequent; on a tie the first seen
    main = max(layouts, key=layouts.get) if layouts else ()
    stamps = [t for names, t, _ in decoded if names == main]
    rows = [position for names, _, position in decoded if names == main]
    stray = len(decoded) - len(rows) + malformed
    if stray:
        warnings.warn(f"{topic}: {stray} message(s) left out: their channels differ from "
                      f"the topic's {main} (or their values do not match their names)",
                      RuntimeWarning, stacklevel=4)
    t_ns = np.array(stamps, dtype=np.int64)
    values = (np.array(rows, dtype=np.float64).reshape(len(rows), len(main)))
    t_ns.flags.writeable = False
    values.flags.writeable = False
    return ChannelVectors(topic, t_ns, main, values, stray)


def bag_parameters(bag: Path) -> dict:
    """The parameters of the run recorded in ``bag`` (its ``params.yaml``), by node.

    Raises
    ------
    BagError
        When ``params.yaml`` is not a ROS params file (a mapping of node
        sections, each with a ``ros__parameters`` mapping).
    """
    path = Path(bag) / "params.yaml"
    if not path.exists() and not path.is_symlink():
        return {}
    path = bag_file(bag, "params.yaml")
    doc = read_yaml_file(path) or {}
    if not isinstance(doc, dict) or not all(
            isinstance(body, dict) and isinstance(body.get("ros__parameters", {}), dict)
            for body in doc.values()):
        raise BagError(f"{path} is not a ROS params file (node: {{ros__parameters: {{...}}}})")
    return {node: body.get("ros__parameters", {}) for node, body in doc.items()}


def status_history(bag: Path | str) -> list[tuple[str, dict[str, str]]]:
    """Every ``/diagnostics`` status in ``bag``, in file order: ``(name, key-values)``."""
    return [(st.name, {kv.key: kv.value for kv in st.values})
            for rec in read_messages(bag, topics=[topics.DIAGNOSTICS])
            for st in rec.message.status]


def final_statuses(bag: Path | str, statuses: list[tuple[str, dict[str, str]]] | None = None
                   ) -> dict[str, dict[str, str]]:
    """The last ``/diagnostics`` key-values of every status name in ``bag``.

    ``statuses``: the bag's :func:`status_history`, when the caller has read
    it (the bag is then not read again).
    """
    return dict(status_history(bag) if statuses is None else statuses)
