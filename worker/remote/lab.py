"""``Lab``: the server's results in a notebook (``from worker import Lab``).

    lab = Lab()                                  # $IMPB_SERVER and $IMPB_TOKEN
    exp = lab.launch("noise", ["IM-PB", "SAGG-RIAC"], seeds=3,
                     settings={"iterations": 5000},
                     grid={"learner.local_noise": [0.02, 0.05, 0.1]})
    exp.wait()
    exp.summary()                                # one row per (algorithm, cell)
    lab.curves(experiment=exp.id)                # long format: run, iteration, space, error
    lab.runs(experiment_id=exp.id, learner__local_noise=0.05, sort="global_error")
    lab.runs(experiment_id=exp.id, all_settings=True)  # every setting, a column each
    lab.episodes(run_id)                         # the episode log as numpy arrays
    lab.plugins()                                # the worlds and learners the server runs

Column names are one scheme in every table (docs/grids.md, "The notebook client"): a setting is
its path (``learner.gamma``, ``iterations``), an error is ``error_<space>`` with ``<space>``
``global`` or a space's name (``error_global``, ``error_Omega0``), ``_mean`` / ``_std`` after it
over seeds (``error_global_mean``); a code has its label beside it (``space_label``,
``strategy_label``, ``goal_space_label``: "arm tip", "pen", ...).

Tables are pandas DataFrames when pandas is installed (from a checkout, ``pip install -e
'.[notebook]'``, which brings matplotlib for ``DataFrame.plot`` too); without it they are lists
of dicts, and the first such answer says how to get DataFrames. Built on httpx like the worker's
client; imports nothing from ``server``.
"""

from __future__ import annotations

import io
import json
import os
import time
import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import httpx
import numpy as np

from worker import __version__
from worker.protocol import STRATEGIES

PAGE = 1000
GLOBAL = "global"  # the space name of the global error (the mean over the spaces)


def error_column(space: str) -> str:
    """The column of a space's error (``global`` included): ``error_Omega0``."""
    return f"error_{space}"


