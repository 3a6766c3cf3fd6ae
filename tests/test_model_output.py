"""The identification tools leave the committed model files alone unless asked by name."""

from __future__ import annotations

import hashlib
import re

import pytest

from hyst_identification import identify, operator_nn, phaser_design, residual_nn
from hyst_identification.model_output import INSTALLED_MODELS, new_folder
from hyst_results import compare


def _snapshot() -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(INSTALLED_MODELS.iterdir()) if p.is_file()}


def test_installed_models_folder_is_the_packages_committed_one():
    assert INSTALLED_MODELS.parent.name == "hyst_bringup"
    assert (INSTALLED_MODELS / identify.JA_FILE).is_file()
    assert identify.default_models_dir() == INSTALLED_MODELS
    assert compare.SOURCE_MODELS == INSTALLED_MODELS


def test_new_folders_never_reuse_a_name(tmp_path):
    first, second = new_folder(tmp_path, "models"), new_folder(tmp_path, "models")
    assert first != second and first.is_dir() and second.is_dir()
    assert re.fullmatch(r"models_\d{8}_\d{6}(_\d+)?", first.name)


def test_operator_identification_writes_a_new_folder_by_default(tmp_path, monkeypatch, capsys):
    before = _snapshot()
    monkeypatch.chdir(tmp_path)
    assert operator_nn.main(["--scenario", "backlash_sum_example", "--samples", "300",
                             "--epochs", "5", "--levels", "4"]) == 0
    (folder,) = tmp_path.iterdir()
    assert folder.name.startswith("models_")
    assert sorted(p.name for p in folder.iterdir()) == [
        "operator_identification.json", "operator_kp.npz", "operator_nn.npz"]
    assert str(folder) in capsys.readouterr().err
    assert _snapshot() == before


@pytest.mark.parametrize("main", [identify.main, operator_nn.main, phaser_design.main,
                                  residual_nn.main])
def test_install_and_an_output_folder_exclude_each_other(main, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    flag = "--models-dir" if main is identify.main else "--out"
    with pytest.raises(SystemExit) as e:
        main(["--install", flag, str(tmp_path / "x")])
    assert e.value.code == 2 and "not allowed with argument" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_identify_without_a_data_set_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert identify.main(["--dataset", str(tmp_path / "none.npz")]) == 2
    assert "no data set" in capsys.readouterr().err and list(tmp_path.iterdir()) == []


def test_the_install_flag_names_the_installed_folder(capsys):
    with pytest.raises(SystemExit):
        residual_nn.main(["--help"])
    assert str(INSTALLED_MODELS) in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("argv, words", [
    (["--install"], "--install goes with --identify"),
    (["--identify", "--install", "--models-dir", "m"], "--install goes with --identify"),
    (["--identify", "--reuse-models"], "--reuse-models needs"),
])
def test_compare_identify_writes_the_package_only_when_installing(argv, words, tmp_path,
                                                                  monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        compare.main(argv)
    assert e.value.code == 2 and words in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []

