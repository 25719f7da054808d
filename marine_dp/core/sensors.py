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
The vessel's sensors: GNSS, gyrocompass, yaw-rate gyro, body velocity, waves, wind.

ROS-free and seeded (streams of ``environment.seed``), sampled on the simulator's time
grid, so lockstep runs stay deterministic.  Each sensor samples at its own rate (a sample
is due on the first simulation step at or after its time) and is delivered ``latency``
seconds later, stamped with the time it was taken.  What they see is the vessel's pose
with the first-order wave motion on it (the measured pose contains the wave-frequency
motion that a DP controller must not fight):

* GNSS: ``[x, y] + eta_WF[0:2] + b + w``, with ``b`` a slowly varying first-order
  Gauss-Markov bias per axis (``bias_sigma``, ``bias_time_constant``) and ``w`` white noise
  (``sigma``); no sample inside a dropout interval ``[start, start + duration)``.  The
  variance it reports is ``sigma^2 + bias_sigma^2`` per axis (the receiver cannot tell
  the bias from the position).
* gyrocompass: ``psi + eta_WF[2] + w`` wrapped to (-pi, pi], variance ``sigma^2``.
* yaw-rate gyro (optional, with the compass): ``r + w``.
* body velocity (optional, a DVL or a GNSS velocity in the body frame): ``[u, v] + w``.
* wave elevation (optional, a wave gauge at the hull, such as a bow-mounted radar gauge
  compensated for the vessel's own motion): ``zeta + w`` (m, up), the elevation at the
  vessel's origin; its noise draws from a stream of its own, so turning it on leaves the
  other sensors' noise as it was.
* apparent wind (optional, an anemometer on the mast): the air's velocity relative to the
  hull, ``[-u_rw, -v_rw] + w`` (m/s, body FRD; :func:`~marine_dp.core.environment.
  apparent_wind`), the wind of the simulator's sea with its gusts; a stream of its own too.
"""

from collections import deque
from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from marine_dp.core.environment import GaussMarkov
from marine_dp.core.errors import ConfigError
from marine_dp.core.kinematics import wrap_angle


class RunStreams:
    """
    The random streams of N runs, one generator each, drawn as one array per call.

    ``standard_normal()`` returns shape (N,): entry i is the next draw of run i's generator,
    the value its single run draws at that point.  Each generator is read ahead in blocks
    of ``block`` (a block of draws equals as many single draws, numpy's Generator fills an
    array one value after the other), so a batch costs one call per run every ``block``
    draws.  Only this object may draw from the generators.
    """

    def __init__(self, generators, block=256):
        self.generators = list(generators)
        self.block = int(block)
        self._buffer = np.empty((len(self.generators), 0))
        self._next = 0

    def standard_normal(self):
        """Return the next standard normal draw of every run, shape (N,)."""
        if self._next == self._buffer.shape[1]:
            self._buffer = np.array([g.standard_normal(self.block) for g in self.generators])
            self._next = 0
        self._next += 1
        return self._buffer[:, self._next - 1]


def _streams(seed, stream):
    """Return the generator of ``[seed, stream]``, or RunStreams of a sequence of seeds."""
    if np.ndim(seed) == 0:
        return np.random.default_rng([seed, stream])
    return RunStreams(np.random.default_rng([s, stream]) for s in seed)


class Measurement:
    """
    One sensor sample.

    ``kind`` ('gnss', 'compass', 'velocity', 'wave', 'wind'), the time it was taken ``t`` (s),
    ``value`` (a tuple, NED / FRD like the model) and ``variance`` (a tuple, one per value);
    the compass sample carries the gyro's ``rate`` and ``rate_variance`` (None without a gyro).
    """

    __slots__ = ('kind', 't', 'value', 'variance', 'rate', 'rate_variance')

    def __init__(self, kind, t, value, variance, rate=None, rate_variance=None):
        self.kind, self.t, self.value, self.variance = kind, t, value, variance
        self.rate, self.rate_variance = rate, rate_variance


class _Schedule:
    """Sample times ``n / rate`` on the step grid, and the latency queue."""

    def __init__(self, rate, latency, name, step_period):
        if not rate > 0.0:
            raise ConfigError(f'{name}.rate', f'must be > 0 Hz, got {rate}')
        if rate * step_period > 1.0 + 1e-9:
            raise ConfigError(f'{name}.rate', f'{rate} Hz is faster than the simulator '
                                              f'(step_period {step_period} s)')
        if not latency >= 0.0:
            raise ConfigError(f'{name}.latency', f'must be >= 0 s, got {latency}')
        self.period, self.latency = 1.0 / rate, float(latency)
        self.n = 0
        self.queue = deque()

    def due(self, t):
        """Return True (once) when the next sample time is at or before ``t``."""
        if t + 1e-9 >= self.n * self.period:
            self.n = math.floor((t + 1e-9) / self.period) + 1
            return True
        return False

    def deliver(self, t):
        """Pop the queued samples whose delivery time has come."""
        out = []
        while self.queue and self.queue[0].t + self.latency <= t + 1e-9:
            out.append(self.queue.popleft())
        return out


@dataclass(frozen=True)
class Channel:
    """
    One sensor's sampling and noise.

    Parameters
    ----------
    rate : float
        Samples per second (Hz), > 0 and no faster than the simulator's step.
    sigma : float
        Standard deviation of the white noise on each value (the value's units), >= 0; for
        the sensors of a batch, an array (N,) of the runs' (all zero or none).
    latency : float
        Delay from the sample's time to its delivery (s), >= 0.

    """

    rate: float
    sigma: float = 0.0
    latency: float = 0.0


@dataclass(frozen=True)
class SensorConfig:
    """
    The sensor suite's settings; ``None`` leaves an optional sensor out.

    Parameters
    ----------
    step_period : float
        The simulator's step (s): the grid samples are taken on.
    gnss, compass : Channel
        Position (m, NED) and heading (rad).
    gnss_bias_sigma : float
        Standard deviation of the GNSS's Gauss-Markov bias per axis (m), >= 0.
    gnss_bias_time_constant : float
        Its time constant (s).
    gnss_dropouts : tuple of (float, float)
        ``(start, duration)`` pairs (s): no GNSS sample in ``[start, start + duration)``.
    gyro_sigma : float or None
        Noise of the yaw-rate gyro that samples with the compass (rad/s); None: no gyro.
    velocity, wave, wind : Channel or None
        Body velocity (m/s, FRD), wave elevation (m, up), apparent wind (m/s, body FRD).
    prefix : str
        What the settings are called in an error: ``'{prefix}.gnss.rate'`` and so on.

    """

    step_period: float
    gnss: Channel
    compass: Channel
    gnss_bias_sigma: float = 0.0
    gnss_bias_time_constant: float = 1.0
    gnss_dropouts: tuple = ()
    gyro_sigma: Optional[float] = None
    velocity: Optional[Channel] = None
    wave: Optional[Channel] = None
    wind: Optional[Channel] = None
    prefix: str = 'sensors'


class Sensors:
    """
    The sensor suite of a :class:`SensorConfig`, seeded by ``seed``; see the module.

    ``sample(t, eta, nu, wave_motion)`` is called at every simulation step with the true
    state; it returns the measurements delivered at ``t``.  With a sequence of N seeds it
    is the sensors of N runs of one configuration (a batch): the same samples at the same
    times, each run's noise from its own seed's streams (:class:`RunStreams`), the values
    of each measurement arrays of shape (N,), and ``eta``, ``nu`` and the wave inputs
    given as sequences of such arrays.

    Raises
    ------
    ConfigError
        A rate, latency or noise out of range, or a dropout of negative duration, named as
        ``config.prefix`` and the sensor's field (``sensors.gnss.rate``).

    """

    def __init__(self, config, seed):
        c, step = config, config.step_period

        def name(sensor, key):
            return f'{c.prefix}.{sensor}.{key}'

        def schedule(sensor):
            ch = getattr(c, sensor)
            if ch is None:
                return None
            if not np.all(np.asarray(ch.sigma) >= 0.0):
                raise ConfigError(name(sensor, 'sigma'), f'must be >= 0, got {ch.sigma}')
            return _Schedule(ch.rate, ch.latency, f'{c.prefix}.{sensor}', step)

        self.gnss, self.compass = schedule('gnss'), schedule('compass')
        self.velocity = schedule('velocity')
        self.wave, self.wind = schedule('wave'), schedule('wind')
        self.gyro = c.gyro_sigma is not None
        for sensor, value in (('gnss', c.gnss_bias_sigma), ('gyro', c.gyro_sigma)):
            if value is not None and not value >= 0.0:
                key = 'bias_sigma' if sensor == 'gnss' else 'sigma'
                raise ConfigError(name(sensor, key), f'must be >= 0, got {value}')

        def sigma(ch):
            return 0.0 if ch is None else ch.sigma

        self.s_gnss, self.s_bias = c.gnss.sigma, c.gnss_bias_sigma
        self.s_psi, self.s_r = c.compass.sigma, c.gyro_sigma or 0.0
        self.s_vel, self.s_wave, self.s_wind = sigma(c.velocity), sigma(c.wave), sigma(c.wind)
        drops = [(float(a), float(d)) for a, d in c.gnss_dropouts]
        if any(not d >= 0.0 for _, d in drops):
            raise ConfigError(name('gnss', 'dropouts'), 'must be pairs [start, duration >= 0] '
                                                        f'(s), got {list(c.gnss_dropouts)}')
        self.dropouts = [(a, a + d) for a, d in drops]
        self._noise = _streams(seed, 4)
        self._wave_noise = _streams(seed, 6)
        self._wind_noise = _streams(seed, 7)
        bias_rng = _streams(seed, 5)
        self.bias = [GaussMarkov(0.0, self.s_bias, c.gnss_bias_time_constant, bias_rng,
                                 name('gnss', 'bias'))
                     for _ in range(2)]
        self._last_t = None

    def in_dropout(self, t):
        """Return True if GNSS is out at ``t``."""
        return any(a <= t < b for a, b in self.dropouts)

    def _w(self, sigma, rng=None):
        if not np.any(sigma > 0.0):  # a batch's per-run sigmas are all zero or none is
            return 0.0
        return sigma * (self._noise if rng is None else rng).standard_normal()

    def sample(self, t, eta, nu, wave, elevation=0.0, wind=None):
        """
        Take the samples due at ``t``; return the measurements delivered at ``t``.

        ``wave``: the first-order wave motion ``(x, y, psi)`` at ``t``, or a callable that
        returns it (called only when a position or heading sample is due); ``elevation``:
        the wave elevation (m) at ``t``, or a callable (called only when a wave sample is due);
        ``wind``: the apparent wind ``(x, y)`` (m/s, body FRD) at ``t``, or a callable, or
        None for a calm (``-u, -v``).
        """
        if self._last_t is not None:
            for b in self.bias:
                b.step(t - self._last_t)
        self._last_t = t
        gnss_due, compass_due = self.gnss.due(t), self.compass.due(t)
        if gnss_due or compass_due:
            w = wave() if callable(wave) else wave
            x, y, psi = eta[0] + w[0], eta[1] + w[1], eta[2] + w[2]
        if gnss_due and not self.in_dropout(t):
            var = self.s_gnss ** 2 + self.s_bias ** 2
            self.gnss.queue.append(Measurement(
                'gnss', t, (x + self.bias[0].value + self._w(self.s_gnss),
                            y + self.bias[1].value + self._w(self.s_gnss)), (var, var)))
        if compass_due:
            rate = rate_var = None
            heading = wrap_angle(psi + self._w(self.s_psi))
            if self.gyro:
                rate, rate_var = nu[2] + self._w(self.s_r), self.s_r ** 2
            self.compass.queue.append(Measurement('compass', t, (heading,),
                                                  (self.s_psi ** 2,), rate, rate_var))
        if self.velocity is not None and self.velocity.due(t):
            var = self.s_vel ** 2
            self.velocity.queue.append(Measurement(
                'velocity', t, (nu[0] + self._w(self.s_vel), nu[1] + self._w(self.s_vel)),
                (var, var)))
        if self.wave is not None and self.wave.due(t):
            zeta = elevation() if callable(elevation) else elevation
            self.wave.queue.append(Measurement('wave', t,
                                               (zeta + self._w(self.s_wave, self._wave_noise),),
                                               (self.s_wave ** 2,)))
        if self.wind is not None and self.wind.due(t):
            a = (-nu[0], -nu[1]) if wind is None else (wind() if callable(wind) else wind)
            var = self.s_wind ** 2
            self.wind.queue.append(Measurement(
                'wind', t, (a[0] + self._w(self.s_wind, self._wind_noise),
                            a[1] + self._w(self.s_wind, self._wind_noise)), (var, var)))
        out = self.gnss.deliver(t) + self.compass.deliver(t)
        if self.velocity is not None:
            out += self.velocity.deliver(t)
        if self.wave is not None:
            out += self.wave.deliver(t)
        if self.wind is not None:
            out += self.wind.deliver(t)
        return out
