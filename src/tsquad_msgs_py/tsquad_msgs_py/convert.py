"""numpy <-> ROS messages, written once for both runtimes.

State (docs/readings.md §1): ``x = (φ, φ̇, θ, θ̇, ψ, ψ̇, x, ẋ, y, ẏ, z, ż)``, world frame ENU,
attitude as ZYX Euler angles (R = Rz(ψ)·Ry(θ)·Rx(φ), body→world).

* ``nav_msgs/Odometry`` follows REP-105: pose in ``header.frame_id`` (world),
  twist in ``child_frame_id`` (body).  So the linear twist is ``Rᵀ·v_world`` and the
  angular twist is the body rate ``(p, q, r)``, obtained from the Euler rates
  with the ZYX kinematics (and inverted on the way back).
* ``trajectory_msgs/MultiDOFJointTrajectory`` reference (one point):
  ``transforms[0]`` = position + attitude quaternion (the yaw quaternion when
  φ_ref = θ_ref = 0); ``velocities[0].linear`` = world velocity;
  ``velocities[0].angular`` = the Euler-angle rates (φ̇, θ̇, ψ̇) of the reference;
  ``accelerations[0].linear`` = optional world acceleration.
* ``geometry_msgs/WrenchStamped`` command: ``u = (u1, u2, u3, u4)`` with u1 the
  total thrust [N] in ``force.z`` and ``torque = (l·u2, l·u3, l·u4)`` [N·m].
"""
from __future__ import annotations

import functools
import math

import numpy as np

from . import msg as M
from . import wire_bytes

IDX_PHI, IDX_THETA, IDX_PSI, IDX_X, IDX_Y, IDX_Z = 0, 2, 4, 6, 8, 10


# --- time ---------------------------------------------------------------------------------
def stamp_from_ns(ns: int, stamp=None):
    """builtin_interfaces/Time from integer nanoseconds (fills ``stamp`` if given)."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    if stamp is None:
        return M.Time(sec=int(sec), nanosec=int(nsec))
    stamp.sec, stamp.nanosec = int(sec), int(nsec)
    return stamp


def ns_from_stamp(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


# --- attitude -----------------------------------------------------------------------------
def euler_to_quaternion(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """ZYX Euler angles (roll φ, pitch θ, yaw ψ) -> unit quaternion ``(x, y, z, w)``."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def quaternion_to_euler(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """Quaternion ``(x, y, z, w)`` (normalized here) -> ZYX Euler ``(φ, θ, ψ)``, θ in [-π/2, π/2]."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n == 0.0:
        raise ValueError("zero quaternion")
    x, y, z, w = x / n, y / n, z / n, w / n
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return phi, theta, psi


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body -> world rotation R = Rz(ψ)·Ry(θ)·Rx(φ)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])


def euler_rates_to_body_rates(phi, theta, dphi, dtheta, dpsi) -> tuple[float, float, float]:
    """(φ̇, θ̇, ψ̇) -> body angular velocity (p, q, r) for ZYX angles."""
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    return (dphi - st * dpsi, cf * dtheta + sf * ct * dpsi, -sf * dtheta + cf * ct * dpsi)


def body_rates_to_euler_rates(phi, theta, p, q, r) -> tuple[float, float, float]:
    """Body (p, q, r) -> (φ̇, θ̇, ψ̇); singular at θ = ±π/2."""
    cf, sf, ct = math.cos(phi), math.sin(phi), math.cos(theta)
    if abs(ct) < 1e-12:
        raise ValueError("Euler rates undefined at theta = +-pi/2 (gimbal lock)")
    tt = math.sin(theta) / ct
    return (p + (q * sf + r * cf) * tt, q * cf - r * sf, (q * sf + r * cf) / ct)


def _state(x) -> np.ndarray:
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.shape != (12,):
        raise ValueError(f"state must have 12 elements (docs/readings.md §1), got shape {np.shape(x)}")
    return x


def _set_xyz(v, a, b, c):
    v.x, v.y, v.z = float(a), float(b), float(c)


def _set_quat(q, phi, theta, psi):
    q.x, q.y, q.z, q.w = euler_to_quaternion(phi, theta, psi)


