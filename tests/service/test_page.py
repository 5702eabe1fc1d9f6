"""The interactive page in headless Chromium (Playwright, the system /usr/bin/chromium)
against a real ``cmrobot serve``: moving a slider changes the readouts (to the in-process
API's values) and the drawn pose (checked from the screenshot's pixels); sliders stop at
the workspace's edge; a mode animates; a move plays as a Meshcat animation beside its
plots; a pallet-cycle job runs, reports its progress, can be cancelled and shows its result."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest

from cmrobot.inertia import composite_inertia

IDLE = "document.body.dataset.state === 'idle'"
TIMEOUT_MS = 120_000


def pixels(page) -> np.ndarray:
    """The viewer's screenshot as an (H, W, 3) float array in [0, 1]."""
    from matplotlib.image import imread

    return np.asarray(imread(io.BytesIO(page.locator("#viewer-pane").screenshot()), format="png")[..., :3], float)


def arm_blue(img: np.ndarray) -> np.ndarray:
    """The host arms' blue (rgba 0.2 0.45 0.8, shaded)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b - r > 0.25) & (b - g > 0.1)


def beam_magenta(img: np.ndarray) -> np.ndarray:
    """The beam elements' magenta (0xCC1AD9)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 0.55) & (b > 0.55) & (g < 0.35)


def readouts(page) -> dict:
    return {key: float(page.inner_text(f"#{key}")) for key in ("a13-x", "a13-y", "a13-z", "jx", "jz", "f-lateral", "f-inplane")}


def slider_theta(page) -> np.ndarray:
    return np.radians([float(page.eval_on_selector(f"#theta{i}", "s => s.value")) for i in range(1, 5)])


@pytest.fixture(scope="module")
def page(browser, served):
    context = browser.new_context(viewport={"width": 1100, "height": 700})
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


def check_readouts(page, reference) -> dict:
    """The readouts are the in-process API's values at the sliders' angles (to the digits shown)."""
    theta = slider_theta(page)
    robot = reference(page.eval_on_selector("#config", "s => s.value"))
    pose = robot.solve(theta)
    shown = readouts(page)
    a13 = robot.frame_positions(pose, ["A13"])["A13"]
    np.testing.assert_allclose([shown["a13-x"], shown["a13-y"], shown["a13-z"]], a13, rtol=0, atol=5.1e-5)  # 4 decimals
    inertia = composite_inertia(robot, pose)
    np.testing.assert_allclose([shown["jx"], shown["jz"]], [inertia.Jx_kgm2, inertia.Jz_kgm2], rtol=0, atol=5.1e-4)  # 3 decimals
    assert shown["f-lateral"] > 0 and shown["f-inplane"] > 0
    return shown


def test_moving_a_slider_changes_the_readouts_and_the_drawn_pose(page, reference):
    before_img = pixels(page)
    assert arm_blue(before_img).mean() > 0.01  # the robot is drawn (> 1 % of the view in arm blue)
    before = check_readouts(page, reference)
    theta2 = page.locator("#theta2")
    theta2.focus()
    page.keyboard.press("End")  # raise the big arm as far as the workspace allows
    page.wait_for_function(IDLE, timeout=TIMEOUT_MS)
    time.sleep(0.3)  # one more animation frame drawn
    after_img = pixels(page)
    after = check_readouts(page, reference)
    assert after["a13-z"] > before["a13-z"] + 0.1  # A13 went up
    changed = np.any(np.abs(after_img - before_img) > 0.1, axis=-1)
    assert changed.mean() > 0.01  # the drawing changed over > 1 % of the view
    rows_before = np.nonzero(arm_blue(before_img))[0].mean()
    rows_after = np.nonzero(arm_blue(after_img))[0].mean()
    assert rows_after < rows_before - 5  # the arms' blue moved up the screen (pixels)


def test_sliders_stop_at_the_edge_of_the_sheared_workspace(page):
    """In D the forearm motor is absolute: theta2 may rise only while thetaA3 = theta3 -
    theta2 stays >= 18.03 deg; the slider at its end is the largest 0.01 deg step inside."""
    theta = np.degrees(slider_theta(page))
    upper = float(page.eval_on_selector("#theta2", "s => s.max"))
    assert theta[1] == pytest.approx(upper, abs=1e-9)
    assert theta[2] - theta[1] >= 18.03 - 1e-9
    assert theta[2] - (upper + 0.01) < 18.03 - 1e-9  # one more step would leave the workspace


