"""The publisher check's decision (no rclpy): who may publish on the bench's topics."""

from __future__ import annotations

import pytest

from hyst_common import topics
from hyst_common.publishers import (PENDING_LOOKS, UNKNOWN_NODE, Endpoint,
                                        PublisherCheck, max_publishers)

RUN = bytes(range(12))          # the run's participant (one process or composed graph)
CTL = bytes(range(100, 112))    # the controller's process
OTHER = bytes(range(200, 212))  # a stranger's


def ep(topic, node, participant, entity=1, ns="/"):
    return Endpoint(topic, node, ns, participant + entity.to_bytes(4, "big"))


def run_graph():
    return [ep(topics.CLOCK, "hyst_plant", RUN, 1), ep(topics.SENSORS, "hyst_plant_io", RUN, 2),
            ep(topics.TRUTH, "hyst_plant", RUN, 3), ep(topics.DIAGNOSTICS, "hyst_plant", RUN, 4),
            ep(topics.COMMAND, "hyst_controller", CTL, 1),
            ep(topics.INTERNALS, "hyst_controller", CTL, 2),
            ep(topics.DIAGNOSTICS, "hyst_controller", CTL, 3)]


def test_the_runs_own_publishers_are_not_foreign_and_pin_their_roles():
    check = PublisherCheck(topics.BENCH_TOPICS)
    assert check.check(run_graph()) == [] and check.present == set()
    assert check.pins == {"plant": RUN, "controller": CTL}
    assert check.check(run_graph()) == []


def test_a_node_name_that_is_not_the_topics_publisher_is_foreign_at_once():
    check = PublisherCheck(topics.BENCH_TOPICS)
    check.check(run_graph())
    replay = ep(topics.DIAGNOSTICS, "hyst_replay", OTHER)
    new = check.check([*run_graph(), replay])
    assert [f.endpoint for f in new] == [replay]
    assert "/hyst_replay is not a publisher of /diagnostics" in new[0].text()
    assert check.present == {topics.DIAGNOSTICS}
    # the controller publishing the plant's clock is foreign too
    wrong = ep(topics.CLOCK, "hyst_controller", CTL, 9)
    assert [f.endpoint for f in check.check([*run_graph(), wrong])] == [wrong]


def test_a_second_participant_named_like_the_plant_is_foreign_and_reported_once():
    check = PublisherCheck(topics.BENCH_TOPICS)
    check.check(run_graph())
    forger = ep(topics.DIAGNOSTICS, "hyst_plant", OTHER)
    new = check.check([*run_graph(), forger])
    assert [f.endpoint for f in new] == [forger]
    assert "a second participant claims the plant's node" in new[0].reason
    assert check.check([*run_graph(), forger]) == []  # seen: not new again
    assert check.present == {topics.DIAGNOSTICS} and len(check.foreign) == 1
    assert check.check(run_graph()) == [] and check.present == set()  # it left


def test_two_participants_claiming_an_unpinned_role_are_both_foreign():
    check = PublisherCheck([topics.COMMAND])
    a, b = ep(topics.COMMAND, "hyst_controller", CTL), ep(topics.COMMAND, "hyst_controller", OTHER)
    assert {f.endpoint for f in check.check([a, b])} == {a, b}
    assert "controller" not in check.pins


def test_another_namespace_and_unwatched_topics():
    check = PublisherCheck([topics.COMMAND], namespace="/bench1")
    mine = ep(topics.COMMAND, "hyst_controller", CTL, ns="/bench1")
    theirs = ep(topics.COMMAND, "hyst_controller", CTL, 2, ns="/bench2")
    clock = ep(topics.CLOCK, "someone", OTHER)  # not watched: not judged
    assert [f.endpoint for f in check.check([mine, theirs, clock])] == [theirs]
    with pytest.raises(ValueError, match="not bench topics"):
        PublisherCheck(["/chatter"])


def test_max_publishers_is_one_per_role():
    assert max_publishers(topics.DIAGNOSTICS) == 2
    assert max_publishers(topics.COMMAND) == max_publishers(topics.CLOCK) == 1


def test_an_endpoint_without_a_node_name_yet_is_judged_when_named_or_after_a_while():
    check = PublisherCheck(topics.BENCH_TOPICS)
    check.check(run_graph())
    unnamed = ep(topics.COMMAND, UNKNOWN_NODE, CTL, 7)
    for _ in range(PENDING_LOOKS - 1):  # the run's own node, discovered before its name
        assert check.check([*run_graph(), unnamed]) == []
    assert check.check(run_graph()) == []
    raw = ep(topics.COMMAND, UNKNOWN_NODE, OTHER)  # a DDS writer that is no ROS node
    found = [check.check([*run_graph(), raw]) for _ in range(PENDING_LOOKS)]
    assert found[:-1] == [[]] * (PENDING_LOOKS - 1) and [f.endpoint for f in found[-1]] == [raw]
