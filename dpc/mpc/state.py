"""Where a DPC agent's state comes from: the state sources.

An agent's i-DPC problem starts from a state x_i. Chapter 4 takes the newest
measurement as that state; chapter 5 predicts it at the control instant from
a delayed, noisy position and the known velocities (5.2). A
:class:`StateSource` turns what arrived on the agent's ports into that state;
the agent (:mod:`dpc.mpc.agent`) never reads a mailbox.
"""
from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from netsim import ConfigurationError, Fifo, Inputs, Measurement, Port, Register

from .model import AgentLayout

#: A FIFO of every sample since the previous job: the predictor needs each
#: velocity, and the newest position whatever arrived in between.
_SAMPLES = 64


def _newer(arrived: Measurement | None, kept: Measurement | None) -> Measurement | None:
    """What arrived this job, else what an earlier job kept."""
    return kept if arrived is None else arrived


class Signal(enum.Enum):
    """What the measurements on a port of a state source are."""

    #: The agent's whole state x_i (chapter 6's carts).
    STATE = "state"
    #: Its positions P^T x_i (5.3), absolute, possibly delayed and noisy.
    POSITION = "position"
    #: Its known velocities (5.1), sampled on a grid.
    VELOCITY = "velocity"


@dataclass(frozen=True)
class StateInput:
    """A port of a state source: the mailbox and what arrives in it."""

    port: Port
    signal: Signal


class StateSource(ABC):
    """The state a DPC agent's problem starts from, from what arrived.

    Contract:

    1. :meth:`inputs` names the ports it reads, each a :class:`StateInput`
       (a :class:`netsim.Port` and the :class:`Signal` it carries); the agent
       declares them among its own ports, so its control task creates them on
       the node before anything is posted. :attr:`measurement_port` is one of
       them: it releases an event-triggered agent, and no job computes before
       it has received something;
    2. :attr:`clocked` says which instant the state is for: False, the
       measurement's own sample time (the agent is released by each arrival,
       chapter 4's TrueTime model); True, the control instant k tau of a
       periodic agent, released at k tau + offset (chapter 5);
    3. :meth:`reset` forgets what earlier jobs left; the agent calls it from
       its own ``reset``, before a run;
    4. :meth:`state` gets the instant the state is wanted for (the control
       instant of a clocked source, the job's time otherwise) and the job's
       :class:`netsim.Inputs` (every item of a FIFO port since the previous
       job, oldest first; a register's newest), and returns the state (n,),
       as a deviation from the agent's equilibrium, or None while it cannot
       tell (no position yet, a velocity sample missing): the agent then
       sends nothing this job. It runs in zero simulated time and never reads
       a mailbox;
    5. with every state it returns, :attr:`sample_s` is the sample time of
       the newest position measurement in it (the known start's 0.0 for an
       estimate that has none yet), so that the age of what each step
       planned from is known whatever the source: ``at_s - sample_s``
       (the agent keeps it, ``AgentStats.ages_s``).
    """

    #: The port that releases an event-triggered agent (item 1).
    measurement_port: str = "meas"
    #: Whether the state is for the control instant of a periodic job (item 2).
    clocked: bool = False
    #: The age bound of the design: a measurement older than this at a
    #: control instant is not used (None: the source has none).
    max_age_s: float | None = None
    #: Jobs whose state could not use a measurement younger than
    #: :attr:`max_age_s` (a source with an age bound counts them).
    stale_steps: int = 0
    #: The sample time of the newest position measurement in the last state
    #: returned (item 5); None before the first.
    sample_s: float | None = None
    #: Whether the source begins from the known x(0), so that the agent
    #: computes before its first measurement (:attr:`netsim.Controller.knows_start`).
    knows_start: bool = False

    @abstractmethod
    def inputs(self) -> dict[str, StateInput]:
        """The ports read, by mailbox name (item 1)."""

    def ports(self) -> dict[str, Port]:
        """The ports of :meth:`inputs`, for the agent's own :meth:`ports`."""
        return {name: spec.port for name, spec in self.inputs().items()}

    def reset(self) -> None:
        """Forget what earlier jobs left (item 3)."""

    @abstractmethod
    def state(self, at_s: float, inputs: Inputs) -> np.ndarray | None:
        """The state at ``at_s``, or None while it cannot tell (item 4)."""


