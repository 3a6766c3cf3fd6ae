"""The staggered amplitude levels of ``hyst_characterise`` (no runs)."""

from __future__ import annotations

import numpy as np
import pytest

from hyst_identification.characterise import amplitude_overrides, staggered_amplitudes


def test_levels_ascend_span_the_range_and_end_at_the_maximum():
    for j in range(11):
        a = staggered_amplitudes(j, 5, 0.5, 0.03, 0.4)
        assert len(a) == 5 and a[-1] == 0.5
        assert all(x < y for x, y in zip(a, a[1:]))
        assert 0.03 <= a[0] < 0.03 * (0.4 / 0.03) ** 0.25 and a[-2] < 0.4


def test_runs_interleave_into_distinct_levels():
    levels = np.array([staggered_amplitudes(j, 5, 0.5, 0.03, 0.4)[:-1] for j in range(11)])
    assert np.unique(levels).size == 44
    # neighbouring dispersions get levels far apart (not a ramp with the dispersion)
    offsets = np.log(levels[:, 0] / 0.03) / np.log(0.4 / 0.03) * 4
    assert np.min(np.abs(np.diff(offsets))) > 0.2


def test_bad_ranges_are_refused():
    for args in ((1, 0.5, 0.03, 0.4), (5, 0.5, 0.4, 0.03), (5, 0.5, 0.0, 0.4), (5, 0.3, 0.03, 0.4)):
        with pytest.raises(ValueError, match="staggered amplitudes"):
            staggered_amplitudes(0, *args)


def test_an_explicit_amplitude_list_or_the_scenario_mode_plays_the_same_levels_everywhere():
    given = ["hyst_controller.amplitudes_a=[0.25,0.5]"]
    assert amplitude_overrides([0.0, 50.0], given, "staggered", 0.03, 0.4) == {0.0: [], 50.0: []}
    assert amplitude_overrides([0.0, 50.0], [], "scenario", 0.03, 0.4) == {0.0: [], 50.0: []}
    per = amplitude_overrides([0.0, 50.0], [], "staggered", 0.03, 0.4)
    assert per[0.0] != per[50.0]
    assert per[0.0][0].startswith("hyst_controller.amplitudes_a=[")
