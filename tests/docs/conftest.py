"""The docs tests share the browser tests' Chromium (tests/e2e/conftest.py)."""

from tests.e2e.conftest import browser  # noqa: F401 (a fixture, used by name)
