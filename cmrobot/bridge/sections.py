"""The warping analyses behind a robot's beam model, solved ahead on an executor's workers.

Building a beam model for the first time solves each member's section with
:func:`cmrobot.fem.section_solver.warping_rectangle` (~0.5 s a section, ~1.2 s to import
``sectionproperties``), one after the other. A command that has workers anyway (an executor
session) can solve them first, side by side: :func:`solve_sections_ahead` sends the sections the
disk cache lacks to the session and stores the solutions; the beam models built afterwards, in
this process and in the workers, read them from disk. The solutions are the same function of the
same inputs wherever they run, so the numbers do not depend on who solved them.
"""

from __future__ import annotations

from collections.abc import Iterable

from cmrobot.bridge.beam_model import _check_options, _link_material, _section_size
from cmrobot.errors import translate_fem_errors
from cmrobot.fem.section_solver import solve_ahead
from cmrobot.rigid.robot import Robot

__all__ = ["solve_sections_ahead", "warping_sections"]


def warping_sections(robot: Robot) -> tuple[tuple[float, float, float, float], ...]:
    """``(width_y_m, height_z_m, wall_m, poissons_ratio)`` of each section the beam model of ``robot``
    solves by the warping analysis (its default ``section_method="warping"``), in member order, each once.

    Raises:
        ModelError: ``robot`` declares no beam model, or a member lacks its section parameters.
    """
    beam, _, _ = _check_options(robot, None, None, "warping")
    _, poisson = _link_material(robot.params)
    return tuple(dict.fromkeys((*_section_size(robot, m.section, m.link), poisson) for m in beam.members))


@translate_fem_errors
def solve_sections_ahead(robots: Iterable[Robot], *, session, progress: bool | None = None) -> int:
    """Solve on ``session`` (an :meth:`cmrobot.executors.Executor.session`) the warping analyses of the
    beam models of ``robots`` that the disk cache lacks, and store them there; how many were solved.

    With the disk cache off (``CMROBOT_CACHE_DIR=off``) nothing is solved ahead (each beam model
    solves its own sections, as without this call). ``progress``: a bar (None: on a terminal).
    """
    sections = [section for robot in robots for section in warping_sections(robot)]

    def on_session(function, specs: list) -> list:
        return session.map(function, specs, desc="section analyses", progress=progress)

    return solve_ahead(sections, map_function=on_session)
