"""The service's robots: an instance of the library's robot cache (:class:`cmrobot.rigid.cache.RobotCache`),
sized by the service's settings, with the two ways in the endpoints use; robots are keyed by
configuration, parameters and payload.

A robot keeps no state between calls and its Pinocchio data are per thread, so concurrent
requests share the one robot of their (configuration, parameters). A solve is a function
of its arguments (:meth:`cmrobot.Robot.solve`), so an answer does not depend on what the
robot served before or alongside: it equals, to the last bit, ``robot.solve(theta,
host=...)`` on a robot from ``cmrobot.load``.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from cmrobot.rigid import cache
from cmrobot.rigid.payload import Payload
from cmrobot.rigid.robot import Pose, Robot
from cmrobot.rigid.workspace import Workspace

__all__ = ["RobotCache", "solve_fresh"]


def solve_fresh(robot: Robot, theta_rad, *, host: bool) -> Pose:
    """Close the loops at ``theta_rad`` [rad] from the solver's cold start: ``robot.solve(theta_rad, host=host)``."""
    return robot.solve(theta_rad, host=host)


class RobotCache(cache.RobotCache):
    """The library's robot cache (thread-safe, bounded LRU, keyed by configuration and
    parameter digest, and payload), as the endpoints use it.

    Args:
        size: Robots kept; the least recently used is dropped beyond it (a request still
            using it finishes with it).
    """

    @contextmanager
    def robot(self, config: str, params: Mapping[str, float], payload: Payload | None = None) -> Iterator[Robot]:
        """The robot of ``config`` with ``params`` and ``payload`` for this request (loaded on
        first use; shared; the request model checked the payload's rating)."""
        yield self.get(config, params, payload=payload)

    def workspace(self, config: str, params: Mapping[str, float] | None = None) -> Workspace:
        """The (immutable) workspace of ``config``."""
        return self.get(config, params).workspace
