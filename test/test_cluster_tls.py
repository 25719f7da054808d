"""A Dask cluster over mutual TLS: the local numbers, and no one in without its certificate."""

import datetime
import json

from marine_dp.cli import cluster, evaluate
from marine_dp.core.errors import ConfigError
import pytest


def _pki(directory, name):
    """Write a CA and one certificate it signed (for every role); return their paths."""
    from ipaddress import ip_address
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID
    now = datetime.datetime.now(datetime.timezone.utc)

    def certificate(subject, key, issuer, issuer_key, ca):
        builder = (x509.CertificateBuilder()
                   .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, subject)]))
                   .issuer_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, issuer)]))
                   .public_key(key.public_key()).serial_number(x509.random_serial_number())
                   .not_valid_before(now - datetime.timedelta(minutes=5))
                   .not_valid_after(now + datetime.timedelta(days=1))
                   .add_extension(x509.BasicConstraints(ca=ca, path_length=None), critical=True))
        if not ca:
            builder = builder.add_extension(
                x509.SubjectAlternativeName([x509.DNSName('localhost'),
                                             x509.IPAddress(ip_address('127.0.0.1'))]),
                critical=False)
        return builder.sign(issuer_key, hashes.SHA256())

    def write(path, data):
        path.write_bytes(data)
        return str(path)
    ca_key, key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(ec.SECP256R1())
    ca = certificate(f'{name} CA', ca_key, f'{name} CA', ca_key, True)
    leaf = certificate(f'{name} node', key, f'{name} CA', ca_key, False)
    pem = serialization.Encoding.PEM
    return {'ca': write(directory / f'{name}_ca.pem', ca.public_bytes(pem)),
            'cert': write(directory / f'{name}_cert.pem', leaf.public_bytes(pem)),
            'key': write(directory / f'{name}_key.pem', key.private_bytes(
                pem, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()))}


def _answer_without_a_certificate(address, ca):
    """Open TLS to ``address`` trusting ``ca`` but with no certificate; return its answer."""
    import socket
    import ssl
    host, port = address[len('tls://'):].rsplit(':', 1)
    context = ssl.create_default_context(cafile=ca)
    context.check_hostname = False
    try:
        with socket.create_connection((host, int(port)), timeout=5) as raw:
            with context.wrap_socket(raw) as s:
                s.sendall(b'\0' * 8)
                return s.recv(1)
    except (ssl.SSLError, OSError):
        return b''


def _tls_args(pki):
    return ['--tls-ca-file', pki['ca'], '--tls-cert', pki['cert'], '--tls-key', pki['key']]


@pytest.mark.slow
def test_a_sweep_on_a_tls_cluster_gives_the_local_numbers_and_no_one_gets_in_without(
        tmp_path):
    pytest.importorskip('cryptography')
    from distributed import LocalCluster, Security
    pki, stranger = _pki(tmp_path, 'cluster'), _pki(tmp_path, 'stranger')
    security = Security(
        tls_ca_file=pki['ca'], tls_scheduler_cert=pki['cert'], tls_scheduler_key=pki['key'],
        tls_worker_cert=pki['cert'], tls_worker_key=pki['key'], tls_client_cert=pki['cert'],
        tls_client_key=pki['key'], require_encryption=True)
    args = ['--scenarios', 'paper_section5', '--runs', '2', '--duration', '2',
            '--no-progress', '--no-figures']
    assert evaluate.main(args + ['--workers', '1', '--output', str(tmp_path / 'local')]) == 0
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, protocol='tls://',
                      host='127.0.0.1', security=security, dashboard_address=None) as c:
        address = c.scheduler_address
        assert address.startswith('tls://')
        assert evaluate.main(args + ['--scheduler', address, *_tls_args(pki),
                                     '--output', str(tmp_path / 'tls')]) == 0
        # Refused: a certificate of another CA (the cluster's CA trusted, so the scheduler
        # is the one that says no), no certificate at all, and the clear.
        stranger_security = Security(tls_ca_file=pki['ca'], tls_client_cert=stranger['cert'],
                                     tls_client_key=stranger['key'], require_encryption=True)
        with pytest.raises(ConfigError, match='cannot connect') as info:
            cluster.Scheduler(address, stranger_security, timeout=5).client()
        assert info.value.name == '--scheduler'
        assert _answer_without_a_certificate(address, pki['ca']) == b''
        with pytest.raises(ConfigError, match='cannot connect'):
            cluster.Scheduler(address.replace('tls://', 'tcp://'), timeout=5).client()
    local = json.loads((tmp_path / 'local' / 'results.json').read_text())
    tls = json.loads((tmp_path / 'tls' / 'results.json').read_text())
    assert local == tls and len(local) == 2 * 4  # runs x controllers of paper_section5


