"""What a controller's design claims about the true state: the interface
the run metrics check (:mod:`dpc.plugin.metrics`), whatever the design.

A tube-based design plans a nominal state x̂_i for agent i and claims that
the true state stays in a set around it. It may also claim a bound on the error
of the state it planned from (a prediction, an estimate). The metrics take
these sets from :meth:`ClaimsTube.claimed_tube` and
:meth:`ClaimsTube.claimed_estimate_error` only, so a new kind of design is
checked the same way as soon as it has those two methods.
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

    def claimed_estimate_error(self, i: int) -> HRep | None:
        """The set in which P^T (x_i(t) - x_i) is claimed to lie, or None.

        x_i is the state agent i's controller planned from at t (the ``x``
        and ``state_time_s`` of a ``plan`` record): a prediction from a
        delayed measurement (chapter 5), an observer's estimate (the
        output-feedback tube design). P^T takes the positions (5.3), where
        the measurement noise and the delay's process noise act.

        Returns
        -------
        (A, b) or None
            A (r, p), b (r,) on agent i's p position axes, b > 0; None if
            the design claims nothing about it (chapter 4's DPC takes its
            measurement as the state).
        """
        ...


class NoTube:
    """The claim of a controller that claims no tube: none, for every agent
    (the centralised baseline of :mod:`dpc.mpc.centralized`)."""

    def claimed_tube(self, i: int) -> HRep | None:
        return None

    def claimed_estimate_error(self, i: int) -> HRep | None:
        return None
