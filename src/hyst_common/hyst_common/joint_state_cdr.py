"""The one codec of the bench's channel vectors: ``sensor_msgs/JointState`` in CDR.

Every per-sample message of the bench (sensor, command, truth, internals) is a
``JointState`` used as a channel vector: the names are the channels, the
positions their values, ``velocity`` and ``effort`` empty. The nodes encode
and decode them with :class:`VectorCodec` (a template per channel list, only
the stamp and the values written per message; :mod:`hyst_common.ros_edge`
hands the bytes to rclpy), and the bag reader
(:mod:`hyst_recorder.bag.reader`) decodes a whole recorded topic with the same
codec, found from its first message (:meth:`VectorCodec.of_message`,
:meth:`VectorCodec.decode_rows`, :func:`decode_uniform_joint_states`). Pure
(no rclpy): little-endian CDR with its 4-byte encapsulation header, as Fast
CDR writes it.
"""

from __future__ import annotations

import struct
from typing import Sequence

import numpy as np

from hyst_common.stamps import NS_PER_S, join_ns, split_ns

#: ``builtin_interfaces/Time`` in CDR right after the 4-byte encapsulation header.
_STAMP = struct.Struct("<iI")
_CDR_LE = b"\x00\x01"
#: Messages compared at once by :meth:`VectorCodec.decode_rows`.
_BLOCK_ROWS = 65536


def write_stamp(buf: bytearray, t_ns: int) -> None:
    """Write the header stamp ``t_ns`` [ns] of a serialised message into ``buf``, in place.

    The stamp (``builtin_interfaces/Time``) of every stamped bench message
    (a ``JointState``'s ``header.stamp``, a ``rosgraph_msgs/Clock``'s
    ``clock``) is the first field of its CDR payload, right after the 4-byte
    encapsulation header.

    Parameters
    ----------
    buf : bytearray
        One serialised message in little-endian CDR.
    t_ns : int
        The time, ns.
    """
    sec, nanosec = split_ns(t_ns)
    _STAMP.pack_into(buf, 4, sec, nanosec)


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


def joint_state_cdr(frame_id: str, names: Sequence[str], n: int) -> tuple[bytearray, int]:
    """CDR (little endian, zero padding) of a ``JointState`` with ``n`` zero positions.

    Returns the bytes and the offset of the first position value. Alignment
    counts from the end of the 4-byte encapsulation header, as Fast CDR does;
    an empty sequence of doubles is not aligned.
    """
    out = bytearray(b"\x00\x01\x00\x00")

    def align(a: int) -> None:
        out.extend(bytes(-(len(out) - 4) % a))

    def string(text: str) -> None:
        raw = text.encode()
        align(4)
        out.extend(struct.pack("<I", len(raw) + 1) + raw + b"\x00")

    out.extend(struct.pack("<iI", 0, 0))
    string(frame_id)
    align(4)
    out.extend(struct.pack("<I", len(names)))
    for name in names:
        string(name)
    align(4)
    out.extend(struct.pack("<I", n))
    if n:
        align(8)
    at = len(out)
    out.extend(bytes(8 * n))
    for _ in ("velocity", "effort"):
        align(4)
        out.extend(struct.pack("<I", 0))
    return out, at