def test_another_configuration_shows_the_same_pose_in_its_motor_angles(page, reference):
    host = np.degrees(slider_theta(page))
    host[2] -= host[1]  # D -> host angles: thetaA3 = theta3 - theta2; thetaA4 = 2 theta4
    host[3] *= 2.0
    page.select_option("#config", "A")
    page.wait_for_function("document.body.dataset.state === 'idle' && document.querySelector('#theta3')", timeout=TIMEOUT_MS)
    np.testing.assert_allclose(np.degrees(slider_theta(page)), host, atol=0.0051)  # on the 0.01 deg grid
    check_readouts(page, reference)


def test_the_mode_button_animates_a_mode_and_stop_ends_it(page):
    page.click("#animate")
    page.wait_for_function(IDLE, timeout=TIMEOUT_MS)
    assert page.inner_text("#status").startswith("mode 1:") and "Hz" in page.inner_text("#status")
    time.sleep(0.5)
    first = pixels(page)
    time.sleep(0.35)  # a quarter of the 1.33 s period later
    second = pixels(page)
    drawn = int(beam_magenta(first).sum())
    assert drawn > 300  # the beam elements are drawn (thin tubes: ~0.2 % of the view)
    assert np.sum(beam_magenta(first) != beam_magenta(second)) > 0.1 * drawn  # and move
    page.click("#stop")
    page.wait_for_function(IDLE, timeout=TIMEOUT_MS)
    time.sleep(0.3)
    assert beam_magenta(pixels(page)).sum() < 0.05 * drawn


def robot_colours(img: np.ndarray) -> np.ndarray:
    """The robot's own colours: the arms' blue, the motors' and chain B's red, chain C's green."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return arm_blue(img) | ((r - g > 0.35) & (r - b > 0.35)) | ((g - r > 0.2) & (g - b > 0.2))


@pytest.mark.parametrize("viewport", [{"width": 800, "height": 700}, {"width": 1100, "height": 520}])
def test_the_camera_frames_the_whole_robot_in_a_narrow_or_low_pane(browser, served, viewport):
    """The camera is fitted to the drawn bodies and the pane's shape: with a narrow (or a
    low) viewer pane and the big arm raised as far as it goes, no part of the robot touches
    the edge of the view (the service's camera, made for the joints and a square pane, cut
    the forearm off at the right), and the robot still fills a fair share of it."""
    context = browser.new_context(viewport=viewport)
    tab = context.new_page()
    try:
        tab.goto(served.url + "/", timeout=TIMEOUT_MS)
        tab.wait_for_function(IDLE, timeout=TIMEOUT_MS)
        theta2 = tab.locator("#theta2")
        theta2.focus()
        tab.keyboard.press("End")
        tab.wait_for_function(IDLE, timeout=TIMEOUT_MS)
        time.sleep(0.3)  # one more animation frame drawn
        robot = robot_colours(pixels(tab))
    finally:
        context.close()
    border = 3  # px
    edges = {"left": robot[:, :border], "right": robot[:, -border:], "top": robot[:border, :], "bottom": robot[-border:, :]}
    assert not any(e.any() for e in edges.values()), {k: int(e.sum()) for k, e in edges.items()}
    rows, cols = np.nonzero(robot)
    assert np.ptp(cols) > 0.4 * robot.shape[1] or np.ptp(rows) > 0.4 * robot.shape[0]  # not a speck in the middle


def test_the_move_panel_plays_a_move_beside_its_torque_and_residual_plots(page, reference, tmp_path):
    """Move: from the sliders' pose to the typed host pose with a 10 kg box; the plots get the
    move's samples, the robot is drawn moving and ends (sliders too) on the target."""
    before = pixels(page)
    page.fill("#move-to", "45,25,55,20")
    page.fill("#move-kg", "10")
    page.click("#move-run")
    page.wait_for_function("document.body.dataset.move === 'playing'", timeout=TIMEOUT_MS)
    time.sleep(0.4)  # well inside the ~1 s move
    during = pixels(page)
    page.wait_for_function("document.body.dataset.move === 'done' && document.body.dataset.state === 'idle'", timeout=TIMEOUT_MS)
    # one Meshcat animation (set_animation): a clip per drawn body, loaded into the viewer's own
    # animator, keyed at >= 20 poses of the move (60 asked; fewer only for a move of fewer samples)
    tracks = int(page.evaluate("document.body.dataset.moveTracks"))
    assert tracks >= 20 and int(page.evaluate("document.body.dataset.moveActions")) == tracks
    assert int(page.evaluate("document.body.dataset.moveKeys")) >= 20
    assert np.any(np.abs(during - before) > 0.1, axis=-1).mean() > 0.002  # moving while the animation plays
    torque_points = int(page.eval_on_selector("#torque-plot", "c => c.dataset.points"))
    residual_points = int(page.eval_on_selector("#residual-plot", "c => c.dataset.points"))
    assert torque_points >= 4 * 100 and residual_points > torque_points / 4  # 200 Hz over the move, then the residual record
    from matplotlib.image import imread

    for plot_id in ("#torque-plot", "#residual-plot"):
        img = np.asarray(imread(io.BytesIO(page.locator(plot_id).screenshot()), format="png")[..., :3], float)
        coloured = (img.max(axis=-1) - img.min(axis=-1)) > 0.3  # the curves' colours (the frame and text are grey)
        assert coloured.mean() > 0.005, plot_id
    summary = page.inner_text("#move-summary")
    assert "peak torques" in summary and "residual" in summary and "mm" in summary
    time.sleep(0.3)
    after = pixels(page)
    assert np.any(np.abs(after - before) > 0.1, axis=-1).mean() > 0.01  # the robot moved in the view
    robot = reference(page.eval_on_selector("#config", "s => s.value"))
    np.testing.assert_allclose(np.degrees(robot.workspace.to_host(slider_theta(page))), [45, 25, 55, 20], atol=0.011)  # 0.01 deg grid
    page.screenshot(path=str(tmp_path / "move_panel.png"))


