"""2-D kinematic schematics of the mechanism in the arm plane, drawn from the model itself.

Nothing here is a hand-made drawing: every line is read from the Pinocchio model at the
pose. The URDF link tree is rebuilt from the model's frames (each link is a BODY frame
whose ``parentFrame`` is the joint or fixed joint that carries it, whose ``parentFrame`` is
the parent link), and every link is drawn as the segments from its origin (the joint that
carries it) to the origins of its child links -- the joints it carries and its named points.
A link with three or more distinct nodes (the frame, the idler, the end member) is also
filled as a plate. Loop-cut frames (``robot.closures``) are drawn as open rings joined by a
dashed line: at a closed pose the two halves coincide and the loop is seen to close.

Coordinates: horizontal = distance along the arm plane ``-x sin(theta1) + y cos(theta1)``
(world ``y`` at theta1 = 0), vertical = world ``z`` [m].
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from cmrobot.errors import InputError

__all__ = ["CHAIN_COLORS", "CHAIN_LABELS", "link_chain", "plot_schematic", "plot_schematics"]

#: Member colour of each chain (host A, chains B, C, D) and of the motors.
CHAIN_COLORS = {"A": "#2f6fc9", "B": "#d62728", "C": "#2ca02c", "D": "#f08c00", "motor": "#d9331f"}
#: Legend text of each chain.
CHAIN_LABELS = {"A": "host A", "B": "chain B", "C": "chain C", "D": "chain D"}
_LINE_WIDTH = {"A": 3.4, "B": 2.2, "C": 2.2, "D": 1.9}
_ZORDER = {"A": 2.0, "B": 2.3, "C": 2.2, "D": 2.4}
_MOTOR = re.compile(r"^motor\d+$")
_SAME_M = 1e-6  # points closer than this [m] are one node / share one label


def link_chain(link: str) -> str:
    """Chain of a URDF link from its name: ``"B"`` (``b_*``), ``"C"``, ``"D"``, ``"motor"`` or host ``"A"``."""
    if _MOTOR.match(link):
        return "motor"
    for prefix, chain in (("b_", "B"), ("c_", "C"), ("d_", "D")):
        if link.startswith(prefix):
            return chain
    return "A"


@dataclass(frozen=True)
class _Member:
    link: str
    chain: str
    origin: np.ndarray  # (2,) plane coordinates of the link origin
    ends: tuple  # plane coordinates of the distinct child nodes


def _plane(points, yaw_rad: float) -> np.ndarray:
    """(..., 3) world points -> (..., 2) arm-plane coordinates (along-plane distance, z)."""
    p = np.asarray(points, float)
    if yaw_rad == 0.0:
        return np.stack([p[..., 1], p[..., 2]], axis=-1)
    return np.stack([-p[..., 0] * np.sin(yaw_rad) + p[..., 1] * np.cos(yaw_rad), p[..., 2]], axis=-1)


def _yaw(robot, pose) -> float:
    theta = getattr(pose, "host_theta_rad", None)
    return float(theta[0]) if theta is not None and len(theta) else 0.0


def _link_tree(model) -> dict[int, int]:
    """BODY frame index -> parent link's BODY frame index (-1 for the root link)."""
    import pinocchio as pin

    parent = {}
    for i, frame in enumerate(model.frames):
        if frame.type != pin.FrameType.BODY:
            continue
        connector = model.frames[frame.parentFrame]
        up = connector.parentFrame
        parent[i] = up if (up != frame.parentFrame and model.frames[up].type == pin.FrameType.BODY) else -1
    return parent


