"""Fixtures of the baseline tests: the tiny bundle of tiny_bundle.py."""

from __future__ import annotations

import pytest
from tiny_bundle import make_tiny_bundle

from ml.bundle import Bundle


@pytest.fixture(scope="session")
def tiny_bundle() -> Bundle:
    return make_tiny_bundle()
