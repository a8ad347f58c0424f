"""The Foxglove message types a platoon's MCAP log writes (protobuf), in a module of their own: they
are imported where a log is written (cosim/platoon/review/mcap_log.py imports this module lazily),
which is the log's own process where it has one: imports that the run's process does not make."""

from __future__ import annotations

from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.ModelPrimitive_pb2 import ModelPrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.duration_pb2 import Duration
from google.protobuf.timestamp_pb2 import Timestamp
from mcap_protobuf.schema import build_file_descriptor_set

__all__ = [
    "build_file_descriptor_set",
    "Color",
    "CubePrimitive",
    "CylinderPrimitive",
    "Duration",
    "FrameTransform",
    "FrameTransforms",
    "LinePrimitive",
    "Log",
    "ModelPrimitive",
    "Point3",
    "Pose",
    "Quaternion",
    "SceneEntity",
    "SceneUpdate",
    "SpherePrimitive",
    "Timestamp",
    "Vector3",
]
