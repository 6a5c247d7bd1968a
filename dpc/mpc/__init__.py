"""Generic distributed MPC (thesis chapters 4 and 5), for any linear system of
agents given as a :class:`~dpc.mpc.model.DistributedModel`.

Owns: convex sets (:mod:`.sets`), LMIs (:mod:`.lmi`), the partitioned model
and ME-ZOH (:mod:`.model`, :mod:`.discretization`), the design and its report
(:mod:`.design`, :mod:`.report`), the i-DPC QP (:mod:`.qp`), Algorithm 4.1 and
the neighbours' references (:mod:`.references`), the state sources
(:mod:`.state`), the DPC agents (:mod:`.agent`, registry names ``dpc``,
``robust_dpc`` and ``tube_dpc``), output-feedback tube DPC's error system and
design (:mod:`.error_tube`, :mod:`.tube_design`), what a design claims of the
true state (:mod:`.claims`), the stacked formulation of 4.8 (:mod:`.stacked`), the
centralised MPC baseline (:mod:`.centralized`, ``centralized_mpc``) and goal
paths (:mod:`.paths`).

May import: ``netsim`` and itself; never ``dpc.casestudy`` or ``dpc.plugin``
(no thesis constant lives here: the case study gives them).
"""
