"""The ROS 2 message definitions tsquad uses, written once.

Every message is a list of ``(field_name, ros_type)`` or
``(field_name, ros_type, default)``, in declaration order, copied from the
``.msg`` files of common_interfaces / rcl_interfaces / rmw_dds_common as shipped
in ROS 2 Jazzy.  From this single table we derive

* the DDS structs of the standalone runtime (:mod:`tsquad_msgs_py.idl`), whose
  CDR layout must equal what rmw_cyclonedds_cpp puts on the wire;
* the REP-2011 type descriptions and RIHS01 hashes (:mod:`tsquad_msgs_py.typehash`);
* ``tsquad topic echo`` output.

ROS types: ``bool byte char int8..uint64 float32 float64 string``, ``string<=N``,
``T[N]`` (array), ``T[]`` (unbounded sequence), ``T[<=N]`` (bounded sequence),
and nested types by full name ``pkg/msg/Type``.
"""
from __future__ import annotations

TIME = "builtin_interfaces/msg/Time"
DURATION = "builtin_interfaces/msg/Duration"
HEADER = "std_msgs/msg/Header"
POINT = "geometry_msgs/msg/Point"
QUATERNION = "geometry_msgs/msg/Quaternion"
POSE = "geometry_msgs/msg/Pose"
VECTOR3 = "geometry_msgs/msg/Vector3"
TWIST = "geometry_msgs/msg/Twist"
TRANSFORM = "geometry_msgs/msg/Transform"
COLOR = "std_msgs/msg/ColorRGBA"
GID = "rmw_dds_common/msg/Gid"

MESSAGES: dict[str, list[tuple]] = {
    # builtin_interfaces
    TIME: [("sec", "int32"), ("nanosec", "uint32")],
    DURATION: [("sec", "int32"), ("nanosec", "uint32")],
    # std_msgs
    HEADER: [("stamp", TIME), ("frame_id", "string")],
    "std_msgs/msg/String": [("data", "string")],
    "std_msgs/msg/Float64": [("data", "float64")],
    "std_msgs/msg/Bool": [("data", "bool")],
    COLOR: [("r", "float32"), ("g", "float32"), ("b", "float32"), ("a", "float32")],
    "std_msgs/msg/MultiArrayDimension": [("label", "string"), ("size", "uint32"), ("stride", "uint32")],
    "std_msgs/msg/MultiArrayLayout": [("dim", "std_msgs/msg/MultiArrayDimension[]"), ("data_offset", "uint32")],
    "std_msgs/msg/Float64MultiArray": [("layout", "std_msgs/msg/MultiArrayLayout"), ("data", "float64[]")],
    # geometry_msgs
    POINT: [("x", "float64"), ("y", "float64"), ("z", "float64")],
    QUATERNION: [("x", "float64", 0.0), ("y", "float64", 0.0), ("z", "float64", 0.0), ("w", "float64", 1.0)],
    POSE: [("position", POINT), ("orientation", QUATERNION)],
    "geometry_msgs/msg/PoseStamped": [("header", HEADER), ("pose", POSE)],
    "geometry_msgs/msg/PoseWithCovariance": [("pose", POSE), ("covariance", "float64[36]")],
    VECTOR3: [("x", "float64"), ("y", "float64"), ("z", "float64")],
    TWIST: [("linear", VECTOR3), ("angular", VECTOR3)],
    "geometry_msgs/msg/TwistStamped": [("header", HEADER), ("twist", TWIST)],
    "geometry_msgs/msg/TwistWithCovariance": [("twist", TWIST), ("covariance", "float64[36]")],
    TRANSFORM: [("translation", VECTOR3), ("rotation", QUATERNION)],
    "geometry_msgs/msg/Wrench": [("force", VECTOR3), ("torque", VECTOR3)],
    "geometry_msgs/msg/WrenchStamped": [("header", HEADER), ("wrench", "geometry_msgs/msg/Wrench")],
    # nav_msgs
    "nav_msgs/msg/Odometry": [
        ("header", HEADER),
        ("child_frame_id", "string"),
        ("pose", "geometry_msgs/msg/PoseWithCovariance"),
        ("twist", "geometry_msgs/msg/TwistWithCovariance"),
    ],
    # trajectory_msgs
    "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint": [
        ("transforms", TRANSFORM + "[]"),
        ("velocities", TWIST + "[]"),
        ("accelerations", TWIST + "[]"),
        ("time_from_start", DURATION),
    ],
    "trajectory_msgs/msg/MultiDOFJointTrajectory": [
        ("header", HEADER),
        ("joint_names", "string[]"),
        ("points", "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint[]"),
    ],
    # sensor_msgs (only what Marker needs)
    "sensor_msgs/msg/CompressedImage": [("header", HEADER), ("format", "string"), ("data", "uint8[]")],
    # visualization_msgs
    "visualization_msgs/msg/UVCoordinate": [("u", "float32"), ("v", "float32")],
    "visualization_msgs/msg/MeshFile": [("filename", "string"), ("data", "uint8[]")],
    "visualization_msgs/msg/Marker": [
        ("header", HEADER),
        ("ns", "string"),
        ("id", "int32"),
        ("type", "int32"),
        ("action", "int32"),
        ("pose", POSE),
        ("scale", VECTOR3),
        ("color", COLOR),
        ("lifetime", DURATION),
        ("frame_locked", "bool"),
        ("points", POINT + "[]"),
        ("colors", COLOR + "[]"),
        ("texture_resource", "string"),
        ("texture", "sensor_msgs/msg/CompressedImage"),
        ("uv_coordinates", "visualization_msgs/msg/UVCoordinate[]"),
        ("text", "string"),
        ("mesh_resource", "string"),
        ("mesh_file", "visualization_msgs/msg/MeshFile"),
        ("mesh_use_embedded_materials", "bool"),
    ],
    "visualization_msgs/msg/MarkerArray": [("markers", "visualization_msgs/msg/Marker[]")],
    # rosgraph_msgs
    "rosgraph_msgs/msg/Clock": [("clock", TIME)],
    # rmw_dds_common: the ROS 2 graph announcement on ros_discovery_info.
    # Gid.msg says char[16]; rosidl maps msg `char` to IDL uint8.
    GID: [("data", "uint8[16]")],
    "rmw_dds_common/msg/NodeEntitiesInfo": [
        ("node_namespace", "string<=256"),
        ("node_name", "string<=256"),
        ("reader_gid_seq", GID + "[]"),
        ("writer_gid_seq", GID + "[]"),
    ],
    "rmw_dds_common/msg/ParticipantEntitiesInfo": [
        ("gid", GID),
        ("node_entities_info_seq", "rmw_dds_common/msg/NodeEntitiesInfo[]"),
    ],
}

