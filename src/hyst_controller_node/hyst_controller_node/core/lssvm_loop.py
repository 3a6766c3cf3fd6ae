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

Each sample is one call of the compiled :func:`lssvm_loop_sample` on the
driver's :attr:`LssvmLoop.kernel_state` and :attr:`LssvmLoop.kernel_constants`
(over the kernels of the reference, the LS-SVM inverse, the RST and the
incremental PID); the batch path's compiled loop calls the same kernel on
the same arrays (:mod:`hyst_experiments.compiled_loop`).
"""

from __future__ import annotations

import numpy as np

from hyst_common.jit import kernel
from hyst_common.params import ParameterError, group, param, parameter_set

from .incremental_pid import IncrementalPidGains, incremental_pid_update
from .lssvm import LssvmInverse, lssvm_inverse_prime, lssvm_inverse_step, load_lssvm_model
from .references import ReferenceParams, reference_arguments, reference_at
from .rst import (RstBounds, RstDesignParams, check_design, design_rst, load_linear_plant,
                  rst_update)
from .siso import SisoIoParams

LAW_RST, LAW_PID, LAW_NONE = "rst", "pid", "none"
#: The feedback laws, by their code in :attr:`LssvmLoop.kernel_constants`.
LAWS: tuple[str, ...] = (LAW_RST, LAW_PID, LAW_NONE)
_RST, _PID = 0, 1
#: Entries of the numbers in :attr:`LssvmLoop.kernel_constants`.
LEAD_S, DT_S, COMMAND_MIN, COMMAND_MAX, PID_KP, PID_KI, PID_KD = range(7)
#: Entries of the loop state in :attr:`LssvmLoop.kernel_state`: the incremental
#: PID's ``(u(k-1), e(k-1), e(k-2))`` and 1 until the first sample primed the memory.
PID_U, PID_E1, PID_E2, FIRST = range(4)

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
        """The channels and the kernel's state and constants of ``p`` (model files loaded)."""
        self.sensor_channels = (p.io.sensor_channel,)
        self.command_channels = (p.io.command_channel,)
        numbers = np.array((p.feedforward_lead_samples * p.sample_time_s, p.sample_time_s,
                            p.io.command_min, p.io.command_max, p.pid.kp, p.pid.ki, p.pid.kd),
                           dtype=float)
        if self.inverse is not None:
            memory = self.inverse.memory
            inverse_state = (memory.state, memory.last, self.inverse.x)
            inverse_constants = self.inverse.kernel_constants
        else:  # empty arrays of the kernel's types, never read
            inverse_state = (np.zeros(0), np.zeros(2), np.zeros(1))
            inverse_constants = (np.zeros(4), np.zeros((0, 1)), np.zeros(0), np.zeros(0),
                                 np.zeros(0))
        if self.rst is not None:
            c = self.rst
            rst_constants = tuple(np.ascontiguousarray(v, dtype=float) for v in (c.t, c.r, c.s))
        else:
            rst_constants = (np.zeros(1), np.zeros(1), np.ones(1))
        rst_state = (np.zeros(rst_constants[2].size - 1), np.zeros(rst_constants[1].size),
                     np.zeros(rst_constants[0].size))
        self._loop_state = np.zeros(4)
        #: ``(loop, stops, last input, features, u_past, y_past, r_past)`` of
        #: :func:`lssvm_loop_sample` (the inverse's memory arrays are its own).
        self.kernel_state = (self._loop_state, *inverse_state, *rst_state)
        #: The reference's arguments (:func:`.references.reference_arguments`), the
        #: law's code in :data:`LAWS`, the feedforward's and the memory input's
        #: flags, the numbers (:data:`LEAD_S` ...), the inverse's
        #: constants (:attr:`.lssvm.LssvmInverse.kernel_constants`) and the RST's
        #: ``t``, ``r``, ``s``.
        self.kernel_constants = (*reference_arguments(p.reference), LAWS.index(p.law),
                                 self.inverse is not None, p.memory_input == "measurement",
                                 numbers, *inverse_constants, *rst_constants)
        self._u = np.zeros(1)
        self._internals = np.zeros(len(LSSVM_LOOP_INTERNAL_CHANNELS))

    def set_params(self, params: LssvmLoopParams) -> None:
        """Take a new parameter set; model files and the RST design are redone, the state reset."""
        self._load(params)
        self.params = params
        self._take(params)
        self.reset()

    def reset(self) -> None:
        """Feedback state to rest, feedforward memory cleared (in place)."""
        for a in self.kernel_state:
            a[:] = 0.0
        self._loop_state[FIRST] = 1.0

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
        lssvm_loop_sample(float(t), float(y[0]), self.kernel_state, self.kernel_constants,
                          self._u, self._internals)
        return self._u.copy(), self._internals.copy()