@pytest.mark.parametrize('extra, option, words', [
    (['--scheduler', 'tcp://127.0.0.1:1', '--tls-cert', 'c.pem'], '--tls-cert',
     'is for a tls:// scheduler'),
    (['--tls-key', 'k.pem'], '--tls-key', 'is for a tls:// scheduler'),
    (['--scheduler', 'tls://127.0.0.1:1', '--tls-ca-file', 'ca.pem'], '--tls-cert',
     'missing'),
    (['--scheduler', 'tls://127.0.0.1:1', '--tls-ca-file', 'nowhere.pem', '--tls-cert',
      'c.pem', '--tls-key', 'k.pem'], '--tls-ca-file', 'nowhere.pem: no such readable file'),
])
def test_tls_options_that_cannot_work_are_refused_naming_the_option(
        extra, option, words, capsys):
    assert evaluate.main(['--scenarios', 'paper_section5', '--runs', '1', '--no-progress',
                          '--no-figures', *extra]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and f'marine_dp_evaluate: {option}: ' in err and words in err
    assert 'Traceback' not in err


def test_a_tls_scheduler_without_certificates_anywhere_is_refused(capsys):
    import dask
    import distributed  # noqa: F401 (its defaults in the configuration before the change)
    with dask.config.set({'distributed.comm.tls.ca-file': None,
                          'distributed.comm.tls.client.cert': None}):
        assert evaluate.main(['--scenarios', 'paper_section5', '--runs', '1',
                              '--no-progress', '--scheduler', 'tls://127.0.0.1:1']) == 2
    err = capsys.readouterr().err
    assert 'marine_dp_evaluate: --tls-ca-file: missing' in err and 'Dask configuration' in err


def test_an_unreachable_scheduler_is_one_line_naming_it():
    scheduler = cluster.Scheduler('tcp://127.0.0.1:9', timeout=1)
    with pytest.raises(ConfigError, match='cannot connect to tcp://127.0.0.1:9') as info:
        scheduler.client()
    assert info.value.name == '--scheduler' and '\n' not in str(info.value)


def test_the_capability_command_refuses_a_tls_option_without_a_tls_scheduler(capsys):
    from marine_dp.cli import capability
    assert capability.main(['supply_vessel', '--level3', '--tls-key', 'k.pem',
                            '--no-plot']) == 2
    err = capsys.readouterr().err
    assert 'marine_dp_capability: --tls-key: is for a tls:// scheduler' in err


@pytest.mark.slow
def test_dask_s_own_scheduler_and_worker_over_tls_as_the_docs_start_them(tmp_path):
    # One process each, started as docs/deployment.md says; the sweep's numbers are the
    # local ones, and a certificate of another CA is turned away.
    pytest.importorskip('cryptography')
    import os
    import shutil
    import socket
    import subprocess
    import sys
    import time
    from distributed import Security
    dask = shutil.which('dask') or os.path.join(os.path.dirname(sys.executable), 'dask')
    pki, stranger = _pki(tmp_path, 'cluster'), _pki(tmp_path, 'stranger')
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    address = f'tls://127.0.0.1:{port}'
    files = ['--tls-ca-file', pki['ca'], '--tls-cert', pki['cert'], '--tls-key', pki['key']]
    procs = [subprocess.Popen([dask, 'scheduler', '--protocol', 'tls', '--host', '127.0.0.1',
                               '--port', str(port), '--dashboard-address', ':0', *files],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        time.sleep(1.0)
        procs.append(subprocess.Popen([dask, 'worker', address, '--nworkers', '2',
                                       '--nthreads', '1', '--no-dashboard', *files],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        client = cluster.Scheduler(address, Security(
            tls_ca_file=pki['ca'], tls_client_cert=pki['cert'], tls_client_key=pki['key'],
            require_encryption=True), timeout=30).client()
        with client:
            client.wait_for_workers(2, timeout=60)
        args = ['--scenarios', 'paper_section5', '--runs', '2', '--duration', '2',
                '--no-progress', '--no-figures']
        assert evaluate.main(args + ['--scheduler', address, *_tls_args(pki),
                                     '--output', str(tmp_path / 'tls')]) == 0
        assert evaluate.main(args + ['--scheduler', address, *_tls_args(stranger),
                                     '--output', str(tmp_path / 'no')]) == 2
        assert not (tmp_path / 'no').exists()
        assert evaluate.main(args + ['--workers', '1', '--output', str(tmp_path / 'local')]) == 0
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(timeout=30)
    local = json.loads((tmp_path / 'local' / 'results.json').read_text())
    tls = json.loads((tmp_path / 'tls' / 'results.json').read_text())
    assert local == tls