def _members(robot, data, yaw_rad: float) -> list[_Member]:
    model = robot.model
    parent = _link_tree(model)
    children: dict[int, list[int]] = {}
    for child, up in parent.items():
        if up >= 0:
            children.setdefault(up, []).append(child)
    members = []
    for link, kids in children.items():
        origin = _plane(data.oMf[link].translation, yaw_rad)
        ends = []
        for kid in kids:
            end = _plane(data.oMf[kid].translation, yaw_rad)
            if np.linalg.norm(end - origin) > _SAME_M and all(np.linalg.norm(end - e) > _SAME_M for e in ends):
                ends.append(end)
        name = model.frames[link].name
        if ends and link_chain(name) != "motor":
            members.append(_Member(name, link_chain(name), origin, tuple(ends)))
    return members


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) of 2-D points, monotone chain."""
    pts = sorted(map(tuple, np.round(points, 12)))
    if len(pts) < 3:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _in_plane_pivots(robot, data, yaw_rad: float) -> list[tuple[str, np.ndarray]]:
    """Revolute joints whose axis is normal to the arm plane: (joint name, plane position)."""
    model = robot.model
    normal = np.array([np.cos(yaw_rad), np.sin(yaw_rad), 0.0])
    axes = {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}
    out = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        kind = joint.shortname()
        m = re.match(r"^JointModelR(?:U)?([XYZ])$", kind)
        if m:
            axis = axes[m.group(1)]
        elif kind.startswith("JointModelRevoluteUnaligned"):
            axis = np.asarray(joint.extract().axis, float)
        else:
            continue
        world_axis = data.oMi[j].rotation @ axis
        if abs(float(world_axis @ normal)) > 0.9:
            out.append((model.names[j], _plane(data.oMi[j].translation, yaw_rad)))
    return out


def _groups(names: list[str], xy: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Coincident points share one label ``"A2/A6/B2"``: [(text, position)], first-seen order."""
    groups: list[tuple[list[str], np.ndarray]] = []
    for name, p in zip(names, xy):
        for members, q in groups:
            if np.linalg.norm(p - q) <= _SAME_M:
                members.append(name)
                break
        else:
            groups.append(([name], p))
    return [("/".join(members), q) for members, q in groups]


_POINT_OFFSETS = [(1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1)]
_MOTOR_OFFSETS = [(-1, -1), (1, -1), (-1, 1), (1, 1), (-1, 0), (1, 0), (0, -1), (0, 1)]


@dataclass
class _Label:
    text: str
    xy: np.ndarray
    offsets: list
    radius: float  # first offset distance [pt]
    style: dict


