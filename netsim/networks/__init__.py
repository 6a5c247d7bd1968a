"""Networks between node ports (the layer above the core).

Owns: the :class:`~netsim.networks.base.Network` base and its registry, the
delay and loss models, the PHY of wired media, and one module per family
(point-to-point delay networks; shared media: CAN, TDMA, CSMA/CD, round
robin, FDMA, FlexRay; switched Ethernet; PROFINET IO; wireless: the radio channel, 802.11,
802.15.4).

May import: ``netsim.core`` and ``netsim.errors``.
"""
from .base import BROADCAST, Network, NetworkStats, make_network, network_registry
from .can import CANBus, CanPhy
from .csma_cd import CSMACDBus
from .fdma import FDMABus
from .flexray import FlexRayBus
from .delay import ConstantDelay, DelayModel, EmpiricalDelay, GaussianDelay, read_csv_column
from .loss import BernoulliLoss, GilbertElliottLoss, LossModel, as_loss_model, loss_registry
from .point_to_point import (ConstantDelayNetwork, DelayNetwork, EmpiricalDelayNetwork,
                             GaussianDelayNetwork, IdealNetwork)
from .phy import FramePhy
from .profinet import ProfinetIO
from .round_robin import RoundRobinBus
from .shared import SharedMedium, Transmission
from .switched import SwitchedEthernet
from .positions import Positions, StatePosition
from .radio import FreeSpaceLoss, LogDistanceLoss, PathLoss, PowerLawLoss, path_loss_registry
from .wireless import RadioMedium
from .wlan import WLAN, DcfTiming
from .zigbee import ZigBee
from .tdma import TDMABus

__all__ = [name for name in dir() if not name.startswith("_")]