#: Message constants (class attributes on both runtimes).
CONSTANTS: dict[str, dict[str, object]] = {
    "visualization_msgs/msg/Marker": {
        "ARROW": 0, "CUBE": 1, "SPHERE": 2, "CYLINDER": 3, "LINE_STRIP": 4, "LINE_LIST": 5,
        "CUBE_LIST": 6, "SPHERE_LIST": 7, "POINTS": 8, "TEXT_VIEW_FACING": 9,
        "MESH_RESOURCE": 10, "TRIANGLE_LIST": 11, "ARROW_STRIP": 12,
        "ADD": 0, "MODIFY": 0, "DELETE": 2, "DELETEALL": 3,
    },
}

#: Messages exported by tsquad_msgs_py.msg (the rmw_dds_common ones are internal).
PUBLIC = [name for name in MESSAGES if not name.startswith("rmw_dds_common/")]


def short_name(full_name: str) -> str:
    """``geometry_msgs/msg/Pose`` -> ``Pose``."""
    return full_name.rsplit("/", 1)[1]


def dds_type_name(full_name: str) -> str:
    """ROS 2 DDS type name: ``geometry_msgs/msg/Pose`` -> ``geometry_msgs::msg::dds_::Pose_``."""
    pkg, kind, name = full_name.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def ros_type_from_dds(dds_name: str) -> str | None:
    """Inverse of :func:`dds_type_name`; None if the name is not a ROS 2 type name."""
    parts = dds_name.split("::")
    if len(parts) != 4 or parts[2] != "dds_" or not parts[3].endswith("_"):
        return None
    return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"


# --- ROS 2 as its users use it (issue 14): parameters, /rosout, TF, services ------------------
# Appended here (not merged into the table above) so the message table's history stays readable.
PARAMETER_VALUE = "rcl_interfaces/msg/ParameterValue"
PARAMETER = "rcl_interfaces/msg/Parameter"
PARAMETER_DESCRIPTOR = "rcl_interfaces/msg/ParameterDescriptor"
SET_PARAMETERS_RESULT = "rcl_interfaces/msg/SetParametersResult"

