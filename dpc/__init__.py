"""dpc: the case study (spring-coupled carts, E-PUCK replica) and the
distributed predictive controllers. Depends on ``netsim`` only through its
public plant, sensor and controller interfaces."""