class VectorCodec:
    """A channel vector with a fixed channel list, serialised without rclpy's conversion.

    rclpy turns every ``JointState`` into its C structure field by field
    (the setters check each name and value, the conversion copies every
    string) before the middleware serialises it; for the bench's vectors that
    costs more than the physics. The channel names of a stream never change,
    so this codec serialises one template message (CDR, as rclpy would) and,
    per message, writes only the stamp and the values into a copy of it; the
    bytes go to :meth:`rclpy.publisher.Publisher.publish` as a serialised
    message. :meth:`decode` reads a serialised message back the same way when
    its layout (frame id, names, lengths) is the template's, and returns None
    otherwise, so the caller falls back to full deserialisation. The bytes
    are those ``serialize_message`` gives for the same message (tested).

    Parameters
    ----------
    names : sequence of str
        The channels, in order.
    frame_id : str, optional
        ``header.frame_id`` of every message.
    """

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        self.names = tuple(names)
        self.frame_id = frame_id
        n = len(self.names)
        tpl, at = joint_state_cdr(frame_id, self.names, n)
        self._template = bytes(tpl)
        self._at = at
        self._end = at + 8 * n
        self._values_struct = struct.Struct(f"<{n}d")
        self._buf = bytearray(self._template)
        self._values = np.frombuffer(self._buf, dtype="<f8", count=n, offset=at)
        layout = joint_state_layout(self._template)
        assert layout is not None and layout[1] == at  # the template parses as itself
        mask = np.zeros(len(tpl), dtype=bool)
        for start, end in layout[3]:
            mask[start:end] = True
        #: The bytes that hold the layout (not the stamp, the values or the padding).
        self._layout_columns = np.flatnonzero(mask)
        self._layout_bytes = np.frombuffer(self._template, dtype=np.uint8)[self._layout_columns]

    @classmethod
    def of_message(cls, data: bytes | memoryview) -> "VectorCodec | None":
        """The codec of a serialised channel vector's layout, None if it is not one.

        Parameters
        ----------
        data : bytes
            One ``sensor_msgs/msg/JointState`` in little-endian CDR
            (:func:`joint_state_layout` says what qualifies).
        """
        layout = joint_state_layout(data)
        if layout is None:
            return None
        (flen,) = struct.unpack_from("<I", data, 12)
        try:
            frame_id = bytes(data[16:16 + flen - 1]).decode("utf-8")
        except UnicodeDecodeError:
            return None
        codec = cls(layout[0], frame_id)
        return codec if codec.size == len(data) else None

    @property
    def size(self) -> int:
        """Bytes of one serialised message."""
        return len(self._template)

    def encode(self, t_ns: int, values: Sequence[float]) -> bytes:
        """Serialised ``JointState`` stamped ``t_ns`` with ``values`` [SI] in channel order."""
        write_stamp(self._buf, t_ns)
        self._values[:] = values
        return bytes(self._buf)

    def decode(self, data: bytes, pick: Sequence[int] | None = None
               ) -> tuple[int, np.ndarray] | None:
        """``(t_ns, values)`` of a serialised message of this layout, None for another layout.

        ``values`` is a new float64 array: the channels in channel order, or
        the channels ``pick`` (indices into :attr:`names`) in that order. A
        message whose padding is not zero (Fast CDR leaves it uninitialised)
        is compared on its layout bytes only.
        """
        tpl = self._template
        if len(data) != len(tpl):
            return None
        if (data[12:self._at] != tpl[12:self._at] or data[self._end:] != tpl[self._end:]
                or data[:4] != tpl[:4]):
            row = np.frombuffer(data, dtype=np.uint8)[self._layout_columns]
            if not np.array_equal(row, self._layout_bytes):
                return None
        sec, nanosec = _STAMP.unpack_from(data, 4)
        values = self._values_struct.unpack_from(data, self._at)
        if pick is not None:
            values = [values[i] for i in pick]
        return join_ns(sec, nanosec), np.array(values, dtype=float)

    def decode_rows(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Stamps and values of many messages of this layout at once, None if one differs.

        Parameters
        ----------
        rows : numpy.ndarray of uint8, shape (M, size)
            One serialised message per row.

        Returns
        -------
        t_ns : numpy.ndarray of int64, shape (M,)
        values : numpy.ndarray, shape (M, n)
        """
        if rows.ndim != 2 or rows.shape[1] != self.size:
            return None
        cols = self._layout_columns
        for a in range(0, rows.shape[0], _BLOCK_ROWS):  # the layout bytes of every message
            if not (rows[a:a + _BLOCK_ROWS, cols] == self._layout_bytes).all():
                return None
        sec = np.ascontiguousarray(rows[:, 4:8]).view("<i4").ravel().astype(np.int64)
        nsec = np.ascontiguousarray(rows[:, 8:12]).view("<u4").ravel().astype(np.int64)
        values = np.ascontiguousarray(rows[:, self._at:self._end]).view("<f8")
        return (sec * NS_PER_S + nsec,
                values.astype(np.float64, copy=False).reshape(rows.shape[0], len(self.names)))


def decode_uniform_joint_states(payload: bytearray, lengths: list[int]
                                ) -> tuple[np.ndarray, tuple[str, ...], np.ndarray] | None:
    """Decode serialised channel vectors that all share one layout, vectorised.

    Parameters
    ----------
    payload : bytearray
        The messages one after the other.
    lengths : list of int
        Length of each message.

    Returns
    -------
    tuple or None
        ``(t_ns, names, values)``; None when the messages differ in layout
        (or are not channel vectors): decode them one by one then.
    """
    n_msgs = len(lengths)
    if n_msgs == 0:
        return np.zeros(0, np.int64), (), np.zeros((0, 0))
    size = lengths[0]
    if any(length != size for length in lengths):
        return None
    rows = np.frombuffer(payload, dtype=np.uint8).reshape(n_msgs, size)
    codec = VectorCodec.of_message(rows[0].tobytes())
    if codec is None:
        return None
    decoded = codec.decode_rows(rows)
    if decoded is None:
        return None
    return decoded[0], codec.names, decoded[1]


__all__ = ["write_stamp", "joint_state_layout", "joint_state_cdr", "VectorCodec",
           "decode_uniform_joint_states"]
