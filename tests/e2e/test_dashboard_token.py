"""With UR5_API_TOKEN set, the dashboard asks for the token once and then launches runs."""

from __future__ import annotations

import signal

import pytest

from tests.serving import serve

from .test_dashboard import open_dashboard, wait_finished

pytestmark = pytest.mark.e2e

TOKEN = "lab-token-123"


@pytest.fixture(scope="module")
def guarded_server(tmp_path_factory):
    server = serve(tmp_path_factory.mktemp("guarded"), {"UR5_API_TOKEN": TOKEN})
    try:
        yield server
    finally:
        server.stop(signal.SIGINT)


def test_dashboard_asks_for_the_token_then_launches(guarded_server, page) -> None:
    prompts: list[str] = []

    def answer(dialog) -> None:
        prompts.append(dialog.message)
        dialog.accept(TOKEN)

    page.on("dialog", answer)
    auth_headers: list[str | None] = []
    page.on(
        "request",
        lambda req: (
            auth_headers.append(req.headers.get("authorization"))
            if req.method == "POST" and req.url.endswith("/api/runs")
            else None
        ),
    )
    open_dashboard(page, guarded_server)
    page.locator('[data-field="duration"] input').fill("1")
    page.click("#launch")
    page.wait_for_function(
        "() => document.querySelector('#live-body') && "
        "document.querySelector('#live-body').getAttribute('data-run')",
        timeout=30_000,
    )
    run_id = page.locator("#live-body").get_attribute("data-run")
    assert len(prompts) == 1 and "token" in prompts[0].lower()
    assert auth_headers == [None, f"Bearer {TOKEN}"]  # refused once, then sent with the token
    assert wait_finished(guarded_server, run_id)["status"] == "completed"

    # The token is remembered for the tab: the next launch asks nothing.
    page.click("#launch")
    page.wait_for_function(
        f"() => document.querySelector('#live-body').getAttribute('data-run') !== '{run_id}'",
        timeout=30_000,
    )
    assert len(prompts) == 1
    assert auth_headers[-1] == f"Bearer {TOKEN}"


def test_a_refused_token_is_said_in_words(guarded_server, page) -> None:
    page.on("dialog", lambda dialog: dialog.accept("wrong"))
    open_dashboard(page, guarded_server)
    page.locator('[data-field="duration"] input').fill("1")
    page.click("#launch")
    notice = page.locator(".notice").first
    notice.wait_for(timeout=30_000)
    assert "403" in notice.inner_text() or "token" in notice.inner_text().lower()
