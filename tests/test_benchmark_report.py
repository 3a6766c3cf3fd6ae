"""``make bench``'s document names the workspace's files relative to it, not the machine's folders."""

from __future__ import annotations

from hyst_benchmarks.report import latest_results


def test_the_latest_results_are_named_relative_to_the_folder_the_bench_runs_in(monkeypatch):
    from hyst_identification.identify import default_models_dir

    root = default_models_dir().parents[2]  # src/hyst_bringup/models -> the repository
    monkeypatch.chdir(root)
    res = latest_results()
    assert res["nn"]["file"] == "src/hyst_bringup/models/latm_nn_inverse.npz"
    assert res["sweep"]["file"] == "bags/latm_sweep/results.json"