def flat_settings(settings: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Stored settings as one column per setting path: ``{"learner.gamma": 1.2, ...}``."""
    out: dict[str, Any] = {}
    for key, value in settings.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flat_settings(value, f"{path}."))
        else:
            out[path] = value
    return out


class LabError(Exception):
    """The server refused or failed a request; the message is the server's own."""

    def __init__(self, message: str, status: int | None = None) -> None:
        super().__init__(message)
        self.status = status


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        return None
    return pandas


_warned = False


def _table(rows: list[dict[str, Any]], columns: Sequence[str] | None = None) -> Any:
    """A DataFrame of ``rows``, or the rows themselves without pandas (saying so once)."""
    global _warned
    pd = _pandas()
    if pd is None:
        if not _warned:
            warnings.warn(
                "pandas is not installed: returning lists of dicts; from a checkout, "
                "pip install -e '.[notebook]' (or pip install pandas) for DataFrames",
                stacklevel=3,
            )
            _warned = True
        return rows
    return pd.DataFrame(rows, columns=list(columns) if columns and not rows else None)


def _detail(resp: httpx.Response) -> str:
    try:
        body = resp.json()
    except ValueError:
        return resp.text[:500]
    detail = body.get("detail", body) if isinstance(body, dict) else body
    if isinstance(detail, list):
        return "; ".join(
            f"{'.'.join(str(p) for p in e.get('loc', []) if p != 'body')}: {e.get('msg', '')}"
            for e in detail
        )
    return str(detail)


def _filters(filters: dict[str, Any]) -> dict[str, Any]:
    """Keyword filters as query parameters: ``learner__gamma=1.2`` is ``learner.gamma=1.2``;
    ``settings={"learner.gamma": 1.2}`` works too; lists (``seed=[0, 1]``) repeat, except a
    setting's, which is the whole list (``world__reset_angles=[0, 0.5, 0]``)."""
    params: dict[str, Any] = {}
    for key, value in filters.items():
        if key == "settings":
            params.update({str(k): v for k, v in dict(value).items()})
        elif value is not None:
            params[key.replace("__", ".")] = value
    return {
        k: json.dumps(list(v)) if "." in k and isinstance(v, list | tuple) else v
        for k, v in params.items()
    }


def _world_of(run: dict[str, Any]) -> str | None:
    """The world a run record names (its settings' ``world_name``; None: not said)."""
    settings = run.get("settings") or {}
    name = settings.get("world_name") if isinstance(settings, dict) else None
    return name if isinstance(name, str) else None


class Experiment:
    """One experiment on the server: its record, progress, table by cell, runs and curves."""

    def __init__(self, lab: Lab, experiment_id: int) -> None:
        self.lab = lab
        self.id = int(experiment_id)

    def __repr__(self) -> str:
        return f"Experiment({self.id})"

    def info(self) -> dict[str, Any]:
        """Its record: name, algorithms, seeds, settings, grid, design, tags, status counts."""
        return self.lab._get_object(f"/api/experiments/{self.id}")

    def progress(self) -> dict[str, Any]:
        """Runs done, iterations done, and ``eta_seconds``."""
        return self.lab._get_object(f"/api/experiments/{self.id}/progress")

    def wait(
        self, poll: float = 5.0, timeout: float | None = None, quiet: bool = False
    ) -> dict[str, Any]:
        """Block until every run is finished (succeeded, failed or cancelled)."""
        start = time.monotonic()
        while True:
            p = self.progress()
            if p["done"] >= p["runs"]:
                return p
            if not quiet:
                eta = p["eta_seconds"]
                left = "?" if eta is None else f"{eta:.0f} s"
                print(f"experiment {self.id}: {p['done']}/{p['runs']} runs done, ETA {left}")
            if timeout is not None and time.monotonic() - start > timeout:
                raise TimeoutError(f"experiment {self.id}: {p['done']}/{p['runs']} runs done")
            time.sleep(poll)

    def summary(self) -> Any:
        """One row per (algorithm, cell): the cell's values (absent for settings the algorithm
        does not read), runs, done, and the final errors' mean and std over seeds,
        ``error_<space>_mean`` / ``error_<space>_std`` (``error_global_mean``)."""
        t = self.lab._get(f"/api/experiments/{self.id}/cells")
        rows = []
        for r in t["rows"]:
            row: dict[str, Any] = {"algorithm": r["algorithm"]}
            for f in t["factors"]:
                row[f] = r["cell"].get(f)
            row["runs"], row["done"] = r["runs"], r["done"]
            for c in t["columns"]:
                row[f"{error_column(c)}_mean"] = r["final"][c]["mean"]
                row[f"{error_column(c)}_std"] = r["final"][c]["std"]
            rows.append(row)
        return _table(rows)

    def runs(self, *, all_settings: bool = False, **filters: Any) -> Any:
        """``Lab.runs`` of this experiment."""
        return self.lab.runs(experiment_id=self.id, all_settings=all_settings, **filters)

    def curves(self) -> Any:
        """``Lab.curves`` of this experiment's finished runs."""
        return self.lab.curves(experiment=self.id)

    def extend(
        self,
        seeds: Iterable[int] = (),
        grid: dict[str, list[Any]] | None = None,
        algorithms: Iterable[str] = (),
    ) -> list[int]:
        """Queue more seeds, grid values or algorithms; returns the ids of the runs added."""
        body = {"seeds": list(seeds), "grid": grid or {}, "algorithms": list(algorithms)}
        got = self.lab._call("POST", f"/api/experiments/{self.id}/extend", json=body)
        return [r["id"] for r in got["added"]]

    def cancel(self) -> int:
        """Cancel its queued and running runs; returns how many."""
        return int(self.lab._call("POST", f"/api/experiments/{self.id}/cancel")["cancelled"])


class Lab:
    """A connection to an impb-lab server (``url`` and ``token`` default to ``$IMPB_SERVER``
    and ``$IMPB_TOKEN``)."""

    def __init__(
        self,
        url: str | None = None,
        token: str | None = None,
        *,
        timeout: float = 60.0,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        url = url or os.environ.get("IMPB_SERVER")
        token = token or os.environ.get("IMPB_TOKEN")
        if not url:
            raise LabError("no server: pass Lab(url, token) or set IMPB_SERVER")
        if not token:
            raise LabError("no token: pass Lab(url, token) or set IMPB_TOKEN")
        self.url = url.rstrip("/")
        self._labels: dict[str, dict[str, str]] = {}  # world name -> space name -> label
        self._http = httpx.Client(
            base_url=self.url,
            headers={"Authorization": f"Bearer {token}", "User-Agent": f"impb-lab/{__version__}"},
            timeout=timeout,
            transport=transport,
        )

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> Lab:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Lab({self.url!r})"

    # -- HTTP --------------------------------------------------------------------------------

    def _request(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        try:
            resp = self._http.request(method, path, **kwargs)
        except httpx.TransportError as exc:
            raise LabError(f"{method} {path}: cannot reach {self.url}: {exc}") from exc
        if resp.status_code >= 400:
            raise LabError(
                f"{method} {path}: HTTP {resp.status_code}: {_detail(resp)}", resp.status_code
            )
        return resp

    def _call(self, method: str, path: str, **kwargs: Any) -> Any:
        resp = self._request(method, path, **kwargs)
        return resp.json() if resp.content else None

    def _get(self, path: str, **params: Any) -> Any:
        return self._call("GET", path, params=params or None)

    def _get_object(self, path: str, **params: Any) -> dict[str, Any]:
        """``_get`` for the routes whose answer is a JSON object (the server's schemas)."""
        got: dict[str, Any] = self._get(path, **params)
        return got

    def _call_object(self, method: str, path: str, **kwargs: Any) -> dict[str, Any]:
        got: dict[str, Any] = self._call(method, path, **kwargs)
        return got

    # -- the API ------------------------------------------------------------------------------

    def launch(
        self,
        name: str,
        algorithms: Sequence[str],
        seeds: int | Sequence[int] = 1,
        *,
        settings: dict[str, Any] | None = None,
        grid: dict[str, list[Any]] | None = None,
        design: str = "grid",
        description: str = "",
        tags: Sequence[str] = (),
        notes: str = "",
        max_attempts: int | None = None,
        world: str | None = None,
    ) -> Experiment:
        """Queue an experiment: algorithms x grid cells x seeds (``seeds=3``: seeds 0, 1, 2).

        ``design`` says which cells ``grid`` has: ``"grid"``, every combination of its values;
        ``"one-at-a-time"``, the first values and each other value varied alone from them.

        ``algorithms`` are any learners installed on the server and ``world`` one of its worlds
        (``plugins()`` lists both; the server's default world, the arm, when None); an unknown
        name is refused by the server, naming the installed ones."""
        shared = dict(settings or {})
        if world is not None:
            shared["world_name"] = world
        body: dict[str, Any] = {
            "name": name,
            "description": description,
            "algorithms": list(algorithms),
            "seeds": list(range(seeds)) if isinstance(seeds, int) else list(seeds),
            "settings": shared,
            "grid": grid or {},
            "design": design,
            "tags": list(tags),
            "notes": notes,
        }
        if max_attempts is not None:
            body["max_attempts"] = max_attempts
        got = self._call("POST", "/api/experiments", json=body)
        return Experiment(self, got["id"])

    def plugins(self) -> dict[str, Any]:
        """The worlds and learners the server runs (``GET /api/plugins``), as data: ``worlds``
        and ``learners`` (name, version, label, settings' JSON schema, what each declares) in
        the server's order, and ``broken``, the entry points that failed to load there."""
        return self._get_object("/api/plugins")

    def experiment(self, experiment_id: int) -> Experiment:
        """The ``Experiment`` of an id (an unknown one raises ``LabError`` here, 404)."""
        exp = Experiment(self, experiment_id)
        exp.info()  # an unknown id fails here, not later
        return exp

    def experiments(self, **filters: Any) -> Any:
        """Every experiment (all pages), one row each, without its settings; filters as the
        server's experiment list takes them (``tag``, ``q``, ...)."""
        rows = self._pages("/api/experiments", _filters(filters))
        return _table([{k: v for k, v in e.items() if k != "settings"} for e in rows])

    def _pages(self, path: str, params: dict[str, Any]) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        offset = 0
        while True:
            page = self._get(path, **params, offset=offset, limit=PAGE)
            out += page["items"]
            offset += len(page["items"])
            if not page["items"] or offset >= page["total"]:
                return out

    def runs(self, *, all_settings: bool = False, **filters: Any) -> Any:
        """Every run matching the filters (all pages): ``experiment_id``, ``algorithm``,
        ``status``, ``seed`` (one or a list), ``tag``, ``q`` (search), ``sort`` (a column of
        the server's run list: ``global_error``, ``created_at``, ...), and any setting as
        ``learner__gamma=1.2``. One row per run, progress flattened (``iteration``, ``rate``,
        ``error_global``, ``error_<space>``), its cell's settings by path
        (``learner.gamma``); with ``all_settings`` every setting of the run, by path (one
        more request per run). ``error`` is a failed run's message."""
        rows = []
        for r in self._pages("/api/runs", _filters(filters)):
            p = r.pop("progress")
            cell = r.pop("cell")
            row = {**r, "iteration": p["iteration"], "rate": p["rate"]}
            row[error_column(GLOBAL)] = p["global_error"]
            for name, v in (p["errors"] or {}).items():
                row[error_column(name)] = v
            if all_settings:
                stored = flat_settings(self.run(r["id"])["settings"])
                row.update({k: v for k, v in stored.items() if k not in ("algorithm", "seed")})
            row.update(cell)
            rows.append(row)
        return _table(rows)

    def run(self, run_id: int) -> dict[str, Any]:
        """One run's record (``GET /api/runs/{id}``), its ``settings`` included."""
        return self._get_object(f"/api/runs/{run_id}")

    def curves(self, runs: Iterable[int] | None = None, *, experiment: int | None = None) -> Any:
        """Evaluation curves in long format: one row per (run, iteration, space) with
        ``error``; ``space`` is a space's name or ``global``. Give run ids or an experiment."""
        if (runs is None) == (experiment is None):
            raise LabError("curves: give runs=[...] or experiment=ID")
        if experiment is not None:
            meta = {r["id"]: r for r in self._pages("/api/runs", {"experiment_id": experiment})}
            ids = [i for i, r in meta.items() if r["status"] == "succeeded"]
        else:
            ids = list(runs or [])
            meta = {i: self.run(i) for i in ids}
        rows = []
        for i in ids:
            c = self._get(f"/api/runs/{i}/curves")
            m = meta[i]
            base = {"run_id": i, "algorithm": m["algorithm"], "seed": m["seed"]}
            base.update(m.get("cell") or {})
            labels = self.space_labels(_world_of(m))
            series = {**c["spaces"], GLOBAL: c["global"]}
            for j, it in enumerate(c["iterations"]):
                for space, values in series.items():
                    v = values[j] if j < len(values) else None
                    label = labels.get(space, space)
                    rows.append(
                        {**base, "iteration": it, "space": space, "space_label": label, "error": v}
                    )
        columns = ["run_id", "algorithm", "seed", "iteration", "space", "space_label", "error"]
        return _table(rows, columns)

    def space_labels(self, world: str | None = None) -> dict[str, str]:
        """A world's space names -> their labels (``{"Omega0": "arm tip", ...}``, and
        ``global``), from ``plugins()``; None: the server's first world."""
        key = world or ""
        if key not in self._labels:
            worlds = self.plugins()["worlds"]
            chosen = next((w for w in worlds if w["name"] == world), worlds[0] if worlds else None)
            spaces = chosen["shape"]["spaces"] if chosen else []
            self._labels[key] = {s["name"]: s["label"] for s in spaces} | {GLOBAL: GLOBAL}
        return self._labels[key]

    def episodes(self, run_id: int) -> dict[str, np.ndarray]:
        """The run's whole episode log as numpy arrays (the ``EpisodeBatch`` columns of the NPZ
        export: iteration, strategy, mode, goal_space, goal, exploration, proc_spaces,
        proc_subtasks, sizes, policies, outcomes), and the codes' labels: ``strategy_label``
        (``random``, ``policy``, ``procedure``) and ``goal_space_label`` (its world's label of
        the goal's space, "" where there was no goal)."""
        resp = self._request("GET", f"/api/runs/{run_id}/episodes", params={"format": "npz"})
        with np.load(io.BytesIO(resp.content), allow_pickle=False) as z:
            log = {k: z[k] for k in z.files}
        names = list(self.space_labels(_world_of(self.run(run_id))).values())[:-1]
        log["strategy_label"] = np.array(STRATEGIES)[log["strategy"].astype(np.int64)]
        goal = log["goal_space"].astype(np.int64)
        labels = np.array([*names, ""])  # -1 (no goal: a random policy) reads ""
        log["goal_space_label"] = labels[np.where(goal >= 0, goal, len(names))]
        return log

    def tag(self, run_id: int, *tags: str) -> dict[str, Any]:
        """Add tags to a run (its others kept); returns the run."""
        current = self.run(run_id)["tags"]
        return self._call_object("PATCH", f"/api/runs/{run_id}", json={"tags": [*current, *tags]})

    def note(self, run_id: int, notes: str) -> dict[str, Any]:
        """Replace a run's notes; returns the run."""
        return self._call_object("PATCH", f"/api/runs/{run_id}", json={"notes": notes})
