"""``impb slurm``: a Slurm job array of ``impb worker``s for a server, and its status.

``impb slurm --server URL --token ADMIN --workers N [...]`` asks the server's admin route for a
worker-scope token (``POST /api/tokens``), writes it to a file only its owner can read (0600)
and submits (``sbatch``) a job array whose tasks read it from there: the token is never written
into the job script (which Slurm keeps, and shows to whoever may read the job). Each array task
runs one worker named ``slurm-<array job id>-<task id>``, so the server's bound on the runs held
per worker name applies to each task, and the server's worker list says which task holds which
run. ``--dry-run`` prints the script instead of submitting it (and makes no token).

The script asks Slurm for ``SIGTERM`` some time before the time limit (``--signal``): a worker
that gets it checkpoints its run, uploads the checkpoint and gives the run back, and the next
worker resumes it there (see ``worker.checkpoint``); preemption (``scancel --signal=TERM``, a
partition's grace time) works the same way.

``impb slurm status [--job ID]`` shows the array's tasks as Slurm sees them (``squeue``; ``sacct``
where accounting is enabled) beside the server's view of their workers (``GET /api/workers``).

This module runs on a login node: it imports nothing from the server.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from worker.errors import CliError

DEFAULT_STATE_DIR = Path("~/.impb/slurm")
WORKER_PREFIX = "slurm"


@dataclass(frozen=True)
class ArraySpec:
    """What the job array is: validated at the command line, rendered by ``render_script``."""

    server: str
    workers: int = 1
    partition: str | None = None
    time: str | None = None
    cpus_per_task: int = 1
    idle_exit: float | None = 600.0
    job_name: str = "impb-workers"
    extra: tuple[str, ...] = ()  # extra #SBATCH lines (without the "#SBATCH " prefix)
    signal_seconds: int = 120  # SIGTERM this long before the time limit: checkpoint, give back
    checkpoint_every: int | None = None
    worker_args: tuple[str, ...] = ()  # more `impb worker` arguments
    impb: tuple[str, ...] = field(default_factory=lambda: (sys.executable, "-m", "worker.cli"))


def worker_name_expr() -> str:
    """The worker name of an array task, as a shell expression the job evaluates."""
    return f"{WORKER_PREFIX}-${{SLURM_ARRAY_JOB_ID}}-${{SLURM_ARRAY_TASK_ID}}"


def render_script(spec: ArraySpec, token_file: Path, log_dir: Path) -> str:
    """The job script; it names the token's file, never the token."""
    lines = [
        "#!/bin/bash",
        f"#SBATCH --job-name={spec.job_name}",
        f"#SBATCH --array=0-{spec.workers - 1}",
        f"#SBATCH --cpus-per-task={spec.cpus_per_task}",
        "#SBATCH --ntasks=1",
        f"#SBATCH --output={log_dir}/%x-%A_%a.out",
        f"#SBATCH --signal=TERM@{spec.signal_seconds}",
    ]
    if spec.partition:
        lines.append(f"#SBATCH --partition={spec.partition}")
    if spec.time:
        lines.append(f"#SBATCH --time={spec.time}")
    lines += [f"#SBATCH {line}" for line in spec.extra]
    worker = [
        *spec.impb,
        "worker",
        "--server",
        spec.server,
        "--token-file",
        str(token_file),
    ]
    if spec.idle_exit is not None:
        worker += ["--idle-exit", f"{spec.idle_exit:g}"]
    if spec.checkpoint_every is not None:
        worker += ["--checkpoint-every", str(spec.checkpoint_every)]
    worker += list(spec.worker_args)
    tail = f' --name "{worker_name_expr()}"'
    lines += [
        "set -euo pipefail",
        "# One learner per task: keep numerical libraries to the task's CPUs.",
        'export OMP_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"',
        "# The worker token is read from a 0600 file; it is not in this script.",
        f"exec srun --kill-on-bad-exit=1 {shlex.join(worker)}{tail}",
        "",
    ]
    return "\n".join(lines)


