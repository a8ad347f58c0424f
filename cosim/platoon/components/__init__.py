"""Native components of a platoon: reference, plant, network, controller, and the attitude loop of
the cascade for under-actuated vehicles.

:data:`KINDS` maps each kind of a system description to its class.
"""

from .attitude import AttitudeComponent
from .controller import ControllerComponent
from .network import NetworkComponent
from .plant import PlantComponent
from .reference import ReferenceComponent, ReferencePath

KINDS = {
    c.kind: c for c in (ReferenceComponent, NetworkComponent, PlantComponent, ControllerComponent, AttitudeComponent)
}

__all__ = [
    "KINDS",
    "AttitudeComponent",
    "ControllerComponent",
    "NetworkComponent",
    "PlantComponent",
    "ReferenceComponent",
    "ReferencePath",
]
