"""Kinematics identities and frame round trips."""

import math

from hypothesis import given, strategies as st
from marine_dp.core import kinematics as kin
import numpy as np

angles = st.floats(-20.0, 20.0, allow_nan=False)
finite = st.floats(-1e3, 1e3, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)


@given(angles)
def test_rotation_is_orthogonal_with_unit_determinant(psi):
    J = kin.rotation(psi)
    np.testing.assert_allclose(J.T @ J, np.eye(3), atol=1e-12)
    assert math.isclose(np.linalg.det(J), 1.0, abs_tol=1e-12)


@given(angles, st.floats(-5.0, 5.0))
def test_rotation_derivative_is_J_times_S(psi, r):
    # J(psi(t)) with psi_dot = r: central difference against J S(r).
    h = 1e-6
    J_dot = (kin.rotation(psi + r * h) - kin.rotation(psi - r * h)) / (2 * h)
    np.testing.assert_allclose(J_dot, kin.rotation(psi) @ kin.skew(r), atol=1e-6)
    np.testing.assert_array_equal(kin.skew(r).T, -kin.skew(r))


@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = float(kin.wrap_angle(a))
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-9)


@given(angles)
def test_quaternion_yaw_round_trip(yaw):
    q = kin.quaternion_from_yaw(yaw)
    assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)
    back = kin.yaw_from_quaternion(*q)
    assert math.isclose(float(kin.wrap_angle(back - yaw)), 0.0, abs_tol=1e-9)


@given(vec3, st.sampled_from(kin.FRAME_CONVENTIONS))
def test_wire_round_trips(v, convention):
    v = np.array(v)
    pose = kin.pose_from_wire(kin.pose_to_wire(v, convention), convention)
    np.testing.assert_allclose(pose[:2], v[:2])
    assert math.isclose(float(kin.wrap_angle(pose[2] - v[2])), 0.0, abs_tol=1e-9)
    np.testing.assert_allclose(kin.rate_from_wire(kin.rate_to_wire(v, convention), convention),
                               v)
    np.testing.assert_allclose(kin.body_from_wire(kin.body_to_wire(v, convention), convention),
                               v)


@given(st.floats(-math.pi, math.pi), vec3)
def test_enu_flu_conversion_is_consistent_with_kinematics(psi_ned, nu_frd):
    # The world velocity J(psi) nu computed in NED/FRD, converted to ENU, equals the one
    # computed in ENU/FLU with the converted yaw and body velocity.
    nu_frd = np.array(nu_frd)
    eta_dot_ned = kin.rotation(psi_ned) @ nu_frd
    yaw_enu = kin.eta_ned_to_enu([0.0, 0.0, psi_ned])[2]
    nu_flu = kin.body_frd_to_flu(nu_frd)
    eta_dot_enu = kin.rotation(yaw_enu) @ nu_flu
    np.testing.assert_allclose(kin.rate_ned_to_enu(eta_dot_ned), eta_dot_enu, atol=1e-9)


def test_known_directions():
    # Heading north in NED (psi = 0) is yaw = pi/2 in ENU; north is +y in ENU.
    np.testing.assert_allclose(kin.eta_ned_to_enu([5.0, 2.0, 0.0]), [2.0, 5.0, math.pi / 2])
    np.testing.assert_allclose(kin.body_frd_to_flu([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    assert kin.frame_ids('ned') == ('odom_ned', 'base_link_frd')
