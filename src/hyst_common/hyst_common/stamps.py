"""Sample times as integer nanoseconds, and their conversion to stamps.

Every bench message carries the time of the sample it belongs to. Times are
kept as integer nanoseconds so that the plant, the controller and the
recorder agree on them exactly; seconds are derived with :func:`ns_to_s` in
one place so that the node graph and the batch path compute the same float.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000


def ns_to_s(t_ns: int) -> float:
    """Seconds from integer nanoseconds (the one conversion used everywhere)."""
    return t_ns * 1e-9


def s_to_ns(t_s: float) -> int:
    """Integer nanoseconds nearest to a time in seconds."""
    return int(round(t_s * NS_PER_S))


def split_ns(t_ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` fields of a ``builtin_interfaces/Time`` for ``t_ns``."""
    return t_ns // NS_PER_S, t_ns % NS_PER_S


def join_ns(sec: int, nanosec: int) -> int:
    """Integer nanoseconds from ``builtin_interfaces/Time`` fields."""
    return sec * NS_PER_S + nanosec