def _text_size_pt(text: str, style: dict) -> tuple[float, float]:
    """Width and height [pt] of ``text`` drawn with ``style`` (the box matplotlib gives it)."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import text_to_path

    size = float(style.get("fontsize", 7.0))
    prop = FontProperties(size=size, weight=style.get("fontweight", "normal"))
    width, _, _ = text_to_path.get_text_width_height_descent(text, prop, ismath=False)
    _, line_height, _ = text_to_path.get_text_width_height_descent("lp", prop, ismath=False)
    return float(width), float(max(line_height, size))


#: Gap [pt] kept between a label's box and the edge of a drawn member.
_LINE_GAP_PT = 1.0
#: Clearance [pt] from a member's centre line when its width is not given: half the widest
#: member (host A, 3.4 pt) and the gap.
_LINE_PAD_PT = 0.5 * max(_LINE_WIDTH.values()) + _LINE_GAP_PT
#: Clearance [pt] kept between two labels' boxes.
_LABEL_PAD_PT = 1.0


def _place_labels(ax, labels: list[_Label], obstacles: list[tuple[np.ndarray, float]], lines: list[np.ndarray] = (),
                  line_pad_pt: float = _LINE_PAD_PT) -> list:
    """Greedy decluttering: put each label at the first offset whose box hits nothing.

    Text boxes are the font's own extents of each text (its glyph widths, bold or not,
    and the line height) in display units with the axes' current layout, so call this
    once the layout is final (after ``fig.draw_without_rendering()``). A label avoids the
    boxes of the labels placed before it and the ``obstacles`` (data point, radius [pt]:
    markers, motor discs); it also avoids the drawn ``lines`` (polylines in data
    coordinates, or ``(polyline, line width [pt])`` pairs; a label keeps half the width
    plus 1 pt from the centre line, ``line_pad_pt`` when no width is given) where it can, and stays inside the axes. Far labels get a leader
    line. Returns the ``Annotation``s.
    """
    ax.apply_aspect()
    to_px = ax.figure.dpi / 72.0
    samples, pads = _line_samples(ax, lines, line_pad_pt, to_px)
    where = ax.transData.transform(np.array([label.xy for label in labels]).reshape(-1, 2))
    board = _Board(where, _obstacle_boxes(ax, obstacles, to_px), samples, pads, ax.bbox.extents, to_px)
    artists = []
    for index in board.crowded_first():
        label = labels[index]
        px, py = where[index]
        w, h = (v * to_px for v in _text_size_pt(label.text, label.style))
        offsets = board.offsets_away(index, label)
        choice = board.search(index, label, offsets, w, h)
        if choice is None:  # nowhere free: the first choice, overlapping
            (dx, dy), radius = offsets[0], label.radius
            box = (px, py, px + w, py + h)
        else:
            dx, dy, radius, box = choice
        far = board.place(index, box, radius > label.radius + 1e-9)
        artists.append(_annotate(ax, label, dx, dy, radius, far))
    return artists


def _obstacle_boxes(ax, obstacles: list[tuple[np.ndarray, float]], to_px: float) -> np.ndarray:
    """(n, 4) display boxes [px] (x0, y0, x1, y1) of the obstacles (data point, radius [pt])."""
    fixed = []
    for xy, r in obstacles:
        x, y = ax.transData.transform(xy)
        fixed.append((x - r * to_px, y - r * to_px, x + r * to_px, y + r * to_px))
    return np.array(fixed, float).reshape(-1, 4)


def _line_samples(ax, lines, line_pad_pt: float, to_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Points [px] every ~1 pt along each drawn segment, with the clearance [px] each needs."""
    samples, pads = [], []
    for line in lines:
        xy, width_pt = line if isinstance(line, tuple) else (line, None)
        pad = (line_pad_pt if width_pt is None else 0.5 * width_pt + _LINE_GAP_PT) * to_px
        pts = ax.transData.transform(np.asarray(xy, float))
        for a, b in zip(pts[:-1], pts[1:]):
            if np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
                n = max(int(np.hypot(*(b - a)) / to_px), 1)
                samples.append(a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a))
                pads.append(np.full(n + 1, pad))
    return (np.vstack(samples) if samples else np.zeros((0, 2))), (np.concatenate(pads) if pads else np.zeros(0))


def _crosses(a, b, c, d) -> bool:
    """Segments ab and cd intersect (proper crossing)."""

    def orient(p, q, r):
        return np.sign((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))

    return orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0


def _center(box) -> np.ndarray:
    """Centre [px] of a display box (x0, y0, x1, y1)."""
    return np.array([(box[0] + box[2]) / 2, (box[1] + box[3]) / 2])


