import pytest

from tsquad_msgs_py import typehash

pytestmark = pytest.mark.standalone_only   # no runtime under test, or the standalone one pinned

# RIHS01 values of every type in defs.MESSAGES, read from the type description files
# (install/<pkg>/share/<pkg>/msg/*.json) of a ROS 2 Jazzy build from source (rosidl 4.6.5,
# common_interfaces / rcl_interfaces / rmw_dds_common jazzy branches)
REFERENCE = {
    "builtin_interfaces/msg/Time": "b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    "builtin_interfaces/msg/Duration": "e8d009f659816f758b75334ee1a9ca5b5c0b859843261f14c7f937349599d93b",
    "std_msgs/msg/Header": "f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    "std_msgs/msg/String": "df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
    "std_msgs/msg/Float64": "705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a",
    "std_msgs/msg/Bool": "feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9",
    "std_msgs/msg/ColorRGBA": "77a7a5b9ae477306097665106e0413ba74440245b1f3d0c6d6405fe5c7813fe8",
    "std_msgs/msg/MultiArrayDimension": "5e773a60a4c7fc8a54985f307c7837aa2994252a126c301957a24e31282c9cbe",
    "std_msgs/msg/MultiArrayLayout": "4c66e6f78e740ac103a94cf63259f968e48c617e7699e829b63c21a5cb50dac6",
    "std_msgs/msg/Float64MultiArray": "1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
    "geometry_msgs/msg/Point": "6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881",
    "geometry_msgs/msg/Quaternion": "8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684",
    "geometry_msgs/msg/Pose": "d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa",
    "geometry_msgs/msg/PoseStamped": "10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
    "geometry_msgs/msg/PoseWithCovariance": "9a7c0fd234b7f45c6098745ecccd773ca1085670e64107135397aee31c02e1bb",
    "geometry_msgs/msg/Vector3": "cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
    "geometry_msgs/msg/Twist": "9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    "geometry_msgs/msg/TwistStamped": "5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64",
    "geometry_msgs/msg/TwistWithCovariance": "49f574f033f095d8b6cd1beaca5ca7925e296e84af1716d16c89d38b059c8c18",
    "geometry_msgs/msg/Transform": "beb83fbe698636351461f6f35d1abb20010c43d55374d81bd041f1ba2581fddc",
    "geometry_msgs/msg/Wrench": "018e8519d57c16adbe97c9fe1460ef21fec7e31bc541de3d653a35895677ce52",
    "geometry_msgs/msg/WrenchStamped": "8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
    "nav_msgs/msg/Odometry": "3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint":
        "6ada1085b5ee64eaa069b074968e69f0e27c8c5e6f5bb0586dd1c834ef0e32b8",
    "trajectory_msgs/msg/MultiDOFJointTrajectory": "3a18fd095292a65cfde8833c72985a30af981f3ec44494655c6267262b443a4a",
    "sensor_msgs/msg/CompressedImage": "15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a",
    "visualization_msgs/msg/UVCoordinate": "f27f7ed21fe360c6066944f856b801a0c0d1e94e815b6886444b42d90b196a26",
    "visualization_msgs/msg/MeshFile": "7710ece15a148fb7c9b546364cfb215bb06098087bd6394fe5b73a493508f8c4",
    "visualization_msgs/msg/Marker": "45b13ccf791f225962bf74e746f9644518855d783a6f42ba0cc14fde2b4f3ce0",
    "visualization_msgs/msg/MarkerArray": "86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
    "rosgraph_msgs/msg/Clock": "692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    "rmw_dds_common/msg/Gid": "ab6f21cfbb0a6dbb837161e1110c2051a2850ed9f9c53944d7115d9bcebedf71",
    "rmw_dds_common/msg/NodeEntitiesInfo": "8ffef65ee2d088c63b1e8fcd31e800ba9fc8dbe0ee15ca60d1676de5218087a7",
    "rmw_dds_common/msg/ParticipantEntitiesInfo": "91a0593bacdcc50ea9bdcf849a938b128412cc1ea821245c663bcd26f83c295e",
}


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_hash_matches_rosidl(name):
    assert typehash.type_hash(name) == "RIHS01_" + REFERENCE[name]


def test_reference_covers_every_type():
    from tsquad_msgs_py import defs
    assert sorted(REFERENCE) == sorted(defs.MESSAGES)


def test_user_data_is_what_rmw_cyclonedds_writes():
    want = b"typehash=RIHS01_" + REFERENCE["std_msgs/msg/String"].encode() + b";"
    assert typehash.user_data("std_msgs/msg/String") == want


def test_referenced_types_sorted_and_complete():
    refs = typehash.referenced_types("nav_msgs/msg/Odometry")
    assert refs == sorted(refs)
    assert "builtin_interfaces/msg/Time" in refs and "geometry_msgs/msg/Quaternion" in refs


def test_bounded_string_and_array_ids():
    assert typehash.field_type_id("string<=256") == 21
    assert typehash.field_type_id("float64[36]") == 59
    assert typehash.field_type_id("geometry_msgs/msg/Point[]") == 145


