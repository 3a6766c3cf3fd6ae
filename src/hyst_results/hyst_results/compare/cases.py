"""What ``hyst_compare`` compares: plants, references, compensators, applicability, tuning.

* :data:`PLANTS`: each plant is a scenario file holding its preset plus
  overrides, the channels and command range a SISO loop uses on it, its
  common test references, the *tuning* reference (none of the test
  references: gains are chosen on it) and the grids the tuning searches;
* :data:`VARIANTS`: the compensators, as (controller, parameter overrides
  that select the method), by the papers' names;
* :func:`applies`: a compensator applies to a plant when its controller is a
  SISO loop of the bench (parameter groups ``io`` and ``reference``) whose
  channels are the plant's, and the method's assumptions hold on the plant
  (:data:`METHOD_LIMITS` says where they do not, and why);
* :func:`tuning`: the parameters a compensator runs with on a plant are those
  of the tuned scenario file ``config/compare_<plant>_<controller>.yaml``
  written by ``hyst_compare --identify`` (:mod:`.tune`); without one the case
  is not run (status ``untuned``), never run with another plant's values.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hyst_identification.open_loop_runs import plant_from_scenario
from hyst_identification.model_output import INSTALLED_MODELS
from hyst_experiments.scenarios import CONTROLLER, PLANT
from hyst_common.params import dotted as flat  # noqa: F401 - YAML tree -> dotted
from hyst_common.params import nested as nest  # noqa: F401 - dotted -> YAML tree
from hyst_controller_node.core.references import ReferenceParams
from hyst_controller_node.core.registry import CONTROLLERS
from hyst_controller_node.core.siso import SisoIoParams

#: Displacement error beyond which a run counts as diverged, in units of the plant's span.
DIVERGED_SPANS = 10.0
#: The source tree's config and models folders (the tuned files are written and read there).
SOURCE_CONFIG = Path(__file__).resolve().parents[3] / "hyst_bringup" / "config"
SOURCE_MODELS = INSTALLED_MODELS


@dataclass(frozen=True)
class RefCase:
    """One reference.

    Attributes
    ----------
    name : str
        Name in the report.
    values : dict
        The ``reference.*`` values (plant unit).
    duration_s : float
        Run length, s.
    transient_s : float
        For ``steps``: time after each level change left out of the metrics
        (they measure the settled tracking, not the reference's jump), s.
    """

    name: str
    values: dict
    duration_s: float
    transient_s: float = 0.0


@dataclass(frozen=True)
class PhaserDesign:
    """Arguments of :func:`hyst_identification.phaser_design.design` for a plant."""

    amplitudes_v: tuple
    centre_v: float
    frequency_hz: float
    band_hz: tuple


@dataclass(frozen=True)
class PlantCase:
    """One plant of the comparison.

    Attributes
    ----------
    name : str
        Name in the report and in the tuned files.
    scenario : str
        Scenario file holding the plant preset (its plant section is used).
    overrides : dict
        ``hyst_plant`` values on top of the preset.
    model_stem : str
        Stem of the plant's model files (``<stem>_lssvm_inverse.npz``,
        ``<stem>_linear_plant.npz``, ``phaser_<stem>.npz``,
        ``operator_<stem>_*``).
    sensor_channel, command_channel : str
        Channels of a SISO loop on this plant.
    command_min, command_max : float
        Command range of the loop, V (the plant's accepted range).
    span : float
        Working span of the output (plant unit), for the divergence test.
    unit, scale, scale_unit : str, float, str
        Plant unit, and the factor and unit the report shows errors in.
    settle_s : float
        Start of the metrics window, s.
    references : tuple of RefCase
        The common test references.
    tuning_reference : RefCase or None
        The reference the gains are tuned on (not one of ``references``).
    pid_grid : tuple of (tuple, tuple, tuple)
        ``kp``, ``ki`` and ``kd`` values every incremental PID on this plant
        is tuned over (the LS-SVM loop's, the phaser loop's and the
        hysteretic-operator paper's: the same grid, so their PIDs compare).
    rst_grid : tuple of (tuple, tuple)
        Dominant-pole natural frequency (Hz) and damping of the RST designs.
    pc_grid : tuple of (tuple, tuple)
        ``lambda`` and ``K`` of the pseudo-control law.
    phaser : PhaserDesign or None
        How the phasers are designed on this plant.
    operator_protocol : tuple of (float, int)
        Frequency (Hz) and samples per run of the decaying sines of
        ``hyst_identify_operator`` (the paper's 5 Hz, 1200 samples; slower
        where the plant's own dynamics would dominate the response).
    feedforward : bool
        The phaser loop's static-gain feedforward (off where the plant's
        first-harmonic gain varies too much with the amplitude for one
        static gain, see ``phaser_backlash_example.yaml``).
    description : str
        One line for the report.
    truth : str
        The model class of the plant's hysteresis truth (the cross-class table).
    """

    name: str
    scenario: str
    overrides: dict
    model_stem: str
    sensor_channel: str
    command_channel: str
    command_min: float
    command_max: float
    span: float
    unit: str
    scale: float
    scale_unit: str
    settle_s: float
    references: tuple
    description: str
    tuning_reference: RefCase | None = None
    pid_grid: tuple = ((), (), ())
    rst_grid: tuple = ((), ())
    pc_grid: tuple = ((), ())
    phaser: PhaserDesign | None = None
    operator_protocol: tuple = (5.0, 1200)
    feedforward: bool = True
    truth: str = ""

    def override_list(self) -> list[str]:
        """The plant overrides as ``hyst_plant.KEY=VALUE`` strings."""
        return [f"{PLANT}.{k}={v}" for k, v in self.overrides.items()]


_UM = 1e-6
_OFF = 17.5 * _UM


def _piezo_references() -> tuple[RefCase, ...]:
    um, off = _UM, _OFF
    return (
        RefCase("sine 1 Hz, 5 um", {"kind": "sine", "offset": off, "amplitude": 5 * um,
                                   "frequency_hz": 1.0}, 3.0),
        RefCase("sine 1 Hz, 15 um", {"kind": "sine", "offset": off, "amplitude": 15 * um,
                                    "frequency_hz": 1.0}, 3.0),
        RefCase("sine 5 Hz, 10 um", {"kind": "sine", "offset": off, "amplitude": 10 * um,
                                    "frequency_hz": 5.0}, 2.0),
        RefCase("sine 20 Hz, 5 um", {"kind": "sine", "offset": off, "amplitude": 5 * um,
                                    "frequency_hz": 20.0}, 1.5),
        RefCase("stepped sine 1 Hz, 5/10/15 um",
                {"kind": "stepped_sine", "offset": off, "frequency_hz": 1.0,
                 "amplitudes": [5 * um, 10 * um, 15 * um], "periods_per_amplitude": 1}, 3.5),
        RefCase("steps +-10/+-5 um, 0.5 s (after 0.1 s)",
                {"kind": "steps", "offset": off, "hold_s": 0.5,
                 "levels": [-10 * um, 10 * um, -5 * um, 5 * um, 0.0]}, 3.0, 0.1),
        RefCase("reversals 0.5 Hz, 15 um", {"kind": "reversals", "offset": off,
                                           "amplitude": 15 * um, "frequency_hz": 0.5}, 4.5),
    )


#: Tuning reference of the piezo plants: reversals at 2 Hz, 12 um (no test reference has it).
_PIEZO_TUNING = RefCase("tuning: reversals 2 Hz, 12 um",
                        {"kind": "reversals", "offset": _OFF, "amplitude": 12 * _UM,
                         "frequency_hz": 2.0}, 3.0)


def _backlash_references() -> tuple[RefCase, ...]:
    return (
        RefCase("paper y_d = 0.1 pi (sin 2t - cos t)",
                {"kind": "sin_minus_cos", "offset": 0.0, "amplitude": 0.1 * math.pi,
                 "frequency_hz": 1.0 / (2.0 * math.pi)}, 4.0 * math.pi),
        RefCase("sine 0.2 Hz, 0.3", {"kind": "sine", "offset": 0.0, "amplitude": 0.3,
                                    "frequency_hz": 0.2}, 10.0),
        RefCase("sine 1 Hz, 0.5", {"kind": "sine", "offset": 0.0, "amplitude": 0.5,
                                  "frequency_hz": 1.0}, 6.0),
        RefCase("steps +-0.4/+-0.2, 2 s (after 0.5 s)",
                {"kind": "steps", "offset": 0.0, "hold_s": 2.0,
                 "levels": [-0.4, 0.4, -0.2, 0.2, 0.0]}, 10.0, 0.5),
        RefCase("reversals 0.1 Hz, 0.5", {"kind": "reversals", "offset": 0.0,
                                         "amplitude": 0.5, "frequency_hz": 0.1}, 12.0),
    )


#: Tuning reference of the example plant: reversals at 0.3 Hz, 0.4 (no test reference has it).
_BACKLASH_TUNING = RefCase("tuning: reversals 0.3 Hz, 0.4",
                           {"kind": "reversals", "offset": 0.0, "amplitude": 0.4,
                            "frequency_hz": 0.3}, 10.0)

_PIEZO = dict(scenario="piezo_stage_characterise", sensor_channel="displacement",
              command_channel="drive_voltage", command_min=-20.0, command_max=120.0,
              span=35e-6, unit="m", scale=1e9, scale_unit="nm", settle_s=0.5,
              references=_piezo_references(), tuning_reference=_PIEZO_TUNING,
              pid_grid=((0.0, 1e5, 3e5, 1e6, 3e6, 1e7), (1.5e7, 5e7, 1.5e8, 4.5e8, 1e9, 3e9),
                        (0.0,)),
              rst_grid=((10.0, 20.0, 30.0, 50.0, 70.0, 100.0, 150.0, 200.0), (0.7, 0.9)),
              phaser=PhaserDesign((5.0, 15.0, 30.0, 45.0, 60.0, 70.0), 50.0, 1.0, (0.1, 20.0)),
              feedforward=True)
#: No creep: the control cases, where a compensator meets its own model class alone.
_NO_CREEP = {"creep.gains": [0.0], "creep.time_constants_s": [1.0]}
#: The plants, in report order.
PLANTS: tuple[PlantCase, ...] = (
    PlantCase(name="piezo_preisach", overrides={}, model_stem="piezo",
              truth="Preisach (lognormal x Gaussian density) plus creep",
              description="piezo stage of the LS-SVM paper, its default truth: Preisach "
                          "hysteresis plus creep (docs/models/piezo.md)", **_PIEZO),
    PlantCase(name="piezo_preisach_no_creep", overrides={**_NO_CREEP},
              model_stem="piezo_preisach_no_creep",
              truth="Preisach (lognormal x Gaussian density), no creep",
              description="the same stage with the default truth's Preisach hysteresis, no "
                          "creep (separates creep from the hysteresis class)", **_PIEZO),
    PlantCase(name="piezo_pi", overrides={"hysteresis.model": "prandtl_ishlinskii",
                                          **_NO_CREEP},
              model_stem="piezo_pi", truth="Prandtl-Ishlinskii (10 play operators)",
              description="the same stage with Prandtl-Ishlinskii hysteresis, no creep "
                          "(control case)", **_PIEZO),
    PlantCase(name="piezo_bouc_wen", overrides={"hysteresis.model": "bouc_wen", **_NO_CREEP},
              model_stem="piezo_bouc_wen", truth="Bouc-Wen (differential model)",
              description="the same stage with Bouc-Wen hysteresis, no creep (control case)",
              **_PIEZO),
    PlantCase(name="backlash_sum_example", scenario="backlash_sum_example", overrides={},
              model_stem="backlash", sensor_channel="displacement",
              command_channel="drive_voltage", command_min=-5.0, command_max=5.0, span=1.0,
              unit="1", scale=1.0, scale_unit="(normalised)", settle_s=2.0,
              references=_backlash_references(), tuning_reference=_BACKLASH_TUNING,
              pid_grid=((3.0, 10.0, 30.0, 100.0, 300.0, 1000.0), (30.0, 300.0, 3000.0, 1e4, 3e4),
                        (0.0, 1.0, 3.0, 10.0)),
              rst_grid=((0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0), (0.7, 0.9)),
              pc_grid=((20.0, 40.0, 80.0, 160.0), (50.0, 200.0, 800.0)),
              phaser=PhaserDesign((0.05, 0.1, 0.2, 0.3, 0.45, 0.6), 0.0, 0.25, (0.02, 5.0)),
              operator_protocol=(0.05, 60000), feedforward=False,
              truth="sum of 50 backlash (play) operators: Prandtl-Ishlinskii family",
              description="example plant of the hysteretic-operator paper: 50 backlash "
                          "operators, normalised units (docs/models/backlash_sum.md)"),
    PlantCase(name="latm", scenario="latm_sine", overrides={}, model_stem="latm",
              sensor_channel="encoder_angle", command_channel="amp_voltage",
              command_min=-10.0, command_max=10.0, span=0.7, unit="rad", scale=1e3,
              scale_unit="mrad", settle_s=0.5, references=(),
              description="the LATM bench (its own compensators: docs/results/latm.md)"),
)


@dataclass(frozen=True)
class Variant:
    """One compensator: a controller and the overrides that select the method."""

    name: str
    controller: str
    overrides: dict = field(default_factory=dict)
    paper: str = ""


#: The compensators by the papers' names.
VARIANTS: tuple[Variant, ...] = (
    Variant("RST-LSSVM", "lssvm_loop", {"law": "rst", "compensation": "lssvm"}, "lssvm"),
    Variant("PID-LSSVM", "lssvm_loop", {"law": "pid", "compensation": "lssvm"}, "lssvm"),
    Variant("RST (no compensation)", "lssvm_loop", {"law": "rst", "compensation": "none"}),
    Variant("incremental PID (no compensation)", "lssvm_loop",
            {"law": "pid", "compensation": "none"}),
    Variant("LSSVM feedforward only", "lssvm_loop", {"law": "none", "compensation": "lssvm"}),
    Variant("pseudo-control + neural estimator", "pseudo_control", {"law": "pseudo_control"},
            "operator"),
    Variant("PID of the hysteretic-operator paper", "pseudo_control", {"law": "pid"},
            "operator"),
    Variant("variable phaser", "phaser", {"phaser.mode": "variable"}, "phaser"),
    Variant("constant phaser", "phaser", {"phaser.mode": "constant"}, "phaser"),
    Variant("no phaser (the same loop, phaser off)", "phaser", {"phaser.mode": "none"}, "phaser"),
)

_PSEUDO_ON_PIEZO = (
    "the pseudo-control law is derived for a second-order plant x1' = x2, x2' = f + g H[v] "
    "whose acceleration the input drives; sampled at 2 ms the piezo stage (2100 Hz "
    "resonance, far above the 250 Hz Nyquist frequency) is a static hysteresis behind a "
    "two-sample delay, relative degree 0, so the law's b_hat, lambda and K have no "
    "meaning there")
_PIEZO_PLANTS = tuple(p.name for p in PLANTS if p.scenario == _PIEZO["scenario"])
_LSSVM_CLASS = ("LS-SVM inverse on 55 stop operators: Prandtl-Ishlinskii family",
                ("piezo_pi", "backlash_sum_example"))
_NO_MODEL = ("no hysteresis model", ())
_PHASER_CLASS = ("lead filter with amplitude-dependent coefficients: no hysteresis model", ())
#: Each compensator's own model class, and the plants whose truth is in that class
#: (the cross-class table of the report).
MODEL_CLASS: dict[str, tuple[str, tuple[str, ...]]] = {
    "RST-LSSVM": _LSSVM_CLASS, "PID-LSSVM": _LSSVM_CLASS, "LSSVM feedforward only": _LSSVM_CLASS,
    "RST (no compensation)": _NO_MODEL, "incremental PID (no compensation)": _NO_MODEL,
    "pseudo-control + neural estimator": (
        "neural estimator of the residual on the (v, h[v]) operator: model-free", ()),
    "PID of the hysteretic-operator paper": _NO_MODEL,
    "variable phaser": _PHASER_CLASS, "constant phaser": _PHASER_CLASS,
    "no phaser (the same loop, phaser off)": _NO_MODEL,
}
#: The operator models of ``hyst_identify_operator`` (identified, not run as compensators).
OPERATOR_MODEL_CLASS: dict[str, tuple[str, tuple[str, ...]]] = {
    "nn": ("NN on (v, h[v]): model-free", ()),
    "kp": ("Krasnosel'skii-Pokrovskii superposition: Preisach family (PI and backlash sums "
           "are special cases)", ("piezo_preisach", "piezo_preisach_no_creep", "piezo_pi",
                                  "backlash_sum_example")),
}
#: Where a method's assumptions do not hold: variant -> plant -> why it is not run.
METHOD_LIMITS: dict[str, dict[str, str]] = {
    "pseudo-control + neural estimator": {p: _PSEUDO_ON_PIEZO for p in _PIEZO_PLANTS},
    "PID of the hysteretic-operator paper": {
        p: "the paper's comparison PID is the baseline of its pseudo-control and is run where "
           "that runs; on the piezo stage the same incremental PID is the row "
           "\"incremental PID (no compensation)\"" for p in _PIEZO_PLANTS},
}


def is_siso_loop(params_cls: type) -> bool:
    """Whether a controller's parameter set has the ``io`` and ``reference`` groups."""
    groups = {f.name: f.default_factory for f in dataclasses.fields(params_cls)
              if f.default_factory is not dataclasses.MISSING}
    return groups.get("io") is SisoIoParams and groups.get("reference") is ReferenceParams


def plant_channels(plant: PlantCase) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Sensor and command channels of the plant's simulator."""
    sim, _ = plant_from_scenario(plant.scenario, plant.override_list())
    return tuple(sim.sensor_channels), tuple(sim.command_channels)


def applies(variant: Variant | str, plant: PlantCase) -> tuple[bool, str]:
    """Whether a compensator (or a registered controller by name) applies to a plant, and why not.

    Parameters
    ----------
    variant : Variant or str
        The compensator, or a name in
        :data:`~hyst_controller_node.core.registry.CONTROLLERS`.
    plant : PlantCase
        The plant.
    """
    if isinstance(variant, str):
        variant = Variant(variant, variant)
    cls = CONTROLLERS[variant.controller].params
    if not is_siso_loop(cls):
        return False, "not a SISO loop with io and reference groups"
    io = SisoIoParams()
    sensors, commands = plant_channels(plant)
    if io.sensor_channel not in sensors or io.command_channel not in commands:
        return False, (f"channels {io.sensor_channel}/{io.command_channel} are not the "
                       f"plant's ({', '.join(sensors)} / {', '.join(commands)})")
    why = METHOD_LIMITS.get(variant.name, {}).get(plant.name)
    if why:
        return False, why
    return True, ""


def variants() -> list[Variant]:
    """:data:`VARIANTS` of registered controllers, plus every other SISO loop under its name."""
    out = [v for v in VARIANTS if v.controller in CONTROLLERS]
    named = {v.controller for v in VARIANTS}
    for name, model in CONTROLLERS.items():
        if name not in named and name != "open_loop_signal" and is_siso_loop(model.params):
            out.append(Variant(name, name))
    return out


def tuned_scenario_path(controller: str, plant: PlantCase,
                        config: Path = SOURCE_CONFIG) -> Path:
    """The tuned scenario file of a controller on a plant (it may not exist yet)."""
    return config / f"compare_{plant.name}_{controller}.yaml"


def tuning(controller: str, plant: PlantCase,
           config: Path = SOURCE_CONFIG) -> tuple[str, dict[str, Any]]:
    """The tuned parameters of a controller on a plant (:func:`tuned_scenario_path` in ``config``).

    Returns
    -------
    name : str
        Scenario name ("" when there is no tuned file).
    values : dict
        Flat controller values without ``reference.*`` and ``io.*`` (the
        comparison sets those).
    """
    path = tuned_scenario_path(controller, plant, config)
    if not path.exists():
        return "", {}
    doc = yaml.safe_load(path.read_text()) or {}
    ctl = flat(doc[CONTROLLER]["ros__parameters"])
    return path.stem, {k: v for k, v in ctl.items()
                       if not k.startswith(("reference.", "io.")) and k != "controller"}
