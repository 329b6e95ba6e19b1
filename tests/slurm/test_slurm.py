"""``impb slurm`` on a real single-node Slurm (``tests/slurm/conftest.py``): a 4 x 2 experiment
run to completion by a job array of two workers, and a run preempted through Slurm (``scancel
--signal=TERM``, then the job's end) resumed from its checkpoint (restoring its state) by
another array task, bit for bit equal to an uninterrupted run. The script and the token's
hand-over are checked without a cluster."""

from __future__ import annotations

import os
import re
import stat
import subprocess
from pathlib import Path

from tests.helpers.procs import ROOT, SMALL_EVAL, Procs, run_of, wait_for
from tests.helpers.run_results import stored
from tests.helpers.worker_with import SLOW_RUNNER, impb_command
from worker import runner
from worker.learners.declarations import ALGORITHMS
from worker.protocol import EpisodeBatch
from worker.remote.slurm import ArraySpec, render_script, status_lines, write_secret
from worker.settings import RunSettings


def impb(
    *args: str, env: dict[str, str] | None = None, run_fn: str | None = None
) -> subprocess.CompletedProcess[str]:
    """``impb ARGS``; ``run_fn``: its workers run that (``tests.helpers.worker_with``)."""
    return subprocess.run(
        [*impb_command(run_fn), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        timeout=120,
        check=False,
    )


def submitted(res: subprocess.CompletedProcess[str]) -> str:
    assert res.returncode == 0, res.stderr
    m = re.search(r"submitted array job (\d+)", res.stdout)
    assert m, res.stdout
    return m.group(1)


def jobs_left(job: str) -> str:
    out = subprocess.run(
        ["squeue", "-h", "-r", "-j", job, "-o", "%i %T"], capture_output=True, text=True
    ).stdout
    return out.strip()


def end_jobs(job: str) -> None:
    subprocess.run(["scancel", job], check=False)
    wait_for(lambda: not jobs_left(job), 120, f"array {job} to end", every=0.5)


# -- without a cluster ----------------------------------------------------------------------------
def test_the_script_names_the_token_file_never_the_token(tmp_path: Path) -> None:
    token = "impb_" + "s3cret" * 5
    path = tmp_path / "state" / "x.token"
    write_secret(path, token)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600 and path.read_text().strip() == token
    spec = ArraySpec(
        server="http://127.0.0.1:9", workers=3, partition="short", time="02:00:00",
        cpus_per_task=2, idle_exit=30, extra=("--account=lab",), checkpoint_every=1000,
    )  # fmt: skip
    script = render_script(spec, path, tmp_path / "logs")
    assert token not in script
    for line in ("#SBATCH --array=0-2", "#SBATCH --partition=short", "#SBATCH --time=02:00:00",
                 "#SBATCH --cpus-per-task=2", "#SBATCH --account=lab"):  # fmt: skip
        assert line in script.splitlines()
    assert f"--token-file {path}" in script and "--checkpoint-every 1000" in script
    assert '--name "slurm-${SLURM_ARRAY_JOB_ID}-${SLURM_ARRAY_TASK_ID}"' in script
    dry = impb("slurm", "--server", "http://127.0.0.1:9", "--workers", "2", "--dry-run",
               "--state-dir", str(tmp_path / "d"))  # fmt: skip
    assert dry.returncode == 0 and "#SBATCH --array=0-1" in dry.stdout
    assert not (tmp_path / "d").exists()  # a dry run makes no token and writes nothing


def test_status_puts_each_task_beside_its_worker() -> None:
    tasks = [{"id": "7_0", "state": "RUNNING", "time": "0:05", "where": "n1"},
             {"id": "7_1", "state": "PENDING", "time": "0:00", "where": "(Resources)"}]  # fmt: skip
    workers = [
        {"name": "slurm-7-0", "run_id": 3, "runs_done": 2, "last_seen_at": "2026-01-01T00:00:00Z"},
        {"name": "slurm-8-0", "run_id": 9, "runs_done": 0, "last_seen_at": "x"},  # another array
    ]
    lines = status_lines("7", tasks, workers)
    assert lines[0].split()[:2] == ["TASK", "SLURM"]
    assert lines[1].split()[:7] == ["7_0", "RUNNING", "0:05", "n1", "slurm-7-0", "3", "2"]
    assert lines[2].split()[:5] == ["7_1", "PENDING", "0:00", "(Resources)", "-"]
    assert len(lines) == 3


# -- on the cluster -------------------------------------------------------------------------------
def test_a_4x2_experiment_runs_to_completion_on_the_cluster(
    slurm_conf: str, procs: Procs, tmp_path: Path
) -> None:
    srv = procs.server()
    api = srv.api()
    body = {
        "name": "on slurm",
        "algorithms": list(ALGORITHMS),
        "seeds": [0, 1],
        "settings": {"iterations": 150, "evaluation": SMALL_EVAL},
    }
    exp = api.post("/api/experiments", json=body)
    assert exp.status_code == 201, exp.text
    run_ids = [r["id"] for r in exp.json()["runs"]]
    state = tmp_path / "slurm"
    job = submitted(
        impb(
            "slurm",
            "--server",
            srv.url,
            "--token",
            srv.token,
            "--workers",
            "2",
            "--idle-exit",
            "8",
            "--state-dir",
            str(state),
        )
    )
    try:
        wait_for(
            lambda: all(run_of(api, r)["status"] == "succeeded" for r in run_ids),
            240, "the array to run the experiment", every=0.5,
        )  # fmt: skip
        names = {run_of(api, r)["worker"] for r in run_ids}
        assert names <= {f"slurm-{job}-0", f"slurm-{job}-1"}, names
        status = impb("slurm", "status", "--token", srv.token, "--state-dir", str(state))
        assert status.returncode == 0, status.stderr
        rows = [line.split() for line in status.stdout.splitlines()[1:]]
        assert sorted(r[0] for r in rows) == [f"{job}_0", f"{job}_1"], status.stdout
        assert {r[4] for r in rows} == {f"slurm-{job}-0", f"slurm-{job}-1"}, status.stdout
        assert sum(int(r[6]) for r in rows) == 8, status.stdout  # runs done, by the server
        # The token: in a 0600 file, not in the script, and of worker scope only.
        (token_file,) = state.glob("*.token")
        assert stat.S_IMODE(token_file.stat().st_mode) == 0o600
        token = token_file.read_text().strip()
        assert token not in next(state.glob("*.sbatch")).read_text()
        denied = srv.api(token).post("/api/runs", json={"settings": {"algorithm": "IM-PB"}})
        assert denied.status_code == 403
        # Idle, the workers exit and the array ends by itself.
        wait_for(lambda: not jobs_left(job), 120, "the idle workers to exit", every=0.5)
    finally:
        end_jobs(job)


def test_a_run_preempted_through_slurm_resumes_on_another_task_bit_for_bit(
    slurm_conf: str, procs: Procs, tmp_path: Path
) -> None:
    settings = RunSettings(algorithm="IM-PB", seed=5, iterations=600, evaluation=SMALL_EVAL)
    batches: list[EpisodeBatch] = []
    want = runner.run(settings, on_batch=batches.append)
    want_digest = EpisodeBatch.concatenate(batches).digest()

    srv = procs.server()
    api = srv.api()
    run_id = api.post("/api/runs", json={"settings": settings.model_dump(mode="json")}).json()["id"]
    state = tmp_path / "slurm"
    # The real learners, slowed after each 25-record upload so that the preemption lands mid-run.
    job = submitted(
        impb(
            "slurm",
            "--server",
            srv.url,
            "--token",
            srv.token,
            "--workers",
            "2",
            "--idle-exit",
            "30",
            "--checkpoint-every",
            "100",
            "--state-dir",
            str(state),
            "--worker-args",
            "--batch-size 25",
            env={"IMPB_TEST_BATCH_DELAY": "0.25"},
            run_fn=SLOW_RUNNER,
        )
    )
    try:
        wait_for(lambda: run_of(api, run_id)["records"] >= 150, 180, "a checkpoint", every=0.2)
        holder = run_of(api, run_id)["worker"]
        task = holder.rsplit("-", 1)[1]
        other = f"slurm-{job}-{1 - int(task)}"
        subprocess.run(["scancel", "--signal=TERM", f"{job}_{task}"], check=True)
        wait_for(lambda: f"{job}_{task} " not in jobs_left(job) + " ", 120, "the job's end")
        wait_for(
            lambda: run_of(api, run_id)["status"] == "succeeded", 180, "the other task", every=0.5
        )
        final = run_of(api, run_id)
        assert final["worker"] == other
        curves, digest, iterations = stored(api, run_id)
        assert digest == want_digest and curves == want.curves
        assert api.get(f"/api/runs/{run_id}/analysis").json() == want.analysis
        assert iterations == list(range(1, settings.iterations + 1))
        logs = state / "logs"
        preempted = (logs / f"impb-workers-{job}_{task}.out").read_text()
        resumed = (logs / f"impb-workers-{job}_{1 - int(task)}.out").read_text()
        assert "giving it back to the queue" in preempted, preempted
        m = re.search(r"resuming from the checkpoint at iteration (\d+)", resumed)
        assert m and 150 <= int(m.group(1)) < settings.iterations, resumed
        assert f"resumed at iteration {m.group(1)} by restoring its state" in resumed, resumed
    finally:
        end_jobs(job)
