"""Native components of a platoon: reference, plant, network, controller.

:data:`KINDS` maps each kind of a system description to its class.
"""

from .controller import ControllerComponent
from .network import NetworkComponent
from .plant import PlantComponent
from .reference import ReferenceComponent, ReferencePath

KINDS = {c.kind: c for c in (ReferenceComponent, NetworkComponent, PlantComponent, ControllerComponent)}

__all__ = ["KINDS", "ControllerComponent", "NetworkComponent", "PlantComponent", "ReferenceComponent",
           "ReferencePath"]
