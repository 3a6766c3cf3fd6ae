"""``hyst_analyze`` plots and exports: units, legends, every experiment type, CSV text."""

from __future__ import annotations

import io
import subprocess

import numpy as np
import pytest
import yaml

from hyst_experiments.analysis import units
from hyst_recorder.bag import read_channel_vectors
from hyst_experiments.tools import analyze
from hyst_controller_node.core import (force_controller, latm_open_loop, lssvm_loop,
                                       open_loop_signal, phaser_loop, pi_feedforward,
                                       pseudo_control, stage_controller)
from hyst_common import topics
from hyst_plant_node.core import hysteretic_stage, latm, plant

ros = pytest.mark.ros

SHORT_STAGE = ["--set", "hyst_plant.duration_s=0.1", "--launch", "composed"]
#: One 5 Hz period at 0.5 A: 2000 samples of the LATM characterisation.
SHORT_LATM = ["--set", "hyst_plant.duration_s=0.2", "--set", "hyst_controller.frequency_hz=5.0",
              "--set", "hyst_controller.periods_per_amplitude=1",
              "--set", "hyst_controller.amplitudes_a=[0.5]"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory, run_experiment):
    """Short stage moves without and with the MNN, and a short LATM characterisation."""
    bags = tmp_path_factory.mktemp("bags")
    return (run_experiment(bags, "reluctance_stage_move", "none", *SHORT_STAGE),
            run_experiment(bags, "reluctance_stage_move", "mnn", *SHORT_STAGE,
                           "--compensation", "mnn"),
            run_experiment(bags, "latm_characterise", "latm", *SHORT_LATM))


def _drawn(bags, **kw):
    """The generic figures by file name, rendered (so tick formatters have run)."""
    figures = dict(analyze.generic_figures(bags, **kw))
    for fig in figures.values():
        fig.savefig(io.BytesIO(), format="png")
    return figures


def _no_offsets(fig):
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            assert axis.get_major_formatter().get_offset() == "", (ax.get_title(), axis)


@ros
def test_stage_figures_are_in_engineering_units(runs):
    none, _, _ = runs
    figs = _drawn([none])
    ax = figs["reference_output.png"].axes[0]
    assert ax.get_ylabel() == "reference and output [um]" and ax.get_xlabel() == "t [s]"
    top = max(line.get_ydata().max() for line in ax.get_lines())
    ref = read_channel_vectors(none, topics.INTERNALS).column("ref_position")
    assert top == pytest.approx(max(ref.max(), read_channel_vectors(
        none, topics.TRUTH).column("true_position").max()) * 1e6)
    assert figs["tracking_error.png"].axes[0].get_ylabel() == "error [um]"
    loop = figs["hysteresis_loop.png"].axes[0]
    assert (loop.get_xlabel(), loop.get_ylabel()) == (
        "true_coil1_current [mA]", "coil1_magnetising_current [mA]")
    panels = [a for a in figs["internals.png"].axes if a.get_visible()]
    titles = {a.get_title() for a in panels}
    assert {"ref_position [um]", "ref_velocity [mm/s]", "ref_acceleration [m/s^2]",
            "position_error [um]", "force_demand [N]", "current{1,2}_demand [mA]",
            "voltage{1,2} [V]", "mnn{1,2}_v_norm [-]", "gap{1,2} [um]"} <= titles
    # every channel drawn once; the two coils' channels share a panel, a legend names them
    names = read_channel_vectors(none, topics.INTERNALS).names
    assert sorted(line.get_label() for a in panels for line in a.get_lines()) == sorted(names)
    assert len(titles) == len(panels) == len(analyze.internals_panels(names)) == 15
    gaps = next(a for a in panels if a.get_title() == "gap{1,2} [um]")
    assert [t.get_text() for t in gaps.get_legend().get_texts()] == ["gap1", "gap2"]
    for fig in figs.values():
        _no_offsets(fig)
    # one run: the title names it, the legend only what is drawn
    assert figs["tracking_error.png"].texts[0].get_text() == \
        "example-2 stage move (controller stage, compensation none)"


