"""Who may publish on the bench's topics: the decision of the publisher check (no rclpy).

Any process on a run's ROS domain can publish on its topics: a forged plant
status on ``/diagnostics`` could end a recording, a ``/clock`` stretch a
bag, a command move the plant. The nodes therefore list the publishers of
the topics they depend on (``get_publishers_info_by_topic``: node name,
namespace, endpoint GID) and hand them to a :class:`PublisherCheck`, which
says which are foreign:

* a publisher whose node is not one the bench expects on that topic
  (:data:`PUBLISHERS`, by role: ``hyst_plant`` and its ``hyst_plant_io``
  input node are the plant, ``hyst_controller`` the controller), or in
  another namespace than the checking node's;
* a publisher of an expected role from a second DDS participant: the first
  participant seen publishing as a role is pinned to it (the participant is
  the GID's first 12 bytes, the Fast DDS GUID prefix: one per ROS context,
  shared by every node of a process or of a composed graph), and every
  other participant claiming that role later is foreign; participants that
  claim an unpinned role in the same look are all foreign (there is no
  telling which is the run's).

What it protects against: a careless or hostile *bench-level* stranger on
the domain (``hyst_replay`` of an old bag, a second run forced onto the
domain, a script publishing a status, a clock or a command under any node
name) is seen within one graph poll and, where a message's origin cannot be
told (a subscription matched with more publishers than its topic has
roles, :func:`max_publishers`), its messages are not acted on. What it does
not protect against: a stranger that starts before the run and takes a
role's name is pinned instead of the run's node (the run's node is then the
foreign one: the run still ends as ``foreign_publisher``); a publisher that
appears, publishes and leaves between two polls while no second publisher
is matched; and anyone who forges DDS traffic itself (GUIDs, node names):
without DDS Security nothing on the wire is authenticated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

from hyst_common import topics

PLANT, CONTROLLER = "plant", "controller"
#: Roles of the bench's node names.
ROLE_OF_NODE: dict[str, str] = {"hyst_plant": PLANT, "hyst_plant_io": PLANT,
                                "hyst_controller": CONTROLLER}
#: Roles that publish on each bench topic.
PUBLISHERS: dict[str, frozenset[str]] = {
    topics.CLOCK: frozenset({PLANT}),
    topics.SENSORS: frozenset({PLANT}),
    topics.TRUTH: frozenset({PLANT}),
    topics.COMMAND: frozenset({CONTROLLER}),
    topics.INTERNALS: frozenset({CONTROLLER}),
    topics.DIAGNOSTICS: frozenset({PLANT, CONTROLLER}),
}
#: Bytes of an endpoint GID that name its DDS participant (the GUID prefix).
PARTICIPANT_BYTES = 12
#: Node name the ROS graph gives an endpoint before its node's announcement
#: (``ros_discovery_info``) has come; DDS discovers the endpoint first.
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
#: Looks an endpoint may stay without a node name before it is judged foreign
#: (a DDS writer that is no ROS node never gets one).
PENDING_LOOKS = 10


def max_publishers(topic: str) -> int:
    """Most publishers a bench run has on ``topic`` (one per role): more means a stranger."""
    return len(PUBLISHERS[topic])


@dataclass(frozen=True)
class Endpoint:
    """One publisher of a topic, as the ROS graph lists it.

    Attributes
    ----------
    topic : str
    node_name, node_namespace : str
        The node that created it (anyone can choose these).
    gid : bytes
        The endpoint GID (participant GUID prefix + entity id).
    """

    topic: str
    node_name: str
    node_namespace: str
    gid: bytes

    @property
    def participant(self) -> bytes:
        """The DDS participant (one per ROS context) the endpoint belongs to."""
        return self.gid[:PARTICIPANT_BYTES]

    def text(self) -> str:
        """``/topic from /ns/node (participant <hex>)``."""
        ns = self.node_namespace.rstrip("/")
        return f"{self.topic} from {ns}/{self.node_name} (participant {self.participant.hex()})"


@dataclass(frozen=True)
class Foreign:
    """A publisher the run did not start, and why it is foreign."""

    endpoint: Endpoint
    reason: str

    def text(self) -> str:
        """One line naming the publisher and the reason."""
        return f"{self.endpoint.text()}: {self.reason}"


@dataclass
class PublisherCheck:
    """Decides which publishers of the watched topics are foreign; keeps what it saw.

    Parameters
    ----------
    watched : iterable of str
        The bench topics the node depends on.
    namespace : str, optional
        The namespace the bench's nodes run in (the checking node's).

    Attributes
    ----------
    pins : dict
        Role -> the participant pinned to it.
    foreign : list of Foreign
        Every foreign publisher seen so far (each once).
    present : set of str
        The watched topics with a foreign publisher in the latest look.
    """

    watched: Iterable[str]
    namespace: str = "/"
    pins: dict[str, bytes] = field(default_factory=dict)
    foreign: list[Foreign] = field(default_factory=list)
    present: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        self.watched = tuple(self.watched)
        unknown = [t for t in self.watched if t not in PUBLISHERS]
        if unknown:
            raise ValueError(f"not bench topics: {unknown}")
        self._seen: set[tuple[str, bytes]] = set()
        self._pending: dict[tuple[str, bytes], int] = {}  # unnamed endpoint -> looks

    def _role(self, e: Endpoint) -> str | None:
        if e.node_namespace.rstrip("/") != self.namespace.rstrip("/"):
            return None
        return ROLE_OF_NODE.get(e.node_name)

    def check(self, endpoints: Iterable[Endpoint]) -> list[Foreign]:
        """Look at the publishers of the watched topics; return the foreign ones not seen before.

        Parameters
        ----------
        endpoints : iterable of Endpoint
            The current publishers (of any topic; the unwatched are skipped).
        """
        current = []
        pending = {}
        for e in endpoints:
            if e.topic not in self.watched:
                continue
            if e.node_name == UNKNOWN_NODE:
                key = (e.topic, e.gid)
                pending[key] = self._pending.get(key, 0) + 1
                if pending[key] < PENDING_LOOKS:
                    continue  # its node's name is on its way: judged when it comes
            current.append(e)
        self._pending = pending
        verdicts: list[Foreign] = []
        claims: dict[str, set[bytes]] = {}
        for e in current:
            role = self._role(e)
            if role is not None and role in PUBLISHERS[e.topic]:
                claims.setdefault(role, set()).add(e.participant)
        for role, participants in claims.items():
            if role not in self.pins and len(participants) == 1:
                self.pins[role] = next(iter(participants))
        for e in current:
            role = self._role(e)
            if role is None or role not in PUBLISHERS[e.topic]:
                who = f"{e.node_namespace.rstrip('/')}/{e.node_name}"
                verdicts.append(Foreign(e, f"{who} is not a publisher of {e.topic} in this "
                                           f"bench run"))
            elif role not in self.pins:
                verdicts.append(Foreign(e, f"{len(claims[role])} participants claim the "
                                           f"{role}'s node"))
            elif e.participant != self.pins[role]:
                verdicts.append(Foreign(e, f"a second participant claims the {role}'s node "
                                           f"(the run's is {self.pins[role].hex()})"))
        self.present = {f.endpoint.topic for f in verdicts}
        new = [f for f in verdicts if (f.endpoint.topic, f.endpoint.gid) not in self._seen]
        self._seen.update((f.endpoint.topic, f.endpoint.gid) for f in new)
        self.foreign.extend(new)
        return new
