"""The cmrobot service: a JSON HTTP API (FastAPI) for kinematics, inertia and dynamics, and
an interactive page with a live Meshcat viewer (``cmrobot serve``).

Its packages (FastAPI, uvicorn, pydantic) are part of the base install. Modules: settings
(limits), models (request bodies), responses (answer models), robots (cache, one robot copy
per request), scene (Meshcat commands for the page), jobs and maps (map jobs), errors (JSON
errors, body size limit), runtime (per-process state), api (the ``/v1`` routes), app
(:func:`create_app`). The JSON answers are the documents of :mod:`cmrobot.documents`, the
CLI's ``--json`` in radians.
"""

from cmrobot.service.app import create_app
from cmrobot.service.settings import ServiceSettings

__all__ = ["ServiceSettings", "create_app"]
