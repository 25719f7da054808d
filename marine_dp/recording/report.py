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
Turn recorded runs into the paper's tables and figures, without ROS.

``report BAG [BAG ...] [--output DIR] [--paper]`` reads each bag (messages decoded
from the bag's own ``ros2msg`` schemas), computes per DOF the max and L2 norm of z1,
the L2 norm of tau, the RMS and the final error, and writes ``metrics.md``,
``metrics.json`` and PNG figures like the paper's Figs. 1-4 (z1, z2, tau, theta_hat)
plus the disturbance against its estimate.  Several bags give Table 1 side by side,
labelled by the harmonic limit each controller reported on ``/diagnostics``.  A run on
thrusters adds the thrust of each thruster against its limits (commanded and, from
vessel_sim, actual; the limits as thrust_allocator reported them on ``/diagnostics``), the
achieved and applied wrench against the commanded one, and per thruster the peak thrust
and the share of commands at a limit.

z1 is recomputed from the recorded odometry and reference at every control step
(full rate), from the true pose (``ground_truth/odom``) when odom was a state estimator's
estimate (which ``fig11_estimate.png`` then draws against the truth); z2, theta_hat and
d_hat are the controller's own, published every ``tuning_decimation`` steps.
"""

import argparse
import functools
import json
import os
import sys
from types import SimpleNamespace

import numpy as np

from marine_dp.core import kinematics as kin
from marine_dp.core.controller import THETA_NAMES
from marine_dp.core.simulation import DOF, metrics
from marine_dp.recording.errors import BagError, reason
from marine_dp.recording.reader import open_bag
from marine_dp.recording.serde import cdr_codec, schema_decoder
from marine_dp.recording.layout import field_steps, read_columns, resolve
from marine_dp.recording.replay import point_stamps_ns, stamp_to_ns
from marine_dp.core.errors import exits_on_config_error

UNITS = {'x': 'm', 'y': 'm', 'psi': 'rad'}
TAU_UNITS = {'x': 'N', 'y': 'N', 'psi': 'N m'}


#: Topics the report reads, by their last parts (a namespace before them is allowed), in
#: the order they are matched, and what each is kept as.
TOPIC_KINDS = (('ground_truth/odom', 'truth'), ('sensors/gnss', 'gnss'),
               ('environment/wind', 'wind'), ('environment/wave_drift', 'drift'),
               ('environment/wave_elevation', 'elevation'), ('wrench/achieved', 'achieved'),
               ('wrench/applied', 'applied'), ('thrusters/command', 'thr_cmd'),
               ('thrusters/state', 'thr_state'), ('odom', 'odom'), ('reference', 'ref'),
               ('wrench', 'wrench'), ('disturbance', 'dist'),
               ('dp_controller/disturbance_estimate', 'dhat'), ('dp_controller/z2', 'z2'),
               ('dp_controller/theta_hat', 'theta'))


_POSE = ('pose.pose.position.x', 'pose.pose.position.y', 'pose.pose.orientation.x',
         'pose.pose.orientation.y', 'pose.pose.orientation.z', 'pose.pose.orientation.w')
_WRENCH = ('wrench.force.x', 'wrench.force.y', 'wrench.torque.z')


def _vector_row(stamp, v):
    return (stamp, v[0], v[1], v[2])


#: The kinds whose row is the header stamp and float64 fields: ``{kind: (fields,
#: row(stamp ns, [value of each field]) -> the row kept)}``, the one place that says what
#: the report keeps of them, whether a message is decoded or read by its layout.
FIELD_ROWS = {
    'odom': (_POSE + ('twist.twist.linear.x', 'twist.twist.linear.y', 'twist.twist.angular.z'),
             lambda s, v: (s, v[0], v[1], kin.yaw_from_quaternion(*v[2:6]), v[6], v[7], v[8])),
    'truth': (_POSE, lambda s, v: (s, v[0], v[1], kin.yaw_from_quaternion(*v[2:6]))),
    'gnss': (_POSE[:2], lambda s, v: (s, v[0], v[1], float('nan'))),  # a fix: no heading
    'elevation': (('point.z',), lambda s, v: (s, v[0], 0.0, 0.0)),
    'z2': (('vector.x', 'vector.y', 'vector.z'), _vector_row),
    **{k: (_WRENCH, _vector_row) for k in ('wrench', 'dist', 'dhat', 'wind', 'drift',
                                           'achieved', 'applied')},
}
_REF_POINT = ('translation.x', 'translation.y', 'rotation.x', 'rotation.y', 'rotation.z',
              'rotation.w')


def _layout_of(key, msg):
    """
    Return ``(fields, rows(stamp ns, values))`` of a message of a FIELD_ROWS kind or 'ref'.

    ``rows`` makes the rows kept of the message from its header stamp and the values of its
    float64 ``fields``; for a trajectory, a row per point, at the header stamp plus the
    point's ``time_from_start`` (as the message has them: every message read by this
    message's layout has the same).
    """
    if key != 'ref':
        fields, row = FIELD_ROWS[key]
        return fields, lambda stamp, v: [row(stamp, v)]
    start = stamp_to_ns(msg.header.stamp)
    offsets = [s - start for s in point_stamps_ns(msg)]
    fields = tuple(f'points[{i}].transforms[0].{f}' for i in range(len(offsets))
                   for f in _REF_POINT)

    def rows(stamp, v):
        return [(stamp + off, v[6 * i], v[6 * i + 1],
                 kin.yaw_from_quaternion(*v[6 * i + 2:6 * i + 6]))
                for i, off in enumerate(offsets)]
    return fields, rows


@functools.lru_cache(maxsize=64)
def _paths(fields):
    """Return the steps (names and indexes) of each of ``fields``."""
    return [field_steps(f) for f in fields]


def _kind(topic):
    """Return what the report keeps of ``topic`` (a key of TOPIC_KINDS), or None."""
    if topic == '/diagnostics':
        return 'diagnostics'
    for suffix, key in TOPIC_KINDS:
        if topic == suffix or topic.endswith('/' + suffix):
            return key
    return None


class Run:
    """The signals of one recorded run, in the model's frames (NED world, FRD body)."""

    def __init__(self, path):
        self.path = os.path.abspath(path)
        self.name = os.path.basename(self.path.rstrip(os.sep))
        try:
            self._read(path)
        except BagError:
            raise
        except Exception as exc:  # noqa: B902 - a hostile bag: whatever its content made of it
            raise BagError(path, f'is not a readable marine_dp run ({reason(exc)})') from None

    def _read(self, path):
        bag = open_bag(path)
        rows = {k: [] for k in ('odom', 'ref', 'wrench', 'z2', 'theta', 'dhat', 'dist',
                                'truth', 'gnss', 'wind', 'drift', 'elevation',
                                'achieved', 'applied', 'thr_cmd', 'thr_state')}
        self.harmonics = None
        self.thruster_names = []
        self.thruster_limits = {}  # name -> (lowest, highest) thrust (N), from /diagnostics
        self.sea = {}  # the simulator's wave parameters, from /diagnostics
        self.convention = None
        # Only the topics the report reads (/clock, the Fourier weights ... not), in log-time
        # order; a message read by its layout is not decoded (it gives the same row).
        kinds = {t: _kind(t) for t in bag.topics}
        messages = list(bag.messages([t for t, k in kinds.items() if k]))
        fast = _rows_by_layout(bag, messages, kinds)
        decoders = {}
        for m, row in zip(messages, fast):
            key = kinds[m.topic]
            if row is not None and (key != 'odom' or self.convention is not None):
                rows[key].extend(row)
                continue
            decode = decoders.get(m.schema.id)
            if decode is None:
                decode = decoders[m.schema.id] = schema_decoder(m.schema)
            self._take(key, m.log_time, decode(m.data), rows)
        if not rows['odom'] or not rows['wrench']:
            raise BagError(path, 'has no odom or wrench messages: not a marine_dp run')
        self.convention = self.convention or 'enu'
        self._arrays(rows)

    def _take(self, key, log_time, msg, rows):
        """Keep what the report needs of one message of kind ``key`` (:func:`_kind`)."""
        if key == 'odom' and self.convention is None:
            self.convention = 'ned' if 'ned' in msg.header.frame_id else 'enu'
        if key in FIELD_ROWS or key == 'ref':
            fields, make = _layout_of(key, msg)
            values = [resolve(msg, path) for path in _paths(fields)]
            rows[key].extend(make(stamp_to_ns(msg.header.stamp), values))
        elif key in ('thr_cmd', 'thr_state'):
            self.thruster_names = self.thruster_names or list(msg.name)
            if list(msg.name) == self.thruster_names:
                rows[key].append((stamp_to_ns(msg.header.stamp), *msg.effort))
        elif key == 'theta':
            rows['theta'].append((log_time, *msg.data))
        elif key == 'diagnostics':
            for status in msg.status:
                if status.name.endswith('dp_controller'):
                    for kv in status.values:
                        if kv.key == 'harmonics':
                            self.harmonics = int(kv.value)
                elif status.name.endswith('vessel_sim'):
                    for kv in status.values:
                        if kv.key.startswith('waves.'):
                            self.sea[kv.key] = float(kv.value)
                elif status.name.endswith('thrust_allocator'):
                    self._take_limits(status.values)

    def _take_limits(self, values):
        found = {}
        for kv in values:
            bound, _, rest = kv.key.partition(' ')
            if bound in ('f_min', 'f_max') and rest.endswith(' (N)'):
                found.setdefault(rest[:-4], {})[bound] = float(kv.value)
        for name, b in found.items():
            if set(b) == {'f_min', 'f_max'}:
                self.thruster_limits[name] = (b['f_min'], b['f_max'])

    def _arrays(self, rows):
        conv = self.convention
        odom = _unique(np.array(rows['odom']))
        self.t0 = odom[0, 0]
        self.t = (odom[:, 0] - self.t0) * 1e-9
        self.eta = _columns(kin.pose_from_wire, odom[:, 1:4], conv)
        self.nu = _columns(kin.body_from_wire, odom[:, 4:7], conv)
        # With a state estimator, odom is its estimate: the errors are the true pose's.
        self.estimated = None
        if rows['truth']:
            truth = _unique(np.array(rows['truth']))
            at = _match(odom[:, 0], truth[:, 0])
            if np.all(at >= 0):
                true_eta = _columns(kin.pose_from_wire, truth[at, 1:4], conv)
                if not np.array_equal(true_eta, self.eta):
                    self.estimated, self.eta = self.eta, true_eta
        wrench = _unique(np.array(rows['wrench']))
        idx = _match(wrench[:, 0], odom[:, 0])
        keep = idx >= 0
        self.tau = np.full((self.t.size, 3), np.nan)
        self.tau[idx[keep]] = _columns(kin.body_from_wire, wrench[keep, 1:4], conv)
        if rows['ref']:
            ref = _unique(np.array(rows['ref']))
            eta_d = _columns(kin.pose_from_wire, ref[:, 1:4], conv)
            eta_d[:, 2] = np.unwrap(eta_d[:, 2])
            self.eta_d = np.column_stack([np.interp(odom[:, 0], ref[:, 0], eta_d[:, i])
                                          for i in range(3)])
        else:
            self.eta_d = np.repeat(self.eta[:1], self.t.size, axis=0)
        z1 = self.eta - self.eta_d
        z1[:, 2] = kin.wrap_angle(z1[:, 2])
        self.z1 = z1
        answered = ~np.isnan(self.tau[:, 0])
        self.answered = answered

        def series(key, convert):
            if not rows[key]:
                return np.zeros(0), np.zeros((0, 3))
            a = np.array(rows[key])
            values = a[:, 1:4]
            return ((a[:, 0] - self.t0) * 1e-9,
                    values if convert is None else _columns(convert, values, conv))
        self.z2_t, self.z2 = series('z2', kin.body_from_wire)
        self.dhat_t, self.dhat = series('dhat', kin.body_from_wire)
        self.dist_t, self.dist = series('dist', kin.body_from_wire)
        self.truth_t, self.truth = series('truth', kin.pose_from_wire)
        self.gnss_t, self.gnss = series('gnss', kin.pose_from_wire)
        self.wind_t, self.wind = series('wind', kin.body_from_wire)
        self.drift_t, self.drift = series('drift', kin.body_from_wire)
        self.elevation_t, elevation = series('elevation', None)
        self.elevation = elevation[:, 0]
        self.achieved_t, self.achieved = series('achieved', kin.body_from_wire)
        self.applied_t, self.applied = series('applied', kin.body_from_wire)
        n = len(self.thruster_names)
        for key in ('thr_cmd', 'thr_state'):
            a = _unique(np.array(rows[key])) if rows[key] else np.zeros((0, n + 1))
            setattr(self, key + '_t', (a[:, 0] - self.t0) * 1e-9)
            setattr(self, key, a[:, 1:])
        if rows['theta']:
            a = np.array(rows['theta'])
            self.theta_t, self.theta = (a[:, 0] - self.t0) * 1e-9, a[:, 1:]
        else:
            self.theta_t, self.theta = np.zeros(0), np.zeros((0, 9))

    def metrics(self):
        """Per-DOF metrics over the control steps that have a wrench (as the core's)."""
        ok = self.answered
        return metrics(SimpleNamespace(t=self.t[ok], z1=self.z1[ok], tau=self.tau[ok]))

    def thruster_metrics(self):
        """
        Per thruster: its limits, the peak commanded |thrust| and the share at a limit.

        A command counts as at a limit within 1e-6 of it (relative); the limits are
        None when the bag has no thrust_allocator diagnostics.
        """
        out = {}
        for i, name in enumerate(self.thruster_names):
            f = self.thr_cmd[:, i]
            low, high = self.thruster_limits.get(name, (None, None))
            share = None
            if high is not None and f.size:
                tol = 1e-6 * max(high, -low)
                at_low = (f <= low + tol) if low < 0 else np.zeros(f.size, bool)
                share = float(np.mean((f >= high - tol) | at_low))
            out[name] = {'f_min': low, 'f_max': high,
                         'peak': float(np.abs(f).max()) if f.size else None,
                         'share_at_limit': share}
        return out


def _rows_by_layout(bag, messages, kinds):
    """
    Return the rows of each of ``messages`` read by its layout, or None: decode it.

    For each topic of a FIELD_ROWS kind or 'ref', and each length of its messages:
    :func:`~marine_dp.recording.layout.read_columns` over them all, by rosbags' codec of
    the bag's own definition of the type and the layout of the first (:func:`_layout_of`).
    A message it leaves (or every message of a type rosbags cannot read) is None.
    """
    out = [None] * len(messages)
    groups = {}
    for i, m in enumerate(messages):
        key = kinds[m.topic]
        if key in FIELD_ROWS or key == 'ref':
            groups.setdefault((m.topic, len(m.data)), []).append(i)
    codecs = {}
    for (topic, _), where in groups.items():
        if topic not in codecs:
            codecs[topic] = cdr_codec(bag.topics[topic], bag.definitions[topic])
        codec = codecs[topic]
        if codec is None:
            continue
        try:
            fields, rows = _layout_of(kinds[topic], codec[0](messages[where[0]].data))
        except Exception:  # noqa: B902 - rosbags refused it, no transform ...: decoded whole
            continue
        read, stamps, values = read_columns([messages[i].data for i in where], *codec,
                                            'header.stamp', fields)
        for j, stamp, v in zip(read.tolist(), stamps.tolist(), values.tolist()):
            out[where[j]] = rows(stamp, v)
    return out


def _columns(convert, rows, convention):
    """Return ``convert`` (a kinematics ``*_from_wire``) of each row of ``rows`` (N, 3)."""
    return convert(rows.T, convention).T.reshape(-1, 3)


def _unique(a):
    """Keep the first row of each stamp (a lockstep resend repeats a step), sorted."""
    _, first = np.unique(a[:, 0], return_index=True)
    return a[np.sort(first)]


def _match(stamps, reference):
    """Index into ``reference`` of each stamp, or -1."""
    pos = np.searchsorted(reference, stamps)
    pos = np.clip(pos, 0, reference.size - 1)
    return np.where(reference[pos] == stamps, pos, -1)


# --- output ------------------------------------------------------------------------------

def metrics_markdown(runs):
    """Return the metrics of ``runs`` as a Markdown table (one block of rows per run)."""
    lines = ['| run | h | DOF | max z1 | L2 z1 | L2 tau | RMS z1 | final z1 |',
             '|-----|---|-----|--------|-------|--------|--------|----------|']
    for run in runs:
        m = run.metrics()
        for d in DOF:
            r = m[d]
            lines.append(f'| {run.name} | {run.harmonics} | {d} ({UNITS[d]}) | '
                         f'{r["max_z1"]:.4f} | {r["l2_z1"]:.4f} | {r["l2_tau"]:.4f} | '
                         f'{r["rms_z1"]:.4f} | {r["final_z1"]:.2e} |')
    return '\n'.join(lines)


def thrusters_markdown(runs):
    """Return the thruster table of ``runs`` (empty when none ran on thrusters)."""
    lines = []
    for run in runs:
        for name, m in run.thruster_metrics().items():
            limits = ('?' if m['f_max'] is None
                      else f'{m["f_min"]:.6g} .. {m["f_max"]:.6g}')
            share = '?' if m['share_at_limit'] is None else f'{100 * m["share_at_limit"]:.1f} %'
            peak = '-' if m['peak'] is None else f'{m["peak"]:.6g}'
            lines.append(f'| {run.name} | {name} | {limits} | {peak} | {share} |')
    if not lines:
        return ''
    return '\n'.join(['| run | thruster | limits (N) | peak commanded thrust, abs (N) | '
                      'commands at a limit |', '|-----|----------|------------|------|------|']
                     + lines)


def figures(run, directory):
    """Write the PNG figures of one run into ``directory``; return their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    os.makedirs(directory, exist_ok=True)
    out = []
    labels = {'x': 'surge / x', 'y': 'sway / y', 'psi': 'yaw / psi'}

    def three(title, t, y, unit_of, fname, extra=None):
        extras = [] if extra is None else extra if isinstance(extra, list) else [extra]
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for i, d in enumerate(DOF):
            axes[i].plot(t, y[:, i], lw=1.0, label=title.split(':')[0])
            for style, (et, ey, label) in zip(('--', ':'), extras):
                axes[i].plot(et, ey[:, i], lw=1.0, ls=style, label=label)
            if extras:
                axes[i].legend(loc='upper right', fontsize=8)
            axes[i].set_ylabel(f'{labels[d]} [{unit_of[d]}]')
            axes[i].grid(True, alpha=0.3)
        axes[-1].set_xlabel('time [s]')
        fig.suptitle(f'{title} ({run.name}, h = {run.harmonics})')
        fig.tight_layout()
        path = os.path.join(directory, fname)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)

    ok = run.answered
    three('z1: tracking error (Fig. 1)', run.t, run.z1, UNITS, 'fig1_z1.png')
    if run.z2.size:
        vel = {'x': 'm/s', 'y': 'm/s', 'psi': 'rad/s'}
        three('z2: auxiliary error (Fig. 2)', run.z2_t, run.z2, vel, 'fig2_z2.png')
    three('tau: control input (Fig. 3)', run.t[ok], run.tau[ok], TAU_UNITS, 'fig3_tau.png')
    if run.theta.size:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        names = THETA_NAMES if run.theta.shape[1] == len(THETA_NAMES) else [
            f'theta[{i}]' for i in range(run.theta.shape[1])]
        for i, name in enumerate(names):
            ax.plot(run.theta_t, run.theta[:, i], lw=1.0, label=name)
        ax.set_xlabel('time [s]')
        ax.set_ylabel('estimate [kg, kg m, kg m^2; kg/s, ...]')
        ax.set_title(f'theta_hat: estimates of M and D entries (Fig. 4) ({run.name})')
        ax.legend(ncol=3, fontsize=8)
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        path = os.path.join(directory, 'fig4_theta_hat.png')
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    if run.dist.size:
        extra = (run.dhat_t, run.dhat, 'd_hat (estimate)') if run.dhat.size else None
        three('d: true disturbance against its estimate d_hat', run.dist_t, run.dist, TAU_UNITS,
              'fig5_disturbance.png', extra)
    if run.wind.size:
        extra = (run.drift_t, run.drift, 'wave drift') if run.drift.size else None
        three('wind: environmental forces over time (body frame)', run.wind_t, run.wind,
              TAU_UNITS, 'fig6_environment.png', extra)
    if run.elevation.size > 64 and {'waves.hs', 'waves.tp', 'waves.gamma'} <= set(run.sea):
        out.append(wave_spectrum_figure(run, directory, plt))
    if run.gnss.size:
        extra = (run.truth_t, run.truth, 'true position') if run.truth.size else None
        three('GNSS: measured against true position', run.gnss_t, run.gnss, UNITS,
              'fig8_measured_position.png', extra)
    if run.estimated is not None:
        three('estimate: the state estimator\'s pose against the true one', run.t,
              run.estimated, UNITS, 'fig11_estimate.png', (run.t, run.eta, 'true pose'))
    if run.thr_cmd.size:
        out.append(thruster_figure(run, directory, plt))
    if run.achieved.size:
        extra = [(run.achieved_t, run.achieved, 'achieved (allocation)')]
        if run.applied.size:
            extra.append((run.applied_t, run.applied, 'applied (thrusters)'))
        three('commanded wrench: against the achieved one', run.t[ok], run.tau[ok], TAU_UNITS,
              'fig10_achieved_wrench.png', extra)
    return out


def thruster_figure(run, directory, plt):
    """Plot each thruster's commanded and actual thrust against its limits."""
    names = run.thruster_names
    stats = run.thruster_metrics()
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.8 + 1.6 * len(names)), sharex=True,
                             squeeze=False)
    for i, name in enumerate(names):
        ax = axes[i, 0]
        ax.plot(run.thr_cmd_t, run.thr_cmd[:, i], lw=1.0, label='commanded')
        if run.thr_state.size:
            ax.plot(run.thr_state_t, run.thr_state[:, i], lw=1.0, ls='--', label='actual')
        m = stats[name]
        if m['f_max'] is not None:
            for bound in (m['f_min'], m['f_max']):
                ax.axhline(bound, color='r', lw=0.8, ls=':')
            ax.set_title(f'{name}: {100 * m["share_at_limit"]:.1f} % of commands at a limit '
                         f'(red: limits)', fontsize=9)
        ax.set_ylabel('thrust [N]')
        ax.grid(True, alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    axes[-1, 0].set_xlabel('time [s]')
    fig.suptitle(f'Thrust per thruster ({run.name})')
    fig.tight_layout()
    path = os.path.join(directory, 'fig9_thrusters.png')
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def wave_spectrum_figure(run, directory, plt):
    """Plot the recorded elevation's Welch spectrum against JONSWAP; return the path."""
    from scipy.signal import welch
    from marine_dp.core.environment import jonswap
    dt = float(np.median(np.diff(run.elevation_t)))
    f, s_f = welch(run.elevation, fs=1.0 / dt, nperseg=min(1024, run.elevation.size))
    omega = 2 * np.pi * f
    hs, tp, gamma = run.sea['waves.hs'], run.sea['waves.tp'], run.sea['waves.gamma']
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(omega, s_f / (2 * np.pi), lw=1.0, label='recorded elevation (Welch)')
    w = np.linspace(max(omega[1], 1e-3), omega[-1], 2000)
    ax.plot(w, jonswap(w, hs, tp, gamma), lw=1.5, ls='--',
            label=f'JONSWAP Hs {hs:g} m, Tp {tp:g} s, gamma {gamma:g}')
    ax.set_xlim(0, min(omega[-1], 4 * 2 * np.pi / tp))
    ax.set_xlabel('omega [rad/s]')
    ax.set_ylabel('S(omega) [m^2 s/rad]')
    ax.set_title(f'Wave spectrum ({run.name}; Hs of the record '
                 f'{4 * np.std(run.elevation):.3g} m)')
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path = os.path.join(directory, 'fig7_wave_spectrum.png')
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(bags, directory, with_figures=True):
    """
    Read ``bags`` and write metrics.md, metrics.json and figures into ``directory``.

    Returns
    -------
    tuple
        ``(runs, {run name: metrics})``.

    """
    runs = [Run(b) for b in bags]
    results = write_summary(runs, directory)
    if with_figures:
        for r in runs:
            figures(r, run_directory(directory, r, len(runs)))
    return runs, results


def run_directory(directory, run, count):
    """Where the figures of ``run`` go in a report of ``count`` runs."""
    return os.path.join(directory, run.name) if count > 1 else directory


def write_summary(runs, directory):
    """Write metrics.md and metrics.json of ``runs`` into ``directory``; return the metrics."""
    os.makedirs(directory, exist_ok=True)
    table = metrics_markdown(runs)
    results = {r.name: {'bag': r.path, 'harmonics': r.harmonics, 'metrics': r.metrics(),
                        'thrusters': r.thruster_metrics()} for r in runs}
    thrusters = thrusters_markdown(runs)
    with open(os.path.join(directory, 'metrics.md'), 'w', encoding='utf-8') as f:
        f.write(table + '\n' + (f'\n{thrusters}\n' if thrusters else ''))
    with open(os.path.join(directory, 'metrics.json'), 'w', encoding='utf-8') as f:
        json.dump(results, f, indent=2)
    return results


def paper_comparison(runs):
    """Return Tables 1 and 2 (ours beside the paper) from runs labelled by harmonics."""
    from marine_dp.core.paper import compare
    by_h = {r.harmonics: r.metrics() for r in runs if r.harmonics is not None}
    return compare(by_h)


@exits_on_config_error('marine_dp_report')
def main(argv=None):
    """Console entry point."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('bags', nargs='+')
    parser.add_argument('--output', default='report')
    parser.add_argument('--paper', action='store_true',
                        help="also print Tables 1 and 2 beside the paper's numbers")
    parser.add_argument('--no-figures', action='store_true')
    args = parser.parse_args(argv)
    try:
        runs, _ = write_report(args.bags, args.output, not args.no_figures)
    except BagError as exc:
        print(f'report: {exc}', file=sys.stderr)
        return 2
    print(metrics_markdown(runs))
    thrusters = thrusters_markdown(runs)
    if thrusters:
        print('\n' + thrusters)
    if args.paper:
        from marine_dp.core.paper import format_tables
        t1, t2 = paper_comparison(runs)
        print()
        print(format_tables(t1, t2))
    print(f'\nwrote {os.path.abspath(args.output)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
