"""Network models between node ports, chosen by name.

Point-to-point networks give every packet an independent delay from a
:class:`DelayModel` (so random delays can reorder packets). Shared-medium
networks (``tdma``, ``can``) serialise frames on one medium: a frame takes
``bits / rate`` seconds, during which the medium is busy. Any network can drop
packets through a :class:`LossModel`.

Registry names: ``ideal``, ``constant``, ``gaussian``, ``empirical``, ``tdma``,
``can``; loss models ``bernoulli`` and ``gilbert_elliott``.
"""
from __future__ import annotations

import csv
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from .kernel import Phase, Simulation
from .packets import Packet
from .registry import Registry

if TYPE_CHECKING:
    from .node import Node

network_registry: Registry["Network"] = Registry("network")
loss_registry: Registry["LossModel"] = Registry("loss model")

#: The thesis's UWB measurement delay (Section 3.1.1).
THESIS_DELAY_MEAN_S = 0.2062
THESIS_DELAY_STD_S = 0.0414


# -- delay models -------------------------------------------------------------
class DelayModel(ABC):
    """Contract: ``sample(rng)`` returns one delay in seconds (>= 0)."""

    @abstractmethod
    def sample(self, rng: np.random.Generator) -> float:
        """One packet's delay."""


@dataclass(frozen=True)
class ConstantDelay(DelayModel):
    """The same delay for every packet."""

    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if self.delay_s < 0:
            raise ValueError(f"delay must be >= 0, got {self.delay_s} s")

    def sample(self, rng: np.random.Generator) -> float:
        return self.delay_s


@dataclass(frozen=True)
class GaussianDelay(DelayModel):
    """Gaussian delay truncated below at ``min_s`` (by redrawing).

    Defaults are the thesis's UWB delay, 206.2 ms mean and 41.4 ms std (3.1.1).
    """

    mean_s: float = THESIS_DELAY_MEAN_S
    std_s: float = THESIS_DELAY_STD_S
    min_s: float = 0.0

    def __post_init__(self) -> None:
        if self.std_s < 0 or self.min_s < 0:
            raise ValueError("std_s and min_s must be >= 0")
        if self.std_s == 0 and self.mean_s < self.min_s:
            raise ValueError("a zero-std delay below min_s can never be drawn")

    def sample(self, rng: np.random.Generator) -> float:
        while True:
            d = self.mean_s + self.std_s * rng.standard_normal()
            if d >= self.min_s:
                return d


@dataclass(frozen=True)
class EmpiricalDelay(DelayModel):
    """Delays resampled (with replacement) from measured values."""

    values_s: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.values_s) == 0:
            raise ValueError("an empirical delay needs at least one value")
        if min(self.values_s) < 0:
            raise ValueError("measured delays must be >= 0")
        object.__setattr__(self, "_array", np.asarray(self.values_s, dtype=float))

    def sample(self, rng: np.random.Generator) -> float:
        arr = self._array  # type: ignore[attr-defined]
        return float(arr[rng.integers(len(arr))])

    @classmethod
    def from_csv(cls, path: str | Path, column: str, scale_s: float = 1.0) -> "EmpiricalDelay":
        """Read ``column`` of a CSV file (lines starting with ``#`` are
        comments), times ``scale_s`` seconds per unit."""
        return cls(tuple(v * scale_s for v in read_csv_column(path, column)))


def read_csv_column(path: str | Path, column: str) -> list[float]:
    """The numbers of one column of a CSV file with ``#`` comment lines."""
    path = Path(path)
    with path.open(newline="") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(lines)
    if reader.fieldnames is None or column not in reader.fieldnames:
        raise KeyError(f"{path}: no column {column!r}; columns: {reader.fieldnames}")
    values = []
    for lineno, row in enumerate(reader, start=2):
        try:
            values.append(float(row[column]))
        except (TypeError, ValueError):
            raise ValueError(f"{path}: data row {lineno}: column {column!r} is "
                             f"not a number: {row[column]!r}") from None
    return values


# -- loss models --------------------------------------------------------------
class LossModel(ABC):
    """Contract: ``lost(rng, link)`` decides one packet's fate on a link.

    ``link`` is ``(src, dst)``; models with memory keep a state per link.
    """

    @abstractmethod
    def lost(self, rng: np.random.Generator, link: tuple[str, str]) -> bool:
        """True if the packet is lost."""


@loss_registry.register("bernoulli")
@dataclass
class BernoulliLoss(LossModel):
    """Each packet lost independently with probability ``p``."""

    p: float

    def __post_init__(self) -> None:
        if not 0 <= self.p <= 1:
            raise ValueError(f"loss probability must be in [0, 1], got {self.p}")

    def lost(self, rng: np.random.Generator, link: tuple[str, str]) -> bool:
        return bool(rng.random() < self.p)


