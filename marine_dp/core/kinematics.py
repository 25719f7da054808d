# Copyright 2026 marine_dp authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
3-DOF kinematics and every frame conversion of the package, in one place.

The model and controller work in Fossen's frames: the world frame is NED (x north,
y east, yaw ``psi`` about down, clockwise seen from above, from north) and the body
frame is FRD (u forward, v starboard, r about down).  ROS (REP-103, REP-105) uses
ENU for the world and FLU for the body.  The functions below convert between
the two; they are the only place where a frame convention is encoded.

All angles are in radians, positions in metres, velocities in m/s and rad/s,
forces in N and moments in N m.
"""

import math

import numpy as np


def wrap_angle(angle):
    """
    Wrap an angle to the half-open interval [-pi, pi).

    Parameters
    ----------
    angle : float or array_like
        Angle(s) in rad.

    Returns
    -------
    float or numpy.ndarray
        The same angle(s) in [-pi, pi).

    """
    if isinstance(angle, float):  # the control law's scalar path: no numpy call overhead
        return (angle + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def rotation(psi):
    """
    Return J(psi), the rotation from the body frame to the world frame.

    Parameters
    ----------
    psi : float
        Yaw angle in rad.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        ``J`` with ``eta_dot = J @ nu`` (paper eq. 1); orthogonal, ``J.T == inv(J)``.

    """
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew(r):
    """
    Return S(r) of paper eq. (14), the skew matrix with ``J_dot = J @ S(r)``.

    Parameters
    ----------
    r : float
        Yaw rate in rad/s.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        Skew-symmetric ``S`` (``S.T == -S``).

    """
    return np.array([[0.0, -r, 0.0], [r, 0.0, 0.0], [0.0, 0.0, 0.0]])


def yaw_from_quaternion(x, y, z, w):
    """
    Return the yaw (rotation about z) of a unit quaternion, in rad.

    Roll and pitch are ignored: a 3-DOF surface vessel is assumed level.
    """
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw):
    """Return the unit quaternion (x, y, z, w) of a pure rotation ``yaw`` about z (rad)."""
    half = 0.5 * yaw
    return (0.0, 0.0, math.sin(half), math.cos(half))


def eta_ned_to_enu(eta):
    """
    Convert a pose [north, east, yaw_ned] to ENU [east, north, yaw_enu].

    ``yaw_enu = pi/2 - yaw_ned``, wrapped to [-pi, pi).  The map is its own inverse
    up to angle wrapping.  ``eta``: shape (3,), or (3, N) for N poses (a column each).
    """
    n, e, psi = eta
    return np.array([e, n, wrap_angle(0.5 * np.pi - psi)])


def eta_enu_to_ned(eta):
    """Convert a pose [east, north, yaw_enu] to NED [north, east, yaw_ned]."""
    return eta_ned_to_enu(eta)


def rate_ned_to_enu(eta_dot):
    """
    Convert a world-frame rate [north_dot, east_dot, yaw_ned_dot] to ENU.

    The same map converts second derivatives: it is linear.
    """
    n_dot, e_dot, psi_dot = eta_dot
    return np.array([e_dot, n_dot, -psi_dot])


def rate_enu_to_ned(eta_dot):
    """Convert an ENU world-frame rate [east_dot, north_dot, yaw_enu_dot] to NED."""
    return rate_ned_to_enu(eta_dot)


def body_frd_to_flu(vec):
    """
    Convert a 3-DOF body vector [surge, sway, yaw] from FRD to FLU.

    Applies to velocities (u, v, r) and to wrenches (X, Y, N) alike: sway and yaw
    change sign.  The map is its own inverse.  ``vec``: shape (3,), or (3, N).
    """
    a, b, c = vec
    return np.array([a, -b, -c])


def body_flu_to_frd(vec):
    """Convert a 3-DOF body vector [surge, sway, yaw] from FLU to FRD."""
    return body_frd_to_flu(vec)


#: Frame conventions a node can speak on the wire.
FRAME_CONVENTIONS = ('enu', 'ned')


def _wire_converter(to_enu, doc):
    """Return ``convert(value, convention)``: ``to_enu(value)`` on 'enu', a copy on 'ned'."""
    def convert(value, convention):
        return to_enu(value) if convention == 'enu' else np.array(value, float)
    convert.__doc__ = doc
    return convert


# Model (NED world, FRD body) to and from the wire convention ('enu': ENU world and FLU
# body, REP-103; 'ned': as the model), each through its *_ned_to_enu or *_enu_to_ned above.
pose_to_wire = _wire_converter(eta_ned_to_enu, 'Convert a model pose (NED) to the wire.')
pose_from_wire = _wire_converter(eta_enu_to_ned, "Convert a wire pose to the model's NED.")
rate_to_wire = _wire_converter(rate_ned_to_enu, 'Convert a world-frame rate (NED) to the wire.')
rate_from_wire = _wire_converter(rate_enu_to_ned, 'Convert a world-frame wire rate to NED.')
body_to_wire = _wire_converter(body_frd_to_flu,
                               "Convert a body vector (FRD) to the wire (FLU on 'enu').")
body_from_wire = _wire_converter(body_flu_to_frd, 'Convert a body vector on the wire to FRD.')


def frame_ids(convention):
    """
    Return (world, body) frame ids of a wire convention.

    'enu' gives ('odom', 'base_link') as REP-105 names them; 'ned' gives
    ('odom_ned', 'base_link_frd'), the names common in marine ROS packages.
    """
    if convention == 'enu':
        return 'odom', 'base_link'
    if convention == 'ned':
        return 'odom_ned', 'base_link_frd'
    raise ValueError(
        f'frame_convention: {convention!r} is not one of {FRAME_CONVENTIONS}')
