"""A data set file that is no data set (cut short, another format) is one line and exit 2."""

from __future__ import annotations

import subprocess

import pytest


@pytest.mark.parametrize("command", [["hyst_identify", "--only", "ja"], ["hyst_benchmark_pso"]])
@pytest.mark.parametrize("content", [b"junk", b"PK\x03\x04cut short"])
def test_a_file_that_is_no_data_set_is_one_line_and_exit_2(tmp_path, command, content):
    bad = tmp_path / "dataset.npz"
    bad.write_bytes(content)
    extra = ["--models-dir", str(tmp_path / "models")] if command[0] == "hyst_identify" else []
    proc = subprocess.run([*command, "--dataset", str(bad), *extra], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    said = (proc.stderr + proc.stdout).strip()
    assert "not a data set of hyst_characterise" in said and "Traceback" not in said, said
    assert len(said.splitlines()) == 1, said
    assert not (tmp_path / "models").exists()
