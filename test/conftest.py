"""Shared fixtures: the paper's scenario from config/paper.yaml."""

import os

from marine_dp.simulation import Scenario
import pytest

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config', 'paper.yaml')


@pytest.fixture
def paper_config():
    """Path of the source tree's config/paper.yaml."""
    return CONFIG


@pytest.fixture
def paper():
    """Return the Section 5 scenario (h = 5)."""
    return Scenario.from_file(CONFIG)
