"""Fixtures of the API tests: one app (TestClient) per module, with warm workers."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.config import Settings
from app.main import create_app


def make_settings(tmp_path, **overrides) -> Settings:
    values = {"scene_enabled": False, "data_dir": tmp_path, "workers": 1, "queue_size": 4}
    values.update(overrides)
    return Settings(**values)


@pytest.fixture(scope="module")
def client(tmp_path_factory) -> Iterator[TestClient]:
    settings = make_settings(tmp_path_factory.mktemp("api"))
    with TestClient(create_app(settings)) as c:
        yield c
