"""The FastAPI application: the ``/v1`` API, the interactive page at ``/`` and the OpenAPI
docs at ``/docs``, every asset served from installed packages (works offline)."""

from __future__ import annotations

import functools
from contextlib import asynccontextmanager
from importlib import resources, util
from pathlib import Path

from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from starlette.responses import Response

from cmrobot import __version__
from cmrobot.service.api import JSONDocument, api_router
from cmrobot.service.errors import BodySizeLimit, error_response, install_error_handlers
from cmrobot.service.runtime import Runtime
from cmrobot.service.settings import ServiceSettings

__all__ = ["ASSETS", "create_app"]


def _swagger_file(name: str) -> Path:
    import swagger_ui_bundle

    return Path(swagger_ui_bundle.swagger_ui_path) / name


def _package_file(package: str, name: str):
    return resources.files(package).joinpath(*name.split("/"))


def _meshcat_file(name: str) -> Path:
    """A file of the installed ``meshcat`` package, found without importing it (its import
    starts nothing but warns about pyzmq's old event loop)."""
    return Path(util.find_spec("meshcat").origin).parent.joinpath(*name.split("/"))


#: The only files the app serves: name in ``/static/{name}`` -> (where it is, media type).
#: No client-named path is ever opened.
ASSETS = {
    "page.js": (lambda: _package_file("cmrobot.service", "static/page.js"), "text/javascript"),
    "page.css": (lambda: _package_file("cmrobot.service", "static/page.css"), "text/css"),
    "meshcat.js": (lambda: _meshcat_file("viewer/dist/main.min.js"), "text/javascript"),
    "swagger-ui-bundle.js": (lambda: _swagger_file("swagger-ui-bundle.js"), "text/javascript"),
    "swagger-ui.css": (lambda: _swagger_file("swagger-ui.css"), "text/css"),
    "favicon.png": (lambda: _swagger_file("favicon-32x32.png"), "image/png"),
}


@functools.cache
def _asset(name: str) -> bytes:
    return ASSETS[name][0]().read_bytes()


@functools.cache
def _page() -> bytes:
    return _package_file("cmrobot.service", "static/index.html").read_bytes()


def _without_fastapi_422(app: FastAPI) -> None:
    """Make ``app.openapi()`` leave out the 422 answer FastAPI adds on its own to every route
    with a parameter, in its own error schema: a route whose parameters cannot fail
    validation (a job id is any text) never answers it, and the routes that do document
    their 422 with the service's error document."""
    generate = app.openapi

    def openapi() -> dict:
        if app.openapi_schema is None:
            schema = generate()
            for operations in schema["paths"].values():
                for operation in operations.values():
                    answer = operation["responses"].get("422", {})
                    if "HTTPValidationError" in str(answer.get("content", "")):
                        del operation["responses"]["422"]
            for name in ("HTTPValidationError", "ValidationError"):
                schema.get("components", {}).get("schemas", {}).pop(name, None)
        return app.openapi_schema

    app.openapi = openapi


def create_app(settings: ServiceSettings | None = None) -> FastAPI:
    """The service as an ASGI application.

    Args:
        settings: Limits; default: those ``cmrobot serve`` put in the environment
            (:data:`cmrobot.service.settings.ENV_SETTINGS`), else the defaults.
    """
    settings = settings or ServiceSettings.from_env()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        runtime = Runtime(settings)
        runtime.start()
        app.state.runtime = runtime
        try:
            yield
        finally:
            runtime.stop()

    app = FastAPI(
        title="cmrobot",
        version=__version__,
        description="Kinematics, inertia and dynamics of the controllable-mechanism palletizing robot, "
                    "configurations A-D. SI units, angles in rad. Errors: {\"error\": {status, type, message, errors}}.",
        docs_url=None,
        redoc_url=None,
        lifespan=lifespan,
        default_response_class=JSONDocument,
    )
    install_error_handlers(app)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.include_router(api_router())
    _without_fastapi_422(app)

    @app.get("/", include_in_schema=False)
    async def page():
        return Response(_page(), media_type="text/html; charset=utf-8")

    @app.get("/static/{name}", include_in_schema=False)
    async def static(name: str):
        if name not in ASSETS:
            return error_response(404, "http", f"no static file {name[:40]!r}; the page's files are: {', '.join(ASSETS)}")
        return Response(_asset(name), media_type=ASSETS[name][1], headers={"Cache-Control": "max-age=3600"})

    @app.get("/docs", include_in_schema=False)
    async def docs():
        return get_swagger_ui_html(openapi_url=app.openapi_url, title="cmrobot API", swagger_js_url="/static/swagger-ui-bundle.js",
                                   swagger_css_url="/static/swagger-ui.css", swagger_favicon_url="/static/favicon.png")

    return app
