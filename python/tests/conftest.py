"""Shared fixtures: one cache per test session, outside the checkout."""

import os

import pytest


@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    # C2F_TEST_CACHE lets a developer reuse collected datasets and networks between runs.
    return os.environ.get("C2F_TEST_CACHE") or str(tmp_path_factory.mktemp("cache"))