def write_secret(path: Path, secret: str) -> None:
    """Create ``path`` readable by its owner only, from the first byte on."""
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(secret + "\n")
    os.chmod(path, 0o600)


def _api(server: str, token: str) -> httpx.Client:
    return httpx.Client(
        base_url=server.rstrip("/"), headers={"Authorization": f"Bearer {token}"}, timeout=30.0
    )


def _answer(resp: httpx.Response, what: str) -> Any:
    if resp.status_code >= 400:
        try:
            detail = resp.json().get("detail", resp.text)
        except ValueError:
            detail = resp.text[:300]
        raise CliError(f"{what}: HTTP {resp.status_code}: {detail}")
    return resp.json()


def make_worker_token(server: str, admin_token: str, name: str) -> str:
    """A worker-scope token from the server's admin route (``POST /api/tokens``)."""
    try:
        with _api(server, admin_token) as http:
            resp = http.post(
                "/api/tokens", json={"name": name, "scope": "worker", "expires_in_seconds": None}
            )
    except httpx.TransportError as exc:
        raise CliError(f"--server {server}: {exc}") from None
    return str(_answer(resp, "making the worker token")["token"])


def server_workers(server: str, token: str) -> list[dict[str, Any]]:
    try:
        with _api(server, token) as http:
            return list(_answer(http.get("/api/workers"), "listing the workers"))
    except httpx.TransportError as exc:
        raise CliError(f"--server {server}: {exc}") from None


def sbatch(script: Path) -> str:
    """Submit; returns the array's job id."""
    if shutil.which("sbatch") is None:
        raise CliError("sbatch: not found (is this a Slurm login node?)")
    res = subprocess.run(
        ["sbatch", "--parsable", str(script)], capture_output=True, text=True, check=False
    )
    if res.returncode != 0:
        raise CliError(f"sbatch: {res.stderr.strip() or res.stdout.strip()}")
    return res.stdout.strip().split(";")[0]


def submit(spec: ArraySpec, admin_token: str, state_dir: Path) -> tuple[str, Path, str]:
    """Make the token, write it and the script, submit: ``(job id, script, token name)``."""
    stamp = time.strftime("%Y%m%d-%H%M%S") + f"-{os.getpid()}"
    name = f"slurm-{stamp}"
    token = make_worker_token(spec.server, admin_token, name)
    token_file = state_dir / f"{stamp}.token"
    write_secret(token_file, token)
    script = state_dir / f"{stamp}.sbatch"
    script.write_text(render_script(spec, token_file, state_dir / "logs"))
    (state_dir / "logs").mkdir(parents=True, exist_ok=True)
    job = sbatch(script)
    record = {
        "job": job,
        "server": spec.server,
        "script": str(script),
        "token_file": str(token_file),
    }
    (state_dir / f"array-{job}.json").write_text(json.dumps(record))
    (state_dir / "last-array.json").write_text(json.dumps(record))
    return job, script, name


def slurm_tasks(job: str) -> list[dict[str, str]]:
    """The array's tasks: ``squeue`` for those still queued or running, then ``sacct`` (if
    accounting is enabled) for the finished ones."""
    tasks: dict[str, dict[str, str]] = {}
    if shutil.which("sacct"):
        res = subprocess.run(
            ["sacct", "-n", "-X", "-P", "-j", job, "-o", "JobID,State,Elapsed,NodeList"],
            capture_output=True,
            text=True,
            check=False,
        )
        if res.returncode == 0:
            for line in res.stdout.splitlines():
                jid, state, elapsed, nodes = (line.split("|") + ["", "", "", ""])[:4]
                tasks[jid] = {"id": jid, "state": state, "time": elapsed, "where": nodes}
    if shutil.which("squeue"):
        res = subprocess.run(
            ["squeue", "-h", "-r", "-t", "all", "-j", job, "-o", "%i|%T|%M|%R"],
            capture_output=True,
            text=True,
            check=False,
        )
        for line in res.stdout.splitlines() if res.returncode == 0 else []:
            jid, state, elapsed, where = (line.split("|") + ["", "", "", ""])[:4]
            tasks[jid] = {"id": jid, "state": state, "time": elapsed, "where": where}
    return [tasks[k] for k in sorted(tasks, key=_task_order)]


