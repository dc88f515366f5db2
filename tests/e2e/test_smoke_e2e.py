"""The served page opens in a real headless Chromium."""

from __future__ import annotations

import pytest

from .conftest import screenshot

pytestmark = pytest.mark.e2e


def test_dashboard_opens_in_chromium(live_server, page) -> None:
    page.goto(live_server.url)
    assert "UR5 Studio" in page.title()
    screenshot(page, "smoke")