# Issue 14: rcl_interfaces messages, TF, and the service halves, read from the same Jazzy build's
# share/<pkg>/{msg,srv}/*.json (the service files list <Srv>_Request / <Srv>_Response).
REFERENCE.update({
    "rcl_interfaces/msg/ParameterValue": "115fc089a387e23c7ecd3525c9189c379109119d6ab82e8dfbde0fdf6a7f9b68",
    "rcl_interfaces/msg/Parameter": "ddfe6442cffc462317adb5c92536a7b6dd55858c5c3e1e328165a6b73c2831af",
    "rcl_interfaces/msg/FloatingPointRange": "e6af23a23c177fee5f3075c8b1e435162a9b63c863d78c06017460b49684262d",
    "rcl_interfaces/msg/IntegerRange": "f7b7fdc0f65f07702e099218e13288c3963bcb9345bde78b560e6cd19800fc5a",
    "rcl_interfaces/msg/ParameterDescriptor": "52175dbfda6c51153101d33d2a9da05743f66f02d5ab2ca9ec4709b46b73d704",
    "rcl_interfaces/msg/SetParametersResult": "cfcc0fb0371ee5159b403960ef4300f8f9d2f1fd6117c8666b7f9654d528a9b1",
    "rcl_interfaces/msg/ListParametersResult": "237ae3428413dcbcfb452b510c42355f3a2b021dc091afa3e18526d57022f1cd",
    "rcl_interfaces/msg/ParameterEvent": "043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204",
    "rcl_interfaces/msg/Log": "e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac",
    "geometry_msgs/msg/TransformStamped": "0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206",
    "tf2_msgs/msg/TFMessage": "e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    "rcl_interfaces/srv/ListParameters_Request": "a1b0b5d6b967a5b8ac5bc8563c3ea678f349e312a6a4967227c5a96bc5ce38df",
    "rcl_interfaces/srv/ListParameters_Response": "31b937b82de3612426be79f231e386259f97e8dc843e3f2845288b4bfa296bdd",
    "rcl_interfaces/srv/GetParameters_Request": "135a9e1c3d7cebef792f6687d7ddf99949b21a0bd9a320d863a9110a3f5cf4d6",
    "rcl_interfaces/srv/GetParameters_Response": "9fa773b46e39cc5d02db6224d8fd520bb9caeeffc2b27c96c1e59431baba9f2a",
    "rcl_interfaces/srv/SetParameters_Request": "130d46386b7e84ea9ecf60608a4d83cbe5e5cb7c6cc5b712b7a4e3a6c254e932",
    "rcl_interfaces/srv/SetParameters_Response": "7a0e8140a0b8d98308fa81a5403a766e610af29a239caf54b7553227906fc266",
    "rcl_interfaces/srv/SetParametersAtomically_Request":
        "db0bd950ed5ed867a0e90b225e44dea382d762c0762ff3e0ee842190042a59e5",
    "rcl_interfaces/srv/SetParametersAtomically_Response":
        "31b1a38c5b0b9d893ee24da45f69638f4561c78461d82d52750f429b534502b8",
    "rcl_interfaces/srv/DescribeParameters_Request": "05dd1c2bc87dec2627105c8070d6f9725c781a4f2ab852975bf105462b82b644",
    "rcl_interfaces/srv/DescribeParameters_Response":
        "ad6747319613c6131589e062e095b469a46cc764f7d0f12a001a49e6cd893995",
    "rcl_interfaces/srv/GetParameterTypes_Request": "87d7ec5ef545d4daa289d500025d31fb2437bc8b8365ca367161c4dac4be33fd",
    "rcl_interfaces/srv/GetParameterTypes_Response": "ac1335dce67c478e669434f6ac2fbff34fcd529580f272d3006785ba8b54e47f",
    "std_srvs/srv/Empty_Request": "458eaf200a3f63d9cc53d19436edebc0c140ef4c93ca75d5bd4ce19fd7759e35",
    "std_srvs/srv/Empty_Response": "0a2858b3f60df644a61d0fa44cfc923a3d3628e0ad9c8ad8534b1a2c92a413dc",
    "std_srvs/srv/Trigger_Request": "d010825374ce8918e72bfd826c82603e60f45419e932ea976f807b74a863a199",
    "std_srvs/srv/Trigger_Response": "2d946c21e2fc3f1e9ca6986a8191d85fcc70097a8bb7771a053564bc47009cdf",
    "std_srvs/srv/SetBool_Request": "c62fbb99d94e1b25e8ef9e109f9581956bb1b3361a45a4e5810c36a90d29932e",
    "std_srvs/srv/SetBool_Response": "d0814e7f7b4880ab77e9c57426c7aa1562ab69f11eef8e2e968812f9cbd0b059",
})


@pytest.mark.parametrize("name", sorted(n for n in REFERENCE if "/srv/" in n or n.startswith(("rcl_", "tf2_"))))
def test_issue14_hash_matches_rosidl(name):
    assert typehash.type_hash(name) == "RIHS01_" + REFERENCE[name]


def test_bounded_sequence_carries_its_bound_in_the_hash():
    # ParameterDescriptor's FloatingPointRange[<=1]: rosidl writes type_id 97 and capacity 1
    d = typehash.individual_description("rcl_interfaces/msg/ParameterDescriptor")
    f = {x["name"]: x["type"] for x in d["fields"]}["floating_point_range"]
    assert (f["type_id"], f["capacity"]) == (97, 1)
