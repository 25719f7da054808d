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

"""The package's errors, and the check that raises one: a leaf imports nothing of marine_dp."""

import numpy as np


class ConfigError(ValueError):
    """A configuration value is wrong; the message names the parameter and the problem."""

    def __init__(self, name, problem):
        super().__init__(f'{name}: {problem}')
        self.name = name
        self.problem = problem

    def __reduce__(self):
        """Pickle by ``(name, problem)``: the error crosses a process pool intact."""
        return type(self), (self.name, self.problem)


class NotInBatch(ConfigError):
    """A configuration the batch engine does not run (yet): run it one run at a time."""


class PlantDiverged(ArithmeticError):
    """The simulated plant's state is no longer finite: the simulator stops rather than lie."""


class NonFiniteInput(ValueError):
    """The pose, velocity or reference given to the law holds NaN or Inf."""


def require_finite(name, value):
    """Raise ConfigError naming ``name`` if ``value`` (a number or an array) holds NaN or Inf."""
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, f'must be finite, got {arr.tolist()}')


def require_vector(name, value, n, positive=False, nonnegative=False, when=''):
    """
    Return ``value`` as a float array of ``n`` entries, checked; else raise ConfigError.

    Finite always; ``positive``: every entry > 0 (the message adds ``when``, e.g. ' for
    controller.type pid'); ``nonnegative``: every entry >= 0.  The error names ``name``.
    """
    a = np.array(value, dtype=float).reshape(-1)
    if a.size != n:
        raise ConfigError(name, f'must have {n} entries, got {a.size}')
    require_finite(name, a)
    if positive and not np.all(a > 0.0):
        raise ConfigError(name, f'must be > 0{when}, got {a.tolist()}')
    if nonnegative and not np.all(a >= 0.0):
        raise ConfigError(name, f'must be >= 0, got {a.tolist()}')
    return a


def exits_on_config_error(prog):
    """
    Wrap a command's ``main(argv)``: a ConfigError becomes one line on stderr and exit 2.

    The line is ``prog: name: problem``, as the nodes and argparse give theirs; no
    traceback.
    """
    import functools
    import sys

    def wrap(main):
        @functools.wraps(main)
        def run(*args, **kwargs):
            try:
                return main(*args, **kwargs)
            except ConfigError as exc:
                print(f'{prog}: {exc}', file=sys.stderr)
                return 2
        return run
    return wrap
