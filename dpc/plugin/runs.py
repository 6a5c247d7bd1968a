"""The built experiments (:class:`netsim.experiments.Run`): a carts run and a
replica run, with their log topics, attachments, metrics and figures."""
from __future__ import annotations

import json
from abc import abstractmethod
from pathlib import Path
from typing import Any

import numpy as np

from netsim import Phase, Plant, Simulation, record_states
from netsim.experiments import Run
from netsim.plants.monitor import StateHistory
from netsim.views.converter import ARENA_ATTACHMENT
from netsim.views.panels import PANELS_ATTACHMENT, Layout

from ..casestudy.carts import SpringGraph
from ..casestudy.epuck import STATE_PER_ROBOT, TH
from ..casestudy.params import CaseStudy
from ..mpc.agent import DPCAgent
from ..mpc.centralized import CentralizedMPC
from ..mpc.claims import ClaimsTube, NoTube
from ..mpc.design import Design
from ..mpc.paths import Waypoints
from ..mpc.report import kept_report
from .arena import arena
from .carts_loop import CartsLoop
from .collect import RunRecords
from .figures import thesis_figures
from .metrics import Series, run_metrics, waypoint_metrics
from .panels import layout
from .replica_loop import ReplicaLoop


class AgentsRun(Run):
    """What a carts run and a replica run share: the robots' log topics, the
    design report and the arena as attachments, metrics and figures from the
    per-robot ``state`` records (:meth:`_record_states` writes them).

    The metrics also need the true state at every plan's instant, which a
    controller takes from a measurement's sample time or its control instant
    (off the ``state`` grid when a sensor waits for its node's CPU, or with a
    coarser ``record_period_s``): a :class:`~netsim.plants.monitor.StateHistory`
    keeps it in memory at every sensor sample and every ``state`` record,
    without a trace record or an extra integration of the plant, so logs and
    the run itself are what they were without it.

    The true state is traced per robot (``/robot<i>/state``: x = [p_x, v_x,
    p_y, v_y] deviations in mm and mm/s, u = forces in mN), and the log's
    topics are named after what they carry: ``/robot<i>/meas`` (positions
    received, with sample, send and arrival times), ``/ctrl<i>/plan``,
    ``/ctrl<i>/qp``.
    """

    #: How figures' legends name an agent.
    body = "cart"

    def __init__(self, sim: Simulation, design: Design, case: CaseStudy,
                 agents: list[DPCAgent] | list[CentralizedMPC],
                 settling_band_mm: float | None = None, goals: Waypoints | None = None) -> None:
        self.sim, self.design, self.case = sim, design, case
        self.agents = agents
        self.settling_band_mm = settling_band_mm
        self.goals = goals
        self.robots = [f"robot{i + 1}" for i in range(len(design.agents))]
        # what the metrics and figures read, collected as it happens: the
        # trace keeps no record (trace_needs)
        self.records = RunRecords(self.robots)
        sim.trace.subscribe(self.records.on_record, RunRecords.KINDS)
        self._record_states()
        # the plant's state at each sample, each robot's truth from it when asked
        self.truth = StateHistory(self._plant(), derive=self._true_states_of)

    @abstractmethod
    def _record_states(self) -> None:
        """Trace each robot's ``state`` (called once, on construction)."""

    @abstractmethod
    def _plant(self) -> Plant:
        """The plant whose state the robots' states are."""

    def _true_states(self) -> list[np.ndarray]:
        """Each robot's true state now, as in its ``state`` records' ``x``."""
        return self._true_states_of(self._plant().state)

    @abstractmethod
    def _true_states_of(self, state: np.ndarray) -> list[np.ndarray]:
        """Each robot's true state, as in its ``state`` records' ``x``, in
        the plant's state ``state``."""

    @abstractmethod
    def applied_inputs(self) -> list[np.ndarray]:
        """Every input applied to each robot, (K_i, m), from the ``actuate`` records."""

    def claims(self) -> ClaimsTube:
        """What the controllers' design claims about the true state: the
        design's tubes for a team of DPC agents; none for the centralised
        baseline, which plans from the measured state (x̂ = x)."""
        return self.design if all(isinstance(a, DPCAgent) for a in self.agents) else NoTube()

    def _actuated(self, sources: list[str]) -> list[np.ndarray]:
        """The ``u`` of every ``actuate`` record of each source, (K, m) per source."""
        m = self.design.model.layout.n_inputs
        return [self.records.actuated_inputs(s, m) for s in sources]

    def trace_needs(self) -> dict[str, tuple[str, ...] | None]:
        """No record: what :meth:`metrics` and :meth:`figures` read is
        collected as it happens (:class:`~dpc.plugin.collect.RunRecords`),
        jobs and packets are counted, delays taken from the networks."""
        return {}

    def attachments(self) -> dict[str, bytes]:
        """The design report, and the arena and the panels of the view for
        ``netsim replay`` and ``--live``."""
        return {"design_report.txt": kept_report(self.design).encode(),
                ARENA_ATTACHMENT: json.dumps(self.arena()).encode(),
                PANELS_ATTACHMENT: self.panels().to_json().encode()}

    def panels(self) -> Layout:
        """See :func:`dpc.plugin.panels.layout`; the settling band is the
        metrics' (2 % of the largest initial deviation unless the file sets it)."""
        ref = float(np.max(np.abs(np.concatenate(self._true_states())))) or 1.0
        band_mm = 0.02 * ref if self.settling_band_mm is None else self.settling_band_mm
        return layout(self.design, self.robots, self.goals, band_mm)

    def arena(self) -> dict[str, Any]:
        """See :func:`dpc.plugin.arena.arena`."""
        return arena(self.design, self.case, self.robots, self.goals)

    def series(self) -> Series:
        """(t, x, u) of the whole plant, stacked from the robots' records."""
        cols = [self.records.states[name] for name in self.robots]
        # a run interrupted between two robots' records of one instant has
        # one record more for the first: keep the instants every robot has
        n = min(len(c[0]) for c in cols)
        t = np.array(cols[0][0][:n])
        model = self.design.model
        x = np.hstack([np.array(c[1], float).reshape(-1, w)[:n]
                       for c, w in zip(cols, model.state_sizes)])
        u = np.hstack([np.array(c[2], float).reshape(-1, w)[:n]
                       for c, w in zip(cols, model.input_sizes)])
        return t, x, u

    def metrics(self) -> dict[str, Any]:
        out = run_metrics(self.sim, self.series(), self.agents, self.design,
                          self.settling_band_mm, claims=self.claims(), truth=self.truth.at,
                          applied=self.applied_inputs(), plans=self.records.plans(),
                          fallbacks=self.records.fallback_flags())
        if self.goals is not None:
            out["waypoints"] = waypoint_metrics(self.series(), self.goals, len(self.design.agents))
        return out

    def figures(self, folder: Path) -> None:
        t, x, u = self.series()
        goal = None if self.goals is None else np.array(
            [[self.goals.position(float(ti), i) for i in range(len(self.design.agents))]
             for ti in t])
        thesis_figures(folder, t, x, u, self.design, self.equilibrium(), self.body, goal)

    def equilibrium(self) -> np.ndarray | None:
        """Absolute equilibrium [x, vx, y, vy] per agent (mm): figures draw
        deviations around it; None draws deviations from 0."""
        return None