@kernel
def lssvm_loop_sample(t: float, y: float, state: tuple, constants: tuple, u: np.ndarray,
                      internals: np.ndarray) -> None:
    """One sample of :class:`LssvmLoop`: the command into ``u``, the internals into ``internals``.

    ``state`` and ``constants`` are :attr:`LssvmLoop.kernel_state` and
    :attr:`LssvmLoop.kernel_constants` (the state advanced in place).
    """
    loop, stops, last, x, u_past, y_past, r_past = state
    (ref_kind, ref_scalars, ref_amplitudes, ref_levels, law, compensate, measured, c,
     inv_c, inv_a, inv_d, inv_alpha, thresholds, rst_t, rst_r, rst_s) = constants
    r = reference_at(t, ref_kind, ref_scalars, ref_amplitudes, ref_levels)[0]
    e = r - y
    u_ff = 0.0
    if compensate:
        if loop[FIRST] != 0.0:
            lssvm_inverse_prime(stops, last, y, inv_c, thresholds)
            loop[FIRST] = 0.0
        r_ahead = reference_at(t + c[LEAD_S], ref_kind, ref_scalars, ref_amplitudes,
                               ref_levels)[0]
        u_ff = lssvm_inverse_step(stops, last, x, measured, y, r_ahead, inv_c, inv_a, inv_d,
                                  inv_alpha, thresholds)
    u_lo, u_hi = c[COMMAND_MIN], c[COMMAND_MAX]
    lo, hi = u_lo - u_ff, u_hi - u_ff
    if law == _PID:
        u_fb = incremental_pid_update(loop[PID_U], loop[PID_E1], loop[PID_E2], e, c[PID_KP],
                                      c[PID_KI], c[PID_KD], c[DT_S], lo, hi)
        loop[PID_U], loop[PID_E1], loop[PID_E2] = u_fb, e, loop[PID_E1]
    elif law == _RST:
        u_fb = rst_update(rst_t, rst_r, rst_s, u_past, y_past, r_past, r, y, lo, hi)
    else:
        u_fb = 0.0
    command = u_ff + u_fb
    saturated = 0.0
    if command >= u_hi or command <= u_lo:
        saturated = 1.0
        if u_lo > command:  # min(max(command, u_lo), u_hi)
            command = u_lo
        if u_hi < command:
            command = u_hi
    u[0] = command
    internals[0], internals[1], internals[2] = r, e, u_ff
    internals[3], internals[4], internals[5] = u_fb, command, saturated


@kernel
def lssvm_loop_step(t: float, y: np.ndarray, state: tuple, constants: tuple, u: np.ndarray,
                    internals: np.ndarray) -> None:
    """:func:`lssvm_loop_sample` on the sensor vector ``y`` (the batch loop's controller kernel)."""
    lssvm_loop_sample(t, y[0], state, constants, u, internals)


__all__ = ["LAW_RST", "LAW_PID", "LAW_NONE", "LAWS", "LSSVM_LOOP_INTERNAL_CHANNELS",
           "LEAD_S", "DT_S", "COMMAND_MIN", "COMMAND_MAX", "PID_KP", "PID_KI", "PID_KD",
           "PID_U", "PID_E1", "PID_E2", "FIRST", "LssvmLoopParams", "LssvmLoop",
           "lssvm_loop_sample", "lssvm_loop_step"]
