"""Reading the bench's bags back (no rclpy).

Messages are read with ``mcap``'s streaming (non-seeking) reader in file
order, which for a bag of the :class:`~hyst_bringup.bag.writer.BagWriter` is
receive order, and decoded with ``mcap_ros2``. The streaming reader needs no
summary section, so a bag whose writer was killed before ``finish()`` still
yields every message of its complete chunks (a warning names the file).

:func:`read_channel_vectors` turns a ``JointState``-as-channel-vector topic
(see :mod:`hyst_interfaces.topics`) into arrays for analysis.
"""

from __future__ import annotations

import struct
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np
import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import NonSeekingReader
from mcap_ros2.decoder import DecoderFactory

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
        doc = yaml.safe_load(f)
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
        Only these topics; all when None.

    Yields
    ------
    BagMessage
    """
    wanted = None if topics is None else list(topics)
    for path in mcap_files(bag_dir):
        with open(path, "rb") as f:
            reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
            it = reader.iter_decoded_messages(topics=wanted, log_time_order=False)
            n = 0
            while True:
                try:
                    schema, channel, message, decoded = next(it)
                except StopIteration:
                    break
                except (EndOfFile, struct.error) as e:
                    warnings.warn(f"{path} ends early after {n} messages (its writer did not "
                                  f"finish): {type(e).__name__}", RuntimeWarning, stacklevel=2)
                    break
                except McapError as e:
                    if n == 0:
                        raise
                    warnings.warn(f"{path}: unreadable after {n} messages: {e}",
                                  RuntimeWarning, stacklevel=2)
                    break
                n += 1
                yield BagMessage(channel.topic, schema.name if schema else "",
                                 message.log_time, message.publish_time, decoded)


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
    stamps: list[int] = []
    rows: list[Any] = []
    names: tuple[str, ...] | None = None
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
