import math

import numpy as np
import pytest

from tsquad_msgs_py import convert as C
from tsquad_msgs_py.msg import Odometry, WrenchStamped

rng = np.random.default_rng(7)


def random_state():
    x = rng.normal(size=12)
    x[2] = rng.uniform(-1.2, 1.2)             # keep θ away from gimbal lock
    x[0], x[4] = rng.uniform(-3, 3), rng.uniform(-3, 3)
    return x


def test_euler_quaternion_known_values():
    q = C.euler_to_quaternion(0.0, 0.0, math.pi / 2)
    assert np.allclose(q, (0, 0, math.sqrt(0.5), math.sqrt(0.5)))
    q = C.euler_to_quaternion(math.pi / 2, 0.0, 0.0)
    assert np.allclose(q, (math.sqrt(0.5), 0, 0, math.sqrt(0.5)))


@pytest.mark.parametrize("i", range(50))
def test_euler_quaternion_roundtrip(i):
    phi, theta, psi = rng.uniform(-3.1, 3.1), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1)
    assert np.allclose(C.quaternion_to_euler(*C.euler_to_quaternion(phi, theta, psi)), (phi, theta, psi), atol=1e-9)


def test_quaternion_matches_rotation_matrix():
    phi, theta, psi = 0.3, -0.4, 1.1
    x, y, z, w = C.euler_to_quaternion(phi, theta, psi)
    Rq = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                   [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                   [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    assert np.allclose(Rq, C.rotation_matrix(phi, theta, psi))


@pytest.mark.parametrize("i", range(30))
def test_odometry_roundtrip(i):
    x = random_state()
    m = C.state_to_odometry(x, 1_700_000_000_123_456_789)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (1_700_000_000, 123_456_789)
    assert np.allclose(C.odometry_to_state(m), x, atol=1e-9)
    # and through the wire
    assert np.allclose(C.odometry_to_state(_through_wire(m)), x, atol=1e-9)


def _through_wire(m):
    if hasattr(type(m), "deserialize"):          # standalone struct
        return type(m).deserialize(m.serialize())
    from rclpy.serialization import deserialize_message, serialize_message  # rclpy message
    return deserialize_message(serialize_message(m), type(m))


def test_odometry_twist_is_body_frame():
    x = np.zeros(12)
    x[4] = math.pi / 2           # yaw 90°: body x points to world +y
    x[7] = 1.0                   # world ẋ = 1
    x[5] = 0.5                   # ψ̇
    m = C.state_to_odometry(x, 0, frame_id="map", child_frame_id="quad1/base_link")
    assert m.header.frame_id == "map" and m.child_frame_id == "quad1/base_link"
    lin, ang = m.twist.twist.linear, m.twist.twist.angular
    assert np.allclose([lin.x, lin.y, lin.z], [0, -1, 0], atol=1e-12)
    assert np.allclose([ang.x, ang.y, ang.z], [0, 0, 0.5])


@pytest.mark.parametrize("i", range(20))
def test_odometry_twist_equals_the_matrix_form(i):
    """The scalar twist of state_to_odometry is Rᵀ·v_world with R = rotation_matrix, and the body
    rates are euler_rates_to_body_rates, to rounding (random states, θ within ±1.2 rad)."""
    x = random_state()
    phi, dphi, theta, dtheta, psi, dpsi = x[:6]
    m = C.state_to_odometry(x, 0)
    lin, ang = m.twist.twist.linear, m.twist.twist.angular
    v = C.rotation_matrix(phi, theta, psi).T @ x[[7, 9, 11]]
    assert np.allclose([lin.x, lin.y, lin.z], v, rtol=0, atol=1e-14)
    assert np.allclose([ang.x, ang.y, ang.z], C.euler_rates_to_body_rates(phi, theta, dphi, dtheta, dpsi),
                       rtol=0, atol=1e-14)
    assert all(type(f) is float for f in (lin.x, ang.z, m.pose.pose.position.x))   # what the codec packs


def test_euler_rates_vs_body_rates_nontrivial():
    phi, theta = 0.4, 0.3
    p, q, r = C.euler_rates_to_body_rates(phi, theta, 0.0, 0.0, 1.0)
    assert np.allclose([p, q, r], [-math.sin(theta), math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta)])
    assert np.allclose(C.body_rates_to_euler_rates(phi, theta, p, q, r), (0, 0, 1))


def test_pose_stamped():
    x = random_state()
    m = C.state_to_pose_stamped(x, 5, "odom")
    assert np.allclose(C.pose_stamped_to_position_euler(m), [x[6], x[8], x[10], x[0], x[2], x[4]])


def test_trajectory_roundtrip_and_yaw_quaternion():
    x = random_state()
    m = C.reference_to_trajectory(x, 10, "odom", accel=[0.1, 0.2, 0.3])
    assert len(m.points) == 1 and len(m.points[0].transforms) == 1
    assert m.points[0].accelerations[0].linear.z == 0.3
    assert np.allclose(C.trajectory_to_reference(m), x)
    yaw_only = np.zeros(12)
    yaw_only[4] = 0.7
    r = C.reference_to_trajectory(yaw_only, 0).points[0].transforms[0].rotation
    assert np.allclose([r.x, r.y, r.z, r.w], [0, 0, math.sin(0.35), math.cos(0.35)])


def test_wrench_roundtrip_and_layout():
    u = np.array([9.81, 0.1, -0.2, 0.05])
    m = C.command_to_wrench(u, 0.25, 42, "quad1/base_link")
    assert isinstance(m, WrenchStamped)
    assert m.wrench.force.z == 9.81 and m.wrench.force.x == 0.0
    assert np.allclose([m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z], 0.25 * u[1:])
    assert np.allclose(C.wrench_to_command(m, 0.25), u)


def test_bad_shapes_rejected():
    with pytest.raises(ValueError, match="12"):
        C.state_to_odometry(np.zeros(11), 0)
    with pytest.raises(ValueError, match="4"):
        C.command_to_wrench(np.zeros(3), 0.2, 0)
    with pytest.raises(ValueError):
        C.quaternion_to_euler(0, 0, 0, 0)


def test_reuses_message():
    m = Odometry()
    out = C.state_to_odometry(np.ones(12) * 0.1, 0, msg=m)
    assert out is m and m.pose.pose.position.x == 0.1
