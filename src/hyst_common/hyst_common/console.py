"""The edge every bench executable shares: a closed stdout ends it quietly; node help.

``hyst_bag_info bag | head`` closes the pipe after ten lines; the tool's next
write raises :class:`BrokenPipeError`, and so does the interpreter's final
flush of ``sys.stdout``. :func:`console_main` wraps a console script's
``main`` the way the Python documentation recommends ("Note on SIGPIPE",
:mod:`signal`): on a broken pipe it points the stdout descriptor at
``/dev/null``, so the flush at exit has nowhere to fail, and ends with exit
code :data:`BROKEN_PIPE_EXIT` (141 = 128 + SIGPIPE, what a shell reports for
a C tool that the same pipe ended) instead of a traceback. Only a broken
stdout is treated so: a :class:`BrokenPipeError` while stdout still has a
reader (a socket or a child's pipe of the tool's own) propagates.

:func:`node_description` and :data:`ROS_ARGS_HELP` are the ``--help`` texts
of the nodes (:func:`hyst_common.ros_edge.parse_node_arguments`).

No rclpy here: the nodes' packages and the bring-up tools both use it.
"""

from __future__ import annotations

import functools
import os
import select
import signal
import sys
import textwrap
from typing import Callable, Sequence

#: Exit code of a tool whose stdout was closed by its reader (128 + SIGPIPE).
BROKEN_PIPE_EXIT = 128 + int(signal.SIGPIPE)


def stdout_reader_gone() -> bool:
    """True when stdout is a pipe or socket whose reader has closed it."""
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        events = poller.poll(0)
    except (OSError, ValueError, AttributeError):  # no real descriptor (captured stdout)
        return False
    return any(e & select.POLLERR for _, e in events)


def _stdout_closed() -> int:
    """Silence stdout for the rest of the process; the exit code to return."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except OSError:
        pass
    return BROKEN_PIPE_EXIT


def console_main(main: Callable[..., int | None]) -> Callable[..., int]:
    """Decorate a console script's ``main``: a reader that stops reading ends it quietly.

    The wrapped ``main(argv)`` returns what ``main`` returns (None as 0),
    with stdout flushed inside the guard; a :class:`BrokenPipeError` from
    writing to stdout returns :data:`BROKEN_PIPE_EXIT` instead of a traceback.
    The wrapper carries ``console_main = True`` (a test checks that every
    console script has it).
    """

    @functools.wraps(main)
    def wrapped(*args, **kwargs) -> int:
        try:
            code = main(*args, **kwargs)
            sys.stdout.flush()
        except BrokenPipeError:
            if not stdout_reader_gone():
                raise
            return _stdout_closed()
        return 0 if code is None else code

    wrapped.console_main = True  # type: ignore[attr-defined]
    return wrapped


#: How a node takes its ROS arguments (the epilog of its ``--help``).
ROS_ARGS_HELP = """\
ROS arguments follow --ros-args, as for every ROS 2 node:
  --params-file FILE      parameters from a ROS 2 params file (a bench scenario)
  -p NAME:=VALUE          one parameter (e.g. -p use_sim_time:=true)
  -r FROM:=TO             remap a topic or the node name
Every parameter, its default, range and unit: docs/PARAMETERS.md (hyst_params)."""


def node_description(summary: str, subscribes: Sequence[str],
                     publishes: Sequence[str]) -> str:
    """The ``--help`` description of a bench node: what it is and its topics."""
    def topics(label: str, names: Sequence[str]) -> str:
        return textwrap.fill(", ".join(names), 79, initial_indent=f"  {label:<12}",
                             subsequent_indent=" " * 14)

    return "\n".join([textwrap.fill(summary, 79), "", topics("subscribes:", subscribes),
                      topics("publishes:", publishes)])


__all__ = ["BROKEN_PIPE_EXIT", "ROS_ARGS_HELP", "console_main", "node_description",
           "stdout_reader_gone"]
