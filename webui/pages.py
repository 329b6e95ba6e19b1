"""The HTML pages. Each is a server-rendered shell (Jinja2, autoescaped); its script fetches the
JSON API (same origin, the login cookie) and draws the data.

    /                    experiments
    /login?code=...      the login link (``webui/login.py``; ``?token=`` is refused on every page)
    /logged-out          where the Log out button (``POST /logout``) lands
    /runs                every run, live
    /launch              the sweep form
    /experiments/{id}    the paper's figures for one sweep
    /runs/{id}           one run: curves, choices, outcomes, interest regions, the arm
    /compare?runs=...    runs (or ?experiments=...) overlaid, settings side by side
    /docs, /redoc        the API's reference (Swagger UI, ReDoc; vendored files, no CDN)

An unknown run or experiment (or any unknown page) answers 404 with a page that says so and
where to go; under ``/api`` a 404 stays JSON (``webui.not_found``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, Response
from fastapi.templating import Jinja2Templates

from server.db.session import Database
from server.stores import runs
from server.stores.run_status import RunStatus
from server.views.world_spaces import experiment_spaces, run_spaces, world_spaces
from webui.assets import module_url, static_url
from webui.forms import launch_choices, settings_fields
from worker.plugins import registry
from worker.plugins.spaces import OutcomeSpace
from worker.protocol import PACKAGE_VERSION, STRATEGIES
from worker.settings import EvaluationConfig, algorithms

TEMPLATES = Jinja2Templates(directory=Path(__file__).parent / "templates")
TEMPLATES.env.globals.update(
    static=static_url,
    module=module_url,
    version=PACKAGE_VERSION,
)

router = APIRouter(include_in_schema=False)


def _installed() -> dict[str, Any]:
    """What the pages' scripts know of the installed plugins (the page context, no run's data):
    each learner's label and declared colour (colours.js fills the rest from its palette), each
    world's label and whether its experiments have the paper's claims."""
    return {
        "learners": [
            {"name": d.name, "label": d.label, "colour": d.colour}
            for d in registry.learners().values()
        ],
        "worlds": [
            {"name": d.name, "label": d.label, "claims": d.claims is not None}
            for d in registry.worlds().values()
        ],
    }


def _page(
    request: Request,
    template: str,
    active: str,
    spaces: tuple[OutcomeSpace, ...] | None = None,
    **context: Any,
) -> HTMLResponse:
    """A page; ``spaces`` are the ones it renders (a run's or an experiment's world's; None:
    the default world's at its default settings)."""
    return TEMPLATES.TemplateResponse(
        request,
        template,
        {
            "active": active,
            "algorithms": algorithms(),
            "installed": _installed(),
            "spaces": [s.to_dict() for s in (world_spaces() if spaces is None else spaces)],
            "strategies": STRATEGIES,
            "unreached_error": EvaluationConfig().unreached_error,
            **context,
        },
    )


@router.get("/")
def home(request: Request) -> HTMLResponse:
    """Experiments."""
    return _page(request, "home.html", "home")


@router.get("/runs")
def runs_page(request: Request) -> HTMLResponse:
    # Every setting's path, for the column chooser (a list setting shows, but does not sort).
    paths = [
        {"path": f["name"].removeprefix("settings."), "kind": f["kind"]}
        for g in settings_fields()
        for f in g["fields"]
    ]
    return _page(
        request,
        "runs.html",
        "runs",
        statuses=[s.value for s in RunStatus],
        setting_paths=paths,
    )


@router.get("/launch")
def launch_page(request: Request) -> HTMLResponse:
    return _page(request, "launch.html", "launch", groups=settings_fields(), **launch_choices())


def not_found_page(request: Request, what: str, back: str = "/", back_label: str = "") -> Response:
    """The 404 page: what was not found, and a link to where the existing ones are listed."""
    resp = _page(
        request,
        "not_found.html",
        "",
        what=what,
        back=back,
        back_label=back_label or "the experiments",
    )
    resp.status_code = 404
    return resp


def _existing_id(request: Request, exists: Callable[[Database, int], bool], raw: str) -> int | None:
    """``raw`` as the id of a stored row, else None (not a number, or no such row).

    The page shell reads no data (its script does, with the login cookie); only whether the id
    exists is checked here, so an unknown one gets a 404 page instead of an empty shell."""
    if not raw.isdigit() or len(raw) > 12:
        return None
    return int(raw) if exists(request.app.state.db, int(raw)) else None


@router.get("/experiments/{experiment_id}", response_model=None)
def experiment_page(request: Request, experiment_id: str) -> Response:
    found = _existing_id(request, runs.experiment_exists, experiment_id)
    if found is None:
        return not_found_page(request, f"experiment {experiment_id}", "/", "the experiments")
    spaces = experiment_spaces(request.app.state.db, found)
    return _page(request, "experiment.html", "home", spaces, experiment_id=found)


@router.get("/runs/{run_id}", response_model=None)
def run_page(request: Request, run_id: str) -> Response:
    found = _existing_id(request, runs.run_exists, run_id)
    if found is None:
        return not_found_page(request, f"run {run_id}", "/runs", "the runs")
    spaces = run_spaces(request.app.state.db, found)
    return _page(request, "run.html", "runs", spaces, run_id=found)


@router.get("/docs")
def swagger_page(request: Request) -> HTMLResponse:
    """Swagger UI from the vendored bundle; its set-up is an external script (CSP-safe)."""
    return _page(request, "api_docs.html", "api", viewer="swagger")


@router.get("/redoc")
def redoc_page(request: Request) -> HTMLResponse:
    return _page(request, "api_docs.html", "api", viewer="redoc")


@router.get("/compare")
def compare_page(request: Request) -> HTMLResponse:
    """``/compare?runs=3,8`` or ``?experiments=1,2``: the address is the shareable link."""
    return _page(request, "compare.html", "runs")
