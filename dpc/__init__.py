"""dpc: the distributed predictive controllers of Ferrario 2021 on ``netsim``.

Three packages, each importing only the ones before it:

``dpc.mpc``
    The generic distributed-MPC machinery (chapters 4 and 5): sets, LMIs, the
    design and its report, the i-DPC QP, Algorithm 4.1, the DPC agents and
    their state sources, the centralised baseline, ME-ZOH, goal paths. It
    knows a system only as a :class:`dpc.mpc.model.DistributedModel`.
``dpc.casestudy``
    The thesis's case study (chapters 2, 3, 6, 7): its parameters and
    constants, the spring-coupled carts, the E-PUCK replica, UWB, the
    laboratory; it hands the carts to ``dpc.mpc`` as a model and gives the
    thesis's design settings.
``dpc.plugin``
    The experiment plug-in of ``netsim`` (entry point ``netsim.setups``): the
    setup kinds ``dpc_carts`` and ``dpc_replica`` with their file models, the
    closed loops they wire, their metrics and figures, and the robust-design
    study.

Every package depends on ``netsim`` only through its public interfaces.
"""
