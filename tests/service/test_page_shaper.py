"""The Move panel's input shaper in headless Chromium (Playwright, the system chromium)
against a real ``cmrobot serve``: ZV at the auto frequency (the end pose's first in-plane
mode with the panel's payload) shows the delay and the residual of the shaped and the
unshaped move exactly as the service answers the same requests over HTTP; a bad frequency
shows the service's own error message in the panel's error line."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import numpy as np
import pytest

IDLE = "document.body.dataset.state === 'idle'"
TIMEOUT_MS = 180_000
TARGET_HOST_DEG = [45.0, 25.0, 55.0, 20.0]
PAYLOAD = {"mass_kg": 10.0}


def post(url: str, body: dict) -> tuple[int, dict]:
    request = urllib.request.Request(url, data=json.dumps(body).encode(), headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=120) as response:
            return response.status, json.load(response)
    except urllib.error.HTTPError as exc:
        return exc.code, json.load(exc)


def slider_theta(page) -> np.ndarray:
    return np.radians([float(page.eval_on_selector(f"#theta{i}", "s => s.value")) for i in range(1, 5)])


@pytest.fixture(scope="module")
def page(browser, served):
    context = browser.new_context(viewport={"width": 1100, "height": 900})
    tab = context.new_page()
    errors = []
    tab.on("pageerror", lambda exc: errors.append(str(exc)))
    tab.goto(served.url + "/", timeout=TIMEOUT_MS)
    tab.wait_for_function(IDLE, timeout=TIMEOUT_MS)
    try:
        yield tab
    finally:
        context.close()
    assert not errors, errors


def move_request(page, reference) -> dict:
    """The panel's move as the service takes it, built here from the sliders and the typed
    target (host angles both, so that the page's own host map is not reused)."""
    config = page.eval_on_selector("#config", "s => s.value")
    robot = reference(config)
    return {"config": config, "host": True, "from_theta_rad": robot.workspace.to_host(slider_theta(page)).tolist(),
            "to_theta_rad": np.radians(TARGET_HOST_DEG).tolist(), "rate_hz": 200, "payload": PAYLOAD}


def test_zv_at_the_auto_frequency_shows_the_services_delay_and_residuals(page, served, reference, tmp_path):
    request = move_request(page, reference)
    page.fill("#move-to", ",".join(f"{v:g}" for v in TARGET_HOST_DEG))
    page.fill("#move-kg", str(PAYLOAD["mass_kg"]))
    page.select_option("#move-shaper", "zv")
    page.fill("#move-shaper-hz", "auto")
    page.fill("#move-shaper-zeta", "")
    page.click("#move-run")
    page.wait_for_function("document.body.dataset.move === 'done' && document.body.dataset.state === 'idle'", timeout=TIMEOUT_MS)
    page.screenshot(path=str(tmp_path / "move_shaper.png"))

    status, modes = post(served.url + "/v1/modes", {"config": request["config"], "host": True,
                                                     "theta_rad": request["to_theta_rad"], "payload": PAYLOAD, "n_modes": 6})
    assert status == 200, modes
    hz = modes["first_in_plane_hz"]
    assert modes["mode_kinds"][modes["frequencies_hz"].index(hz)] == "in-plane"
    status, shaped = post(served.url + "/v1/move", {**request, "shaper": {"kind": "zv", "frequencies_hz": [hz]}})
    assert status == 200, shaped
    status, unshaped = post(served.url + "/v1/move", request)
    assert status == 200, unshaped

    text = page.inner_text("#move-shaping")
    assert f"ZV at {hz:.2f} Hz" in text and "limits re-checked on the shaped move: within" in text
    # printed to 4 decimals [s]; the delay is the shaper's duration rounded up to the 5 ms step
    assert float(page.inner_text("#move-delay")) == pytest.approx(shaped["shaping"]["delay_s"], abs=5.1e-5)
    # residual peaks printed to 4 decimals [mm]: the page's requests differ from these only in
    # the last bits of the angles (degrees and the host map in the browser)
    shown_shaped = float(page.inner_text("#move-compare td.peak.shaped"))
    shown_unshaped = float(page.inner_text("#move-compare td.peak.unshaped"))
    assert shown_shaped == pytest.approx(1e3 * shaped["residual"]["peak_m"], abs=5.1e-5)
    assert shown_unshaped == pytest.approx(1e3 * unshaped["residual"]["peak_m"], abs=5.1e-5)
    assert shown_shaped < shown_unshaped  # the shaper cancels the dominant mode it is tuned to
    for cls, doc in (("shaped", shaped), ("unshaped", unshaped)):
        settle = doc["residual"]["settle_s"]
        assert settle is not None  # the 30 s record after the move runs on past the settling
        assert float(page.inner_text(f"#move-compare td.settle.{cls}")) == pytest.approx(settle, abs=5.1e-4)  # 3 decimals
        assert float(page.inner_text(f"#move-compare td.duration.{cls}")) == pytest.approx(doc["duration_s"], abs=5.1e-4)
    assert page.inner_text("#move-error") == ""
    # the plots: the shaped move's torques; its residual over the unshaped one's (both records)
    torque_points = int(page.eval_on_selector("#torque-plot", "c => c.dataset.points"))
    residual_points = int(page.eval_on_selector("#residual-plot", "c => c.dataset.points"))
    assert torque_points == 4 * len(shaped["t_s"])
    assert residual_points == len(shaped["deflection_t_s"]) + len(unshaped["deflection_t_s"])


def test_a_bad_shaper_frequency_shows_the_services_error(page, served, reference):
    request = move_request(page, reference)
    page.fill("#move-to", ",".join(f"{v:g}" for v in TARGET_HOST_DEG))
    page.select_option("#move-shaper", "zv")
    page.fill("#move-shaper-hz", "0")
    page.click("#move-run")
    page.wait_for_function("document.body.dataset.move === 'failed' && document.body.dataset.state === 'idle'",
                           timeout=TIMEOUT_MS)
    status, answer = post(served.url + "/v1/move", {**request, "shaper": {"kind": "zv", "frequencies_hz": [0]}})  # as JSON.stringify sends it
    assert status == 422
    message = answer["error"]["message"]
    assert "frequencies_hz" in message
    assert page.inner_text("#move-error") == message
    assert page.inner_text("#move-shaping") == "" and page.inner_text("#move-compare") == ""  # no stale result
    assert not page.is_disabled("#move-run")
