"""ROS 2 message types as Cyclone DDS (Python) IDL structs, written here from the ROS 2
interface definitions (std_msgs, geometry_msgs, sensor_msgs, tf2_msgs,
diagnostic_msgs, rosgraph_msgs, rcl_interfaces, visualization_msgs (Jazzy)) and from
msg/msg/*.msg of knee_sim_msgs. The DDS type names follow the ROS 2 convention
`pkg::msg::dds_::Name_` (services: `pkg::srv::dds_::Name_Request_` / `_Response_`); a wrong name never matches, so receiving anything at all is
a check of the type. Topic names go on the wire as `rt/<name>`.
"""

from dataclasses import dataclass, field

import cyclonedds.idl.types as t
from cyclonedds.idl import IdlStruct


def _n(pkg, name):
    return f"{pkg}::msg::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=_n("builtin_interfaces", "Time")):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Duration(IdlStruct, typename=_n("builtin_interfaces", "Duration")):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename=_n("std_msgs", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Float64(IdlStruct, typename=_n("std_msgs", "Float64")):
    data: t.float64 = 0.0


@dataclass
class ColorRGBA(IdlStruct, typename=_n("std_msgs", "ColorRGBA")):
    r: t.float32 = 0.0
    g: t.float32 = 0.0
    b: t.float32 = 0.0
    a: t.float32 = 0.0


@dataclass
class Vector3(IdlStruct, typename=_n("geometry_msgs", "Vector3")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Point(IdlStruct, typename=_n("geometry_msgs", "Point")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename=_n("geometry_msgs", "Quaternion")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename=_n("geometry_msgs", "Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename=_n("geometry_msgs", "PoseStamped")):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class Twist(IdlStruct, typename=_n("geometry_msgs", "Twist")):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistStamped(IdlStruct, typename=_n("geometry_msgs", "TwistStamped")):
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@dataclass
class Wrench(IdlStruct, typename=_n("geometry_msgs", "Wrench")):
    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
class WrenchStamped(IdlStruct, typename=_n("geometry_msgs", "WrenchStamped")):
    header: Header = field(default_factory=Header)
    wrench: Wrench = field(default_factory=Wrench)


@dataclass
class TruncatedWrenchStamped(IdlStruct, typename=_n("geometry_msgs", "WrenchStamped")):
    """A fault: the WrenchStamped type name with only its header, so a reader of the
    real type gets a payload that ends before the wrench (a truncated CDR payload)."""
    header: Header = field(default_factory=Header)


@dataclass
class Transform(IdlStruct, typename=_n("geometry_msgs", "Transform")):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename=_n("geometry_msgs", "TransformStamped")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename=_n("tf2_msgs", "TFMessage")):
    transforms: t.sequence[TransformStamped] = field(default_factory=list)


@dataclass
class PointField(IdlStruct, typename=_n("sensor_msgs", "PointField")):
    name: str = ""
    offset: t.uint32 = 0
    datatype: t.uint8 = 0
    count: t.uint32 = 0


@dataclass
class PointCloud2(IdlStruct, typename=_n("sensor_msgs", "PointCloud2")):
    header: Header = field(default_factory=Header)
    height: t.uint32 = 0
    width: t.uint32 = 0
    fields: t.sequence[PointField] = field(default_factory=list)
    is_bigendian: bool = False
    point_step: t.uint32 = 0
    row_step: t.uint32 = 0
    data: t.sequence[t.uint8] = field(default_factory=list)
    is_dense: bool = False


@dataclass
class CompressedImage(IdlStruct, typename=_n("sensor_msgs", "CompressedImage")):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
class KeyValue(IdlStruct, typename=_n("diagnostic_msgs", "KeyValue")):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename=_n("diagnostic_msgs", "DiagnosticStatus")):
    level: t.uint8 = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: t.sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename=_n("diagnostic_msgs", "DiagnosticArray")):
    header: Header = field(default_factory=Header)
    status: t.sequence[DiagnosticStatus] = field(default_factory=list)


@dataclass
class Clock(IdlStruct, typename=_n("rosgraph_msgs", "Clock")):
    clock: Time = field(default_factory=Time)


@dataclass
class Log(IdlStruct, typename=_n("rcl_interfaces", "Log")):
    stamp: Time = field(default_factory=Time)
    level: t.uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: t.uint32 = 0


@dataclass
class UVCoordinate(IdlStruct, typename=_n("visualization_msgs", "UVCoordinate")):
    u: t.float32 = 0.0
    v: t.float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename=_n("visualization_msgs", "MeshFile")):
    filename: str = ""
    data: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
