"""Optuna's cost per trial on each study storage: a seeded TPE study over the 18 Table 1 parameters with a
trivial objective, so the wall time per trial is the sampler plus the storage.

Run: ``.venv/bin/python benchmarks/bench_storage.py [--trials 60] [--repeats 3] [--postgres URL] [--out FILE]``;
prints a table and writes ``benchmarks/results/bench_storage.json``. Storages: in memory (the sampler alone),
Optuna's journal file (``JournalStorage(JournalFileBackend)``, file locks, safe for several local processes),
SQLite with Optuna's defaults (rollback journal, full sync), SQLite as fabgen opens it
(:func:`fabgen.tune.storage.open_storage`: WAL, ``synchronous=NORMAL``, ``BEGIN IMMEDIATE``, heartbeats), and,
with ``--postgres``, a PostgreSQL database as fabgen opens it. Each run is a fresh study in a fresh file (or
a new study name on the server); the overhead of a storage is its time per trial minus the in-memory one.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import tempfile
import time
import warnings
from pathlib import Path
from typing import Callable

import optuna
from optuna.storages import BaseStorage, JournalStorage, RDBStorage
from optuna.storages.journal import JournalFileBackend

from fabgen.tune.search_space import search_space, suggest
from fabgen.tune.samplers import make_sampler
from fabgen.tune.storage import open_storage, storage_url

RESULTS = Path(__file__).resolve().parent / "results" / "bench_storage.json"


def _objective(trial: optuna.Trial) -> float:
    """The sum of squares of the sampled runtime vector (nothing to compute: the storage shows)."""
    return float((suggest(trial) ** 2).sum())


def _per_trial_ms(make: Callable[[int], BaseStorage], trials: int, repeats: int) -> list[float]:
    """Milliseconds per trial of ``trials`` TPE trials on a fresh storage ``make(i)``, for each of ``repeats``
    runs."""
    times = []
    for i in range(repeats):
        storage = make(i)
        study = optuna.create_study(storage=storage, study_name=f"bench-{i}-{time.time_ns()}",
                                    sampler=make_sampler(0), direction="minimize")
        t0 = time.perf_counter()
        study.optimize(_objective, n_trials=trials)
        times.append(1e3 * (time.perf_counter() - t0) / trials)
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--postgres", default=None, metavar="URL", help="also a PostgreSQL database (postgresql://...)")
    ap.add_argument("--out", default=str(RESULTS), help="the JSON file to write [benchmarks/results/bench_storage.json]")
    args = ap.parse_args()
    if args.trials < 1 or args.repeats < 1:
        ap.error("--trials and --repeats must be >= 1")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
    with tempfile.TemporaryDirectory() as tmp:
        storages: dict[str, Callable[[int], BaseStorage]] = {
            "memory": lambda i: optuna.storages.InMemoryStorage(),
            "journal file": lambda i: JournalStorage(JournalFileBackend(f"{tmp}/journal-{i}.log")),
            "sqlite (Optuna defaults)": lambda i: RDBStorage(f"sqlite:///{tmp}/plain-{i}.db"),
            "sqlite (fabgen)": lambda i: open_storage(storage_url(f"{tmp}/fabgen-{i}.db")),
        }
        if args.postgres:
            storages["postgresql (fabgen)"] = lambda i: open_storage(storage_url(args.postgres))
        rows = {name: _per_trial_ms(make, args.trials, args.repeats) for name, make in storages.items()}
    memory = statistics.median(rows["memory"])
    table = [{"storage": name, "ms_per_trial": round(statistics.median(t), 2),
              "overhead_ms": round(statistics.median(t) - memory, 2), "runs_ms": [round(x, 2) for x in t]}
             for name, t in rows.items()]
    print(f"{args.trials} TPE trials, {len(search_space())} parameters, trivial objective; median of "
          f"{args.repeats} runs")
    print(f"{'storage':28s} {'ms/trial':>9s} {'overhead':>9s}")
    for r in table:
        print(f"{r['storage']:28s} {r['ms_per_trial']:9.1f} {r['overhead_ms']:9.1f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "trials": args.trials, "repeats": args.repeats, "parameters": len(search_space()),
        "optuna": optuna.__version__, "machine": platform.machine(), "python": platform.python_version(),
        "rows": table}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
