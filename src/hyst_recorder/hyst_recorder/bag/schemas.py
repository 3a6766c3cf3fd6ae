"""Message definitions and type hashes of installed ROS 2 message types (no rclpy).

A rosbag2 MCAP file carries, for every message type, a schema with encoding
``ros2msg``, the name ``pkg/msg/Type`` and the *full* definition: the type's
``.msg`` text followed by every type it depends on, each introduced by a line
of 80 ``=`` and a ``MSG: pkg/Type`` line. :func:`message_definition` builds
that text the way ``rosbag2_storage_mcap``'s ``MessageDefinitionCache`` does
(Jazzy): the ``.msg`` files are taken verbatim, comments included, the
dependencies of a definition are visited in sorted order, depth first, each
at most once, under the name as written in the field (``std_msgs/Header``, or
``pkg/Type`` for a bare ``Type`` of the same package). Readers such as
``mcap_ros2`` and ``rosbags`` parse the comments away themselves.

:func:`type_hash` reads the ``RIHS01_...`` type description hash that
``rosidl`` installs in the ``.json`` file next to the ``.msg`` file.

Definitions are searched in ``<prefix>/share/<pkg>/msg/`` for every prefix of
``AMENT_PREFIX_PATH`` and for ``sys.prefix`` (a virtual environment holding the
Jazzy wheels).
"""

from __future__ import annotations

import functools
import json
import os
import re
import sys
from pathlib import Path

#: The line that separates the definitions in a ``ros2msg`` schema.
SEPARATOR = "=" * 80

# pkg/Type or pkg/msg/Type
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:msg/)?([a-zA-Z][a-zA-Z0-9_]*)$")
# the type of a field line ("std_msgs/Header header", "KeyValue[] values");
# the same expression rosbag2 uses, so the dependency set is the same
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
    "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"})
_MAX_DEPTH = 50


class DefinitionNotFoundError(LookupError):
    """No ``.msg`` file of a message type is installed on the search path."""


def _split(type_name: str) -> tuple[str, str]:
    m = _TYPE_NAME.match(type_name)
    if m is None:
        raise ValueError(f"'{type_name}' is not a message type name (pkg/msg/Type)")
    return m.group(1), m.group(2)


def search_prefixes() -> tuple[Path, ...]:
    """Install prefixes searched for ``share/<pkg>/msg``, in search order."""
    entries = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    entries.append(sys.prefix)
    seen: dict[str, None] = {}
    for e in entries:
        seen.setdefault(os.path.abspath(e), None)
    return tuple(Path(p) for p in seen)


@functools.lru_cache(maxsize=None)
def _msg_file(package: str, name: str, suffix: str) -> Path | None:
    for prefix in search_prefixes():
        path = prefix / "share" / package / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    return None


@functools.lru_cache(maxsize=None)
def _msg_text(package: str, name: str) -> str:
    path = _msg_file(package, name, ".msg")
    if path is None:
        searched = ", ".join(str(p / "share" / package / "msg") for p in search_prefixes())
        raise DefinitionNotFoundError(
            f"no definition of {package}/msg/{name}: {name}.msg is in none of {searched}")
    return path.read_text(encoding="utf-8")


def _dependencies(text: str, package: str) -> list[str]:
    deps: set[str] = set()
    for m in _FIELD_TYPE.finditer(text):
        field_type = m.group(1)
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)  # rosbag2 keeps them in a std::set


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Full ``ros2msg`` definition of a message type, as rosbag2 writes it.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` (or ``pkg/Type``), e.g. ``sensor_msgs/msg/JointState``.

    Returns
    -------
    str
        The type's ``.msg`` text, then each dependency as
        ``"\\n" + 80 * "=" + "\\nMSG: pkg/Type\\n" + its .msg text``.

    Raises
    ------
    ValueError
        For a malformed type name.
    DefinitionNotFoundError
        When the type or one of its dependencies is not installed.
    """
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f"definition of {type_name} nests deeper than {_MAX_DEPTH}")
        package, short = _split(name)
        text = _msg_text(package, short)
        out = [text]
        for dep in _dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out.append(f"\n{SEPARATOR}\nMSG: {dep}\n")
                out.append(append(dep, depth - 1))
        return "".join(out)

    return append(type_name, _MAX_DEPTH)


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """``RIHS01_...`` type description hash of a message type, ``""`` if unknown.

    Read from the ``type_hashes`` entry of the ``.json`` type description
    that ``rosidl`` installs next to the ``.msg`` file.
    """
    package, short = _split(type_name)
    path = _msg_file(package, short, ".json")
    if path is None:
        return ""
    try:
        hashes = json.loads(path.read_text(encoding="utf-8")).get("type_hashes", [])
    except (OSError, ValueError):
        return ""
    full = f"{package}/msg/{short}"
    for entry in hashes:
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""
