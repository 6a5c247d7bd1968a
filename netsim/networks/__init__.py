"""Networks between node ports (the layer above the core).

Owns: the :class:`~netsim.networks.base.Network` base and its registry, the
delay and loss models, and one module per family (point-to-point delay
networks, shared media: CAN, TDMA). May import: ``netsim.core`` and
``netsim.errors``.
"""
from .base import BROADCAST, Network, NetworkStats, make_network, network_registry
from .can import CANBus
from .delay import ConstantDelay, DelayModel, EmpiricalDelay, GaussianDelay, read_csv_column
from .loss import BernoulliLoss, GilbertElliottLoss, LossModel, as_loss_model, loss_registry
from .point_to_point import (ConstantDelayNetwork, DelayNetwork, EmpiricalDelayNetwork,
                             GaussianDelayNetwork, IdealNetwork)
from .shared import SharedMedium
from .tdma import TDMABus

__all__ = [name for name in dir() if not name.startswith("_")]