@dataclass
class _Board:
    """What the labels of one axes must avoid, in display units [px], and what is placed so far."""

    where: np.ndarray  # (n, 2) anchor point of each label
    fixed: np.ndarray  # (m, 4) obstacle boxes
    samples: np.ndarray  # (k, 2) points along the drawn members
    pads: np.ndarray  # (k,) clearance of each sample
    frame: np.ndarray  # (4,) the axes' box
    to_px: float  # px per pt
    placed: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # boxes of the labels placed
    leaders: list = field(default_factory=list)  # (box centre, anchor) of the leader lines

    def crowded_first(self) -> list[int]:
        """Label indices, the most crowded (most anchors within 30 pt) first."""
        crowd = [int(np.sum(np.hypot(*(self.where - w).T) < 30 * self.to_px)) for w in self.where]
        return sorted(range(len(self.where)), key=lambda i: (-crowd[i], i))

    def offsets_away(self, index: int, label: _Label) -> list:
        """The label's offset directions, those pointing away from its neighbours (within 30 pt) first."""
        offsets = list(label.offsets)
        near = [w_ for w_ in self.where if 1.0 < np.hypot(*(w_ - self.where[index])) < 30 * self.to_px]
        if near:
            away = self.where[index] - np.mean(near, axis=0)
            offsets.sort(key=lambda d: -float(np.dot(np.array(d) / np.hypot(*d), away)))
        return offsets

    def closest_is(self, index: int, box) -> bool:
        """The box centre is nearer to this label's point than to any other labelled point."""
        where = self.where
        center = _center(box)
        others = np.hypot(*(where - where[index]).T) > 1.0  # (coincident anchors are the same point)
        return not np.any(others) or np.hypot(*(center - where[index])) < np.hypot(*(where[others] - center).T).min()

    def leader_ok(self, index: int, box) -> bool:
        """The leader of a far label crosses no other leader and no placed label."""
        center = _center(box)
        anchor = self.where[index]
        if any(_crosses(center, anchor, c, a) for c, a in self.leaders):
            return False
        for b in self.placed:
            corners = [(b[0], b[1]), (b[2], b[1]), (b[2], b[3]), (b[0], b[3])]
            if any(_crosses(center, anchor, corners[k], corners[(k + 1) % 4]) for k in range(4)):
                return False
        return True

    def free(self, box, strict: bool) -> bool:
        """The box is inside the axes, clear of labels and obstacles and, if ``strict``, of the members."""
        frame, samples, pads = self.frame, self.samples, self.pads
        if not (frame[0] <= box[0] and box[2] <= frame[2] and frame[1] <= box[1] and box[3] <= frame[3]):
            return False
        gap = _LABEL_PAD_PT * self.to_px
        for boxes in (self.placed, self.fixed):
            if np.any((boxes[:, 0] < box[2] + gap) & (box[0] - gap < boxes[:, 2]) & (boxes[:, 1] < box[3] + gap) & (box[1] - gap < boxes[:, 3])):
                return False
        if strict and len(samples):
            inside = ((samples[:, 0] > box[0] - pads) & (samples[:, 0] < box[2] + pads)
                      & (samples[:, 1] > box[1] - pads) & (samples[:, 1] < box[3] + pads))
            if np.any(inside):
                return False
        return True

    def search(self, index: int, label: _Label, offsets: list, w: float, h: float):
        """First free (dx, dy, radius [pt], box [px]) over growing radii, strict pass first; None if none."""
        px, py = self.where[index]
        to_px = self.to_px
        for strict in (True, False):
            for radius in label.radius + np.array([0.0, 5.0, 11.0, 19.0, 30.0, 44.0, 60.0]):
                for dx, dy in offsets:
                    x0 = px + dx * radius * to_px - (w if dx < 0 else (w / 2 if dx == 0 else 0))
                    y0 = py + dy * radius * to_px - (h if dy < 0 else (h / 2 if dy == 0 else 0))
                    box = (x0, y0, x0 + w, y0 + h)
                    # a label next to its point must be nearest to it; farther ones get a leader
                    if self.free(box, strict) and (not strict or (self.leader_ok(index, box) if radius > label.radius else self.closest_is(index, box))):
                        return (dx, dy, float(radius), box)
        return None

    def place(self, index: int, box, moved_out: bool) -> bool:
        """Record the label's box; True (and a leader recorded) if it is far from its point."""
        self.placed = np.vstack([self.placed, box])
        far = moved_out or not self.closest_is(index, box)
        if far:
            self.leaders.append((_center(box), self.where[index]))
        return far


def _annotate(ax, label: _Label, dx: float, dy: float, radius: float, far: bool):
    """The label's ``Annotation`` at offset (dx, dy) x radius [pt] from its point, with a leader if ``far``."""
    return ax.annotate(
        label.text,
        xy=label.xy,
        xytext=(dx * radius, dy * radius),
        textcoords="offset points",
        ha="left" if dx > 0 else ("right" if dx < 0 else "center"),
        va="bottom" if dy > 0 else ("top" if dy < 0 else "center"),
        zorder=8,
        arrowprops=dict(arrowstyle="-", lw=0.6, color="0.25", shrinkA=0, shrinkB=1.5) if far else None,
        **label.style,
    )


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _angles_text(pose) -> str:
    theta = getattr(pose, "host_theta_rad", None)
    if theta is None:
        return ""
    deg = ", ".join(f"{v:.1f}" for v in np.degrees(np.asarray(theta, float)))
    names = ", ".join(f"θ{i + 1}" for i in range(len(theta)))
    return f"host ({names}) = ({deg})°"