class MeasuredState(StateSource):
    """The state is the measurement as received (chapter 4's DPC, which
    ignores any delay): the whole state arrives on ``port``, a register that
    rejects stale packets."""

    def __init__(self, port: str = "meas") -> None:
        self.measurement_port = port

    def inputs(self) -> dict[str, StateInput]:
        return {self.measurement_port: StateInput(Port(Register, drop_stale=True),
                                                  Signal.STATE)}

    def state(self, at_s: float, inputs: Inputs) -> np.ndarray | None:
        measurement = inputs.measurement()
        if measurement is None:
            return None
        self.sample_s = measurement.sample_time_s
        return np.asarray(measurement.value, float)


class _PositionsAndVelocities(StateSource):
    """Base of the sources that read absolute positions (FIFO
    ``position_port``, stale packets rejected) and known velocities (FIFO
    ``velocity_port``), at the control instant of a periodic agent."""

    clocked = True

    def __init__(self, layout: AgentLayout, origin: Any, position_port: str = "meas",
                 velocity_port: str = "vel") -> None:
        self.layout = layout
        self.origin = np.asarray(origin, float)
        self.measurement_port = position_port
        self.velocity_port = velocity_port
        self.reset()

    def inputs(self) -> dict[str, StateInput]:
        return {self.measurement_port: StateInput(Port(Fifo, _SAMPLES, drop_stale=True),
                                                  Signal.POSITION),
                self.velocity_port: StateInput(Port(Fifo, _SAMPLES), Signal.VELOCITY)}

    def _deviation(self, position: Measurement) -> np.ndarray:
        """The measured positions minus the equilibrium (measurements are absolute)."""
        return np.asarray(position.value, float)[:len(self.layout.positions)] - self.origin


class NewestState(_PositionsAndVelocities):
    """Chapter 4's DPC with positions and velocities on separate ports (the
    replica): the newest of each, as if they were the state now (no delay
    compensation)."""

    def reset(self) -> None:
        self._pos: Measurement | None = None
        self._vel: Measurement | None = None

    def state(self, at_s: float, inputs: Inputs) -> np.ndarray | None:
        self._pos = _newer(inputs.newest(self.measurement_port), self._pos)
        self._vel = _newer(inputs.newest(self.velocity_port), self._vel)
        if self._pos is None or self._vel is None:
            return None
        self.sample_s = self._pos.sample_time_s
        return self.layout.assemble(self._deviation(self._pos),
                                    np.asarray(self._vel.value, float))