# --- odometry / pose ----------------------------------------------------------------------
def state_to_odometry(x, stamp_ns: int, frame_id: str = "odom", child_frame_id: str = "base_link", msg=None):
    """12-state -> nav_msgs/Odometry (pose in world, twist in body frame, REP-105).

    v_body = Rᵀ(φ, θ, ψ)·v_world (:func:`rotation_matrix`) and the body rates of
    :func:`euler_rates_to_body_rates`, written out in Python floats: every plant tick builds one,
    and the 3×3 matrix with numpy scalars took ~58 µs of a 280 µs tick (``tests/msgs/test_convert.py``
    checks it against the matrix form)."""
    px, py, pz, qx, qy, qz, qw, lx, ly, lz, ax, ay, az = state_to_odometry_values(x)
    m = msg if msg is not None else M.Odometry()
    stamp_from_ns(stamp_ns, m.header.stamp)
    m.header.frame_id = frame_id
    m.child_frame_id = child_frame_id
    pos, q = m.pose.pose.position, m.pose.pose.orientation
    pos.x, pos.y, pos.z = px, py, pz
    q.x, q.y, q.z, q.w = qx, qy, qz, qw
    lin, ang = m.twist.twist.linear, m.twist.twist.angular
    lin.x, lin.y, lin.z = lx, ly, lz
    ang.x, ang.y, ang.z = ax, ay, az
    return m


def state_to_odometry_values(x) -> tuple:
    """12-state -> the 13 values of :func:`state_to_odometry`'s message, in Python floats: position
    x, y, z, orientation x, y, z, w, body linear velocity x, y, z, body rates x, y, z."""
    phi, dphi, theta, dtheta, psi, dpsi, px, vx, py, vy, pz, vz = _state(x).tolist()
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (px, py, pz, *euler_to_quaternion(phi, theta, psi),
            cp * ct * vx + sp * ct * vy - st * vz,              # the columns of R, dotted with v_world
            (cp * st * sf - sp * cf) * vx + (sp * st * sf + cp * cf) * vy + ct * sf * vz,
            (cp * st * cf + sp * sf) * vx + (sp * st * cf - cp * sf) * vy + ct * cf * vz,
            dphi - st * dpsi, cf * dtheta + sf * ct * dpsi, -sf * dtheta + cf * ct * dpsi)


_ZERO36 = (0.0,) * 36


@functools.cache
def _writer(type_name: str):
    return wire_bytes.stamped_writer(type_name)


def state_to_odometry_bytes(x, stamp_ns: int, frame_id: str = "odom", child_frame_id: str = "base_link") -> bytes:
    """:func:`state_to_odometry`'s message as its serialized sample (``wire_bytes.stamped_writer``;
    zero covariances), for ``publisher.publish(bytes)`` on either runtime: the plant's 100 Hz output."""
    v = state_to_odometry_values(x)
    return _writer("nav_msgs/msg/Odometry")(stamp_ns, frame_id, (*v[:7], *_ZERO36, *v[7:], *_ZERO36),
                                            (child_frame_id,))


def odometry_to_state(msg) -> np.ndarray:
    """nav_msgs/Odometry -> 12-state (inverse of :func:`state_to_odometry`).

    v_world = R(φ, θ, ψ)·v_body and the Euler rates of :func:`body_rates_to_euler_rates`, written
    out in scalars (the hot path of every controller: one array built, no 3×3 matrix; ~2 µs
    against ~4.5 µs with ``rotation_matrix``)."""
    pose = msg.pose.pose
    p, o = pose.position, pose.orientation
    tw = msg.twist.twist
    lin, ang = tw.linear, tw.angular
    return _odometry_state(p.x, p.y, p.z, o.x, o.y, o.z, o.w, lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)


#: where an Odometry's pose and twist lie in its flattened values (``codec.stamped_reader``):
#: pose.pose (7), pose.covariance (36), twist.twist (6), twist.covariance (36)
_ODOM_POSE, _ODOM_TWIST = slice(0, 7), slice(43, 49)


def odometry_values_to_state(v) -> np.ndarray:
    """An Odometry read from its bytes (``codec.stamped_reader``: the 85 float64 in wire order)
    -> the 12-state of :func:`odometry_to_state`, the same arithmetic."""
    return _odometry_state(*v[_ODOM_POSE], *v[_ODOM_TWIST])


def _odometry_state(px, py, pz, qx, qy, qz, qw, vx, vy, vz, wx, q, r) -> np.ndarray:
    phi, theta, psi = quaternion_to_euler(qx, qy, qz, qw)
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    if abs(ct) < 1e-12:
        raise ValueError("Euler rates undefined at theta = +-pi/2 (gimbal lock)")
    a = q * sf + r * cf
    return np.array([phi, wx + a * (st / ct), theta, q * cf - r * sf, psi, a / ct,
                     px, cp * ct * vx + (cp * st * sf - sp * cf) * vy + (cp * st * cf + sp * sf) * vz,
                     py, sp * ct * vx + (sp * st * sf + cp * cf) * vy + (sp * st * cf - cp * sf) * vz,
                     pz, -st * vx + ct * sf * vy + ct * cf * vz])


