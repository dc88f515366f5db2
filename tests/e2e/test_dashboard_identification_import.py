"""The Identification tab's import (real headless Chromium against a real ``ur5 serve``): a
simulated experiment's recording written in each supported format (this project's CSV,
ur_rtde's comma-separated and UR's RTDE client's space-separated recordings, the latter also
with currents and the user's torque constants) is chosen in the file input, identified, and
tabulated; the table's values are those of identifying the in-memory recording with the same
processing, and lie within 3 sigma of the plant's base parameters (computed here from the
plant). A file missing a torque column gets the server's error naming that column."""

from __future__ import annotations

import numpy as np
import pytest

from ur5core import UR5Params
from ur5core import identification as idn
from ur5core.regressor import base_parameters

from .conftest import screenshot

pytestmark = pytest.mark.e2e

K_T = [13.3, 13.3, 13.3, 9.3, 9.3, 9.3]  # torque constants [N m/A], illustrative
PLANT = UR5Params().with_payload(2.0, np.array([0.0, 0.0, 0.05]))


@pytest.fixture(scope="module")
def recording() -> idn.Recording:
    design = idn.excitation(PLANT, harmonics=3, period=6.0, n_samples=30, max_iterations=3,
                            n_random=2, seed=0)  # fmt: skip
    m = idn.MeasurementModel(sample_rate=200.0, seed=3)  # 200 Hz: files well under 1 MiB
    return idn.experiment(design.trajectory, PLANT, measurement=m).recording


def _write(tmp_path, rec: idn.Recording, fmt: str):
    path = tmp_path / f"experiment-{fmt}.{'csv' if fmt == 'csv' else 'txt'}"
    if fmt == "csv":
        idn.write_csv(path, rec)
    elif fmt == "ur_rtde":
        idn.write_rtde(path, rec)
    elif fmt == "rtde_client":
        idn.write_rtde(path, rec, delimiter=" ")
    else:
        idn.write_rtde(path, rec, delimiter=" ", torque="current", torque_constants=K_T)
    return path


def _shown(page) -> np.ndarray:
    cells = page.locator("#idn-import-table tbody tr td:nth-child(2)")
    return np.array([float(x) for x in cells.all_inner_texts()])


def _identify(page, path, *, currents: bool = False) -> None:
    page.set_input_files("#idn-import-file", str(path))
    page.select_option("#idn-import-torque", "current" if currents else "auto")
    page.fill("#idn-import-constants", ", ".join(map(str, K_T)) if currents else "")
    with page.expect_response(lambda r: r.url.endswith("/api/identification/import"),
                              timeout=120_000):  # fmt: skip
        page.click("#idn-import-form button[type=submit]")


def test_import_each_format_identifies_and_a_bad_file_names_its_column(
    live_server, page, tmp_path, recording
) -> None:
    page.goto(f"{live_server.url}/#identification")
    page.wait_for_selector("body[data-ready=true]", timeout=30_000)
    ref = idn.identify(idn.process(recording, idn.Processing()), method="wls")
    true = np.concatenate([base_parameters(PLANT).values, np.zeros(12)])
    out = page.locator("#idn-import-result")
    for fmt in ("csv", "ur_rtde", "rtde_client", "rtde_current"):
        _identify(page, _write(tmp_path, recording, fmt), currents=fmt == "rtde_current")
        page.wait_for_selector('#idn-import-result[data-state="done"]', timeout=60_000)
        assert page.locator("#idn-import-table tbody tr").count() == 36 + 12
        shown = _shown(page)
        np.testing.assert_allclose(shown, ref.theta, rtol=6e-4, atol=1e-12)  # printed: 4 digits
        z = np.abs(shown - true) / ref.std
        assert np.mean(z <= 3.0) >= 0.9, (fmt, z)
        assert f"experiment-{fmt}" in out.locator("[data-role=idn-summary]").inner_text()
        if fmt == "csv":
            screenshot(page, "dashboard-identification-import-wide")
    # a CSV without tau3: the server's 422 names the column, shown in the tab
    bad = tmp_path / "no-tau3.csv"
    lines = _write(tmp_path, recording, "csv").read_text().splitlines()
    header = lines[0].split(",")
    k = header.index("tau3")
    bad.write_text("\n".join(",".join(c for i, c in enumerate(line.split(",")) if i != k)
                             for line in lines) + "\n")  # fmt: skip
    _identify(page, bad)
    page.wait_for_selector('#idn-import-result[data-state="failed"]', timeout=60_000)
    message = out.locator(".callout.bad").inner_text()
    assert "tau3" in message and "recording" in message, message
    screenshot(page, "dashboard-identification-import-error-wide")
