"""SI units of the recorded channels and the engineering units plots show them in.

Every channel travels in SI units (:mod:`hyst_common.topics`); its
unit follows from its name and, where the same name means different
quantities, from the bag's plant (the LATM's ``true_velocity`` is an
angular velocity). :func:`channel_unit` gives the SI unit ("" for a
dimensionless channel, None when the name is unknown), and
:func:`engineering` the factor and unit (um, mN, mrad, mA, ...) that bring
the largest magnitude of a signal into [1, 1000).
"""

from __future__ import annotations

import math
import re
from typing import Iterable

import numpy as np

#: SI unit of every channel the plants and controllers publish ("" dimensionless).
CHANNEL_UNITS: dict[str, str] = {
    # sensors and commands (hyst_common.topics)
    "encoder_position": "m", "accelerometer": "m/s^2", "coil1_current": "A",
    "coil2_current": "A", "load_cell_force": "N", "encoder_angle": "rad",
    "current_clamp": "A", "displacement": "m",
    "amp1_voltage": "V", "amp2_voltage": "V", "amp_voltage": "V", "drive_voltage": "V",
    # truth of the reluctance plant
    "true_position": "m", "true_velocity": "m/s", "true_acceleration": "m/s^2",
    "true_coil1_current": "A", "true_coil2_current": "A",
    "coil1_magnetising_current": "A", "coil2_magnetising_current": "A",
    "actuator1_force": "N", "actuator2_force": "N", "gap1": "m", "gap2": "m",
    "amp1_applied_voltage": "V", "amp2_applied_voltage": "V", "end_stop": "",
    # truth of the LATM
    "true_angle": "rad", "equilibrium_angle": "rad", "amplifier_current": "A",
    "motor_current": "A", "field_h": "A/m", "magnetisation_m": "A/m",
    "preisach_input": "A", "preisach_state": "",
    "amp_applied_voltage": "V",
    # truth of the hysteretic stage
    "true_displacement": "m", "sensor_filtered": "m", "equilibrium_displacement": "m",
    "hysteresis_input": "V", "hysteresis_output": "V", "creep_output": "V",
    "drive_applied_voltage": "V",
    # controller internals: stage and force loops (liu2014)
    "ref_position": "m", "ref_velocity": "m/s", "ref_acceleration": "m/s^2",
    "position_error": "m", "feedback_force": "N", "force_demand": "N",
    "force1_demand": "N", "force2_demand": "N", "measured_force": "N",
    "force1_measured": "N", "force2_measured": "N", "current1_demand": "A",
    "current2_demand": "A", "current1_compensation": "A", "current2_compensation": "A",
    "voltage1": "V", "voltage2": "V", "mnn1_w_norm": "A", "mnn2_w_norm": "A",
    "mnn1_v_norm": "", "mnn2_v_norm": "", "ref_force": "N", "force_error": "N",
    "current_demand": "A", "current_compensation": "A", "voltage": "V",
    "mnn_w_norm": "A", "mnn_v_norm": "",
    # LATM open loop and PI + feedforward
    "ref_current": "A", "ref_amplitude": "A", "ref_angle": "rad", "angle_error": "rad",
    "ff_current": "A", "pi_current": "A", "pi_integral": "A", "saturated": "",
    # SISO stage loops: LS-SVM, phaser, pseudo-control, open-loop signal
    "ref_displacement": "m", "tracking_error": "m", "ff_voltage": "V", "fb_voltage": "V",
    "command_voltage": "V", "feedforward_v": "V", "feedback_v": "V", "phaser_input": "V",
    "phaser_magnitude": "V", "phaser_output": "V", "velocity_estimate": "m/s",
    "filtered_error": "m/s", "pseudo_control": "m/s^2", "nn_estimate": "m/s^2",
    "robust_term": "m/s^2", "operator_h": "", "w_norm": "", "v_norm": "", "phi": "",
    "ref_voltage": "V",
}

#: Channels whose unit depends on the plant (``hyst_plant.plant``).
PLANT_CHANNEL_UNITS: dict[str, dict[str, str]] = {
    "latm": {"true_velocity": "rad/s"},
}

#: Units of names no table holds, from words in the name (first match).
_NAME_RULES = ((re.compile(r"voltage|_v$"), "V"), (re.compile(r"current"), "A"),
               (re.compile(r"force"), "N"), (re.compile(r"angle"), "rad"),
               (re.compile(r"position|displacement|gap"), "m"))

#: Engineering prefixes, smallest first.
_PREFIXES = ((1e-9, "n"), (1e-6, "u"), (1e-3, "m"), (1.0, ""), (1e3, "k"), (1e6, "M"))


def channel_unit(channel: str, plant: str = "") -> str | None:
    """SI unit of a channel: "" when dimensionless, None when its name is unknown.

    Parameters
    ----------
    channel : str
        Channel name (``topic:channel`` is accepted too).
    plant : str, optional
        The bag's plant model (``hyst_plant.plant``), for the names that
        depend on it.
    """
    name = channel.rpartition(":")[2]
    unit = PLANT_CHANNEL_UNITS.get(plant, {}).get(name, CHANNEL_UNITS.get(name))
    if unit is not None:
        return unit
    return next((u for rule, u in _NAME_RULES if rule.search(name)), None)


def engineering(unit: str | None, values: Iterable[np.ndarray] | float) -> tuple[float, str]:
    """Factor and unit that show ``values`` (in ``unit``) with magnitudes in [1, 1000).

    Returns ``(scale, shown)``: plot ``value * scale`` against the unit
    ``shown`` (e.g. ``(1e6, "um")`` for errors of some micrometres). A
    dimensionless or unknown unit, or all-zero values, keep the scale 1.

    Parameters
    ----------
    unit : str or None
        SI unit, as from :func:`channel_unit`.
    values : array or iterable of arrays, or a float
        The values to show (NaN ignored), or their largest magnitude.
    """
    if isinstance(values, (int, float)):
        peak = abs(float(values))
    else:
        peaks = [float(np.nanmax(np.abs(v))) for v in values
                 if np.size(v) and not np.all(np.isnan(v))]
        peak = max(peaks, default=0.0)
    if not unit or peak == 0.0 or not math.isfinite(peak):
        return 1.0, unit or ""
    factor = next((f for f, _ in reversed(_PREFIXES) if peak >= f), _PREFIXES[0][0])
    prefix = dict(_PREFIXES)[factor]
    return 1.0 / factor, prefix + unit


def unit_label(unit: str | None) -> str:
    """``[unit]`` for an axis label: ``[-]`` when dimensionless, ``[SI]`` when unknown."""
    if unit is None:
        return "[SI]"
    return f"[{unit}]" if unit else "[-]"


__all__ = ["CHANNEL_UNITS", "PLANT_CHANNEL_UNITS", "channel_unit", "engineering",
           "unit_label"]
