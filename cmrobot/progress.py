"""Progress bars on long work: shown on a terminal, quiet in logs and pipes."""

from __future__ import annotations

import sys

__all__ = ["progress_bar"]


def progress_bar(*, total: int, desc: str, unit: str = "it", enabled: bool | None = None):
    """A tqdm bar on standard error.

    Args:
        total: Number of steps.
        desc: Label.
        unit: Name of one step.
        enabled: True/False to force; None (default): only when standard error is a
            terminal, so that logs of batch runs are not flooded.
    """
    from tqdm import tqdm

    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(total=total, desc=desc, unit=unit, leave=False, disable=not enabled, file=sys.stderr)