def _legend_handles(chains) -> list:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=CHAIN_COLORS[c], lw=_LINE_WIDTH[c], label=CHAIN_LABELS[c]) for c in ("A", "B", "C", "D") if c in chains]
    handles += [
        Line2D([], [], ls="none", marker="o", ms=12, color=CHAIN_COLORS["motor"], alpha=0.85, label="motor"),
        Line2D([], [], ls="none", marker="o", ms=7, mfc="white", mec="0.15", label="revolute pair"),
        Line2D([], [], ls="--", lw=1.0, marker="o", ms=9, mfc="none", mec="k", color="k", label="loop cut (closed)"),
        Line2D([], [], ls="none", marker="o", ms=3.5, color="k", label="named point"),
    ]
    return handles


def plot_schematic(robot, pose, *, ax=None, annotate: bool = True, legend: bool = True, fontsize: float = 7.0, label_now: bool = True):
    """Draw the mechanism of ``robot`` at ``pose`` in the arm plane and return the axes.

    Members are coloured by chain (host A blue, B red, C green, D orange, from the link
    names), motors are big red discs labelled M1..M4 (from ``robot.spec.actuators``), named
    points are black dots labelled A1.., B.., C.., D.., H, I, J (coincident points share
    a label), the ground is hatched under the base. Never calls ``plt.show()``.

    Args:
        robot: A :class:`cmrobot.Robot`.
        pose: A :class:`cmrobot.Pose` of ``robot``.
        ax: Axes to draw in; default: a new ``matplotlib.figure.Figure`` (not registered
            with pyplot, so nothing needs closing).
        annotate: Label the named points.
        legend: Draw a legend of the chains and symbols.
        fontsize: Label font size [pt].
        label_now: Place the labels now (they are placed, avoiding each other, for the
            figure's current layout); :func:`plot_schematics` defers it until all panels
            are drawn.

    Returns:
        The ``matplotlib.axes.Axes``. Artists carry ``gid``s: ``"named_points"`` (one
        line, data in ``robot.point_names()`` order), ``"motors"`` (actuator order),
        ``"member:<link>"``, ``"plate:<link>"``, ``"pivots"``, ``"cut:<closure>"``, ``"ground"``.
    """
    import pinocchio as pin
    from matplotlib.figure import Figure

    if ax is None:
        ax = Figure(figsize=(7.5, 5.2), layout="constrained").add_subplot()
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pose.q)
    yaw = _yaw(robot, pose)
    members = _members(robot, data, yaw)
    chains = _draw_members(ax, members)
    actuators, motor_xy = _draw_motors(ax, robot, data, yaw)
    _draw_pivots(ax, robot, data, yaw)
    cut_rings = _draw_cuts(ax, robot, data, yaw)
    names, xy = _draw_named_points(ax, robot, pose, yaw)
    _draw_ground(ax, model, data, yaw, [xy, motor_xy, *[np.array([m.origin, *m.ends]) for m in members]] if (members or names) else [])
    _dress_axes(ax, robot, pose, yaw, chains, legend=legend, fontsize=fontsize)
    # labels: placed once the layout is final (see _label_axes)
    jobs = []
    if len(motor_xy):
        style = dict(fontsize=fontsize + 1, color=CHAIN_COLORS["motor"], fontweight="bold")
        jobs += [_Label(t, p, _MOTOR_OFFSETS, 9.0, style) for t, p in _groups([f"M{a.index}" for a in actuators], motor_xy)]
    if annotate and names:
        jobs += [_Label(t, p, _POINT_OFFSETS, 5.0, dict(fontsize=fontsize, color="k")) for t, p in _groups(names, xy)]
    obstacles = [(p, 2.5) for p in xy] + [(p, 8.5) for p in motor_xy] + cut_rings
    lines = [(np.column_stack(line.get_data()), float(line.get_linewidth())) for line in ax.get_lines()
             if (line.get_gid() or "").startswith("member:")]
    ax._viz_pending_labels = (jobs, obstacles, lines)
    if label_now:
        _label_axes([ax])
    return ax