def _task_order(jid: str) -> tuple[int, str]:
    _, _, task = jid.partition("_")
    return (int(task), jid) if task.isdigit() else (-1, jid)


def status_lines(job: str, tasks: list[dict[str, str]], workers: list[dict[str, Any]]) -> list[str]:
    """One line per array task: Slurm's state beside the server's view of its worker."""
    prefix = f"{WORKER_PREFIX}-{job}-"
    by_task = {w["name"][len(prefix) :]: w for w in workers if w["name"].startswith(prefix)}
    rows: list[tuple[str, ...]] = [
        ("TASK", "SLURM", "TIME", "WHERE", "WORKER", "RUN", "DONE", "LAST SEEN")
    ]
    seen: set[str] = set()
    for t in tasks:
        task = t["id"].partition("_")[2]
        w = by_task.get(task)
        seen.add(task)
        rows.append(_row(t["id"], t["state"], t["time"], t["where"], w))
    for task, w in sorted(by_task.items()):
        if task not in seen:
            rows.append(_row(f"{job}_{task}", "(gone)", "", "", w))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  ".join(c.ljust(n) for c, n in zip(r, widths, strict=True)).rstrip() for r in rows]


def _row(
    jid: str, state: str, elapsed: str, where: str, w: dict[str, Any] | None
) -> tuple[str, ...]:
    if w is None:
        return (jid, state, elapsed, where, "-", "-", "-", "-")
    run = "-" if w.get("run_id") is None else str(w["run_id"])
    return (
        jid,
        state,
        elapsed,
        where,
        w["name"],
        run,
        str(w.get("runs_done", 0)),
        w["last_seen_at"],
    )


# -- command line (its options: worker/cli/slurm.py) ------------------------------------------
def run_from_args(args: argparse.Namespace) -> int:
    state_dir = Path(args.state_dir or os.environ.get("IMPB_SLURM_DIR") or DEFAULT_STATE_DIR)
    state_dir = state_dir.expanduser()
    if args.action == "status":
        return _status(args, state_dir)
    if not args.server:
        raise CliError("--server (or IMPB_SERVER) is needed")
    extra = tuple(line.strip() for line in args.sbatch)
    for line in extra:
        if not line.startswith("-") or "\n" in line:
            raise CliError(f"--sbatch {line!r}: expected one sbatch option such as --account=lab")
    spec = ArraySpec(
        server=args.server,
        workers=args.workers,
        partition=args.partition,
        time=args.time,
        cpus_per_task=args.cpus_per_task,
        idle_exit=args.idle_exit,
        job_name=args.job_name,
        extra=extra,
        checkpoint_every=args.checkpoint_every,
        worker_args=tuple(shlex.split(args.worker_args)),
    )
    if args.dry_run:
        print(render_script(spec, state_dir / "<made at submission>.token", state_dir / "logs"))
        return 0
    if not args.token:
        raise CliError("--token (or IMPB_TOKEN): an admin token is needed to make worker tokens")
    job, script, name = submit(spec, args.token, state_dir)
    print(f"submitted array job {job}: {spec.workers} workers for {spec.server} ({script})")
    print(f"their worker token is named {name!r}: revoke it once the array is done")
    return 0


def _status(args: argparse.Namespace, state_dir: Path) -> int:
    job = args.job
    server = args.server
    if job is None:
        last = state_dir / "last-array.json"
        if not last.exists():
            raise CliError("--job: no array submitted from here yet; name one")
        record = json.loads(last.read_text())
        job, server = record["job"], server or record["server"]
    if not server or not args.token:
        raise CliError("--server and --token (or IMPB_SERVER, IMPB_TOKEN) are needed")
    for line in status_lines(job, slurm_tasks(job), server_workers(server, args.token)):
        print(line)
    return 0