@loss_registry.register("gilbert_elliott")
@dataclass
class GilbertElliottLoss(LossModel):
    """Two-state Markov loss (Gilbert-Elliott), one chain per link.

    Before each packet the chain moves good->bad with ``p_good_bad`` and
    bad->good with ``p_bad_good``; the packet is then lost with ``loss_good``
    or ``loss_bad``. The stationary loss rate is
    ``(p_bad_good * loss_good + p_good_bad * loss_bad) / (p_good_bad + p_bad_good)``.
    """

    p_good_bad: float
    p_bad_good: float
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        for name in ("p_good_bad", "p_bad_good", "loss_good", "loss_bad"):
            v = getattr(self, name)
            if not 0 <= v <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {v}")
        self._bad: dict[tuple[str, str], bool] = {}

    @property
    def stationary_loss(self) -> float:
        """Long-run fraction of packets lost."""
        total = self.p_good_bad + self.p_bad_good
        if total == 0:
            return self.loss_good
        return (self.p_bad_good * self.loss_good + self.p_good_bad * self.loss_bad) / total

    def lost(self, rng: np.random.Generator, link: tuple[str, str]) -> bool:
        bad = self._bad.get(link, False)
        bad = (rng.random() >= self.p_bad_good) if bad else (rng.random() < self.p_good_bad)
        self._bad[link] = bad
        return bool(rng.random() < (self.loss_bad if bad else self.loss_good))


def as_loss_model(value: LossModel | Mapping[str, Any] | None) -> LossModel | None:
    """A loss model from an instance, ``{"model": name, **params}`` or None."""
    if value is None or isinstance(value, LossModel):
        return value
    params = dict(value)
    try:
        name = params.pop("model")
    except KeyError:
        raise ValueError(f"loss model needs a 'model' key ({loss_registry.names()})") from None
    return loss_registry.create(name, **params)


# -- networks -----------------------------------------------------------------
@dataclass
class NetworkStats:
    """Counters of a network."""

    sent: int = 0
    delivered: int = 0
    dropped: int = 0


