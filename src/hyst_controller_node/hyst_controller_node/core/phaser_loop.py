"""SISO displacement loop through a constant or variable phaser (``controller: phaser``).

Per sample, with the reference ``r`` (:mod:`.references`) and the reading ``y``::

    w   = ff (r - y_c) / G                         feedforward: nominal inverse static gain
    u_fb: incremental PID on e = r - y             (:mod:`.incremental_pid`)
    q   = w + u_fb                                 phaser input, V about the centre u_c
    p   = L_pa[q]   (|q| or its last half swing)   :class:`.phaser.PhaserFilter`
    v   = sat(u_c + p)

``G`` (m/V), ``y_c`` and ``u_c`` come from the phaser model file (the design
identifies them on the plant, ``hyst_design_phaser``). The phaser sits in
cascade in front of the plant, the feedback regulation corrects what the
phase compensation leaves (the paper's closed-loop use). ``phaser.mode:
constant`` uses the single design angle for every amplitude; ``variable``
the amplitude-dependent denominator; ``none`` passes ``q`` through (the
same loop without compensation).
"""

from __future__ import annotations

import numpy as np

from hyst_common.params import group, param, parameter_set

from .incremental_pid import IncrementalPidGains, incremental_pid_state, incremental_pid_step
from .phaser import PhaserFilter, load_phaser_model
from .references import ReferenceParams, reference
from .siso import SisoIoParams, clamp_command


@parameter_set
class PhaserOptions:
    """Which phaser (group ``phaser``).

    Attributes
    ----------
    mode : str
        ``constant``, ``variable`` or ``none`` (no phaser).
    model_file : str
        Phaser model file (path or ``package://`` URI).
    amplitude_source : str
        ``instantaneous`` (``|q|``) or ``reversal`` (half swing at the last reversal).
    magnitude_of : str
        ``input``: the magnitude of the phaser input ``q`` (the paper's
        ``|u|``); ``feedforward``: of the feedforward ``w`` alone (the
        reference's swing, without the feedback's ripple).
    """

    mode: str = param("variable", "phaser", choices=("constant", "variable", "none"))
    model_file: str = param("package://hyst_bringup/models/phaser_piezo.npz",
                            "phaser model file (path or package:// URI)")
    amplitude_source: str = param("reversal", "magnitude the variable phaser uses",
                                  choices=("instantaneous", "reversal"))
    magnitude_of: str = param("input", "signal the magnitude is taken of: the phaser input "
                              "or the feedforward alone", choices=("input", "feedforward"))


@parameter_set
class PhaserLoopParams:
    """Parameters of ``controller: phaser``.

    Attributes
    ----------
    sample_time_s : float
        Controller sample time, s.
    feedforward : bool
        Add the nominal inverse static gain of the reference.
    phaser, io, pid, reference
        Parameter groups.
    """

    sample_time_s: float = param(2e-3, "controller sample time", "s", 1e-6, 0.1, read_only=True)
    feedforward: bool = param(True, "nominal inverse static gain feedforward of the reference")
    phaser: PhaserOptions = group(PhaserOptions)
    io: SisoIoParams = group(SisoIoParams)
    pid: IncrementalPidGains = group(IncrementalPidGains)
    reference: ReferenceParams = group(ReferenceParams)


#: Names of the internals vector of :class:`PhaserLoop`, in order.
PHASER_INTERNAL_CHANNELS: tuple[str, ...] = (
    "ref_displacement", "tracking_error", "feedforward_v", "feedback_v", "phaser_input",
    "phaser_magnitude", "phaser_output", "voltage")


class PhaserLoop:
    """Driver of ``controller: phaser``.

    Raises
    ------
    ModelFileError
        If the phaser model file does not match (it is read in every mode:
        the feedforward scaling and the centre come from it).
    """

    internal_channels: tuple[str, ...] = PHASER_INTERNAL_CHANNELS

    def __init__(self, params: PhaserLoopParams) -> None:
        self.params = params
        self.sensor_channels = (params.io.sensor_channel,)
        self.command_channels = (params.io.command_channel,)
        self.model = load_phaser_model(params.phaser.model_file)
        self._make_filter()
        self.reset()

    def _make_filter(self) -> None:
        p = self.params
        self.filter = PhaserFilter(self.model, p.phaser.mode == "variable", p.sample_time_s,
                                   0.0, p.phaser.amplitude_source)

    def set_params(self, params: PhaserLoopParams) -> None:
        """Take a new parameter set; a new model file is read, the filter state kept."""
        old = self.params
        self.params = params
        if params.phaser.model_file != old.phaser.model_file:
            self.model = load_phaser_model(params.phaser.model_file)
        x = self.filter.x
        self._make_filter()
        self.filter.x = x

    def reset(self) -> None:
        """Filter to zero, PID restarted at the next sample's error (bumpless)."""
        self.filter.reset()
        self._pid = None

    def step(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One control sample: ``y`` the displacement (m) -> drive (V) and internals."""
        p, m = self.params, self.model
        r = reference(t, p.reference)[0]
        e = r - float(y[0])
        w = (r - m.y_centre_m) / m.plant_gain_m_per_v if p.feedforward else 0.0
        if self._pid is None:  # bumpless start: no derivative kick on the first error
            self._pid = incremental_pid_state(0.0, e)
        lo, hi = p.io.command_min - m.u_centre_v, p.io.command_max - m.u_centre_v
        self._pid, u_fb = incremental_pid_step(self._pid, e, p.pid, p.sample_time_s, lo - w,
                                               hi - w)
        q = w + u_fb
        if p.phaser.mode == "none":
            out, mag = q, abs(q)
        else:
            out, mag = self.filter.step(q, w if p.phaser.magnitude_of == "feedforward" else q)
        v = clamp_command(m.u_centre_v + out, p.io)
        return np.array((v,)), np.array((r, e, w, u_fb, q, mag, out, v))


__all__ = ["PhaserOptions", "PhaserLoopParams", "PHASER_INTERNAL_CHANNELS", "PhaserLoop"]
