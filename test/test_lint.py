"""The ament linters that install from PyPI, with the package's settings (setup.cfg)."""

import os

from ament_flake8.main import main_with_errors
from ament_pep257.main import main as pep257_main
import pytest

ROOT = os.path.join(os.path.dirname(__file__), '..')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=[os.path.join(ROOT, 'marine_dp'),
                                        os.path.join(ROOT, 'test'),
                                        os.path.join(ROOT, 'setup.py'),
                                        '--config', os.path.join(ROOT, 'setup.cfg')])
    assert rc == 0, f'{len(errors)} flake8 errors:\n' + '\n'.join(errors)


@pytest.mark.pep257
@pytest.mark.linter
def test_pep257():
    rc = pep257_main(argv=[os.path.join(ROOT, 'marine_dp'), os.path.join(ROOT, 'test')])
    assert rc == 0, 'pep257 found errors (printed above)'
