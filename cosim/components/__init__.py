"""Native components of a platoon: reference, plant, network, controller."""

from .controller import ControllerComponent
from .network import NetworkComponent, NetworkParams
from .plant import PlantComponent
from .reference import ReferenceComponent, ReferencePath

__all__ = [
    "ControllerComponent", "NetworkComponent", "NetworkParams", "PlantComponent", "ReferenceComponent",
    "ReferencePath",
]