class Marker(IdlStruct, typename=_n("visualization_msgs", "Marker")):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: t.int32 = 0
    type: t.int32 = 0
    action: t.int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: t.sequence[Point] = field(default_factory=list)
    colors: t.sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: t.sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False


@dataclass
class MarkerArray(IdlStruct, typename=_n("visualization_msgs", "MarkerArray")):
    markers: t.sequence[Marker] = field(default_factory=list)


@dataclass
class CondyleContact(IdlStruct, typename=_n("knee_sim_msgs", "CondyleContact")):
    force: Vector3 = field(default_factory=Vector3)
    moment: Vector3 = field(default_factory=Vector3)
    area: t.float64 = 0.0
    max_pressure: t.float64 = 0.0
    centre_of_pressure: Point = field(default_factory=Point)
    node_count: t.uint32 = 0


@dataclass
class ContactState(IdlStruct, typename=_n("knee_sim_msgs", "ContactState")):
    header: Header = field(default_factory=Header)
    medial: CondyleContact = field(default_factory=CondyleContact)
    lateral: CondyleContact = field(default_factory=CondyleContact)


@dataclass
class WearEstimate(IdlStruct, typename=_n("knee_sim_msgs", "WearEstimate")):
    max_linear_wear_medial: t.float64 = 0.0
    max_linear_wear_lateral: t.float64 = 0.0
    volumetric_wear: t.float64 = 0.0
    max_creep: t.float64 = 0.0


@dataclass
class WearState(IdlStruct, typename=_n("knee_sim_msgs", "WearState")):
    header: Header = field(default_factory=Header)
    cycles: t.float64 = 0.0
    method_i: WearEstimate = field(default_factory=WearEstimate)
    method_ii: WearEstimate = field(default_factory=WearEstimate)
    method_iii: WearEstimate = field(default_factory=WearEstimate)


# rcl_interfaces parameter services (node_param_peer.py)

def srv(name):
    return f"rcl_interfaces::srv::dds_::{name}_"


def msg(name):
    return _n("rcl_interfaces", name)


# rcl_interfaces/msg/ParameterType
NOT_SET, BOOL, INTEGER, DOUBLE, STRING = 0, 1, 2, 3, 4


@dataclass
class ParameterValue(IdlStruct, typename=msg("ParameterValue")):
    type: t.uint8 = 0
    bool_value: bool = False
    integer_value: t.int64 = 0
    double_value: t.float64 = 0.0
    string_value: str = ""
    byte_array_value: t.sequence[t.uint8] = field(default_factory=list)
    bool_array_value: t.sequence[bool] = field(default_factory=list)
    integer_array_value: t.sequence[t.int64] = field(default_factory=list)
    double_array_value: t.sequence[t.float64] = field(default_factory=list)
    string_array_value: t.sequence[str] = field(default_factory=list)


@dataclass
class Parameter(IdlStruct, typename=msg("Parameter")):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
class ListParametersResult(IdlStruct, typename=msg("ListParametersResult")):
    names: t.sequence[str] = field(default_factory=list)
    prefixes: t.sequence[str] = field(default_factory=list)


@dataclass
class SetParametersResult(IdlStruct, typename=msg("SetParametersResult")):
    successful: bool = False
    reason: str = ""


@dataclass
class ListReq(IdlStruct, typename=srv("ListParameters_Request")):
    prefixes: t.sequence[str] = field(default_factory=list)
    depth: t.uint64 = 0


@dataclass
class ListResp(IdlStruct, typename=srv("ListParameters_Response")):
    result: ListParametersResult = field(default_factory=ListParametersResult)


@dataclass
class GetReq(IdlStruct, typename=srv("GetParameters_Request")):
    names: t.sequence[str] = field(default_factory=list)


@dataclass
class GetResp(IdlStruct, typename=srv("GetParameters_Response")):
    values: t.sequence[ParameterValue] = field(default_factory=list)


@dataclass
class SetReq(IdlStruct, typename=srv("SetParameters_Request")):
    parameters: t.sequence[Parameter] = field(default_factory=list)


@dataclass
class SetResp(IdlStruct, typename=srv("SetParameters_Response")):
    results: t.sequence[SetParametersResult] = field(default_factory=list)


def stamp_s(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def cloud_fields(c):
    """{name: [values]} of a little-endian PointCloud2 (float32 / uint8 fields)."""
    import struct

    data = bytes(c.data)
    out = {}
    for f in c.fields:
        fmt, size = {7: ("<f", 4), 2: ("<B", 1), 8: ("<d", 8)}[f.datatype]
        out[f.name] = [
            struct.unpack_from(fmt, data, i * c.point_step + f.offset)[0]
            for i in range(c.width * c.height)
        ]
    return out
