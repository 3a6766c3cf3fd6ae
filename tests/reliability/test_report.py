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
