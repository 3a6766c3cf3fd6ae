"""Invalid scenarios and parameters fail at start, name what is wrong, write nothing."""

from __future__ import annotations

import contextlib
import subprocess

import pytest

from hyst_experiments import runner as experiment

pytestmark = pytest.mark.ros


def _experiment(tmp_path, *args):
    return subprocess.run(["hyst_experiment", *args, "--bags-dir", str(tmp_path / "bags")],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("override, words", [
    ("hyst_plant.amplifier.bandwidth_hz=-1", ["amplifier.bandwidth_hz", "[1, 1e+06] Hz"]),
    ("hyst_controller.pid.kp=fast", ["pid.kp", "float"]),
    ("hyst_plant.bandwidth=3", ["unknown parameter", "bandwidth"]),
    ("hyst_controller.reference.times_s=[0.0, 1.0]", ["unknown parameter"]),
    ("hyst_nobody.x=1", ["unknown section", "hyst_nobody"]),
])
def test_experiment_rejects_bad_parameters_before_starting(tmp_path, override, words):
    proc = _experiment(tmp_path, "reluctance_stage_move", "--set", override)
    assert proc.returncode == 2, proc.stderr
    for w in words:
        assert w in proc.stderr
    assert not list((tmp_path / "bags").glob("*")), "nothing may be written"


def test_experiment_rejects_malformed_yaml(tmp_path):
    bad = tmp_path / "broken.yaml"
    bad.write_text("hyst_plant:\n  ros__parameters: [1, 2\n")
    proc = _experiment(tmp_path, str(bad))
    assert proc.returncode == 2 and "not valid YAML" in proc.stderr


def test_unknown_scenario_lists_the_known_ones(tmp_path):
    proc = _experiment(tmp_path, "no_such_scenario")
    assert proc.returncode == 2 and "reluctance_stage_move" in proc.stderr


def test_node_rejects_out_of_range_parameter_at_start():
    proc = subprocess.run(["plant_node", "--ros-args", "-p", "amplifier.bandwidth_hz:=-5.0"],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "amplifier.bandwidth_hz" in proc.stderr and "[1, 1e+06] Hz" in proc.stderr


def _one_line(proc) -> str:
    """The runner's whole stderr: exactly one line, no traceback."""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


def _rejected(capsys, tmp_path, *args) -> str:
    """``hyst_experiment`` in this process (it rejects before starting anything): exit 2
    and the one line it printed (an exception would be the traceback)."""
    assert experiment.main([*args, "--bags-dir", str(tmp_path / "bags")]) == 2
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and not out.out, out
    return lines[0]


@pytest.fixture
def scenario_files(tmp_path):
    """Hostile scenario files: not UTF-8, and a folder named like a scenario."""
    non_utf8 = tmp_path / "latin1.yaml"
    non_utf8.write_bytes(b"hyst_plant:\n  ros__parameters:\n    seed: \xff\xfe\n")
    folder = tmp_path / "x.yaml"
    folder.mkdir()
    return {"non_utf8": non_utf8, "folder": folder}


@pytest.mark.parametrize("which, words", [
    ("non_utf8", ["latin1.yaml", "not UTF-8"]),
    ("folder", ["x.yaml", "not a file"]),
])
def test_hostile_scenario_files_get_one_line_and_exit_2(tmp_path, capsys, scenario_files,
                                                        which, words):
    line = _rejected(capsys, tmp_path, str(scenario_files[which]))
    assert all(w in line for w in words), line
    assert not (tmp_path / "bags").exists()


@pytest.mark.parametrize("override, words", [
    ("hyst_controller.pid.kp=" + "9" * 400, ["pid.kp", "too large for a float",
                                             "400 characters"]),
    ("hyst_plant.seed=" + "9" * 400, ["seed", "outside its range"]),
    ("hyst_plant.seed=" + "9" * 5000, ["hyst_plant.seed", "not valid YAML"]),
    ("hyst_plant.seed=[1, 2", ["hyst_plant.seed", "not valid YAML", "column 6"]),
    ("hyst_controller.pid={kp: 1", ["hyst_controller.pid", "not valid YAML"]),
    # in range, but no sense: the plant would start before its subscribers listen
    ("hyst_plant.bench.wait_for_subscribers=0", ["bench.wait_for_subscribers = 0",
                                                 "2 sensor subscribers"]),
    ("hyst_plant.bench.wait_for_subscribers=1", ["bench.wait_for_subscribers = 1"]),
    # a controller discretised for another sample time than the plant's
    ("hyst_controller.sample_time_s=0.0004", ["hyst_controller.sample_time_s = 0.0004 s",
                                              "hyst_plant.sample_time_s = 0.0005 s"]),
])
def test_hostile_overrides_get_one_line_and_exit_2(tmp_path, capsys, override, words):
    line = _rejected(capsys, tmp_path, "reluctance_stage_move", "--set", override)
    assert all(w in line for w in words), line
    assert len(line) < 400, "the value is shortened, not printed whole"
    assert not list((tmp_path / "bags").glob("*")), "nothing may be written"


@pytest.mark.parametrize("name, words", [
    ("a/b", ["'a/b'", "one folder name"]),
    ("..", ["'..'", "not a folder name"]),
    ("../escape", ["'../escape'", "one folder name"]),
    ("x" * 300, ["300 bytes long", "at most 200"]),
])
def test_hostile_run_names_get_one_line_and_exit_2(tmp_path, capsys, name, words):
    line = _rejected(capsys, tmp_path, "reluctance_stage_move", "--run-name", name)
    assert all(w in line for w in words), line
    assert not list((tmp_path / "bags").glob("*")) and not (tmp_path / "escape").exists()


@contextlib.contextmanager
def _tmpfs(path, options):
    """A tmpfs mounted at ``path`` (root only: skipped with the reason otherwise)."""
    path.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs ({proc.stderr.strip() or 'mount failed'}); "
                    "needs root")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


def test_read_only_or_missing_bags_folder_gets_one_line_and_exit_2(tmp_path):
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    for bags, words in ((not_a_folder / "bags", ["file/bags", "Not a directory"]),
                        (not_a_folder, ["cannot be written"])):
        proc = subprocess.run(["hyst_experiment", "reluctance_stage_move", "--bags-dir",
                               str(bags)], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2
        line = _one_line(proc)
        assert all(w in line for w in words), line
    # chmod does not stop root: a read-only mount does
    with _tmpfs(tmp_path / "ro", "size=1m,ro") as ro:
        proc = subprocess.run(["hyst_experiment", "reluctance_stage_move", "--bags-dir",
                               str(ro)], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2
        assert "Read-only file system" in _one_line(proc)


def test_full_bags_folder_fails_with_one_line_and_no_half_written_files(tmp_path):
    with _tmpfs(tmp_path / "full", "size=64k") as full:
        proc = subprocess.run(["hyst_experiment", "reluctance_stage_move", "--bags-dir",
                               str(full), "--run-name", "f", "--set",
                               "hyst_plant.duration_s=0.2"],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 1
        assert "Traceback" not in proc.stderr, proc.stderr
        ours = [line for line in proc.stderr.splitlines() if not line.startswith("[INFO]")]
        assert any("No space left on device" in line for line in ours), proc.stderr
        assert any("cut short" in line for line in ours), proc.stderr
        left = {p.name: p.stat().st_size for p in (full / "f").iterdir()}
        assert "metadata.yaml.tmp" not in left and left.get("params.yaml", 1) > 0, left
        assert left["f_0.mcap"] > 0  # the chunks written are kept for --repair


@pytest.mark.parametrize("run_code, code", [(0, 1), (3, 1), (5, 1), (7, 7), (143, 143)])
def test_a_bag_left_with_a_corrupt_metadata_yaml_gets_one_line_and_exit_1(
        tmp_path, capsys, monkeypatch, run_code, code):
    """The run's bag cannot be read (its ``metadata.yaml`` does not parse): one line naming
    the file, exit 1 (failure) over 0, 3, 5 (7 and the signals stand), the bag kept as it is."""
    def run_leaving_a_corrupt_bag(req, params_file, stop):
        req.bag.mkdir()
        (req.bag / f"{req.bag.name}_0.mcap").write_bytes(b"\x89MCAP0\r\n")
        (req.bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
        return run_code

    monkeypatch.setattr(experiment, "run_composed", run_leaving_a_corrupt_bag)
    got = experiment.main(["reluctance_stage_move", "--launch", "composed", "--run-name", "c",
                           "--bags-dir", str(tmp_path / "bags")])
    out = capsys.readouterr()
    lines = out.err.strip().splitlines()
    assert got == code and len(lines) == 1 and not out.out, out
    assert "metadata.yaml" in lines[0] and "not valid YAML" in lines[0], lines[0]
    bag = tmp_path / "bags" / "c"
    assert sorted(p.name for p in bag.iterdir()) == ["c_0.mcap", "metadata.yaml", "params.yaml"]
