"""Displacement loop of the LS-SVM paper: inverse LS-SVM feedforward plus RST or incremental PID.

``controller: lssvm_loop`` (Baziyad et al. 2022: RST-LSSVM; their earlier
PID-LSSVM for comparison). Per sample ``k`` (time ``t_k``, sample time
``T``), with the measured displacement ``y(k)`` (channel ``io.sensor_channel``)
and the reference ``r`` (:mod:`.references`)::

    u_ff(k) = H^-1(r(t_k + lead T))                    [V]   compensation: none | lssvm
    u_fb(k) = RST or incremental PID on r(k), y(k)      [V]   loop.law: rst | pid | none
              limited to [command_min - u_ff, command_max - u_ff]
    u(k)    = u_ff(k) + u_fb(k)                          [V]   in [command_min, command_max]

Feedforward. ``H^-1`` is the stop-operator memory plus the LS-SVM of
:mod:`.lssvm` (its memory primed at the first sample with the measured rest
displacement, as in the identification), fed with the reference ``lead``
samples ahead
(``feedforward_lead_samples``, default 2: the command answering sample ``k``
is applied over ``[t_(k+1), t_(k+2))`` on a bench with a one-sample
computation delay, so ``y(k+2)`` is the first sample it moves). The
identification pairs the voltages with the displacements the same number of
samples later, so the model and the loop agree.

Feedback. ``rst``: the pole-placement RST controller of :mod:`.rst`,
designed when the controller starts from the linear design plant in
``plant_model_file`` (identified by ``hyst_identify_lssvm``) and the
specification ``rst.*``; the design must meet the robustness bounds
(:class:`.rst.RstBounds`: modulus margin >= 0.5, delay margin >= 1 sample,
``max |S_yb| <= 1.5``) or the controller refuses to start. ``pid``: the
incremental PID of :mod:`.incremental_pid`. Both keep the limited output in
their state (no windup; see those modules). ``none``: feedforward only.

Internals (``/controller/internals``): ``ref_displacement`` (m),
``tracking_error`` (m), ``ff_voltage``, ``fb_voltage``, ``command_voltage``
(V), ``saturated`` (0/1).
"""

from __future__ import annotations

import numpy as np

from hyst_common.params import ParameterError, group, param, parameter_set

from .incremental_pid import (INCREMENTAL_PID_ZERO_STATE, IncrementalPidGains,
                              incremental_pid_step)
from .lssvm import LssvmInverse, load_lssvm_model
from .references import ReferenceParams, reference
from .rst import (RstBounds, RstDesignParams, check_design, design_rst, load_linear_plant,
                  rst_step, rst_zero_state)
from .siso import SisoIoParams

LAW_RST, LAW_PID, LAW_NONE = "rst", "pid", "none"

#: Names of the internals vector of :class:`LssvmLoop`, in order.
LSSVM_LOOP_INTERNAL_CHANNELS: tuple[str, ...] = (
    "ref_displacement", "tracking_error", "ff_voltage", "fb_voltage", "command_voltage",
    "saturated")


@parameter_set
class LssvmLoopParams:
    """Parameters of ``controller: lssvm_loop``.

    Attributes
    ----------
    sample_time_s : float
        Controller sample time ``T``, s (the paper: 2 ms); must equal the
        sample time of the design plant for ``law: rst``.
    law : str
        Feedback law: ``rst``, ``pid`` or ``none``.
    compensation : str
        Feedforward: ``lssvm`` (inverse LS-SVM with stop memory) or ``none``.
    model_file : str
        LS-SVM inverse model file (path or ``package://`` URI), read for
        ``compensation: lssvm``.
    plant_model_file : str
        Linear design plant of the RST (path or ``package://`` URI), read for
        ``law: rst``.
    memory_input : str
        ``reference``: the stop memory runs on the reference ``lead`` samples
        ahead; ``measurement``: on the measured displacement, the features
        being those of the move from ``y(k)`` to ``r(t_k + lead T)``
        (:meth:`.lssvm.LssvmInverse.step_measured`).
    feedforward_lead_samples : int
        How many samples ahead the feedforward reads the reference.
    io, pid, rst, reference
        Parameter groups (channels and command range, PID gains, RST
        specification, reference signal).
    """

    sample_time_s: float = param(2e-3, "controller sample time", "s", 1e-6, 0.1, read_only=True)
    law: str = param(LAW_RST, "feedback law", choices=(LAW_RST, LAW_PID, LAW_NONE))
    compensation: str = param("lssvm", "inverse-hysteresis feedforward",
                              choices=("none", "lssvm"))
    model_file: str = param("package://hyst_bringup/models/piezo_lssvm_inverse.npz",
                            "LS-SVM inverse model file (path or package:// URI)")
    plant_model_file: str = param("package://hyst_bringup/models/piezo_linear_plant.npz",
                                  "linear design plant of the RST (path or package:// URI)")
    memory_input: str = param("measurement", "what feeds the stop memory of the feedforward: "
                              "the reference, or the measured displacement",
                              choices=("reference", "measurement"))
    feedforward_lead_samples: int = param(2, "samples the feedforward reads the reference "
                                          "ahead", "samples", 0, 100)
    io: SisoIoParams = group(SisoIoParams)
    pid: IncrementalPidGains = group(IncrementalPidGains)
    rst: RstDesignParams = group(RstDesignParams)
    reference: ReferenceParams = group(ReferenceParams)