class CartsRun(AgentsRun):
    """A built carts experiment (:class:`AgentsRun`), the plant's state traced
    every tau."""

    def __init__(self, sim: Simulation, loop: CartsLoop, design: Design, case: CaseStudy,
                 settling_band_mm: float | None = None,
                 goals: Waypoints | None = None) -> None:
        self.loop = loop
        super().__init__(sim, design, case, loop.agents, settling_band_mm, goals)

    def _record_states(self) -> None:
        model = self.design.model
        record_states(self.loop.plant, model.tau_s, parts={
            name: (range(model.state_slice(i).start, model.state_slice(i).stop),
                   range(model.input_slice(i).start, model.input_slice(i).stop))
            for i, name in enumerate(self.robots)})

    def _plant(self) -> Plant:
        return self.loop.plant

    def _true_states_of(self, state: np.ndarray) -> list[np.ndarray]:
        return [state[self.design.model.state_slice(i)] for i in range(len(self.robots))]

    def equilibrium(self) -> np.ndarray | None:
        """The carts' rest positions for more than two carts (the graph's
        shape, around which the 2-D figure draws them); None for the
        thesis's two, whose figures draw deviations from 0 as chapter 6 does."""
        if len(self.robots) <= 2:
            return None
        rest = SpringGraph.of(self.case).equilibrium()
        eq = np.zeros(4 * len(self.robots))
        eq[0::4], eq[2::4] = rest[:, 0], rest[:, 1]
        return eq

    def applied_inputs(self) -> list[np.ndarray]:
        """Per cart, from its own actuator, or from the centralised one's (all carts)."""
        model = self.design.model
        if isinstance(self.agents[0], CentralizedMPC):
            u = self.records.actuated_inputs("central/actuator", sum(model.input_sizes))
            return [u[:, model.input_slice(i)] for i in range(len(self.robots))]
        return self._actuated([f"agent{i + 1}/actuator" for i in range(len(self.robots))])

    def topic_aliases(self) -> dict[str, str]:
        """Log topics by meaning: sensors under the robot, controllers as ``ctrl<i>``."""
        out = {"central/controller": "ctrl", "central/sensor": "robots"}
        for i, robot in enumerate(self.robots):
            node = f"agent{i + 1}"
            out.update({f"{node}/controller": f"ctrl{i + 1}", f"{node}/sensor": robot,
                        f"{node}/telemetry": f"{robot}/telemetry",
                        f"{node}/actuator": f"{robot}/actuator"})
        return out