class DelayCompensation(_PositionsAndVelocities):
    """The one-step predictor (5.2), generalised to any measurement age.

    Positions come from the newest position measurement (sampled at t_s, with
    noise v); velocities are known (5.1: they are the software's own virtual
    state), posted on a grid of ``velocity_period_s`` by a telemetry task.
    The predicted position at the control instant t_c is p(t_s) plus the
    integral of the known velocity from t_s to t_c: Euler as (5.2)
    (``rule="euler"``) or the trapezoid rule (``"trapezoid"``, default),
    which is exact for the replica's piecewise-linear velocities to second
    order.

    Parameters
    ----------
    layout : AgentLayout
        Where positions and velocities sit in the agent's state.
    origin : (p,) array
        Equilibrium position of the agent (measurements are absolute).
    velocity_period_s : float
        The velocity samples' grid.
    rule : {"trapezoid", "euler"}
    """

    #: Velocity samples kept behind the newest (older positions are not used).
    _KEPT = 200

    def __init__(self, layout: AgentLayout, origin: Any, velocity_period_s: float,
                 rule: str = "trapezoid", position_port: str = "meas",
                 velocity_port: str = "vel") -> None:
        if rule not in ("euler", "trapezoid"):
            raise ConfigurationError(f"rule must be 'euler' or 'trapezoid', got {rule!r}")
        if velocity_period_s <= 0:
            raise ConfigurationError(f"velocity_period_s must be positive, "
                                     f"got {velocity_period_s}")
        self.rule = rule
        self._vel_period = velocity_period_s
        super().__init__(layout, origin, position_port, velocity_port)

    def reset(self) -> None:
        # the velocity samples by grid index, as floats: _displacement sums a few
        # floats a step (numpy's per-call cost on 2-vectors was most of it)
        self._vel: dict[int, list[float]] = {}
        self._vel_low = 0   # no key of _vel is below it
        self._last_pos: Measurement | None = None

    def state(self, at_s: float, inputs: Inputs) -> np.ndarray | None:
        for m in inputs[self.velocity_port]:
            self._store_velocity(m)
        self._last_pos = _newer(inputs.newest(self.measurement_port), self._last_pos)
        meas = self._last_pos
        if meas is None:
            return None
        v_now = self._velocity_at(at_s)
        p = self._predicted(meas, at_s)
        if v_now is None or p is None:
            return None
        self.sample_s = meas.sample_time_s
        return self.layout.assemble(p - self.origin, v_now)

    def _velocity_at(self, t_s: float) -> np.ndarray | None:
        v = self._vel.get(int(round(t_s / self._vel_period)))
        return None if v is None else np.array(v)

    def _displacement(self, t0_s: float, t1_s: float) -> np.ndarray | None:
        """The integral of the known velocity from t0 to t1 (both on the
        velocity grid), by the rule; None if a sample is missing."""
        h = self._vel_period
        vel, euler = self._vel, self.rule == "euler"
        out = [0.0] * len(self.layout.positions)
        axes = range(len(out))
        # (per axis, the sums of numpy's out += h * (va or 0.5 * (va + vb)): the same floats)
        for i in range(int(round(t0_s / h)), int(round(t1_s / h))):
            va, vb = vel.get(i), vel.get(i + 1)
            if va is None or vb is None:
                return None
            for c in axes:
                out[c] += h * (va[c] if euler else 0.5 * (va[c] + vb[c]))
        return np.array(out)

    def _predicted(self, meas: Measurement, at_s: float) -> np.ndarray | None:
        """The absolute position ``meas`` predicts at ``at_s``."""
        d = self._displacement(meas.sample_time_s, at_s)
        return None if d is None else np.asarray(meas.value, float)[:len(d)] + d

    def _store_velocity(self, m: Measurement) -> None:
        idx = int(round(m.sample_time_s / self._vel_period))
        self._vel[idx] = np.asarray(m.value, float).tolist()
        self._vel_low = min(self._vel_low, idx)
        cut = idx - self._KEPT
        if cut > self._vel_low:   # (else no key is below cut: nothing to drop)
            # the keys below cut lie in [_vel_low, cut): dropped by index, not by a
            # scan of the 200 kept (once a sample, that scan was most of a step's state)
            vel = self._vel
            for old in range(self._vel_low, cut):
                vel.pop(old, None)
            self._vel_low = cut


