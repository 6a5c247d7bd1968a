"""Reference trajectories of DPC: Algorithm 4.1 (initial trajectories and the
horizon N) and the per-agent bookkeeping of the trajectories received from
neighbours (4.4)."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from netsim.core import cache

from .design import AgentDesign, Design, DesignError, start_outside_bounds
from .qp import AgentQP, QPSolution


@dataclass
class InitialReferences:
    """Result of Algorithm 4.1: the horizon and each agent's x~(0..N-1), u~(0..N-1)."""

    horizon: int
    x_ref: list[np.ndarray]  # per agent (N, 4)
    u_ref: list[np.ndarray]  # per agent (N, 2)


def coupling_inputs(design: Design, i: int, x_refs: dict[int, np.ndarray]) -> np.ndarray:
    """c(h) = sum_j A_ij x~_j(h), rows h, for agent i."""
    a = design.agents[i]
    out = None
    for j, Aij in a.A_ij.items():
        term = x_refs[j] @ Aij.T
        out = term if out is None else out + term
    if out is None:
        return np.zeros_like(next(iter(x_refs.values())))
    return out


def initial_references(design: Design, x0: np.ndarray) -> InitialReferences:
    """:func:`algorithm_4_1`, computed once per design and x(0) (the runs of a
    sweep from the same start share it); each call gets its own copy."""
    memo = design.__dict__.setdefault("_initial_references", {})
    x0 = np.asarray(x0, float)
    key = x0.tobytes()
    if key not in memo:
        disk_key = None
        if "_cache_key" in design.__dict__:   # a cached design: its references go on disk too
            disk_key = cache.key("algorithm_4_1", design.__dict__["_cache_key"], key,
                                 code=(str(Path(__file__).parent),))
            found = cache.load(disk_key)
            if isinstance(found, InitialReferences):
                memo[key] = found
        if key not in memo:
            with cache.computing():     # (the same bits whatever the caller's BLAS threads)
                memo[key] = algorithm_4_1(design, x0)
            if disk_key is not None:
                cache.store(disk_key, memo[key])
    return copy.deepcopy(memo[key])


def algorithm_4_1(
    design: Design, x0: np.ndarray, horizon_max: int | None = None
) -> InitialReferences:
    """Algorithm 4.1: start with N = 1, x~(0) = x(0), u~(0) = K x(0); while some
    x~_i(N-1) is outside its terminal set, solve every i-DPC problem of horizon
    N without terminal constraint (bounding h = N by Xhat), append x~_i(N) =
    xhat_i(N|0) and u~_i(N) = K_i xhat_i(N|0), exchange, N += 1.

    Raises :class:`DesignError` if an i-DPC problem is infeasible or N grows
    beyond ``horizon_max``.
    """
    design.require_feasible()
    if (why := start_outside_bounds(design, x0)) is not None:
        raise DesignError(f"Algorithm 4.1: {why}")
    horizon_max = horizon_max or design.settings.horizon_max
    M = len(design.agents)
    xs = [np.asarray(x0, float)[design.model.state_slice(i)] for i in range(M)]
    x_ref = [x[None, :].copy() for x in xs]
    u_ref = [(a.K @ x)[None, :] for a, x in zip(design.agents, xs)]
    # Step 1 asks for "a feasible value" of u~(0): K x(0) may not be (it can
    # ask for more than Uhat or push the velocity out of Xhat), so the first
    # solve leaves u(0) free and u~(0) takes its value.
    def plan(a: AgentDesign, N: int, free_first_input: bool = False) -> QPSolution:
        qp = AgentQP(a, N, terminal=False, free_first_input=free_first_input,
                     backend=design.settings.qp_backend)
        c = coupling_inputs(design, a.index, {j: x_ref[j] for j in a.A_ij})
        sol = qp.solve(xs[a.index], x_ref[a.index], u_ref[a.index], c)
        if not sol.ok:
            layout = design.model.layout
            moved = qp.least_relaxation(xs[a.index], x_ref[a.index], u_ref[a.index], c,
                                        layout.state_labels, layout.input_labels)
            why = "; ".join(f"{r.name} by {r.amount:.3g}" for r in moved[:3]
                            if not math.isnan(r.amount))
            unknown = [r.name for r in moved if math.isnan(r.amount)]
            raise DesignError(f"Algorithm 4.1: agent {a.index + 1}'s i-DPC problem is "
                              f"{sol.status} at N = {N}: x(0) is outside the feasible region"
                              + (f" (the least relaxation that makes it feasible moves "
                                 f"{why})" if why else "")
                              + "".join(f"; {u}" for u in unknown))
        return sol

    for a in design.agents:
        u_ref[a.index] = plan(a, 1, free_first_input=True).u_plan[:1].copy()
    N = 1
    while not all(a.X_f.contains(x_ref[a.index][N - 1]) for a in design.agents):
        if N >= horizon_max:
            raise DesignError(
                f"Algorithm 4.1: the reference trajectories have not reached the "
                f"terminal sets within N = {horizon_max}"
            )
        new_x, new_u = [], []
        for a in design.agents:
            sol = plan(a, N)
            new_x.append(sol.x_plan[N])
            new_u.append(a.K @ sol.x_plan[N])
        for i in range(M):
            x_ref[i] = np.vstack([x_ref[i], new_x[i]])
            u_ref[i] = np.vstack([u_ref[i], new_u[i]])
        N += 1
    return InitialReferences(N, x_ref, u_ref)


