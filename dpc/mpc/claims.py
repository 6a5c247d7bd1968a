"""What a controller's design claims about the true state: the interface
the run metrics check (:mod:`dpc.plugin.metrics`), whatever the design.

A tube-based design plans a nominal state x̂_i for agent i and claims that
the true state stays in a set around it. The metrics take that set from
:meth:`ClaimsTube.claimed_tube` only, so a new kind of design is checked
the same way as soon as it has that one method.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

#: The H-representation (A, b) of the polyhedron {e : A e <= b}.
HRep = tuple[np.ndarray, np.ndarray]


@runtime_checkable
class ClaimsTube(Protocol):
    """A design that says where the true state lies around its plans."""

    def claimed_tube(self, i: int) -> HRep | None:
        """The set in which x_i(t) - x̂_i is claimed to lie, or None.

        x_i(t) is agent i's *true* state at the instant t of a plan, x̂_i the
        plan's nominal state: the ``state_time_s`` and ``x_hat`` of a
        ``plan`` trace record (:class:`dpc.mpc.agent.DPCAgent`). The claim
        must be about the true state, not about the controller's own
        measurement or prediction of it: a design that plans from a
        prediction x̄ with x̄ - x̂ in Z and x - x̄ in D claims Z ⊕ D.

        Parameters
        ----------
        i : int
            The agent (0-based).

        Returns
        -------
        (A, b) or None
            A (r, n_i), b (r,) in agent i's state coordinates, with b > 0
            (the set contains 0 in its interior); None if the design claims
            no tube for agent i (the centralised baseline plans from the
            measured state and bounds nothing around it).
        """
        ...


class NoTube:
    """The claim of a controller that claims no tube: none, for every agent
    (the centralised baseline of :mod:`dpc.mpc.centralized`)."""

    def claimed_tube(self, i: int) -> HRep | None:
        return None