class ReplicaRun(AgentsRun):
    """A built replica experiment. ``/robot<i>/state`` holds P's deviation and
    true velocity (x = [p_x, v_x, p_y, v_y], mm and mm/s, the velocity from the
    wheel speeds, so with saturation), the commanded velocity (v_cmd), the
    force (u, mN) and the heading (theta_rad), every ``record_period_s``."""

    body = "robot"

    def __init__(self, sim: Simulation, loop: ReplicaLoop, design: Design, case: CaseStudy,
                 settling_band_mm: float | None = None, record_period_s: float = 0.1) -> None:
        self.loop = loop
        self.record_period_s = record_period_s
        super().__init__(sim, design, case, loop.agents, settling_band_mm)

    def _record_states(self) -> None:
        sim, robots = self.sim, self.loop.lab.robots
        eq = np.asarray(self.loop.lab.equilibrium, float)

        def sample(k: int) -> None:
            state = robots.state
            p = robots.p_positions(state) - eq
            v = robots.p_velocity(state)
            v_cmd = robots.commanded_velocity()
            theta = state.reshape(len(self.robots), STATE_PER_ROBOT)[:, TH]
            u = robots.u
            for i, name in enumerate(self.robots):
                sim.record("state", name, x=[p[i, 0], v[i, 0], p[i, 1], v[i, 1]],
                           u=u[2 * i:2 * i + 2].tolist(), v_cmd=v_cmd[i].tolist(),
                           theta_rad=float(theta[i]))

        sim.every(self.record_period_s, Phase.MONITOR, sample)

    def _plant(self) -> Plant:
        return self.loop.lab.robots

    def _true_states_of(self, state: np.ndarray) -> list[np.ndarray]:
        """As the ``state`` records' ``x``: P's deviation and true velocity."""
        robots = self.loop.lab.robots
        p = robots.p_positions(state) - np.asarray(self.loop.lab.equilibrium, float)
        v = robots.p_velocity(state)
        return [np.array([p[i, 0], v[i, 0], p[i, 1], v[i, 1]]) for i in range(len(self.robots))]

    def applied_inputs(self) -> list[np.ndarray]:
        return self._actuated([f"{robot}/actuator" for robot in self.robots])

    def topic_aliases(self) -> dict[str, str]:
        """The tags' samples and arrivals on ``/robot<i>/sample`` and
        ``/robot<i>/meas``, the controllers on ``/ctrl<i>/plan``, ``/ctrl<i>/qp``."""
        out = {f"{robot}/uwb": robot for robot in self.robots}
        out.update({f"ctrl{i + 1}/controller": f"ctrl{i + 1}" for i in range(len(self.robots))})
        return out

    def equilibrium(self) -> np.ndarray:
        eq = np.zeros(4 * len(self.robots))
        e = np.asarray(self.loop.lab.equilibrium, float)
        eq[0::4], eq[2::4] = e[:, 0], e[:, 1]
        return eq