_MORE_MESSAGES: dict[str, list[tuple]] = {
    # rcl_interfaces (Jazzy): the parameter services, /parameter_events and /rosout
    PARAMETER_VALUE: [
        ("type", "uint8"), ("bool_value", "bool"), ("integer_value", "int64"), ("double_value", "float64"),
        ("string_value", "string"), ("byte_array_value", "byte[]"), ("bool_array_value", "bool[]"),
        ("integer_array_value", "int64[]"), ("double_array_value", "float64[]"),
        ("string_array_value", "string[]"),
    ],
    PARAMETER: [("name", "string"), ("value", PARAMETER_VALUE)],
    "rcl_interfaces/msg/FloatingPointRange": [("from_value", "float64"), ("to_value", "float64"), ("step", "float64")],
    "rcl_interfaces/msg/IntegerRange": [("from_value", "int64"), ("to_value", "int64"), ("step", "uint64")],
    PARAMETER_DESCRIPTOR: [
        ("name", "string"), ("type", "uint8"), ("description", "string"), ("additional_constraints", "string"),
        ("read_only", "bool", False), ("dynamic_typing", "bool", False),
        ("floating_point_range", "rcl_interfaces/msg/FloatingPointRange[<=1]"),
        ("integer_range", "rcl_interfaces/msg/IntegerRange[<=1]"),
    ],
    SET_PARAMETERS_RESULT: [("successful", "bool"), ("reason", "string")],
    "rcl_interfaces/msg/ListParametersResult": [("names", "string[]"), ("prefixes", "string[]")],
    "rcl_interfaces/msg/ParameterEvent": [
        ("stamp", TIME), ("node", "string"), ("new_parameters", PARAMETER + "[]"),
        ("changed_parameters", PARAMETER + "[]"), ("deleted_parameters", PARAMETER + "[]"),
    ],
    "rcl_interfaces/msg/Log": [
        ("stamp", TIME), ("level", "uint8"), ("name", "string"), ("msg", "string"), ("file", "string"),
        ("function", "string"), ("line", "uint32"),
    ],
    # tf2_msgs: /tf and /tf_static
    "geometry_msgs/msg/TransformStamped": [("header", HEADER), ("child_frame_id", "string"), ("transform", TRANSFORM)],
    "tf2_msgs/msg/TFMessage": [("transforms", "geometry_msgs/msg/TransformStamped[]")],
}

#: Services: ``pkg/srv/Name`` -> its request and response fields. Each half joins the message
#: table as ``pkg/srv/Name_Request`` / ``pkg/srv/Name_Response`` (rosidl's names; their RIHS01
#: hashes are what rmw puts in USER_DATA). An empty half gets rosidl's placeholder member.
SERVICE_FIELDS: dict[str, tuple[list[tuple], list[tuple]]] = {
    "rcl_interfaces/srv/ListParameters": (
        [("prefixes", "string[]"), ("depth", "uint64")],
        [("result", "rcl_interfaces/msg/ListParametersResult")]),
    "rcl_interfaces/srv/GetParameters": ([("names", "string[]")], [("values", PARAMETER_VALUE + "[]")]),
    "rcl_interfaces/srv/SetParameters": (
        [("parameters", PARAMETER + "[]")], [("results", SET_PARAMETERS_RESULT + "[]")]),
    "rcl_interfaces/srv/SetParametersAtomically": (
        [("parameters", PARAMETER + "[]")], [("result", SET_PARAMETERS_RESULT)]),
    "rcl_interfaces/srv/DescribeParameters": (
        [("names", "string[]")], [("descriptors", PARAMETER_DESCRIPTOR + "[]")]),
    "rcl_interfaces/srv/GetParameterTypes": ([("names", "string[]")], [("types", "uint8[]")]),
    "std_srvs/srv/Empty": ([], []),
    "std_srvs/srv/Trigger": ([], [("success", "bool"), ("message", "string")]),
    "std_srvs/srv/SetBool": ([("data", "bool")], [("success", "bool"), ("message", "string")]),
}
_EMPTY = [("structure_needs_at_least_one_member", "uint8")]

MESSAGES.update(_MORE_MESSAGES)
#: ``pkg/srv/Name`` -> (request type name, response type name)
SERVICES: dict[str, tuple[str, str]] = {}
for _srv, (_rq, _rs) in SERVICE_FIELDS.items():
    SERVICES[_srv] = (_srv + "_Request", _srv + "_Response")
    MESSAGES[_srv + "_Request"] = list(_rq) or list(_EMPTY)
    MESSAGES[_srv + "_Response"] = list(_rs) or list(_EMPTY)
PUBLIC += [name for name in _MORE_MESSAGES]

CONSTANTS.update({
    "rcl_interfaces/msg/Log": {"DEBUG": 10, "INFO": 20, "WARN": 30, "ERROR": 40, "FATAL": 50},
    "rcl_interfaces/srv/ListParameters_Request": {"DEPTH_RECURSIVE": 0},
})
PUBLIC_SERVICES = list(SERVICES)