class Network(ABC):
    """Base of all networks: sending, loss, delivery into mailboxes, tracing.

    Subclasses implement :meth:`_transmit`, which must eventually call
    :meth:`_deliver` or :meth:`_drop` for the packet.

    Parameters
    ----------
    sim : Simulation
    name : str
        Unique name; also the key of its random streams (``net/<name>/...``).
    loss : LossModel or dict, optional
        Packet loss, combined with the network's own timing.
    """

    def __init__(self, sim: Simulation, name: str,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        self.sim = sim
        self.name = name
        self.loss = as_loss_model(loss)
        self.stats = NetworkStats()
        self.delays_s: list[float] = []
        self._seq = 0
        self._source = f"net/{name}"
        self._loss_rng = sim.rng(f"net/{name}/loss")
        sim.add(self._source, self)

    def _node(self, node: "Node | str") -> "Node":
        if isinstance(node, str):
            try:
                return self.sim.components[node]
            except KeyError:
                raise KeyError(f"network {self.name!r}: no node named {node!r}") from None
        return node

    def send(self, src: "Node", dst: "Node | str", port: str, payload: Any,
             size_bits: int = 0, priority: int = 0) -> Packet:
        """Send ``payload`` from ``src`` to mailbox ``port`` of ``dst``."""
        dst_name = dst if isinstance(dst, str) else dst.name
        if dst_name not in self.sim.components:
            self._node(dst_name)  # raises the clear error
        self._seq += 1
        sim = self.sim
        packet = Packet(self._seq, self.name, src.name, dst_name, port, payload,
                        size_bits, priority, sim.env._now)
        self.stats.sent += 1
        if sim.trace.enabled:
            sim.record("sent", self._source, seq=packet.seq, src=packet.src, dst=dst_name,
                       port=port, size_bits=size_bits, priority=priority)
        self._transmit(packet)
        return packet

    def _is_lost(self, packet: Packet) -> bool:
        return self.loss is not None and self.loss.lost(self._loss_rng, (packet.src, packet.dst))

    @abstractmethod
    def _transmit(self, packet: Packet) -> None:
        """Carry ``packet``: schedule its delivery or drop it."""

    def _deliver(self, packet: Packet) -> None:
        """Hand ``packet`` to its destination mailbox (now)."""
        sim = self.sim
        now = sim.env._now
        packet.arrival_s = now
        delay = now - packet.send_time_s
        self.stats.delivered += 1
        self.delays_s.append(delay)
        if sim.trace.enabled:
            sim.record("delivered", self._source, seq=packet.seq, src=packet.src,
                       dst=packet.dst, sent_s=packet.send_time_s, delay_s=delay)
        sim.components[packet.dst].mailbox(packet.port).post(packet)

    def _drop(self, packet: Packet, reason: str) -> None:
        self.stats.dropped += 1
        self.sim.record("dropped", self._source, seq=packet.seq, src=packet.src,
                        dst=packet.dst, sent_s=packet.send_time_s, reason=reason)


class DelayNetwork(Network):
    """Point-to-point network: each packet gets an independent delay."""

    def __init__(self, sim: Simulation, name: str, delay: DelayModel,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        super().__init__(sim, name, loss)
        self.delay = delay
        self._delay_rng = sim.rng(f"net/{name}/delay")

    def _transmit(self, packet: Packet) -> None:
        if self._is_lost(packet):
            self._drop(packet, "loss")
            return
        self.sim.call_in(self.delay.sample(self._delay_rng), Phase.DELIVER,
                         self._deliver, packet)


@network_registry.register("ideal")
class IdealNetwork(DelayNetwork):
    """Zero delay (delivery still goes through the event queue, at the same
    instant, in the ``DELIVER`` phase)."""

    def __init__(self, sim: Simulation, name: str,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        super().__init__(sim, name, ConstantDelay(0.0), loss)


@network_registry.register("constant")
class ConstantDelayNetwork(DelayNetwork):
    """A constant delay ``delay_s``."""

    def __init__(self, sim: Simulation, name: str, delay_s: float,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        super().__init__(sim, name, ConstantDelay(delay_s), loss)


@network_registry.register("gaussian")
class GaussianDelayNetwork(DelayNetwork):
    """Gaussian delay, truncated below at ``min_s`` (thesis defaults)."""

    def __init__(self, sim: Simulation, name: str, mean_s: float = THESIS_DELAY_MEAN_S,
                 std_s: float = THESIS_DELAY_STD_S, min_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        super().__init__(sim, name, GaussianDelay(mean_s, std_s, min_s), loss)


@network_registry.register("empirical")
class EmpiricalDelayNetwork(DelayNetwork):
    """Delays resampled from measured values, given inline or as a CSV column.

    Parameters
    ----------
    values_s : sequence of float, optional
        The measured delays in seconds.
    file, column, scale_s :
        Or: read ``column`` of CSV ``file``, times ``scale_s`` seconds per unit.
    """

    def __init__(self, sim: Simulation, name: str, values_s: Sequence[float] | None = None,
                 file: str | Path | None = None, column: str | None = None,
                 scale_s: float = 1.0,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        if (values_s is None) == (file is None):
            raise ValueError("give either values_s or file (with column)")
        if file is not None:
            if column is None:
                raise ValueError("an empirical delay file needs a column")
            delay = EmpiricalDelay.from_csv(file, column, scale_s)
        else:
            delay = EmpiricalDelay(tuple(float(v) for v in values_s))  # type: ignore[union-attr]
        super().__init__(sim, name, delay, loss)


class SharedMedium(Network):
    """A medium that carries one frame at a time at ``rate_bps``.

    A frame of a packet of ``size_bits`` occupies the medium for
    ``max(min_frame_bits, size_bits + overhead_bits) / rate_bps`` seconds and
    is delivered ``propagation_s`` after its last bit. Lost frames still use
    the medium.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float,
                 overhead_bits: int = 0, min_frame_bits: int = 0,
                 propagation_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        if not rate_bps > 0:
            raise ValueError(f"network {name!r}: rate must be positive, got {rate_bps}")
        super().__init__(sim, name, loss)
        self.rate_bps = float(rate_bps)
        self.overhead_bits = overhead_bits
        self.min_frame_bits = min_frame_bits
        self.propagation_s = propagation_s

    def frame_time_s(self, packet: Packet) -> float:
        """Time the packet's frame occupies the medium."""
        bits = max(self.min_frame_bits, packet.size_bits + self.overhead_bits)
        return bits / self.rate_bps

    def _start_frame(self, packet: Packet, duration_s: float) -> None:
        self.sim.record("tx_start", self._source, seq=packet.seq, src=packet.src,
                        duration_s=duration_s)
        self.sim.call_in(duration_s, Phase.DELIVER, self._end_frame, packet)

    def _end_frame(self, packet: Packet) -> None:
        self.sim.record("tx_end", self._source, seq=packet.seq, src=packet.src)
        if self._is_lost(packet):
            self._drop(packet, "loss")
        elif self.propagation_s > 0:
            self.sim.call_in(self.propagation_s, Phase.DELIVER, self._deliver, packet)
        else:
            self._deliver(packet)
        self._medium_free()

    def _medium_free(self) -> None:
        """Hook: the medium has become free."""


@network_registry.register("can")
class CANBus(SharedMedium):
    """CAN (CSMA/AMP): when the bus is free, the pending frame with the
    smallest priority number wins arbitration; transmission is not preempted.

    Arbitration runs in the ``MEDIUM`` phase, so all frames queued at one
    instant compete. ``overhead_bits`` defaults to 47 (a standard 11-bit-ID
    data frame without stuffing); ``min_frame_bits`` to 47.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float = 1e6,
                 overhead_bits: int = 47, min_frame_bits: int = 47,
                 propagation_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        super().__init__(sim, name, rate_bps, overhead_bits, min_frame_bits,
                         propagation_s, loss)
        self._queue: list[Packet] = []
        self._busy = False
        self._arbitration_pending = False

    def _transmit(self, packet: Packet) -> None:
        self._queue.append(packet)
        self._request_arbitration()

    def _request_arbitration(self) -> None:
        if not self._busy and not self._arbitration_pending and self._queue:
            self._arbitration_pending = True
            self.sim.call_in(0.0, Phase.MEDIUM, self._arbitrate)

    def _arbitrate(self) -> None:
        self._arbitration_pending = False
        if self._busy or not self._queue:
            return
        winner = min(self._queue, key=lambda p: (p.priority, p.seq))
        self._queue.remove(winner)
        self._busy = True
        self._start_frame(winner, self.frame_time_s(winner))

    def _medium_free(self) -> None:
        self._busy = False
        self._request_arbitration()


@network_registry.register("tdma")
class TDMABus(SharedMedium):
    """TDMA: a cyclic schedule of slots of ``slot_s`` seconds, each owned by
    one node; a node's frames leave, first in first out, only inside its own
    slots, and only if they end within the slot.

    Parameters
    ----------
    schedule : sequence of str
        Node name owning each slot of the cycle (a node may own several).
    slot_s : float
        Slot length; the cycle is ``len(schedule) * slot_s``, starting at 0.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float, slot_s: float,
                 schedule: Sequence[str], overhead_bits: int = 0,
                 min_frame_bits: int = 0, propagation_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        if not slot_s > 0:
            raise ValueError(f"network {name!r}: slot_s must be positive")
        if not schedule:
            raise ValueError(f"network {name!r}: empty TDMA schedule")
        super().__init__(sim, name, rate_bps, overhead_bits, min_frame_bits,
                         propagation_s, loss)
        self.slot_s = float(slot_s)
        self.schedule = tuple(schedule)
        self.cycle_s = len(self.schedule) * self.slot_s
        self._free_at: dict[str, float] = {}

    def slots_of(self, node: str) -> list[int]:
        """Indices of the slots ``node`` owns."""
        return [i for i, owner in enumerate(self.schedule) if owner == node]

    def next_start(self, node: str, earliest_s: float, duration_s: float) -> float:
        """Earliest time >= ``earliest_s`` at which a frame of ``duration_s``
        from ``node`` fits entirely inside one of its slots."""
        slots = self.slots_of(node)
        if not slots:
            raise ValueError(f"network {self.name!r}: node {node!r} owns no TDMA slot "
                             f"(schedule {list(self.schedule)})")
        if duration_s > self.slot_s * (1 + 1e-12):
            raise ValueError(f"network {self.name!r}: a {duration_s * 1e3:.3f} ms frame "
                             f"does not fit a {self.slot_s * 1e3:.3f} ms slot")
        cycle = math.floor(earliest_s / self.cycle_s)
        while True:
            for i in slots:
                start = cycle * self.cycle_s + i * self.slot_s
                end = start + self.slot_s
                t = max(start, earliest_s)
                if t + duration_s <= end + 1e-12:
                    return t
            cycle += 1

    def _transmit(self, packet: Packet) -> None:
        duration = self.frame_time_s(packet)
        earliest = max(self.sim.env._now, self._free_at.get(packet.src, 0.0))
        start = self.next_start(packet.src, earliest, duration)
        self._free_at[packet.src] = start + duration
        self.sim.call_at(start, Phase.MEDIUM, self._start_frame, packet, duration)


def make_network(sim: Simulation, name: str, model: str, **params: Any) -> Network:
    """Build the network registered as ``model`` (e.g. ``"gaussian"``)."""
    return network_registry.get(model)(sim, name, **params)
