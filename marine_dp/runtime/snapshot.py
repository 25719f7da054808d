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
The controller's snapshot: what it has learned, kept on disk for a restart.

``dp_controller`` with ``snapshot.file`` writes its adaptive state (the paper's law:
theta_hat and the Fourier weights W; the PID: its integral) there every
``snapshot.period`` of its steps' stamps, atomically: a temporary file in the same
directory, flushed and synced, then renamed over the old one, so a reader (the next
process, after a SIGKILL or the OOM killer) finds the last whole snapshot or the one
before, never half of one.

At start the node resumes a snapshot instead of theta0 only if it is of the same vessel
(:data:`VESSEL`: the nominal model theta0 and the limits the tuner takes from the vessel)
and the same controller configuration (every other parameter but those of
:data:`PROTOCOL`, which change how the node talks, not what the estimates mean), at most
``snapshot.max_age`` old on the wall clock, finite, of the controller's shapes and within
its safety limits.  Otherwise it says why in one line and starts from theta0.

The file is JSON (a few hundred numbers), each float written so that it reads back to
the same bits.
"""

import json
import math
import os
import time

from marine_dp.core.controller import adaptive_state, restore_adaptive_state
from marine_dp.core.errors import ConfigError

FORMAT = 'marine_dp dp_controller snapshot'
VERSION = 1
#: The parameters that say which vessel the estimates were learned on.
VESSEL = ('theta0', 'safety.max_wrench', 'safety.max_tracking_error')
#: The parameters that change how the node runs and talks, not what its estimates mean.
PROTOCOL = ('frame_convention', 'time_mode', 'world_frame_id', 'body_frame_id',
            'diagnostics_period', 'executor', 'realtime_priority', 'autostart',
            'input_timeout', 'tuning_decimation', 'realtime_trigger',
            'exit_on_simulation_done', 'require_reference', 'actuation_feedback',
            'feedforward.timeout', 'safety.health_window', 'safety.anti_windup_threshold',
            'snapshot.file', 'snapshot.period', 'snapshot.max_age')
_MAX_BYTES = 1 << 20  # a snapshot is a few kB; a larger file is not one


class SnapshotRefused(Exception):
    """A snapshot that is not resumed; the message says why."""


def _plain(value):
    """Return ``value`` as JSON has it (lists, floats, strings, bools)."""
    if isinstance(value, bool) or isinstance(value, str) or value is None:
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return float(value)


def identity(params):
    """
    Return ``(vessel, configuration)``: the parameters a snapshot must match.

    Parameters
    ----------
    params : dict
        Validated ``dp_controller`` parameters.

    Returns
    -------
    tuple of dict
        ``{name: value}`` of :data:`VESSEL`, and of every other parameter but those of
        :data:`PROTOCOL`.

    """
    vessel = {name: _plain(params[name]) for name in VESSEL}
    configuration = {name: _plain(value) for name, value in sorted(params.items())
                     if name not in VESSEL and name not in PROTOCOL}
    return vessel, configuration


def document(params, controller, stamp_ns, steps, wall=None):
    """Return the snapshot of ``controller`` (a dict, as the file holds it)."""
    vessel, configuration = identity(params)
    return {'format': FORMAT, 'version': VERSION,
            'written': time.time() if wall is None else float(wall),
            'stamp_ns': int(stamp_ns), 'steps': int(steps), 'pid': os.getpid(),
            'vessel': vessel, 'configuration': configuration,
            'state': {name: value.tolist()
                      for name, value in adaptive_state(controller).items()}}


def write_atomic(path, text):
    """
    Write ``text`` to ``path`` so that a reader sees the old file or the new, whole.

    A temporary file beside ``path`` (``.NAME.tmp``: one, whatever a killed writer left)
    is written, flushed and synced to disk, then renamed over ``path``
    (:func:`os.replace`, atomic on POSIX); the directory is synced after.

    Raises
    ------
    OSError
        If it cannot be written; ``path`` is then as it was.

    """
    directory = os.path.dirname(os.path.abspath(path))
    tmp = os.path.join(directory, f'.{os.path.basename(path)}.tmp')
    try:
        with open(tmp, 'w', encoding='utf-8') as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _differs(kind, have, want):
    """Return the first parameter whose value differs between ``have`` and ``want``."""
    if not isinstance(have, dict):
        return f'{kind} is not a table'
    for name in sorted(set(have) | set(want)):
        if name not in have:
            return f'written without {name}'
        if name not in want:
            return f'written with {name}, which this controller does not have'
        if have[name] != want[name]:
            return f'{name} was {have[name]!r}, is {want[name]!r}'
    return ''


def read(path, params, now=None):
    """
    Return the snapshot at ``path`` if this controller may resume it, else raise.

    Parameters
    ----------
    path : str
        The ``snapshot.file``.
    params : dict
        This controller's validated ``dp_controller`` parameters.
    now : float, optional
        Wall clock (s since the epoch); default now.

    Raises
    ------
    FileNotFoundError
        If there is none.
    SnapshotRefused
        Naming what is wrong: not a snapshot, another vessel, another configuration,
        too old.

    """
    try:
        with open(path, 'rb') as f:
            data = f.read(_MAX_BYTES + 1)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise SnapshotRefused(f'cannot be read ({exc.strerror or exc})') from None
    if len(data) > _MAX_BYTES:
        raise SnapshotRefused(f'is over {_MAX_BYTES} bytes: not a snapshot')
    try:
        doc = json.loads(data.decode('utf-8'))
    except (UnicodeDecodeError, ValueError) as exc:
        raise SnapshotRefused(f'is not a snapshot (not JSON: {exc})') from None
    except RecursionError:
        raise SnapshotRefused('is not a snapshot (nested too deep)') from None
    if not isinstance(doc, dict) or doc.get('format') != FORMAT:
        raise SnapshotRefused('is not a snapshot (no format line of one)')
    if doc.get('version') != VERSION:
        raise SnapshotRefused(f'is of version {doc.get("version")!r}, this reads {VERSION}')
    vessel, configuration = identity(params)
    why = _differs('vessel', doc.get('vessel'), vessel)
    if why:
        raise SnapshotRefused(f'is of another vessel ({why})')
    why = _differs('configuration', doc.get('configuration'), configuration)
    if why:
        raise SnapshotRefused(f'is of another controller configuration ({why})')
    written = doc.get('written')
    if not isinstance(written, (int, float)) or not math.isfinite(written):
        raise SnapshotRefused('has no time of writing')
    age = (time.time() if now is None else now) - written
    if age > params['snapshot.max_age']:
        raise SnapshotRefused(f'is {age:.1f} s old (snapshot.max_age '
                              f"{params['snapshot.max_age']:g} s)")
    if not isinstance(doc.get('state'), dict):
        raise SnapshotRefused('has no state table')
    doc['age'] = age
    return doc


class SnapshotKeeper:
    """
    Write a controller's snapshot every ``snapshot.period``; resume one at start.

    Parameters
    ----------
    params : dict
        Validated ``dp_controller`` parameters; ``snapshot.file`` '' keeps none.

    """

    def __init__(self, params):
        self.params = params
        self.path = params['snapshot.file']
        self.period_ns = int(round(params['snapshot.period'] * 1e9))
        self.next_ns = None
        self.written = 0
        self.failures = 0
        self.last_failure = ''
        self.started = 'no snapshot.file: from theta0'
        if self.path:
            directory = os.path.dirname(os.path.abspath(self.path))
            try:
                os.makedirs(directory, exist_ok=True)
            except OSError as exc:
                raise ConfigError('snapshot.file', f'its directory {directory} cannot be '
                                                   f'made ({exc.strerror or exc})') from None
            if os.path.isdir(self.path):
                raise ConfigError('snapshot.file', f'{self.path} is a directory')

    @property
    def enabled(self):
        """Return True with a ``snapshot.file``."""
        return bool(self.path)

    def resume(self, supervisor, now=None):
        """
        Resume the snapshot into ``supervisor``'s controller, if it may be.

        A refused snapshot is renamed to ``snapshot.file`` + ``.refused``, so that the
        snapshots this controller writes do not overwrite it.

        Returns
        -------
        tuple
            ``(outcome, line)``: outcome 'off' (no ``snapshot.file``), 'none' (no
            snapshot there yet), 'refused' or 'resumed'; line the one line to log.

        """
        if not self.enabled:
            return 'off', self.started
        where = f'snapshot.file {self.path}'
        try:
            doc = read(self.path, self.params, now)
            controller = supervisor.controller
            before = adaptive_state(controller)
            try:
                restore_adaptive_state(controller, doc['state'])
            except ValueError as exc:
                raise SnapshotRefused(f'does not fit the controller: {exc}') from None
            bad = supervisor.implausible()
            if bad:
                restore_adaptive_state(controller, before)
                raise SnapshotRefused(f'is beyond the safety limits: {bad}')
        except FileNotFoundError:
            self.started = f'no snapshot yet at {self.path}: from theta0'
            return 'none', f'{where}: none yet, starting from theta0'
        except SnapshotRefused as exc:
            self.started = f'refused ({exc}): from theta0'
            kept = self.path + '.refused'
            try:
                os.replace(self.path, kept)
            except OSError:
                kept = ''
            line = f'{where} {exc}: not resumed, starting from theta0'
            return 'refused', line + (f' (kept as {kept})' if kept else '')
        self.started = (f"resumed ({doc['age']:.1f} s old, written by pid {doc.get('pid')} "
                        f"after {doc.get('steps')} steps)")
        return 'resumed', (f"{where}: resumed the adaptive estimates ({doc['age']:.1f} s "
                           f"old, written by process {doc.get('pid')} after "
                           f"{doc.get('steps')} steps)")

    def after_step(self, controller, stamp_ns, steps):
        """
        Write the snapshot if ``snapshot.period`` has passed since the last (by stamp).

        Returns
        -------
        str
            '' or the line to log when a write failed (the controller goes on).

        """
        if not self.enabled:
            return ''
        if self.next_ns is not None and stamp_ns < self.next_ns:
            return ''
        self.next_ns = stamp_ns + self.period_ns
        text = json.dumps(document(self.params, controller, stamp_ns, steps))
        try:
            write_atomic(self.path, text)
        except OSError as exc:
            self.failures += 1
            reason = exc.strerror or str(exc)
            first = reason != self.last_failure
            self.last_failure = reason
            return (f'snapshot.file {self.path}: cannot be written ({reason}); the '
                    'controller goes on without') if first else ''
        self.written += 1
        return ''

    def status_values(self):
        """Return ``[(key, value)]`` for diagnostics."""
        if not self.enabled:
            return []
        values = [('snapshot at start', self.started), ('snapshots written', str(self.written))]
        if self.failures:
            values.append(('snapshot write failures', f'{self.failures} ({self.last_failure})'))
        return values
