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
A Dask distributed scheduler to run trials on, in the clear or over mutual TLS.

``--scheduler tcp://host:8786`` talks to the scheduler unencrypted and unauthenticated:
for a cluster on a trusted network only.  ``--scheduler tls://host:8786`` with
``--tls-ca-file``, ``--tls-cert`` and ``--tls-key`` (PEM files) encrypts the connection and
proves the client to the scheduler with a certificate signed by the cluster's CA, as the
scheduler and workers prove themselves to it (distributed's ``Security``; the scheduler
and workers are started with ``--tls-ca-file``, ``--tls-cert``, ``--tls-key`` of their
own, and refuse a client without a certificate of that CA).  Without the three options a
``tls://`` address takes them from the Dask configuration
(``distributed.comm.tls.ca-file`` and ``distributed.comm.tls.client.cert`` / ``.key``), as
Dask's own clients do.  See docs/deployment.md, "A cluster that lets no one in".
"""

import os

from marine_dp.core.errors import ConfigError

#: The options, the Security argument each fills and what it is.
TLS_OPTIONS = (('--tls-ca-file', 'tls_ca_file', "the cluster's CA certificate (PEM)"),
               ('--tls-cert', 'tls_client_cert', "this client's certificate (PEM), signed "
                                                 'by that CA'),
               ('--tls-key', 'tls_client_key', "this client's private key (PEM)"))
#: Seconds to wait for the scheduler before giving up.
CONNECT_TIMEOUT = 30


def add_arguments(parser):
    """Add ``--scheduler`` and the ``--tls-*`` options to ``parser`` (or a group)."""
    parser.add_argument('--scheduler', default='', metavar='ADDRESS',
                        help='a Dask distributed scheduler (tcp://host:8786, or tls://host:8786 '
                             "with the --tls-* files): run the trials on its cluster (pip "
                             "install 'marine_dp[cluster]')")
    for option, _, what in TLS_OPTIONS:
        parser.add_argument(option, default='', metavar='FILE', help=f'with tls://: {what}')


class Scheduler:
    """
    Where to run: a scheduler's ``address`` and the ``security`` to reach it with.

    ``security`` is a ``distributed.Security`` for ``tls://`` (None for ``tcp://``: Dask's
    default, its configuration's); ``timeout`` the seconds to wait for the scheduler.
    """

    def __init__(self, address, security=None, timeout=CONNECT_TIMEOUT):
        self.address, self.security, self.timeout = address, security, timeout

    def __bool__(self):
        return bool(self.address)

    def client(self):
        """
        Return a connected ``distributed.Client``.

        Raises
        ------
        ConfigError
            ``--scheduler`` when the scheduler cannot be reached or refuses the client
            (a wrong certificate, or none for a TLS cluster), with the reason.

        """
        from distributed import Client
        try:
            return Client(self.address, security=self.security, timeout=self.timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            message = f'cannot connect to {self.address}: {reason}'
            raise ConfigError('--scheduler', message) from None


def scheduler_of(args):
    """
    Return the Scheduler the parsed ``args`` name (false when there is none).

    Raises
    ------
    ConfigError
        A ``--tls-*`` option without a ``tls://`` scheduler, a ``tls://`` scheduler with
        only some of them (or none, and no certificates in the Dask configuration), or a
        file that cannot be read, naming the option.

    """
    address = args.scheduler or ''
    given = {option: getattr(args, option[2:].replace('-', '_')) for option, _, _ in
             TLS_OPTIONS}
    if not address.startswith('tls://'):
        for option, value in given.items():
            if value:
                raise ConfigError(option, f'is for a tls:// scheduler, got --scheduler '
                                          f'{address or "(none)"}')
        return Scheduler(address)
    if not any(given.values()):
        return Scheduler(address, _configured_security(address))
    for option, value in given.items():
        if not value:
            raise ConfigError(option, f'missing: a tls:// scheduler needs '
                                      f'{", ".join(o for o, _, _ in TLS_OPTIONS)}')
    for option, value in given.items():
        if not os.path.isfile(value) or not os.access(value, os.R_OK):
            raise ConfigError(option, f'{value}: no such readable file')
    from distributed import Security
    return Scheduler(address, Security(require_encryption=True, **{
        key: given[option] for option, key, _ in TLS_OPTIONS}))


def _configured_security(address):
    """Return the Security of the Dask configuration, refusing one without certificates."""
    from distributed import Security
    security = Security()
    if not (security.tls_ca_file and security.tls_client_cert):
        raise ConfigError('--tls-ca-file', f'missing: {address} needs --tls-ca-file, '
                                           '--tls-cert and --tls-key (or '
                                           'distributed.comm.tls in the Dask configuration)')
    return security
