"""The HTML pages. Each is a server-rendered shell (Jinja2, autoescaped); its script fetches the
JSON API (same origin, the login cookie) and draws the data.

    /                    experiments (and the login link ``/?token=...``)
    /runs                every run, live
    /launch              the sweep form
    /experiments/{id}    the paper's figures for one sweep
    /runs/{id}           one run: curves, choices, outcomes, interest regions, the arm
    /compare?runs=...    runs (or ?experiments=...) overlaid, settings side by side
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from fastapi.templating import Jinja2Templates

from server.api.deps import COOKIE
from webui.assets import STATIC_URL
from webui.forms import ALGORITHMS, settings_fields
from worker.learners.config import LEARNER_READS
from worker.protocol import PACKAGE_VERSION, STRATEGIES
from worker.world.spaces import SPACES

TEMPLATES = Jinja2Templates(directory=Path(__file__).parent / "templates")
TEMPLATES.env.globals.update(
    static=lambda path: f"{STATIC_URL}/{path}?v={PACKAGE_VERSION}",
    version=PACKAGE_VERSION,
)

router = APIRouter(include_in_schema=False)


def _page(request: Request, template: str, active: str, **context: Any) -> HTMLResponse:
    return TEMPLATES.TemplateResponse(
        request,
        template,
        {
            "active": active,
            "algorithms": ALGORITHMS,
            "spaces": [s.to_dict() for s in SPACES],
            "strategies": STRATEGIES,
            **context,
        },
    )


@router.get("/", response_model=None)
def home(request: Request, token: str | None = None) -> Response:
    """Experiments. The login link (``/?token=...``, as Jupyter's) sets the cookie and drops the
    token from the address bar."""
    if token:
        resp = RedirectResponse("/", status_code=303)
        resp.set_cookie(COOKIE, token, httponly=True, samesite="strict")
        return resp
    return _page(request, "home.html", "home")


@router.get("/runs")
def runs_page(request: Request) -> HTMLResponse:
    return _page(request, "runs.html", "runs")


@router.get("/launch")
def launch_page(request: Request) -> HTMLResponse:
    reads = {a: sorted(f) for a, f in LEARNER_READS.items()}
    return _page(request, "launch.html", "launch", groups=settings_fields(), reads=reads)


@router.get("/experiments/{experiment_id}")
def experiment_page(request: Request, experiment_id: int) -> HTMLResponse:
    return _page(request, "experiment.html", "home", experiment_id=experiment_id)


@router.get("/compare")
def compare_page(request: Request) -> HTMLResponse:
    """``/compare?runs=3,8`` or ``?experiments=1,2``: the address is the shareable link."""
    return _page(request, "compare.html", "runs")


@router.get("/runs/{run_id}")
def run_page(request: Request, run_id: int) -> HTMLResponse:
    return _page(request, "run.html", "runs", run_id=run_id)
