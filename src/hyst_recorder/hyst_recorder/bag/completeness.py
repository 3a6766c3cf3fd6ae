"""Whether a bench bag holds every message the plant announced.

The recorder writes into ``metadata.yaml`` (``custom_data``) the counts the
plant's final status announced (``hyst.expected_counts``), the messages the
bag lacks per topic (``hyst.missing_counts``) and ``hyst.complete``. A bag
whose recorder did not finish (stopped, killed) and was repaired has none of
them; its counts are then taken from the plant's final status in the bag, if
the bag holds it (:func:`hyst_common.topics.expected_counts`), and the
bag is incomplete either way: the recorder did not see the run to its end. (A
repaired bag without ``/bench/sensors`` is not taken for a bench recording.)
Every tool that reads a bag asks :func:`bag_completeness`; the recorder's
``hyst.complete`` is :func:`finished_completeness` of what it writes, the same
rule.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

from hyst_recorder.bag.reader import read_metadata, status_history
from hyst_recorder.bag.stream import BagError
from hyst_common import topics


@dataclass(frozen=True)
class Completeness:
    """What a bag lacks.

    Attributes
    ----------
    complete : bool
        False when the bag lacks announced messages or its recorder did not
        finish it after the plant's final state.
    missing : dict of str to int
        Messages lacking per topic (only topics that lack any); empty when
        not known.
    expected : dict of str to int
        The announced counts per topic (empty when not known).
    reason : str
        Why it is incomplete, one line; empty when complete.
    announced : bool
        False for a bag without the bench's counts (not recorded by the
        bench's recorder): ``complete`` then says only that nothing is known
        to be missing.
    by_recorder : bool
        True when the recorder finished the bag (it wrote
        ``hyst.missing_counts``): ``missing`` and ``expected`` are its counts
        (not known when ``counts_readable`` is False); False when it did not
        finish it (they come from a repaired bag's plant status) or they are
        not known.
    counts_readable : bool
        False when the recorder's counts in ``metadata.yaml`` cannot be read
        (a corrupt bag; ``reason`` says why): what the bag lacks is not known.
    """

    complete: bool
    missing: dict = field(default_factory=dict)
    expected: dict = field(default_factory=dict)
    reason: str = ""
    announced: bool = True
    by_recorder: bool = False
    counts_readable: bool = True

    def missing_text(self) -> str:
        """``topic n, topic n`` of the missing messages (empty when none are known)."""
        return ", ".join(f"{t} {n}" for t, n in sorted(self.missing.items()))


def finished_completeness(end_state: str | None, missing: Mapping[str, int],
                          expected: Mapping[str, int]) -> Completeness:
    """Whether a bag its recorder finished is complete: the rule of ``hyst.complete``.

    Parameters
    ----------
    end_state : str or None
        The plant's final state the recorder saw (``hyst.end_state``); None
        or ``interrupted`` when it finished before one.
    missing : mapping of str to int
        Messages the bag lacks per topic (``hyst.missing_counts``).
    expected : mapping of str to int
        The counts the plant announced (``hyst.expected_counts``).

    Returns
    -------
    Completeness
        Incomplete when messages are missing, the recording stopped before
        the plant's final state, or the plant ended the run because the
        recorder fell behind (``recorder_timeout``).
    """
    missing = {str(t): int(n) for t, n in missing.items() if int(n) > 0}
    expected = {str(t): int(n) for t, n in expected.items()}
    if missing:
        return Completeness(False, missing, expected,
                            f"lacks {sum(missing.values())} messages the plant announced",
                            by_recorder=True)
    if end_state in (None, "interrupted"):
        return Completeness(False, {}, expected,
                            "recording stopped before the plant's final state", by_recorder=True)
    if end_state == topics.STATE_RECORDER_TIMEOUT:
        return Completeness(False, {}, expected,
                            "the plant ended the run early: the recorder fell behind "
                            "(recorder_timeout)", by_recorder=True)
    return Completeness(True, {}, expected, by_recorder=True)


def _plant_final_counts(statuses: Iterable[tuple[str, dict[str, str]]]) -> dict[str, int]:
    """The counts announced by the plant's last final status (empty without one)."""
    final: dict[str, str] = {}
    for name, values in statuses:
        if name == topics.PLANT_STATUS and values.get("state") in topics.FINAL_STATES:
            final = values
    return topics.expected_counts(final) if final else {}


def _recorded_counts(bag: Path, meta: dict) -> dict[str, int]:
    counts = {}
    for t in meta.get("topics_with_message_count") or []:
        name = (t.get("topic_metadata") or {}).get("name")
        if isinstance(name, str) and isinstance(t.get("message_count"), int):
            counts[name] = t["message_count"]
    return counts


def bag_completeness(bag: Path | str,
                     statuses: list[tuple[str, dict[str, str]]] | None = None) -> Completeness:
    """Whether ``bag`` holds every message of its run (see the module docstring).

    Parameters
    ----------
    bag : pathlib.Path or str
        The bag folder.
    statuses : list of (str, dict), optional
        The bag's ``/diagnostics`` statuses
        (:func:`~hyst_recorder.bag.reader.status_history`), when the caller
        has read them: a repaired bag's are then not decoded again.

    Raises
    ------
    BagError
        When the bag has no ``metadata.yaml`` (repair it first) or its
        ``custom_data`` is not a mapping of strings.
    """
    bag = Path(bag)
    meta = read_metadata(bag)
    custom = meta.get("custom_data") or {}
    if not isinstance(custom, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in custom.items()):
        raise BagError(f"{Path(bag) / 'metadata.yaml'}: custom_data is not a mapping of "
                       "strings (rosbag2's form)")
    if "hyst.missing_counts" in custom:
        try:
            return finished_completeness(
                custom.get("hyst.end_state", "interrupted"),
                json.loads(custom["hyst.missing_counts"]),
                json.loads(custom.get("hyst.expected_counts") or "{}"))
        except (ValueError, TypeError, AttributeError) as e:
            return Completeness(False, reason=f"unreadable hyst.missing_counts: {e}",
                                by_recorder=True, counts_readable=False)
    counts = _recorded_counts(bag, meta)
    if "hyst.end_state" not in custom and ("hyst.repaired_from" not in custom
                                           or topics.SENSORS not in counts):
        # not a bench recording (a repaired one holds the plant's sensor topic)
        return Completeness(True, announced=False)
    # a bench recorder that did not finish: its bag was repaired
    expected = _plant_final_counts(status_history(bag) if statuses is None else statuses)
    if not expected:
        return Completeness(False, reason="the recorder did not finish the bag and it lacks "
                                          "the plant's final status (the end of the run)")
    missing = {t: n - counts.get(t, 0) for t, n in expected.items() if counts.get(t, 0) < n}
    return Completeness(False, missing, expected,
                        "the recorder did not finish the bag (repaired)"
                        + (f"; lacks {sum(missing.values())} messages the plant announced"
                           if missing else ""))
