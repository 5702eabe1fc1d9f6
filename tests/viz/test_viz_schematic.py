"""The 2-D schematic is drawn from the model: points, members, loops, motors, labels."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from cmrobot import viz
from cmrobot.viz.schematic import CHAIN_COLORS, link_chain


def _plane(p, yaw):
    p = np.asarray(p, float)
    return np.array([-p[0] * np.sin(yaw) + p[1] * np.cos(yaw), p[2]])


def _line(ax, gid):
    lines = [line for line in ax.get_lines() if line.get_gid() == gid]
    assert len(lines) == 1, f"{gid}: {len(lines)} lines"
    return lines[0]


@pytest.fixture(autouse=True)
def no_show(monkeypatch):
    """plt.show must never be called, and no pyplot figure may be left open."""

    def forbidden(*args, **kwargs):
        raise AssertionError("plt.show() was called")

    monkeypatch.setattr(plt, "show", forbidden)
    before = set(plt.get_fignums())
    yield
    assert set(plt.get_fignums()) == before


@pytest.mark.parametrize("config", ["A", "B", "C", "D"])
def test_named_points_and_motors_are_at_the_model_coordinates(robot_pose, config):
    robot, pose = robot_pose(config)
    ax = viz.plot_schematic(robot, pose)
    assert isinstance(ax, Axes)
    points = _line(ax, "named_points")
    world = robot.frame_positions(pose)
    names = robot.point_names()
    assert list(world) == names
    np.testing.assert_allclose(points.get_xdata(), [world[n][1] for n in names], rtol=0, atol=1e-12)
    np.testing.assert_allclose(points.get_ydata(), [world[n][2] for n in names], rtol=0, atol=1e-12)
    motors = _line(ax, "motors")
    expected = robot.motor_positions(pose)
    order = [a.motor for a in robot.spec.actuators]
    np.testing.assert_allclose(motors.get_xdata(), [expected[m][1] for m in order], rtol=0, atol=1e-12)
    np.testing.assert_allclose(motors.get_ydata(), [expected[m][2] for m in order], rtol=0, atol=1e-12)
    assert to_rgba(motors.get_color())[:3] == pytest.approx(to_rgba(CHAIN_COLORS["motor"])[:3])


def test_off_plane_yaw_uses_the_distance_along_the_arm_plane(robot_pose):
    robot, pose = robot_pose("D", (35.0, 30.0, 60.0, 20.0))
    yaw = pose.host_theta_rad[0]
    ax = viz.plot_schematic(robot, pose)
    world = robot.frame_positions(pose)
    xy = np.array([_plane(world[n], yaw) for n in robot.point_names()])
    points = _line(ax, "named_points")
    np.testing.assert_allclose(np.column_stack([points.get_xdata(), points.get_ydata()]), xy, rtol=0, atol=1e-12)
    assert "[m]" in ax.get_xlabel() and "35.0" in ax.get_xlabel()
    # at theta1 = 35 deg, world y alone would be wrong: the arm reaches ~1.9 m along the plane
    assert points.get_xdata().max() == pytest.approx(max(np.hypot(world[n][0], world[n][1]) for n in world), rel=0.05)


def test_labels_title_aspect(robot_pose):
    robot, pose = robot_pose("D")
    ax = viz.plot_schematic(robot, pose)
    assert ax.get_xlabel() == "y [m]"
    assert ax.get_ylabel() == "z [m]"
    title = ax.get_title()
    assert "Configuration D" in title
    assert "(0.0, 10.0, 40.0, 0.0)°" in title
    assert ax.get_aspect() == 1.0
    texts = {t.get_text() for t in ax.texts}
    labelled = {name for text in texts for name in text.split("/")}
    assert set(robot.point_names()) <= labelled
    assert {"M1", "M2", "M3", "M4"} <= labelled
    # coincident points share one label, e.g. A2, A6, B2 and D1 at the shoulder
    assert any(set(t.split("/")) >= {"A2", "A6", "B2", "D1"} for t in texts)
    ground = [p for p in ax.patches if p.get_gid() == "ground"]
    assert len(ground) == 1 and ground[0].get_hatch()


def test_annotate_false_has_no_point_labels(robot_pose):
    robot, pose = robot_pose("C")
    ax = viz.plot_schematic(robot, pose, annotate=False, legend=False)
    texts = {t.get_text() for t in ax.texts}
    assert texts and all(t.startswith("M") for t in texts)  # only the motor labels
    assert ax.get_legend() is None


def test_members_follow_the_model_and_are_coloured_by_chain(robot_pose):
    robot, pose = robot_pose("D")
    ax = viz.plot_schematic(robot, pose)
    world = robot.frame_positions(pose)
    members = {line.get_gid()[len("member:"):]: line for line in ax.get_lines() if (line.get_gid() or "").startswith("member:")}
    assert {"big_arm", "forearm", "b_crank", "b_rod", "b_lever", "c_crank", "c_rod", "c_tail", "d_crank1", "d_rod1", "d_rod2", "d_crank3"} <= set(members)
    for link, line in members.items():
        assert to_rgba(line.get_color())[:3] == pytest.approx(to_rgba(CHAIN_COLORS[link_chain(link)])[:3]), link

    def ends(link):
        line = members[link]
        xy = np.column_stack([line.get_xdata(), line.get_ydata()])
        return xy[np.all(np.isfinite(xy), axis=1)]

    # the big arm is the segment A2 -> A4, the crank of chain B is B2 -> B1
    for link, a, b in [("big_arm", "A2", "A4"), ("b_crank", "B2", "B1"), ("c_crank", "C1", "C2"), ("d_crank1", "D1", "D2")]:
        np.testing.assert_allclose(ends(link), [world[a][1:], world[b][1:]], atol=1e-12)
    # links with three joints are plates through all of them
    plates = {p.get_gid() for p in ax.patches}
    assert {"plate:end_member", "plate:d_idler", "plate:turntable"} <= plates
    assert len(ends("end_member")) == 4  # closed triangle A12 A11 A13
    assert {tuple(np.round(p, 12)) for p in ends("end_member")} == {tuple(np.round(world[n][1:], 12)) for n in ("A11", "A12", "A13")}


def test_loop_cuts_close(robot_pose):
    robot, pose = robot_pose("D")
    ax = viz.plot_schematic(robot, pose)
    cuts = [c for c in robot.closures if c.type == "point"]
    assert len(cuts) == 6
    for closure in cuts:
        line = _line(ax, f"cut:{closure.name}")
        xy = np.column_stack([line.get_xdata(), line.get_ydata()])
        p = robot.frame_positions(pose, [closure.frame1, closure.frame2])
        np.testing.assert_allclose(xy, [p[closure.frame1][1:], p[closure.frame2][1:]], atol=1e-12)
        assert np.linalg.norm(xy[0] - xy[1]) < 1e-9  # the loop is closed at the pose


def test_draws_into_a_given_axes(robot_pose):
    robot, pose = robot_pose("A")
    fig = Figure()
    ax = fig.add_subplot()
    assert viz.plot_schematic(robot, pose, ax=ax) is ax
    assert fig.axes == [ax]


def test_plot_schematics_a_to_d(all_robot_poses, tmp_path):
    fig = viz.plot_schematics(all_robot_poses)
    assert isinstance(fig, Figure)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().split(":")[0] for ax in visible] == [f"Configuration {c}" for c in "ABCD"]
    assert len(fig.legends) == 1
    legend = {t.get_text() for t in fig.legends[0].get_texts()}
    assert {"host A", "chain B", "chain C", "chain D", "motor", "named point"} <= legend
    path = viz.save_figure(fig, tmp_path / "schematics.png", dpi=60)
    assert path.stat().st_size > 10_000
    fig_row = viz.plot_schematics(all_robot_poses[:2])
    assert sum(ax.get_visible() for ax in fig_row.axes) == 2


def test_plot_schematics_needs_pairs():
    with pytest.raises(ValueError):
        viz.plot_schematics([])


@pytest.mark.parametrize("host_deg", [(0.0, -7.49, 18.03, -60.0), (-120.0, 37.4, 70.0, 60.0), (90.0, 20.0, 30.0, 0.0)])
def test_workspace_corners(robot_pose, host_deg):
    robot, pose = robot_pose("D", host_deg)
    ax = viz.plot_schematic(robot, pose)
    yaw = np.radians(host_deg[0])
    world = robot.frame_positions(pose)
    points = _line(ax, "named_points")
    expected = np.array([_plane(world[n], yaw) for n in robot.point_names()])
    np.testing.assert_allclose(np.column_stack([points.get_xdata(), points.get_ydata()]), expected, rtol=0, atol=1e-12)
    # every label stays inside the axes
    canvas = FigureCanvasAgg(ax.figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    for text in ax.texts:
        box = text.get_window_extent(renderer)
        assert frame.x0 - 1 <= box.x0 and box.x1 <= frame.x1 + 1 and frame.y0 - 1 <= box.y0 and box.y1 <= frame.y1 + 1, text.get_text()


def _segment_hits_box(a, b, box) -> bool:
    """The segment ab (display coordinates) passes through the open rectangle ``box`` (Liang-Barsky clipping)."""
    t0, t1 = 0.0, 1.0
    d = b - a
    for p, q in ((-d[0], a[0] - box.x0), (d[0], box.x1 - a[0]), (-d[1], a[1] - box.y0), (d[1], box.y1 - a[1])):
        if p == 0:
            if q <= 0:
                return False
            continue
        t = q / p
        if p < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 >= t1:
            return False
    return True


@pytest.mark.parametrize("config", "ABCD")
def test_no_label_lies_on_a_member(robot_pose, config):
    """The README's schematics (host (0, 15, 40, 0) deg, 7 x 6 in): no label's text box is
    crossed by the centre line of a drawn member (D's M3/M4 label lay on chain C's crank)."""
    from matplotlib.text import Text

    robot, pose = robot_pose(config, (0.0, 15.0, 40.0, 0.0))
    fig = Figure(figsize=(7, 6))
    FigureCanvasAgg(fig)
    ax = viz.plot_schematic(robot, pose, ax=fig.add_subplot())
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    segments = []
    for line in ax.get_lines():
        if (line.get_gid() or "").startswith("member:"):
            xy = ax.transData.transform(np.column_stack(line.get_data()))
            segments += [(a, b) for a, b in zip(xy[:-1], xy[1:]) if np.all(np.isfinite(a)) and np.all(np.isfinite(b))]
    assert len(segments) > 10
    labels = [t for t in ax.texts if t.get_text()]
    assert {"M1", "M2"} <= {name for t in labels for name in t.get_text().split("/")}
    for text in labels:
        box = Text.get_window_extent(text, renderer)  # the text alone, not its leader line
        crossed = [i for i, (a, b) in enumerate(segments) if _segment_hits_box(a, b, box)]
        assert not crossed, f"{config}: label {text.get_text()!r} lies on {len(crossed)} member segment(s)"
