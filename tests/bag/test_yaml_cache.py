"""A bag's YAML files are parsed once however many readers ask, and again when they change."""

from __future__ import annotations

import os

import yaml

from hyst_recorder.bag import reader


def _count_loads(monkeypatch) -> list[int]:
    calls = [0]
    load = yaml.load

    def counting(*args, **kwargs):
        calls[0] += 1
        return load(*args, **kwargs)

    monkeypatch.setattr(reader.yaml, "load", counting)
    return calls


def test_params_are_parsed_once_and_callers_get_copies(tmp_path, monkeypatch):
    (tmp_path / "params.yaml").write_text(
        "hyst_plant:\n  ros__parameters:\n    sample_time: 0.0001\n", encoding="utf-8")
    calls = _count_loads(monkeypatch)
    first = reader.bag_parameters(tmp_path)
    first["hyst_plant"]["sample_time"] = 1.0  # a caller changing its copy
    for _ in range(5):
        assert reader.bag_parameters(tmp_path) == {"hyst_plant": {"sample_time": 0.0001}}
    assert calls[0] == 1


def test_a_changed_file_is_parsed_again(tmp_path, monkeypatch):
    path = tmp_path / "params.yaml"
    path.write_text("a:\n  ros__parameters: {x: 1}\n", encoding="utf-8")
    calls = _count_loads(monkeypatch)
    assert reader.bag_parameters(tmp_path) == {"a": {"x": 1}}
    path.write_text("a:\n  ros__parameters: {x: 22}\n", encoding="utf-8")
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert reader.bag_parameters(tmp_path) == {"a": {"x": 22}}
    assert calls[0] == 2