def test_the_cycle_panel_runs_a_cycle_job_and_charts_cycles_per_hour(page, served):
    """Two boxes of the shipped pallet for A and D: the job's progress reaches 1, the table
    shows each configuration's cycles per hour as the job's own result says (read back from
    the API), and the bar chart has a bar pair per configuration."""
    import json
    import urllib.request

    page.fill("#cycle-size", "1,2,1")
    page.fill("#cycle-configs", "A,D")
    page.fill("#cycle-kg", "12")
    page.click("#cycle-run")
    page.wait_for_function("document.body.dataset.cycle === 'done'", timeout=TIMEOUT_MS)
    assert float(page.evaluate("document.body.dataset.cycleProgress")) == 1.0
    assert int(page.eval_on_selector("#cycle-plot", "c => c.dataset.bars")) == 2
    with urllib.request.urlopen(served.url + "/v1/jobs") as response:
        job = next(j for j in json.load(response) if j["kind"] == "cycle" and j["request"]["payload_kg"] == 12.0)
    with urllib.request.urlopen(served.url + f"/v1/jobs/{job['id']}") as response:
        result = json.load(response)["result"]
    for config in ("A", "D"):
        shown = float(page.inner_text(f"#cycle-table tr[data-config='{config}'] td.cph"))
        assert shown == pytest.approx(result["configs"][config]["cycles_per_hour"], abs=0.5)  # printed to 0 decimals
    from matplotlib.image import imread

    img = np.asarray(imread(io.BytesIO(page.locator("#cycle-plot").screenshot()), format="png")[..., :3], float)
    blue = (img[..., 2] - img[..., 0] > 0.3)  # the with-waits bars (#1f77b4)
    assert blue.mean() > 0.01


def test_the_cycle_panel_cancels_a_running_job(page):
    """A 12-box cycle of all four configurations, cancelled once it has begun: the job ends
    cancelled (between two boxes) before its progress reaches 1, and the panel is ready again."""
    page.fill("#cycle-size", "2,3,2")
    page.fill("#cycle-configs", "A,B,C,D")
    page.click("#cycle-run")
    page.wait_for_function("document.body.dataset.cycle === 'running' && Number(document.body.dataset.cycleProgress) > 0",
                           timeout=TIMEOUT_MS)
    page.click("#cycle-cancel")
    page.wait_for_function("document.body.dataset.cycle === 'cancelled'", timeout=TIMEOUT_MS)
    assert float(page.evaluate("document.body.dataset.cycleProgress")) < 1.0
    assert "cancelled" in page.inner_text("#cycle-state")
    assert not page.is_disabled("#cycle-run") and page.is_disabled("#cycle-cancel")
