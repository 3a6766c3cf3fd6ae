"""The reliability report: counting and rendering (no nodes started)."""

from __future__ import annotations

from hyst_reliability.faults import FAULTS, FaultOutcome
from hyst_reliability.report import LOCKSTEP_FAULTS, SUITES, Tally, render


def test_tally_counts_survivals_losses_and_failed_checks():
    t = Tally("x")
    t.add(FaultOutcome("x", checks={"a": True, "b": True}, measures={"m": 1.0}, lost=0))
    t.add(FaultOutcome("x", checks={"a": True, "b": False}, measures={"m": 3.0}, lost=2,
                       lost_by_topic={"/clock": 2}))
    t.add(FaultOutcome("x", checks={"a": True}, lost=-1))  # no announcement: not counted
    assert (t.tried, t.survived, t.lost) == (3, 2, [0, 2])
    assert dict(t.failures) == {"b": 1} and t.measures["m"] == [1.0, 3.0]
    assert t.lost_topics == {"/clock": [2, 1]}  # messages, trials
    assert not FaultOutcome("empty").survived, "a trial that checked nothing never survives"


def test_report_has_a_row_per_fault_and_suite_and_the_totals():
    faults = {name: Tally(name) for name in FAULTS}
    for name, t in faults.items():
        t.add(FaultOutcome(name, checks={"ok": True}, lost=0 if name in LOCKSTEP_FAULTS else 1))
    suites = {node: Tally(what, tried=4, survived=3, failures={"test_x": 1})
              for node, what in SUITES}
    text = render(faults, suites, repeat=1, wall_s=60.0)
    for name in FAULTS:
        assert f"| {name} |" in text
    for node, _ in SUITES:
        assert f"`{node}`" in text
    n = len(FAULTS) + 4 * len(SUITES)
    assert f"trials: {n}, survived as specified: {len(FAULTS) + 3 * len(SUITES)}" in text
    lockstep = sum(1 for name in FAULTS if name in LOCKSTEP_FAULTS)
    wallclock = len(FAULTS) - lockstep
    assert f"messages lost in lockstep runs: 0 (target 0), in 0 of {lockstep} " in text
    assert f"messages lost in wall-clock runs: {wallclock}, in {wallclock} of {wallclock} " \
        in text
    assert "| 1 (1 of 1 trials) |" in text and "| 0 (0 of 1 trials) |" in text
    assert "failed: test_x (1x)" in text


def test_a_bag_with_unreadable_recorder_counts_is_a_failed_check_not_unannounced(tmp_path):
    """A corrupt ``hyst.missing_counts`` is said (check and detail), not taken for a bag
    without an announcement."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bag"))
    from test_bag_roundtrip import write_sensor_bag

    from hyst_recorder.bag.completeness import bag_completeness
    from hyst_reliability.faults import COUNTS_READABLE, _lost

    w = write_sensor_bag(tmp_path / "b", 10)
    w.set_custom_data("hyst.end_state", "finished")
    w.set_custom_data("hyst.missing_counts", "{not json")
    w.finish()
    c = bag_completeness(tmp_path / "b")
    assert not c.complete and c.by_recorder and not c.counts_readable
    assert c.reason.startswith("unreadable hyst.missing_counts")
    out = FaultOutcome("x", checks={"ok": True})
    assert _lost(tmp_path / "b", out=out) == -1
    assert out.checks[COUNTS_READABLE] is False and not out.survived
    assert out.detail.startswith("unreadable hyst.missing_counts")
    t = Tally("x")
    t.add(out)
    assert dict(t.failures) == {COUNTS_READABLE: 1}
