"""Stateful drivers of the plant, shared by the ROS node and the direct (batch) loop.

:class:`SampledPlant` is the part every plant model shares: sample counting,
the computation delay line, the command check with its latched safe state
and the sensor noise blocks. A model subclasses it and supplies three
methods, ``_output(w)``, ``_truth()`` and ``_integrate(t, u)``
(:class:`PlantSimulator`: the reluctance bench; :class:`.latm.LatmSimulator`:
the limited-angle torque motor).

Both paths call the same three methods in the same order per sample,
``measure()`` (and ``truth()``), then ``advance(u)``, so their results are
bit-identical by construction.

Timing and delay: at sample ``k`` (time ``t_k = k * dt``) the controller
reads ``measure()`` and answers with a command ``u_k``. ``advance(u_k)`` holds
the command that answered sample ``k - d`` (``d = delay_samples``; 0 V before
any) over ``[t_k, t_{k+1})`` and integrates to ``t_{k+1}``.

Bad commands: a command with a non-finite entry, the wrong length or an
entry beyond the voltage limit latches the safe state: every amplifier gets
0 V from that interval on (including commands already in the delay line),
:attr:`SampledPlant.fault` names the first reason, and
:attr:`SampledPlant.bad_commands` counts every bad command. The simulator
never raises for a bad command value; the node decides to end the run.

Noise: standard normal draws come from ``numpy.random.Generator(PCG64(seed))``
in blocks of :data:`NOISE_BLOCK` samples; the draws of sample ``k`` are row
``k mod NOISE_BLOCK`` of block ``k // NOISE_BLOCK``, so they depend on ``k``
only, and ``measure()`` twice at the same ``k`` gives the same values.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from typing import Any

import numpy as np

from hyst_common.stamps import ns_to_s, s_to_ns

from .plant import (PlantState, ReluctancePlantParams, discretise, initial_state, plant_output,
                    plant_step, plant_truth, samples_in_run)

#: Samples of sensor noise drawn at once.
NOISE_BLOCK = 1024


class SampledPlant(ABC):
    """What every emulated bench shares, advanced one sample at a time.

    Parameters
    ----------
    params : parameter set
        The model's parameters; must have ``sample_time_s``, ``duration_s``,
        ``delay_samples``, ``seed`` and ``noise_enabled``.
    sensor_channels, command_channels, truth_channels : tuple of str
        Channel names of :meth:`measure`, :meth:`advance` and :meth:`truth`.
    voltage_limit : float
        Largest accepted ``|command|``, V.

    Attributes
    ----------
    sensor_channels, command_channels, truth_channels : tuple of str
        As given.
    k : int
        Current sample index.
    dt_ns : int
        Sample time, ns.
    n_samples : int
        Samples in a run of ``duration_s``.
    safe_state : bool
        Latched after a bad command: all amplifiers at 0 V.
    fault : str or None
        Reason of the safe state.
    bad_commands : int
        Number of bad commands received.
    """

    def __init__(self, params: Any, sensor_channels: tuple[str, ...],
                 command_channels: tuple[str, ...], truth_channels: tuple[str, ...],
                 voltage_limit: float) -> None:
        self.params = params
        self.sensor_channels = sensor_channels
        self.command_channels = command_channels
        self.truth_channels = truth_channels
        self.dt_ns = s_to_ns(params.sample_time_s)
        self.n_samples = samples_in_run(params)
        self.k = 0
        self.safe_state = False
        self.fault: str | None = None
        self.bad_commands = 0
        self._zero = np.zeros(len(command_channels))
        self._pending: deque[np.ndarray] = deque(self._zero for _ in range(params.delay_samples))
        self._voltage_limit = voltage_limit
        self._n_sensors = len(sensor_channels)
        self._rng = np.random.Generator(np.random.PCG64(params.seed))
        self._noise = np.zeros((NOISE_BLOCK, self._n_sensors))
        self._noise_block = -1

    # -- the model's part -----------------------------------------------------
    @abstractmethod
    def _output(self, w: np.ndarray) -> np.ndarray:
        """Sensor readings of the current state for the standard normal draws ``w``."""

    @abstractmethod
    def _truth(self) -> np.ndarray:
        """True quantities of the current state."""

    @abstractmethod
    def _integrate(self, t: float, u: np.ndarray) -> None:
        """Advance the state from ``t`` by one sample with the voltages ``u`` held."""

    # -- the driver interface -------------------------------------------------
    @property
    def t_ns(self) -> int:
        """Time of sample ``k``, integer ns (``k * dt_ns``)."""
        return self.k * self.dt_ns

    @property
    def finished(self) -> bool:
        """True once ``n_samples`` commands have been applied."""
        return self.k >= self.n_samples

    def measure(self) -> np.ndarray:
        """Sensor readings at sample ``k`` in :attr:`sensor_channels` order."""
        return self._output(self._noise_row(self.k))

    def truth(self) -> np.ndarray:
        """True quantities at sample ``k`` in :attr:`truth_channels` order."""
        return self._truth()

    def advance(self, u: np.ndarray) -> None:
        """Apply the delayed command and integrate from ``t_k`` to ``t_{k+1}``.

        Parameters
        ----------
        u : sequence of float
            The command answering sample ``k``, V, in :attr:`command_channels`
            order. A bad command latches the safe state (see module docstring).
        """
        self._apply(*self._checked(u))

    def _apply(self, command: Any, reason: str) -> None:
        """Delay line, safe state and integration of a checked command (None: bad)."""
        if command is None:
            self.bad_commands += 1
            self.enter_safe_state(reason)
            command = self._zero
        self._pending.append(command)
        applied = self._pending.popleft()
        if self.safe_state:
            applied = self._zero
        self._integrate(ns_to_s(self.k * self.dt_ns), applied)
        self.k += 1

    def enter_safe_state(self, reason: str) -> None:
        """Latch the safe state (0 V on every amplifier); the first reason is kept.

        Parameters
        ----------
        reason : str
            Why, e.g. a bad command or a command timeout.
        """
        if not self.safe_state:
            self.safe_state = True
            self.fault = (f"sample {self.k} (t = {ns_to_s(self.t_ns):.6f} s): {reason}; "
                          f"safe state, 0 V on every amplifier")

    # -- hand-over to a compiled loop (hyst_experiments.compiled_loop) -------
    @property
    def command_range(self) -> tuple[float, float]:
        """The accepted range of every command entry, V (``[-voltage_limit, voltage_limit]``).

        A model with a narrower range (the hysteretic stage) gives its own;
        :meth:`_checked` refuses anything outside it.
        """
        return -float(self._voltage_limit), float(self._voltage_limit)

    def noise_block(self, k: int) -> tuple[np.ndarray, int]:
        """The draws of the noise block holding sample ``k`` and that block's first sample.

        Drawn as :meth:`measure` draws them (``k`` never decreases); row
        ``k - start`` is sample ``k``'s. Zeros when the noise is off.
        """
        if self.params.noise_enabled:
            self._draw_noise(k)
        return self._noise, k - k % NOISE_BLOCK

    def delay_line(self) -> np.ndarray:
        """The commands in the delay line, oldest first, shape ``(delay_samples, n_commands)`` (a copy)."""
        line = np.zeros((len(self._pending), len(self.command_channels)))
        for j, command in enumerate(self._pending):
            line[j] = command
        return line

    def set_delay_line(self, line: np.ndarray) -> None:
        """Replace the delay line by the rows of ``line``, oldest first (copied)."""
        self._pending = deque(np.array(row, dtype=float) for row in line)

    def reject_command(self, u: object) -> None:
        """Count the bad command ``u`` answering sample ``k`` and latch the safe state.

        For a loop that checked ``u`` itself: the fault is worded by the same
        check as :meth:`advance`'s (:meth:`_checked`).
        """
        self.bad_commands += 1
        self.enter_safe_state(self._checked(u)[1])

    def _checked(self, u: object) -> tuple[np.ndarray | None, str]:
        """The command as a new float array, or ``None`` and the reason it is bad."""
        names = self.command_channels
        try:
            command = np.array(u, dtype=float)
        except (TypeError, ValueError):
            return None, f"command {u!r} is not numeric"
        if command.shape != (len(names),):
            return None, (f"command has shape {command.shape}, expected ({len(names)},) "
                          f"for ({', '.join(names)})")
        limit = self._voltage_limit
        values = command.tolist()
        for v in values:  # a plain loop: no comprehension frame per sample
            if not -limit <= v <= limit:  # nan fails it
                break
        else:  # the usual case
            return command, ""
        for name, value in zip(names, values):
            if not math.isfinite(value):
                return None, f"command {name} = {value!r} is not finite"
            if abs(value) > limit:
                return None, (f"command {name} = {value!r} V is outside the voltage limit "
                              f"[-{limit:g}, {limit:g}] V")
        return command, ""

    def _noise_row(self, k: int) -> np.ndarray:
        """Standard normal draws of sample ``k`` (zeros when noise is off)."""
        if not self.params.noise_enabled:
            return self._noise[0]
        self._draw_noise(k)
        return self._noise[k % NOISE_BLOCK]

    def _draw_noise(self, k: int) -> None:
        """Draw the noise blocks up to the one of sample ``k`` (``k`` never decreases)."""
        block = k // NOISE_BLOCK
        while self._noise_block < block:
            self._noise = self._rng.standard_normal((NOISE_BLOCK, self._n_sensors))
            self._noise_block += 1


class PlantSimulator(SampledPlant):
    """The emulated reluctance-actuator bench (see :mod:`.plant`).

    Parameters
    ----------
    params : ReluctancePlantParams
        Plant parameters.

    Attributes
    ----------
    model : DiscretePlant
        The discretised plant.
    state : PlantState
        State at sample ``k``.
    """

    def __init__(self, params: ReluctancePlantParams) -> None:
        self.model = discretise(params)
        super().__init__(params, self.model.sensor_channels, self.model.command_channels,
                         self.model.truth_channels, params.amplifier.voltage_limit_v)
        self.state: PlantState = initial_state(self.model)

    def _output(self, w: np.ndarray) -> np.ndarray:
        return plant_output(self.state, w, self.model)

    def _truth(self) -> np.ndarray:
        return plant_truth(self.state, self.model)

    def _integrate(self, t: float, u: np.ndarray) -> None:
        plant_step(self.state, u, self.model)
