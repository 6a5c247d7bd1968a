"""Plants (the layer above networks): what is controlled.

Owns: the :class:`~netsim.plants.base.Plant` contract,
LTI (continuous and discrete) and ODE plants, noise models, process
disturbances and the true-state monitor. May import: ``netsim.core`` and
``netsim.errors``.
"""
from .base import Index, Plant
from .disturbance import PeriodicDisturbance
from .lti import DiscreteLTIPlant, LTIPlant
from .monitor import record_states
from .noise import BoxCornerNoise, GaussianNoise, NoiseModel, as_noise, as_vector, noise_registry
from .ode import ODEPlant

__all__ = [name for name in dir() if not name.startswith("_")]