class ObserverState(DelayCompensation):
    """A fixed-gain observer of the positions, for output-feedback tube DPC
    (:mod:`dpc.mpc.tube_design`): the estimate is carried from one control
    instant to the next with the known velocities, and corrected towards the
    newest measurement predicted to now,

        phat(k) = phat_pred(k) + L (y_pred(k) - phat_pred(k)),
        phat_pred(k) = phat(k-1) + integral of the known velocity,

    so that the position-estimation error follows e+ = (1 - L)(e + w) +
    L (r - v) + o (:mod:`dpc.mpc.error_tube`). L = 1 is the predictor (5.2).
    A measurement older than ``max_age_s`` at the control instant is not used
    (the error set covers the w of ``ceil(max_age_s / tau)`` steps): the
    estimate then runs on the known velocities alone, and the step is counted
    in :attr:`stale_steps` unless the known start is itself that young (it
    counts as a measurement sampled at 0.0, without noise). The first
    estimate is the known start x(0) (``start``, the state Algorithm 4.1's
    references and xhat(0) start from, so that estimate, nominal and
    references agree at k = 0 and every agent acts from its first control
    instant on), or without it the first usable measurement predicted to now.

    Parameters
    ----------
    layout, origin, velocity_period_s, rule :
        As :class:`DelayCompensation`.
    gain : float
        L, in (0, 1].
    max_age_s : float
        The age bound of the design.
    start : (n,) array, optional
        The agent's known x(0), a deviation from ``origin``, at t = 0.
    """

    def __init__(self, layout: AgentLayout, origin: Any, velocity_period_s: float, gain: float,
                 max_age_s: float, rule: str = "trapezoid", position_port: str = "meas",
                 velocity_port: str = "vel", start: Any = None) -> None:
        if not 0 < gain <= 1:
            raise ConfigurationError(f"the observer gain must be in (0, 1], got {gain}")
        if max_age_s <= 0:
            raise ConfigurationError(f"max_age_s must be positive, got {max_age_s}")
        self.gain = float(gain)
        self.max_age_s = float(max_age_s)
        self.start = None if start is None else np.asarray(start, float).reshape(layout.n_states)
        self.knows_start = self.start is not None
        super().__init__(layout, origin, velocity_period_s, rule, position_port, velocity_port)

    def check_delay(self, least_delay_s: float, network: str) -> None:
        """Refuse a position network none of whose measurements could be
        used: a measurement is at least its delay old when it arrives, so
        with every delay at or above the age bound every control step would
        have no state."""
        problem = too_old_problem(self.max_age_s, least_delay_s, network)
        if problem is not None:
            raise ConfigurationError(f"setup.tube.age_s: {problem}")

    def reset(self) -> None:
        super().reset()
        self._estimate: np.ndarray | None = None
        self._estimate_s = 0.0
        # the sample time of the newest measurement in the estimate (the known
        # start counts as one at 0.0: what an estimate from it alone is that old)
        self._newest_used_s = 0.0
        self.sample_s = None
        if self.start is not None:
            # x(0) known: the estimate starts there, with the velocity sample at t = 0
            pos, vel = list(self.layout.positions), list(self.layout.velocities)
            self._estimate = self.start[pos] + self.origin
            self._vel[0] = self.start[vel].tolist()
        #: Control instants without a measurement young enough to use.
        self.stale_steps = 0

    def state(self, at_s: float, inputs: Inputs) -> np.ndarray | None:
        for m in inputs[self.velocity_port]:
            self._store_velocity(m)
        self._last_pos = _newer(inputs.newest(self.measurement_port), self._last_pos)
        meas = self._last_pos
        usable = meas is not None and at_s - meas.sample_time_s <= self.max_age_s + 1e-9
        v_now = self._velocity_at(at_s)
        if v_now is None:
            return None
        if self._estimate is None:
            if not usable:
                return None
            first = self._predicted(meas, at_s)
            if first is None:
                return None
            self._estimate, self._estimate_s = first, at_s
            self.sample_s = self._newest_used_s = meas.sample_time_s
            return self.layout.assemble(first - self.origin, v_now)
        moved = self._displacement(self._estimate_s, at_s)
        if moved is None:
            return None
        estimate = self._estimate + moved
        if usable:
            y = self._predicted(meas, at_s)
            if y is None:
                return None
            estimate = estimate + self.gain * (y - estimate)
            self._newest_used_s = meas.sample_time_s
        elif at_s - self._newest_used_s > self.max_age_s + 1e-9:
            # (no measurement young enough, nor the known start: it counts as
            # one sampled at 0.0, so the steps before the first arrives are not stale)
            self.stale_steps += 1
        self._estimate, self._estimate_s = estimate, at_s
        self.sample_s = self._newest_used_s
        return self.layout.assemble(estimate - self.origin, v_now)


def too_old_problem(max_age_s: float, least_delay_s: float, network: str) -> str | None:
    """Why no measurement over ``network`` would be young enough for an
    observer whose age bound is ``max_age_s`` (:meth:`ObserverState.check_delay`),
    or None if some could be."""
    if least_delay_s < max_age_s:
        return None
    return (f"{max_age_s:g} s is not above the least delay of network {network!r} "
            f"({least_delay_s:g} s): no position measurement would ever be young enough "
            "to use, and every control step would be skipped")