def state_to_pose_stamped(x, stamp_ns: int, frame_id: str = "odom", msg=None):
    s = _state(x).tolist()                      # Python floats: cheaper than numpy scalars per field
    m = msg if msg is not None else M.PoseStamped()
    stamp_from_ns(stamp_ns, m.header.stamp)
    m.header.frame_id = frame_id
    pos = m.pose.position
    pos.x, pos.y, pos.z = s[6], s[8], s[10]
    _set_quat(m.pose.orientation, s[0], s[2], s[4])
    return m


def pose_stamped_to_position_euler(msg) -> np.ndarray:
    """PoseStamped -> (x, y, z, φ, θ, ψ)."""
    p, o = msg.pose.position, msg.pose.orientation
    return pose_values_to_position_euler((p.x, p.y, p.z, o.x, o.y, o.z, o.w))


def pose_values_to_position_euler(v) -> np.ndarray:
    """A PoseStamped's 7 values as read from its bytes (x, y, z, quaternion x, y, z, w;
    ``codec.stamped_reader``) -> (x, y, z, φ, θ, ψ)."""
    return np.array([v[0], v[1], v[2], *quaternion_to_euler(v[3], v[4], v[5], v[6])])


# --- reference trajectory -----------------------------------------------------------------
def reference_to_trajectory(x_ref, stamp_ns: int, frame_id: str = "odom", accel=None, msg=None):
    """12-state reference -> MultiDOFJointTrajectory with one point (see module doc)."""
    (tx, ty, tz, qx, qy, qz, qw), vel_values, acc_values = _reference_point(x_ref, accel)
    m = msg if msg is not None else M.MultiDOFJointTrajectory()
    stamp_from_ns(stamp_ns, m.header.stamp)
    m.header.frame_id = frame_id
    tf, vel, acc = M.Transform(), M.Twist(), M.Twist()
    _set_xyz(tf.translation, tx, ty, tz)
    tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = qx, qy, qz, qw
    for tw, v in ((vel, vel_values), (acc, acc_values)):
        _set_xyz(tw.linear, *v[:3])
        _set_xyz(tw.angular, *v[3:])
    m.points = [M.MultiDOFJointTrajectoryPoint(transforms=[tf], velocities=[vel], accelerations=[acc])]
    return m


def _reference_point(x_ref, accel=None) -> tuple:
    """The one point of :func:`reference_to_trajectory` as (transform 7 values, velocity 6,
    acceleration 6; ``wire_bytes.trajectory_reader``'s order), Python floats."""
    phi, dphi, theta, dtheta, psi, dpsi, px, vx, py, vy, pz, vz = _state(x_ref).tolist()
    ax, ay, az = (0.0, 0.0, 0.0) if accel is None else np.asarray(accel, dtype=float).reshape(3).tolist()
    return ((px, py, pz, *euler_to_quaternion(phi, theta, psi)), (vx, vy, vz, dphi, dtheta, dpsi),
            (ax, ay, az, 0.0, 0.0, 0.0))


def reference_to_trajectory_bytes(x_ref, stamp_ns: int, frame_id: str = "odom", accel=None) -> bytes:
    """:func:`reference_to_trajectory`'s message as its serialized sample (``wire_bytes.trajectory_bytes``),
    for ``publisher.publish(bytes)`` on either runtime: the formation and leader nodes' 50 Hz output."""
    return wire_bytes.trajectory_bytes(stamp_ns, frame_id, *_reference_point(x_ref, accel))


def trajectory_to_reference(msg) -> np.ndarray:
    """First point of a MultiDOFJointTrajectory -> 12-state reference."""
    _stamp, _frame, tf, vel, _acc = wire_bytes.trajectory_values(msg)
    return trajectory_values_to_reference(tf, vel)


def trajectory_values_to_reference(tf, vel) -> np.ndarray:
    """The first point of a MultiDOFJointTrajectory as ``wire_bytes.trajectory_reader`` reads it (its
    transform's 7 values, its velocity's 6 or None) -> 12-state reference (zero rates without a
    velocity). ValueError without a transform."""
    if tf is None:
        raise ValueError("MultiDOFJointTrajectory has no point/transform")
    tx, ty, tz, qx, qy, qz, qw = tf
    phi, theta, psi = quaternion_to_euler(qx, qy, qz, qw)
    if vel is None:
        return np.array([phi, 0.0, theta, 0.0, psi, 0.0, tx, 0.0, ty, 0.0, tz, 0.0])
    vx, vy, vz, wx, wy, wz = vel
    return np.array([phi, wx, theta, wy, psi, wz, tx, vx, ty, vy, tz, vz])