@ros
def test_compare_names_the_runs_by_what_differs_without_plots(runs, tmp_path, monkeypatch):
    none, mnn, _ = runs
    figs = _drawn([none, mnn])
    legend = [t.get_text() for t in figs["tracking_error.png"].axes[0].get_legend().get_texts()]
    assert legend == ["example-2 stage move: controller.compensation=none",
                      "example-2 stage move: controller.compensation=mnn"]
    monkeypatch.chdir(tmp_path)
    assert analyze.main(["--compare", str(none), str(mnn)]) == 0
    out = tmp_path / "compare_none_vs_mnn"
    for name in ("reference_output", "tracking_error", "hysteresis_loop", "internals"):
        assert (out / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "mnn" / "mnn.png").is_file()  # the experiment's own figure of each run


@ros
def test_latm_characterisation_bags_plot_with_their_plants_channels(runs, tmp_path):
    _, _, bag = runs
    proc = subprocess.run(["hyst_analyze", str(bag), "--plots", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in tmp_path.iterdir()} == {
        "reference_output.png", "tracking_error.png", "hysteresis_loop.png", "internals.png",
        "latm_loop.png"}
    figs = _drawn([bag])
    loop = figs["hysteresis_loop.png"].axes[0]
    assert (loop.get_xlabel(), loop.get_ylabel()) == ("motor_current [mA]",
                                                      "equilibrium_angle [mrad]")
    assert figs["reference_output.png"].axes[0].get_ylabel() == "reference and output [mrad]"
    assert {a.get_title() for a in figs["internals.png"].axes} == {
        "ref_current [mA]", "ref_amplitude [mA]", "voltage [V]"}
    # a channel the bag lacks is named, exit code 2
    proc = subprocess.run(["hyst_analyze", str(bag), "--plots", str(tmp_path / "x"),
                           "--loop-input", f"{topics.TRUTH}:true_coil1_current"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "no channel 'true_coil1_current'" in proc.stderr
    assert "Traceback" not in proc.stderr


@ros
def test_csv_export_writes_the_shortest_round_trip_text(runs, tmp_path):
    none, _, _ = runs
    assert analyze.main([str(none), "--export", "csv", "--topics", topics.TRUTH,
                         "--fields", "true_position", "gap1", "--out", str(tmp_path)]) == 0
    lines = (tmp_path / "none_bench_truth.csv").read_text().splitlines()
    assert lines[0] == "t_s,true_position,gap1"
    assert [line.split(",")[0] for line in lines[1:4]] == ["0.0", "0.0005", "0.001"]
    truth = read_channel_vectors(none, topics.TRUTH)
    for line, row in zip(lines[1:], truth.values):
        _, x, gap = line.split(",")
        assert float(x) == row[truth.names.index("true_position")]
        assert float(gap) == row[truth.names.index("gap1")]
        assert x == repr(float(x)) and gap == repr(float(gap))


def _fake_bag(folder, controller=None, plant=None, description="example-2 stage move"):
    folder.mkdir()
    doc = {"hyst_experiment": {"ros__parameters": {"description": description}},
           "hyst_controller": {"ros__parameters": {"controller": "stage",
                                                   "compensation": "none", **(controller or {})}},
           "hyst_plant": {"ros__parameters": {"plant": "reluctance", "seed": 0, **(plant or {})}},
           "hyst_recorder": {"ros__parameters": {"run_name": folder.name,
                                                 "output_dir": str(folder.parent)}}}
    (folder / "params.yaml").write_text(yaml.safe_dump(doc))
    return folder


def test_run_labels_name_the_scenario_and_what_differs(tmp_path):
    a = _fake_bag(tmp_path / "a")
    b = _fake_bag(tmp_path / "b", {"compensation": "mnn", "pid": {"kp": 4e5}}, {"seed": 3})
    assert analyze.run_labels([a]) == ["example-2 stage move (controller stage, compensation "
                                       "none)"]
    # the compensation first, then the others by name; never the run's name or folder
    assert analyze.run_labels([a, b]) == [
        "example-2 stage move: controller.compensation=none, controller.pid.kp=-, plant.seed=0",
        "example-2 stage move: controller.compensation=mnn, controller.pid.kp=400000, "
        "plant.seed=3"]
    c = _fake_bag(tmp_path / "c", {"compensation": "mnn", "pid": {"kp": 4e5, "ki": 1.0}},
                  {"seed": 3})
    assert analyze.run_labels([a, c])[1] == (
        "example-2 stage move: controller.compensation=mnn, controller.pid.ki=1, "
        "controller.pid.kp=400000 (+1 more)")
    twin = _fake_bag(tmp_path / "twin")
    assert analyze.run_labels([a, twin]) == ["example-2 stage move [a]",
                                             "example-2 stage move [twin]"]
    other = _fake_bag(tmp_path / "other", description="example-1 force tracking")
    assert analyze.run_labels([a, other])[1] == "example-1 force tracking"


def test_internals_panels_pair_the_coils_channels():
    names = ["ref_position", "force_demand", "force1_demand", "gap1", "force2_demand",
             "gap2", "mnn1_w_norm", "mnn2_w_norm", "voltage1", "coil12", "coil22", "x2"]
    assert analyze.internals_panels(names) == [
        ("ref_position",), ("force_demand",), ("force1_demand", "force2_demand"),
        ("gap1", "gap2"), ("mnn1_w_norm", "mnn2_w_norm"), ("voltage1",), ("coil12",),
        ("coil22",), ("x2",)]
    assert [analyze.panel_title(p) for p in analyze.internals_panels(names)[2:6]] == [
        "force{1,2}_demand", "gap{1,2}", "mnn{1,2}_w_norm", "voltage1"]


def test_engineering_units():
    assert units.engineering("m", 1.55e-5) == (1e6, "um")
    assert units.engineering("m", 3.5e-4) == (1e6, "um")
    assert units.engineering("m/s", 0.01) == (1e3, "mm/s")
    assert units.engineering("N", 0.05) == (1e3, "mN")
    assert units.engineering("N", 15.0) == (1.0, "N")
    assert units.engineering("rad", 0.35) == (1e3, "mrad")
    assert units.engineering("A", [np.array([0.6, -0.1]), np.array([np.nan])]) == (1e3, "mA")
    assert units.engineering("A/m", 7.3e3) == (1e-3, "kA/m")
    assert units.engineering("V", [np.zeros(3)]) == (1.0, "V")
    assert units.engineering("", 1e-5) == (1.0, "")
    assert units.unit_label("") == "[-]" and units.unit_label(None) == "[SI]"


PUBLISHED_CHANNELS = (
    plant.STAGE_SENSOR_CHANNELS + plant.STAGE_COMMAND_CHANNELS + plant.STAGE_TRUTH_CHANNELS
    + plant.FIXED_TARGET_SENSOR_CHANNELS + plant.FIXED_TARGET_COMMAND_CHANNELS
    + plant.FIXED_TARGET_TRUTH_CHANNELS + latm.LATM_SENSOR_CHANNELS
    + latm.LATM_COMMAND_CHANNELS + latm.LATM_TRUTH_CHANNELS + latm.LATM_PREISACH_TRUTH_CHANNELS
    + hysteretic_stage.STAGE_SENSOR_CHANNELS + hysteretic_stage.STAGE_COMMAND_CHANNELS
    + hysteretic_stage.STAGE_TRUTH_CHANNELS + stage_controller.STAGE_INTERNAL_CHANNELS
    + force_controller.FORCE_INTERNAL_CHANNELS + latm_open_loop.OPEN_LOOP_INTERNAL_CHANNELS
    + pi_feedforward.LATM_PI_INTERNAL_CHANNELS + lssvm_loop.LSSVM_LOOP_INTERNAL_CHANNELS
    + phaser_loop.PHASER_INTERNAL_CHANNELS + pseudo_control.PSEUDO_CONTROL_INTERNAL_CHANNELS
    + open_loop_signal.OPEN_LOOP_SIGNAL_INTERNAL_CHANNELS)


def test_every_published_channel_has_a_unit():
    assert [c for c in PUBLISHED_CHANNELS if c not in units.CHANNEL_UNITS] == []
    assert units.channel_unit("true_velocity", "latm") == "rad/s"
    assert units.channel_unit("true_velocity", "reluctance") == "m/s"
    assert units.channel_unit(f"{topics.TRUTH}:gap1") == "m"
    assert units.channel_unit("spare_voltage") == "V" and units.channel_unit("spare") is None
    for plant_name, channels in analyze.LOOP_CHANNELS.items():
        assert all(units.channel_unit(c, plant_name) for c in channels)