def _frame_xy(model, data, name: str, yaw_rad: float) -> np.ndarray:
    """Arm-plane position [m] of the model frame ``name``."""
    return _plane(data.oMf[model.getFrameId(name)].translation, yaw_rad)


def _draw_members(ax, members: list[_Member]) -> set:
    """Draw each link (segments origin -> child nodes, or a plate for >= 3 nodes); returns the chains drawn."""
    from matplotlib.patches import Polygon

    chains = set()
    for m in members:
        color, lw, z = CHAIN_COLORS[m.chain], _LINE_WIDTH[m.chain], _ZORDER[m.chain]
        chains.add(m.chain)
        nodes = np.array([m.origin, *m.ends])
        hull = _hull(nodes) if len(nodes) >= 3 else nodes[:0]
        if len(hull) >= 3:
            # a plate (three or more joints on one rigid link): outline + light fill
            outline = np.vstack([hull, hull[:1]])
            ax.plot(outline[:, 0], outline[:, 1], color=color, lw=0.55 * lw, solid_joinstyle="round", zorder=z, gid=f"member:{m.link}")
            ax.add_patch(Polygon(hull, closed=True, facecolor=color, edgecolor="none", alpha=0.25, zorder=z - 0.5, gid=f"plate:{m.link}"))
            continue
        xs, ys = [], []
        for end in m.ends:
            xs += [m.origin[0], end[0], np.nan]
            ys += [m.origin[1], end[1], np.nan]
        ax.plot(xs[:-1], ys[:-1], color=color, lw=lw, solid_capstyle="round", zorder=z, gid=f"member:{m.link}")
    return chains


def _draw_motors(ax, robot, data, yaw_rad: float) -> tuple[list, np.ndarray]:
    """Motor discs under the members (links seen passing through them); returns the actuators and their (n, 2) positions [m]."""
    model = robot.model
    actuators = [a for a in getattr(robot.spec, "actuators", ()) if a.motor and model.existFrame(a.motor)]
    motor_xy = np.array([_frame_xy(model, data, a.motor, yaw_rad) for a in actuators]).reshape(-1, 2)
    if len(motor_xy):
        ax.plot(motor_xy[:, 0], motor_xy[:, 1], ls="none", marker="o", ms=17, color=CHAIN_COLORS["motor"], alpha=0.85, zorder=1.5, gid="motors")
    return actuators, motor_xy


def _draw_pivots(ax, robot, data, yaw_rad: float) -> None:
    """White rings at the revolute pairs of the tree whose axis is normal to the arm plane."""
    pivots = _in_plane_pivots(robot, data, yaw_rad)
    if pivots:
        pxy = np.array([p for _, p in pivots])
        ax.plot(pxy[:, 0], pxy[:, 1], ls="none", marker="o", ms=7, mfc="white", mec="0.15", mew=0.9, zorder=5, gid="pivots")


def _draw_cuts(ax, robot, data, yaw_rad: float) -> list[tuple[np.ndarray, float]]:
    """Open rings joined by a dashed line at each point loop cut; returns the rings as (position [m], radius [pt])."""
    cut_rings = []
    for closure in robot.closures:
        if closure.type != "point":
            continue
        p1, p2 = _frame_xy(robot.model, data, closure.frame1, yaw_rad), _frame_xy(robot.model, data, closure.frame2, yaw_rad)
        cut_rings += [(p1, 4.5), (p2, 4.5)]
        ax.plot([p1[0], p2[0]], [p1[1], p2[1]], ls="--", lw=1.0, color="k", marker="o", ms=9, mfc="none", mec="k", mew=1.2, zorder=5.5, gid=f"cut:{closure.name}")
    return cut_rings


def _draw_named_points(ax, robot, pose, yaw_rad: float) -> tuple[list, np.ndarray]:
    """Black dots at the robot's named points; returns their names and (n, 2) positions [m]."""
    names = robot.point_names() if hasattr(robot, "point_names") else []
    world = robot.frame_positions(pose, names) if names else {}
    xy = _plane(np.array([world[n] for n in names]), yaw_rad) if names else np.zeros((0, 2))
    if names:
        ax.plot(xy[:, 0], xy[:, 1], ls="none", marker="o", ms=3.5, color="k", zorder=6, gid="named_points")
    return names, xy


