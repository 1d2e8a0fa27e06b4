"""Shared fixtures: the default model, built once per test session."""

import pytest

from toc_ros.core.model.model import load_model


@pytest.fixture(scope="session")
def model():
    return load_model()


@pytest.fixture(scope="session")
def arm(model):
    return model.arm