class LssvmLoop:
    """Driver of ``controller: lssvm_loop`` (ROS node and batch loop).

    Parameters
    ----------
    params : LssvmLoopParams
        Parameters; the model files the selected options need are loaded and
        the RST is designed here.

    Raises
    ------
    ModelFileError
        If a model file is missing or does not match its format.
    ParameterError
        If the RST design fails its robustness bounds, or the design plant's
        sample time differs from ``sample_time_s``.
    """

    internal_channels: tuple[str, ...] = LSSVM_LOOP_INTERNAL_CHANNELS

    def __init__(self, params: LssvmLoopParams) -> None:
        self._load(params)
        self.params = params
        self._take(params)
        self.reset()

    def _load(self, p: LssvmLoopParams) -> None:
        self.inverse = (LssvmInverse(load_lssvm_model(p.model_file))
                        if p.compensation == "lssvm" else None)
        self.rst = None
        if p.law == LAW_RST:
            plant = load_linear_plant(p.plant_model_file)
            if abs(plant.sample_time_s - p.sample_time_s) > 1e-12:
                raise ParameterError(
                    f"parameter 'sample_time_s' = {p.sample_time_s!r} s differs from the "
                    f"sample time {plant.sample_time_s!r} s of the RST design plant "
                    f"{p.plant_model_file}")
            c = design_rst(plant, p.rst)
            bad = check_design(c, RstBounds())
            if bad:
                raise ParameterError("RST design (parameters 'rst.*') fails its robustness "
                                     "bounds: " + "; ".join(bad))
            self.rst = c

    def _take(self, p: LssvmLoopParams) -> None:
        self.sensor_channels = (p.io.sensor_channel,)
        self.command_channels = (p.io.command_channel,)
        self._dt = p.sample_time_s
        self._lead = p.feedforward_lead_samples * p.sample_time_s
        self._lo, self._hi = p.io.command_min, p.io.command_max
        self._measured = p.memory_input == "measurement"

    def set_params(self, params: LssvmLoopParams) -> None:
        """Take a new parameter set; model files and the RST design are redone, the state reset."""
        self._load(params)
        self.params = params
        self._take(params)
        self.reset()

    def reset(self) -> None:
        """Feedback state to rest, feedforward memory cleared."""
        self._pid = INCREMENTAL_PID_ZERO_STATE
        self._rst = rst_zero_state(self.rst) if self.rst is not None else None
        if self.inverse is not None:
            self.inverse.reset()
        self._first = True

    def step(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One control sample.

        Parameters
        ----------
        t : float
            Sample time, s.
        y : numpy.ndarray, shape (1,)
            ``io.sensor_channel`` (displacement), m.

        Returns
        -------
        u : numpy.ndarray, shape (1,)
            ``io.command_channel`` command, V.
        internals : numpy.ndarray
            :data:`LSSVM_LOOP_INTERNAL_CHANNELS` values (m, m, V, V, V, 0/1).
        """
        p = self.params
        r = reference(t, p.reference)[0]
        yk = float(y[0])
        e = r - yk
        u_ff = 0.0
        if self.inverse is not None:
            if self._first:
                self.inverse.prime(yk)
                self._first = False
            r_ahead = reference(t + self._lead, p.reference)[0]
            u_ff = (self.inverse.step_measured(yk, r_ahead) if self._measured
                    else self.inverse.step(r_ahead))
        lo, hi = self._lo - u_ff, self._hi - u_ff
        if p.law == LAW_PID:
            self._pid, u_fb = incremental_pid_step(self._pid, e, p.pid, self._dt, lo, hi)
        elif p.law == LAW_RST:
            self._rst, u_fb = rst_step(self._rst, r, yk, self.rst, lo, hi)
        else:
            u_fb = 0.0
        u = u_ff + u_fb
        saturated = 0.0
        if u >= self._hi or u <= self._lo:
            saturated = 1.0
            u = min(max(u, self._lo), self._hi)
        return np.array((u,)), np.array((r, e, u_ff, u_fb, u, saturated))


__all__ = ["LAW_RST", "LAW_PID", "LAW_NONE", "LSSVM_LOOP_INTERNAL_CHANNELS",
           "LssvmLoopParams", "LssvmLoop"]