# --- command ------------------------------------------------------------------------------
def command_to_wrench(u, l: float, stamp_ns: int, frame_id: str = "base_link", msg=None):  # noqa: E741 (l: arm length)
    """u = (u1 thrust [N], u2, u3, u4) -> WrenchStamped: force.z = u1, torque = (l·u2, l·u3, l·u4)."""
    u = np.asarray(u, dtype=float).reshape(-1)
    if u.shape != (4,):
        raise ValueError(f"command must have 4 elements (u1..u4), got shape {u.shape}")
    m = msg if msg is not None else M.WrenchStamped()
    stamp_from_ns(stamp_ns, m.header.stamp)
    m.header.frame_id = frame_id
    _set_xyz(m.wrench.force, 0.0, 0.0, u[0])
    _set_xyz(m.wrench.torque, l * u[1], l * u[2], l * u[3])
    return m


def command_to_wrench_bytes(u, l: float, stamp_ns: int, frame_id: str = "base_link") -> bytes:  # noqa: E741 (l: arm length)
    """:func:`command_to_wrench`'s message as its serialized sample (``wire_bytes.stamped_writer``):
    the controller's 100 Hz output."""
    u = np.asarray(u, dtype=float).reshape(-1)
    if u.shape != (4,):
        raise ValueError(f"command must have 4 elements (u1..u4), got shape {u.shape}")
    u1, u2, u3, u4 = u.tolist()
    return _writer("geometry_msgs/msg/WrenchStamped")(stamp_ns, frame_id, (0.0, 0.0, u1, l * u2, l * u3, l * u4))


def wrench_to_command(msg, l: float) -> np.ndarray:  # noqa: E741 (l: arm length)
    """WrenchStamped -> u = (force.z, torque.x/l, torque.y/l, torque.z/l)."""
    f, t = msg.wrench.force, msg.wrench.torque
    return wrench_values_to_command((f.x, f.y, f.z, t.x, t.y, t.z), l)


def wrench_values_to_command(w, l: float) -> np.ndarray:  # noqa: E741 (l: arm length)
    """A WrenchStamped read from its bytes (force x, y, z, torque x, y, z; ``codec.stamped_reader``)
    -> u of :func:`wrench_to_command`."""
    if l == 0:
        raise ValueError("arm length l must be non-zero")
    return np.array([w[2], w[3] / l, w[4] / l, w[5] / l])


# --- TF (tf2_msgs/TFMessage on /tf) --------------------------------------------------------
def state_to_transform(x, stamp_ns: int, frame_id: str = "map", child_frame_id: str = "base_link", msg=None):
    """12-state -> geometry_msgs/TransformStamped ``frame_id -> child_frame_id``: translation =
    position, rotation = the ZYX attitude quaternion (the same pose as :func:`state_to_odometry`'s).
    For ``/tf`` put one per vehicle in a ``TFMessage(transforms=[...])``."""
    s = _state(x)
    m = msg if msg is not None else M.TransformStamped()
    stamp_from_ns(stamp_ns, m.header.stamp)
    m.header.frame_id = frame_id
    m.child_frame_id = child_frame_id
    _set_xyz(m.transform.translation, s[6], s[8], s[10])
    _set_quat(m.transform.rotation, s[0], s[2], s[4])
    return m


def states_to_tf_message(states, stamp_ns: int, child_frame_ids, frame_id: str = "map", msg=None):
    """(N, 12) states -> tf2_msgs/TFMessage with one transform per vehicle (reuses ``msg``'s
    transforms when their count matches, so a 100 Hz broadcaster allocates nothing)."""
    states = np.asarray(states, dtype=float).reshape(-1, 12)
    if len(child_frame_ids) != len(states):
        raise ValueError(f"{len(states)} states but {len(child_frame_ids)} child frame ids")
    m = msg if msg is not None else M.TFMessage()
    if len(m.transforms) != len(states):
        m.transforms = [M.TransformStamped() for _ in states]
    for t, s, child in zip(m.transforms, states, child_frame_ids):
        state_to_transform(s, stamp_ns, frame_id, child, msg=t)
    return m
