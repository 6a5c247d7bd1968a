"""The ``netsim`` experiment plug-in of the case study (entry point group
``netsim.setups``, module :mod:`.setups`): ``setup: {kind: dpc_carts}`` and
``{kind: dpc_replica}`` in experiment files.

Owns: the setup sections' pydantic models (:mod:`.params`), the setup kinds
(:mod:`.setups`), the closed loops they wire (:mod:`.carts_loop`,
:mod:`.replica_loop`), the built runs (:mod:`.runs`) with their metrics
(:mod:`.metrics`), Rerun arena (:mod:`.arena`) and figures (:mod:`.figures`),
and the robust-design study (:mod:`.robust_study`).

May import: ``netsim``, ``dpc.mpc`` and ``dpc.casestudy``.
"""
