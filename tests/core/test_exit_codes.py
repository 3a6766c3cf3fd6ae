"""The exit-code precedence rule (hyst_common.topics.run_exit_code)."""

from __future__ import annotations

import pytest

from hyst_common import topics


@pytest.mark.parametrize("code", [0, 3, 4, 6])
def test_an_incomplete_bag_overrides_how_the_run_ended(code):
    assert topics.run_exit_code(code, incomplete=True) == topics.EXIT_INCOMPLETE
    assert topics.run_exit_code(code, incomplete=False) == code


@pytest.mark.parametrize("code", [1, 2, 5, 7, 130])
def test_failure_invalid_foreign_and_signals_stay(code):
    assert topics.run_exit_code(code, incomplete=True) == code


def test_the_overridden_codes_are_the_final_states_that_record_a_whole_run():
    codes = {topics.STATE_EXIT_CODES[s] for s in topics.FINAL_STATES}
    assert set(topics.INCOMPLETE_OVERRIDES) == codes - {topics.EXIT_INCOMPLETE,
                                                         topics.EXIT_FOREIGN}