class NeighbourReferences:
    """What agent i knows of its neighbours' reference states, by step, and
    how the exchange went (the thesis's future work: delays and losses on
    the links between agents).

    Counts per neighbour j: ``received`` (updates that arrived),
    ``extrapolated`` (steps of j's reference agent i needed before j's update
    for it arrived, predicted by F_jj: the update was late or lost), ``late``
    (updates that arrived after their step had been extrapolated), and
    ``stale_steps`` (agent i's steps that used at least one extrapolated
    reference, any neighbour). ``missing`` is the total extrapolated.
    """

    def __init__(self, design: Design, i: int, init: InitialReferences) -> None:
        self.design = design
        self.i = i
        self.known: dict[int, dict[int, np.ndarray]] = {
            j: {h: init.x_ref[j][h] for h in range(init.horizon)} for j in design.agents[i].A_ij
        }
        self.received = {j: 0 for j in self.known}
        self.extrapolated = {j: 0 for j in self.known}
        self.late = {j: 0 for j in self.known}
        self.stale_steps = 0
        self._guessed: dict[int, set[int]] = {j: set() for j in self.known}
        # per neighbour, the oldest step its table may still hold (window drops older)
        self._oldest = {j: 0 for j in self.known}

    @property
    def missing(self) -> int:
        """Neighbours' reference steps extrapolated, in all."""
        return sum(self.extrapolated.values())

    def receive(self, j: int, step: int, x: np.ndarray) -> None:
        if j in self.known:
            self.received[j] += 1
            if step in self._guessed[j]:
                self.late[j] += 1
                self._guessed[j].discard(step)
            if step >= self._oldest[j]:   # (older: never asked again, not kept)
                self.known[j][step] = np.asarray(x, float)

    def counts(self) -> dict[str, object]:
        """The exchange's counts (class docstring), in all and by neighbour
        (1-based, as the logs name agents); ``never_arrived`` = extrapolated
        - late: updates lost, or still on their way when the run ended."""
        late, ext = sum(self.late.values()), self.missing
        return {"received": sum(self.received.values()), "extrapolated": ext, "late": late,
                "never_arrived": ext - late, "stale_steps": self.stale_steps,
                "by_neighbour": {f"agent{j + 1}": {
                    "received": self.received[j], "extrapolated": self.extrapolated[j],
                    "late": self.late[j], "never_arrived": self.extrapolated[j] - self.late[j]}
                    for j in sorted(self.known)}}

    def window(self, k: int, N: int) -> dict[int, np.ndarray]:
        """x~_j(k .. k+N-1) for every neighbour; a missing step (message late
        or lost) is extrapolated with the neighbour's F_jj and counted."""
        out = {}
        stale = False
        for j, table in self.known.items():
            guessed = self._guessed[j]
            try:
                rows = [table[s] for s in range(k, k + N)]
                missing = False
            except KeyError:
                rows, missing = [table.get(s) for s in range(k, k + N)], True
            if missing or (guessed and not guessed.isdisjoint(range(k, k + N))):
                # a step missing, or one still extrapolated: step by step
                for h, s in enumerate(range(k, k + N)):
                    x = rows[h]
                    if x is None:
                        self.extrapolated[j] += 1
                        guessed.add(s)
                        stale = True
                        prev = rows[h - 1] if h else table[max(t for t in table if t < s)]
                        x = rows[h] = table[s] = self.design.agents[j].F_ii @ prev
                    elif s in guessed:
                        stale = True   # still the extrapolation: the update has not come
            out[j] = np.array(rows)
            # steps before k - 1 are never asked again (k only grows)
            low = self._oldest[j]
            for s in range(low, k - 1):
                table.pop(s, None)
            self._oldest[j] = max(low, k - 1)
        self.stale_steps += stale
        return out
