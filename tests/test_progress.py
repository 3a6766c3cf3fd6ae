"""Progress of the long commands (tqdm, redrawn every second) and the stderr of failed runs."""

from __future__ import annotations

import json
import re
import sys
import time

import pytest

from hyst_identification import characterise
from hyst_experiments.progress import REFRESH_S, ProgressBar
from hyst_results import reluctance
from hyst_experiments.scenarios import load_scenario


def test_bar_is_drawn_at_once_and_redrawn_before_the_first_unit(capsys):
    bar = ProgressBar("job", 3, unit="run")
    first = capsys.readouterr().err
    assert "job:" in first and "0/3" in first  # drawn when made
    time.sleep(REFRESH_S + 0.5)
    assert "00:01" in capsys.readouterr().err  # the elapsed time runs with no unit done
    bar.update(1, "first run")
    bar.advance("second run")
    bar.close()
    bar.close()  # idempotent
    err = capsys.readouterr().err
    assert "2/3" in err and "second run" in err
    assert re.search(r"\d s/run|run/s", err), err  # the rate, once a unit is done
    assert re.search(r"<\d\d:\d\d", err), err      # and the time left


def test_lines_go_above_the_bar_and_a_disabled_bar_draws_nothing(capsys):
    with ProgressBar("quiet", 2, enabled=False) as bar:
        bar.advance()
        bar.write("a line")
    out = capsys.readouterr()
    assert out.err == "a line\n"


def _fake_runs(monkeypatch, exit_code: int, summary: dict | None):
    program = ("import json, sys; print('the run said why', file=sys.stderr); "
               f"print({json.dumps(json.dumps(summary)) if summary else repr('')}); "
               f"sys.exit({exit_code})")
    monkeypatch.setattr(characterise, "graph_command",
                        lambda scenario, overrides, bags, name: [sys.executable, "-c", program])


def test_characterise_keeps_the_stderr_of_a_failed_run(tmp_path, monkeypatch, capsys):
    _fake_runs(monkeypatch, 4, None)
    results = characterise.run_all(tmp_path, [25.0], [], workers=1)
    assert results[25.0] == {"exit_code": 4, "state": "no summary"}
    log = characterise.stderr_log(tmp_path, 25.0)
    assert log.read_text() == "the run said why\n"
    err = capsys.readouterr().err
    assert str(log) in err and "the run said why" in err


def test_characterise_drops_the_stderr_of_a_clean_run(tmp_path, monkeypatch, capsys):
    overrides = [f"hyst_plant.duration_s={characterise.signal_duration_s([])!r}"]
    dt = load_scenario(characterise.SCENARIO, overrides).resolved["hyst_plant"]["sample_time_s"]
    n = round(characterise.signal_duration_s(overrides) / dt)
    _fake_runs(monkeypatch, 0, {"exit_code": 0, "state": "finished", "steps": n,
                                "commands": n, "counters": {"stale_commands": 0}})
    results = characterise.run_all(tmp_path, [0.0], overrides, workers=1)
    assert characterise.check_run(results[0.0], n) == ""
    assert list(tmp_path.iterdir()) == []


@pytest.mark.ros
def test_results_reluctance_keeps_the_stderr_of_a_failed_run(tmp_path):
    with pytest.raises(RuntimeError) as e:
        reluctance._run("no_such_scenario", "none", 0, tmp_path, "case")
    log = tmp_path / "case.stderr.log"
    assert str(log) in str(e.value) and "exited with 2" in str(e.value)
    assert "no_such_scenario" in log.read_text()