def _draw_ground(ax, model, data, yaw_rad: float, drawn: list[np.ndarray]) -> None:
    """Hatched ground under the base (the root link's origin), 24 % of the drawing's span [m] wide."""
    from matplotlib.patches import Rectangle

    root = [i for i, up in _link_tree(model).items() if up == -1]
    base = _plane(data.oMf[root[0]].translation, yaw_rad) if root else np.zeros(2)
    everything = np.vstack(drawn) if drawn else base[None]
    span = float(max(np.ptp(everything[:, 0]), np.ptp(everything[:, 1]), 0.5))
    half, depth = 0.12 * span, 0.025 * span
    ax.add_patch(Rectangle((base[0] - half, base[1] - depth), 2 * half, depth, hatch="////", fill=False, lw=0, edgecolor="0.3", zorder=1, gid="ground"))
    ax.plot([base[0] - half, base[0] + half], [base[1], base[1]], color="0.2", lw=1.5, zorder=1.1)


def _dress_axes(ax, robot, pose, yaw_rad: float, chains: set, *, legend: bool, fontsize: float) -> None:
    """Limits, equal aspect, grid, axis labels [m], title (host angles [deg]) and the legend if asked."""
    ax.margins(0.04)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, lw=0.4, alpha=0.4)
    ax.set_axisbelow(True)
    if abs(yaw_rad) < 1e-15:
        ax.set_xlabel("y [m]")
    else:
        ax.set_xlabel(f"distance along the arm plane [m] (θ1 = {np.degrees(yaw_rad):.1f}°)")
    ax.set_ylabel("z [m]")
    config = getattr(robot, "config", "")
    ax.set_title(f"Configuration {config}: {_angles_text(pose)}", fontsize=fontsize + 3)
    if legend:
        ax.legend(handles=_legend_handles(chains), loc="lower right", fontsize=fontsize, framealpha=0.9)


def _label_axes(axes) -> None:
    """Run the figure's layout, then place the pending labels of ``axes``."""
    axes = list(axes)
    if not axes:
        return
    axes[0].figure.draw_without_rendering()
    for ax in axes:
        jobs, obstacles, lines = getattr(ax, "_viz_pending_labels", ([], [], []))
        ax._viz_pending_labels = ([], [], [])
        _place_labels(ax, jobs, obstacles, lines)


def plot_schematics(robots_and_poses, *, fig=None, ncols: int | None = None, annotate: bool = True, fontsize: float = 6.5):
    """One schematic panel per ``(robot, pose)`` pair (e.g. configurations A-D) and one legend.

    Args:
        robots_and_poses: Iterable of ``(robot, pose)`` pairs (or a dict of them).
        fig: Figure to draw in; default: a new ``matplotlib.figure.Figure`` sized to fit.
        ncols: Panels per row; default 2 for four panels (2 x 2), else all in one row.
        annotate: Label the named points.

    Returns:
        The ``matplotlib.figure.Figure``.
    """
    from matplotlib.figure import Figure

    pairs = list(robots_and_poses.values() if hasattr(robots_and_poses, "values") else robots_and_poses)
    if not pairs:
        raise InputError("plot_schematics needs at least one (robot, pose) pair")
    n = len(pairs)
    ncols = ncols or (2 if n == 4 else n)
    nrows = -(-n // ncols)
    if fig is None:
        fig = Figure(figsize=(6.8 * ncols, 5.0 * nrows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    chains = set()
    for ax, (robot, pose) in zip(axes, pairs):
        plot_schematic(robot, pose, ax=ax, annotate=annotate, legend=False, fontsize=fontsize, label_now=False)
        chains |= {link_chain(line.get_gid()[len("member:"):]) for line in ax.get_lines() if (line.get_gid() or "").startswith("member:")}
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.legend(handles=_legend_handles(chains), loc="outside lower center", ncol=len(_legend_handles(chains)), fontsize=fontsize + 1)
    _label_axes(axes[:n])
    return fig
