"""``coax-sim sweep SPEC.toml --out DIR``: many in-process flights on Dask (docs/sweeps.md).

Each case (``sweep_spec.Case``) is one task: a worker parses its ``coax-sim fly`` arguments with
coax-sim's own parser and flies them with ``coax_sim.cli.fly_case``, the code ``coax-sim fly``
runs, so a row's metrics are the single flight's. Workers are long-lived processes: imports and
numba's compilation happen once per worker. The engine: an embedded ``LocalCluster`` (one
single-threaded worker process per core, loopback only) or ``--scheduler`` an existing cluster.
Each finished case is a JSON line in DIR/cases.jsonl at once (Ctrl-C keeps them; ``--resume``
flies only the others); DIR/results.parquet and DIR/summary.md are built from it
(``sweep_report``).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from coax_cli.command import InputError
from coax_sim.sweep_spec import OK, Case, cases, load_spec, parse_case

CASES_FILE = "cases.jsonl"
# A Dask nanny starts its worker with OMP/MKL/OPENBLAS_NUM_THREADS=1 (its default
# distributed.nanny.pre-spawn-environ). A flight with a scaled plant depends on OpenBLAS's thread
# count in its last bits (torques at rounding level, ~1e-14 N m), so the embedded cluster's
# workers keep this process's environment and fly bit for bit as `coax-sim fly` here.
NANNY_ENVIRON = "distributed.nanny.pre-spawn-environ"
SAME_BLAS_THREADS = {"MALLOC_TRIM_THRESHOLD_": 65536}
CONNECT_TIMEOUT_S = 60.0  # for --scheduler to answer and the workers to join


class _TimedOut(Exception):
    pass


def _status(result: Any) -> str:
    """A flown case's status: ok (its scenario's goal reached), crashed, or failed: what failed."""
    from coax_sim.metrics import goal_report
    if result.crash is not None:
        return "crashed"
    if result.fault is not None:
        return f"failed: {result.fault}"
    return OK if result.metrics["goal_reached"] else f"failed: {goal_report(result.metrics)}"


def _flat(value: Any) -> Any:
    """A metrics value as a table cell: lists and dicts JSON-encoded."""
    return json.dumps(value) if isinstance(value, list | dict) else value


def _worker_address() -> str:
    from distributed import get_worker
    try:
        return get_worker().address
    except ValueError:  # called outside a worker (a test flying a case directly)
        return ""


def run_case(case: Case, timeout_s: float | None = None) -> dict[str, Any]:
    """Fly one case and return its row: case, scenario, seed, the varied keys, every metrics.json
    key (lists/dicts JSON-encoded), wall_time_s (the whole case), worker, status and command.
    An exception is the row's status ("failed: <reason>"); past timeout_s of wall time the flight
    stops at its next progress report (every 10 s of sim time) as "timed out"."""
    from coax_sim.cli import fly_case
    wall0 = time.perf_counter()

    def deadline(_: str) -> None:
        if timeout_s is not None and time.perf_counter() - wall0 > timeout_s:
            raise _TimedOut
    metrics: dict[str, Any] = {}
    try:
        result = fly_case(parse_case(case), progress=deadline)
        metrics, status = result.metrics, _status(result)
    except _TimedOut:
        status = "timed out"
    except Exception as e:  # noqa: BLE001 -- a case's failure is its row, never a lost case
        status = f"failed: {e}" if isinstance(e, ValueError) else f"failed: {type(e).__name__}: {e}"
    row = {"case": case.index, "scenario": case.scenario, "seed": case.seed}
    row.update({k: _flat(v) for k, v in metrics.items()})
    row.update({k: _flat(v) for k, v in case.varied.items()})
    row.update(wall_time_s=time.perf_counter() - wall0, worker=_worker_address(), status=status,
               command=case.command())
    return row


def lost_row(case: Case, reason: str) -> dict[str, Any]:
    """The row of a case whose task itself failed (its worker died): status failed: reason."""
    return {"case": case.index, "scenario": case.scenario, "seed": case.seed,
            **{k: _flat(v) for k, v in case.varied.items()}, "wall_time_s": None, "worker": "",
            "status": f"failed: {reason}", "command": case.command()}


def read_rows(out: Path) -> list[dict[str, Any]]:
    """The finished rows in DIR/cases.jsonl (none if absent), by case index."""
    path = out / CASES_FILE
    if not path.exists():
        return []
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return sorted(rows, key=lambda r: r["case"])


def resume_rows(out: Path, all_cases: list[Case]) -> list[dict[str, Any]]:
    """The rows already in DIR/cases.jsonl, checked to be this SPEC's (InputError else)."""
    rows = read_rows(out)
    for row in rows:
        i = row["case"]
        if i >= len(all_cases) or row["command"] != all_cases[i].command():
            raise InputError(f"--resume: {out / CASES_FILE} case {i} is not this SPEC's ({row['command']})")
    return rows


@contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A Dask client: on the cluster at ``scheduler`` (waiting for ``workers`` workers if given),
    else on an embedded LocalCluster of ``workers`` (default: one per core) single-threaded
    worker processes on loopback, closed on exit."""
    import logging

    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except OSError as e:
            raise InputError(f"--scheduler {scheduler}: {e}") from None
        with client:
            try:
                client.wait_for_workers(workers or 1, timeout=CONNECT_TIMEOUT_S)
            except TimeoutError:
                raise InputError(f"--scheduler {scheduler}: fewer than {workers or 1} workers after "
                                 f"{CONNECT_TIMEOUT_S:g} s") from None
            yield client
        return
    with dask.config.set({NANNY_ENVIRON: SAME_BLAS_THREADS}), \
            LocalCluster(processes=True, n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                         host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


def _progress(done: int, total: int, failed: int, started: float, flown: int, remaining: int) -> str:
    rate = flown / max(time.perf_counter() - started, 1e-9)
    eta = f"{remaining / rate:.0f} s" if flown else "?"
    return f"{done}/{total} cases, {failed} failed, ETA {eta}"


def run_sweep(todo: list[Case], out: Path, *, total: int, done_before: int, failed_before: int,
              scheduler: str | None = None, workers: int | None = None, timeout_s: float | None = None,
              report: Callable[[str], None] | None = None) -> bool:
    """Fly the cases on Dask, appending each finished row to DIR/cases.jsonl; report the progress
    line after each. Returns False if interrupted (Ctrl-C: the futures cancelled, the cluster
    closed, the finished rows kept)."""
    from distributed import as_completed
    done, failed = done_before, failed_before
    started = time.perf_counter()
    with dask_client(scheduler, workers) as client, (out / CASES_FILE).open("a") as sink:
        futures = client.map(run_case, todo, timeout_s=timeout_s, pure=False)
        case_of = {f.key: c for f, c in zip(futures, todo, strict=True)}
        try:
            for future in as_completed(futures):
                try:
                    row = future.result()
                except Exception as e:  # noqa: BLE001 -- the task itself failed (its worker died)
                    row = lost_row(case_of[future.key], f"{type(e).__name__}: {e}")
                sink.write(json.dumps(row) + "\n")
                sink.flush()
                done += 1
                failed += row["status"] != OK
                if report:
                    report(_progress(done, total, failed, started, done - done_before, total - done))
        except KeyboardInterrupt:
            client.cancel(futures)
            return False
    return True


def add_sweep_parser(sub) -> None:
    p = sub.add_parser("sweep", help="fly many cases (grid, Monte Carlo) on Dask",
                       description="Fly every case of SPEC (a TOML file: docs/sweeps.md) as an in-process "
                                   "`coax-sim fly` on a Dask cluster; write DIR/results.parquet (a row per case), "
                                   "DIR/summary.md and figures.")
    p.add_argument("spec", metavar="SPEC.toml")
    p.add_argument("--out", metavar="DIR", required=True, help="the sweep's folder")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="run on this existing Dask cluster (default: an embedded one on loopback)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the embedded cluster (default: one per core); with --scheduler: "
                        "wait for N workers")
    p.add_argument("--resume", action="store_true", help="fly only the cases not yet in DIR/cases.jsonl")
    p.add_argument("--case-timeout", type=float, metavar="S", help="wall s per case before it is 'timed out'")
    p.set_defaults(func=_sweep)


def _sweep(args: argparse.Namespace) -> int:
    from coax_cli.logdir import check_log_dir
    from coax_sim.sweep_report import write_outputs
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers: at least 1")
    spec = load_spec(args.spec)
    all_cases = cases(spec)
    out = check_log_dir(args.out)
    if (out / CASES_FILE).exists() and not args.resume:
        raise InputError(f"{out / CASES_FILE} exists: --resume continues that sweep, or give another --out")
    rows = resume_rows(out, all_cases) if args.resume else []
    finished = {r["case"] for r in rows}
    todo = [c for c in all_cases if c.index not in finished]
    print(f"sweep {args.spec}: {len(all_cases)} cases, {len(todo)} to fly -> {out}", file=sys.stderr)
    tty = sys.stderr.isatty()
    complete = run_sweep(todo, out, total=len(all_cases), done_before=len(rows),
                         failed_before=sum(r["status"] != OK for r in rows), scheduler=args.scheduler,
                         workers=args.workers, timeout_s=args.case_timeout,
                         report=lambda line: print(("\r" if tty else "") + line, end="" if tty else "\n",
                                                   file=sys.stderr, flush=True)) if todo else True
    if tty:
        print(file=sys.stderr)
    rows = read_rows(out)
    for path in write_outputs(out, spec, rows):
        print(f"wrote {path}")
    if not complete:
        print(f"coax-sim: interrupted: {len(rows)} of {len(all_cases)} cases done; --resume continues",
              file=sys.stderr)
        return 130
    return 0
