"""Pallet-cycle jobs (``POST /v1/cycle``): :func:`cmrobot.motion.cycle.pallet_cycle` of each
configuration in turn on the job thread, with the progress over the boxes of every
configuration and a cancellation honoured between two boxes. The result is the cycle
report's JSON document (:func:`cmrobot.documents.cycle_document`, what ``cmrobot cycle``
writes as report.json)."""

from __future__ import annotations

from cmrobot.errors import SweepCancelled
from cmrobot.service.jobs import JobCancelled
from cmrobot.service.models import CycleRequest

__all__ = ["check_cycle", "run_cycle"]


def check_cycle(body: CycleRequest) -> None:
    """Refuse the job's bad input before it is queued: the box above the rated payload
    (without allow_overload), parameters that make no robot, a box or the pick out of the
    workspace of any configuration (the project's errors, answered 422)."""
    from cmrobot.motion.cycle import check_cycle_input

    check_cycle_input(body.configs(), body.checked_pattern(), params=dict(body.params), payload_kg=body.payload_kg,
                      allow_overload=body.allow_overload, workspace=True)


def run_cycle(request: dict, progress, cancelled) -> dict:
    """Compute the cycle job ``request`` (a validated :class:`CycleRequest` as a dict):
    ``progress(fraction)`` after every box, :class:`JobCancelled` when ``cancelled()``."""
    from cmrobot.documents import cycle_document
    from cmrobot.motion.cycle import pallet_cycle

    body = CycleRequest.model_validate(request)
    pattern = body.checked_pattern()
    configs = body.configs()
    total = len(configs) * pattern.n_boxes
    cycles = {}
    try:
        for index, config in enumerate(configs):
            def on_progress(boxes: int, before: int = index * pattern.n_boxes) -> None:
                progress((before + boxes) / total)

            cycles[config] = pallet_cycle(config, pattern, **body.cycle_options(), progress=False, on_progress=on_progress,
                                          cancelled=cancelled)
    except SweepCancelled:
        raise JobCancelled from None
    return cycle_document(cycles)
