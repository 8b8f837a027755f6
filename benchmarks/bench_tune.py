"""Wall time of ``fabgen tune``: 60 Panda ring trials (600-step episodes) with 1 and 2 workers, and each lever.

``--command`` is the benchmark a user would run: the whole ``fabgen tune PLANNER --trials 60`` command with its
defaults (validation, plots) timed from process start to exit, and its trial loop (the first trial's start to
the last one's end, from the study), for ``--jobs`` 1 and 2, beside the same run's bare episodes: as many as the
command ran (its trials' and its validation's, on the same scenario seeds at the manual parameters) in a plain
loop, in Python (``engine="python"``, the reference) and in C, and their physics alone (the episodes' recorded
commands replayed through ``mj_step`` right after each C episode, :func:`bench_sim.physics_time`), and
``fabgen --help``; ``--rounds`` times (3), with the medians of each ratio. It prints the ratios with pass or
miss against the targets (whole command <= 1.2x the bare Python episodes with one worker and <= 0.7x with two,
the trial loop <= 1.5x the physics of the trials' episodes, the command's start to its first trial <= 1 s,
``fabgen --help`` <= 0.5 s) and writes ``benchmarks/results/bench_tune_command.json``. The commands run as a
user's rerun does: fabgen's bytecode compiled (Python writes it on a first import unless
``PYTHONDONTWRITEBYTECODE`` is set) and the scenarios of its trials and validation kept, as a first run keeps
them (:mod:`fabgen.scenarios.cache`, drawn into this run's own cache folder before the rounds); each round also times a one-worker command with nothing kept
(``FABGEN_SCENARIO_CACHE=0``: every draw solved again, as on a first run), reported beside the targets.

Run: ``.venv/bin/python benchmarks/bench_tune.py [--trials 60] [--skip-baseline] [--quality-seeds 3]``; prints the
tables and writes ``benchmarks/results/bench_tune.json`` (with the machine: CPUs, model, load average).
``--baseline REV --ab ROUNDS`` instead compares the defaults of the working tree and of revision ``REV`` (the
same study on both, interleaved ``ROUNDS`` times per worker count, medians and their ratio) and writes
``benchmarks/results/bench_tune_ab.json``: the check that a change does not slow tuning down.

Targets on the 2-core machine: 60 trials in <= 5 s with one worker and <= 3 s with ``--jobs 2``. Every study is a
fresh one on a fresh file (the manual parameters as trial 0, TPE seed 0), so the storage, the workers' start-up
and the scene compilation are included.

Studies (``jobs`` 1 and 2 each):

* ``baseline``: fabgen before these levers (commit :data:`BASELINE_COMMIT` or ``--baseline``, extracted with
  ``git archive`` and run in a subprocess on the same planner): SQLite, spawned workers, every contact through
  MuJoCo's broadphase, one transaction per sampled parameter, every SQLite transaction with the write lock, a look
  for dead workers before every trial;
* ``fabgen``: the defaults (a journal file, forked workers, explicit contact pairs, parameters in one
  transaction, deferred SQLite reads, dead workers looked for once per heartbeat interval), and the same with
  one lever undone each: ``sqlite`` (the SQLite storage), ``spawn`` (spawned workers), ``broadphase`` (no
  explicit pairs), ``per-parameter writes`` and ``locked reads`` (both on SQLite, where they apply);
* ``pruner median`` / ``pruner hyperband``: the defaults with a pruner (trials pruned, best cost); the best
  cost of 60 trials with and without each pruner on ``--quality-seeds`` tuning seeds (scenario and sampler).

Episode levers (ring, 20 scenario seeds x the manual and 2 random parameter sets): explicit contact pairs
(the largest cost difference to the broadphase: 0 means bit for bit), the physics step (cost difference to the
5 ms step, the velocity servo's tracking error at the end of a period, episode time), and stopping an episode at
rest (the share of the steps after which ``|qdot|`` and ``|qddot|`` stay below 1e-4: what an exact early stop
could skip). Process start-up: importing fabgen's tuner in a fresh interpreter (what a spawned worker pays) and
building the objective.
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import platform
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from contextlib import contextmanager
from io import BytesIO
from pathlib import Path
from typing import Any, Iterator

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "bench_tune.json"
#: the commit whose tuner is the baseline (the last one before the faster-trial levers)
BASELINE_COMMIT = "d283389"
TARGETS_S = {1: 5.0, 2: 3.0}
#: the rest criterion of the early-stop measurement [rad/s, rad/s^2]
REST = 1e-4

_BASELINE_SCRIPT = """
import json, sys, tempfile
from fabgen.tune.objective import EpisodeRecipe
from fabgen.tune.study import StudyConfig, run_study
if __name__ == "__main__":
    planner, trials, jobs, suffix = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    with tempfile.TemporaryDirectory() as tmp:
        config = StudyConfig(storage=f"{tmp}/b{suffix}", study_name="bench", n_trials=trials, seed=0, jobs=jobs,
                             progress=False)
        outcome = run_study(config, EpisodeRecipe(planner, "ring", seed=0, duration=30.0))
        best = min(t.value for t in outcome.study.get_trials() if t.value is not None)
        print(json.dumps({"wall_s": outcome.wall_s, "trials": outcome.new_trials, "best_cost": best}))
"""


def machine() -> dict[str, Any]:
    """What ran the benchmark."""
    model = ""
    try:
        model = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpus": os.cpu_count(), "cpu_model": model, "platform": platform.platform(),
            "python": platform.python_version(), "load_average": [round(x, 2) for x in os.getloadavg()]}


@contextmanager
def lever_undone(name: str) -> Iterator[None]:
    """The fabgen defaults with lever ``name`` undone in this process (forked workers inherit it)."""
    from fabgen.sim.control import ControlConfig
    from fabgen.tune import objective, storage, workers

    saved: list[tuple[Any, str, Any]] = []

    def patch(owner: Any, attr: str, value: Any) -> None:
        saved.append((owner, attr, getattr(owner, attr)))
        setattr(owner, attr, value)

    if name == "spawn":
        patch(workers, "START_METHOD", "spawn")
    elif name == "broadphase":
        patch(objective, "control_config", lambda controller: ControlConfig(controller=controller, contact_pairs=False))
    elif name == "per-parameter writes":
        patch(storage.FabgenStorage, "_batchable", False)
    elif name == "locked reads":
        patch(storage, "READ_METHODS", ())
    try:
        yield
    finally:
        for owner, attr, value in reversed(saved):
            setattr(owner, attr, value)


def run(planner: str, trials: int, jobs: int, storage: str, pruner: str | None = None, seed: int = 0) -> dict:
    """One fresh 60-trial study: wall time, trials, best cost, pruned trials."""
    from optuna.trial import TrialState

    from fabgen.tune.objective import EpisodeRecipe
    from fabgen.tune.study import StudyConfig, run_study

    config = StudyConfig(storage=storage, study_name="bench", n_trials=trials, seed=seed, jobs=jobs, progress=False,
                         pruner=pruner)
    outcome = run_study(config, EpisodeRecipe(planner, "ring", seed=seed, duration=30.0))
    got = outcome.study.get_trials()
    return {"wall_s": round(outcome.wall_s, 3), "trials": outcome.new_trials,
            "best_cost": round(min(t.value for t in got if t.state == TrialState.COMPLETE), 5),
            "pruned": sum(t.state == TrialState.PRUNED for t in got)}


def baseline(planner: str, trials: int, jobs: int, tmp: Path, commit: str = BASELINE_COMMIT,
             suffix: str = ".db") -> dict | None:
    """The study of the baseline commit's tuner (storage ``suffix``: ``.db`` SQLite, ``.journal`` a journal
    file), in a subprocess on its own sources; ``None`` without git."""
    tree = tmp / f"baseline-{commit}"
    if not tree.exists():
        try:
            archive = subprocess.run(["git", "archive", commit, "fabgen"], cwd=ROOT, capture_output=True,
                                     check=True).stdout
        except (OSError, subprocess.CalledProcessError):
            return None
        tree.mkdir()
        tarfile.open(fileobj=BytesIO(archive)).extractall(tree)
    script = tree / "bench_baseline.py"
    script.write_text(_BASELINE_SCRIPT)
    out = subprocess.run([sys.executable, str(script), planner, str(trials), str(jobs), suffix], cwd=tree, text=True,
                         capture_output=True, env={**os.environ, "PYTHONPATH": str(tree)}, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    return {"wall_s": round(r["wall_s"], 3), "trials": r["trials"], "best_cost": round(r["best_cost"], 5), "pruned": 0}


def episode_levers(planner: str, seeds: int = 20) -> dict:
    """The episode levers on ring (module docstring)."""
    from fabgen.params import manual_vector
    from fabgen.sim.control import ControlConfig
    from fabgen.sim.episode import Simulator
    from fabgen.sim.policy import PlannerPolicy
    from fabgen.scenarios.scenario import make_scenario
    from fabgen.spec import load_robot_for
    from fabgen.tune.search_space import random_vector

    policy = PlannerPolicy(planner)
    robot = load_robot_for(policy.spec)
    sets = [manual_vector()] + [random_vector(np.random.default_rng([7, i])) for i in range(2)]
    configs = {"pairs, 5 ms": ControlConfig(), "broadphase, 5 ms": ControlConfig(contact_pairs=False),
               "pairs, 10 ms": ControlConfig(timestep=0.01), "pairs, 25 ms": ControlConfig(timestep=0.025)}
    out: dict[str, dict] = {}
    results: dict[str, list] = {name: [] for name in configs}
    for seed in range(seeds):
        scenario = make_scenario("ring", robot, seed)
        for name, control in configs.items():
            sim = Simulator(policy.spec, scenario, control, robot=robot)
            results[name] += [sim.run(policy, p) for p in sets]
    reference = results["pairs, 5 ms"]
    limit = sim.model.actuator_ctrlrange[:robot.dof, 1]   # the servos' command range: the URDF velocity limits
    for name, rs in results.items():
        walls = [r.wall_time for r in rs]
        # the servo's velocity error at the end of each period (the command clipped as MuJoCo clips it)
        track = [float(np.abs(r.qdot[1:] - np.clip(r.qdot[:-1] + r.dt * r.qddot, -limit, limit)).max()) for r in rs]
        out[name] = {"episode_ms": round(1e3 * statistics.median(walls), 2),
                     "max_abs_cost_change": float(max(abs(r.metrics.cost - b.metrics.cost) for r, b in zip(rs, reference))),
                     "contact_episodes": sum(r.metrics.contact_steps > 0 for r in rs),
                     "max_tracking_error": round(max(track), 5), "episodes": len(rs)}
    skippable, at_rest = [], 0
    for r in reference:
        v, a = np.abs(r.qdot[:-1]).max(axis=1), np.abs(r.qddot).max(axis=1)
        moving = np.flatnonzero((v >= REST) | (a >= REST))
        first = 0 if len(moving) == 0 else int(moving[-1]) + 1
        skippable.append(1.0 - first / len(v))
        at_rest += int(first < len(v))
    out["rest stop"] = {"rest_threshold": REST, "episodes": len(reference), "episodes_at_rest_before_the_end": at_rest,
                        "skippable_step_share": round(float(np.mean(skippable)), 4),
                        "final_speed_median": float(np.median([np.abs(r.qdot[-1]).max() for r in reference]))}
    return out


def startup(planner: str) -> dict:
    """Seconds to import the tuner in a fresh interpreter (a spawned worker), and to build the objective."""
    code = ("import time; t0 = time.perf_counter(); import fabgen.tune.study, fabgen.tune.objective; "
            "t1 = time.perf_counter(); from fabgen.tune.objective import EpisodeRecipe; "
            f"EpisodeRecipe({planner!r}, 'ring').build(); print(t1 - t0, time.perf_counter() - t1)")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
            for _ in range(3)]
    return {"import_s": round(min(float(r[0]) for r in runs), 3), "build_objective_s": round(min(float(r[1]) for r in runs), 3)}


#: the A/B comparison's target: the working tree's 60 trials at most this many times the baseline's
AB_TARGET = 1.05


def ab(commit: str, trials: int, rounds: int, path: Path) -> None:
    """The defaults (a journal file) of the working tree and of ``commit`` on the same planner, A B A B ...
    ``rounds`` times per worker count: medians, their ratio and the target's pass or miss, to ``path``."""
    from fabgen.codegen.build import build_planner

    out = {"benchmark": "tune_ab", "baseline_commit": commit, "trials": trials, "rounds": rounds,
           "target_ratio": AB_TARGET, "jobs": {}}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        planner = str(build_planner("panda", out_dir=tmp / "panda", max_obstacles=10).dir)
        for jobs in (1, 2):
            walls: dict[str, list[float]] = {"baseline": [], "working tree": []}
            for i in range(rounds):
                b = baseline(planner, trials, jobs, tmp, commit, ".journal")
                if b is None:
                    raise SystemExit(f"git archive {commit} failed: run from a clone with the commit")
                walls["baseline"].append(b["wall_s"])
                walls["working tree"].append(run(planner, trials, jobs, str(tmp / f"ab{jobs}-{i}.journal"))["wall_s"])
            med = {k: statistics.median(v) for k, v in walls.items()}
            ratio = med["working tree"] / med["baseline"]
            out["jobs"][str(jobs)] = {"walls_s": walls, "median_s": med, "ratio": round(ratio, 3),
                                     "met": ratio <= AB_TARGET}
            print(f"jobs {jobs}: baseline {med['baseline']:.2f} s, working tree {med['working tree']:.2f} s, ratio "
                  f"{ratio:.3f} (target <= {AB_TARGET}: {'met' if ratio <= AB_TARGET else 'MISSED'})", flush=True)
    out["machine"] = machine()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")


#: the whole command's targets (module docstring)
COMMAND_TARGETS = {"command_1_over_bare_python": 1.2, "command_2_over_bare_python": 0.7,
                   "loop_over_physics": 1.5, "first_trial_s": 1.0, "help_s": 0.5}
#: rounds of the whole-command measurement (medians over them: the machine's speed drifts)
COMMAND_ROUNDS = 3


def _fabgen() -> list[str]:
    """The ``fabgen`` command of this interpreter's environment (its console script), else ``python -m``."""
    script = Path(sys.executable).with_name("fabgen")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "fabgen.cli"]


def _timed(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """Wall time of a command from its start to its exit, its start (Unix time) and its stdout (it must
    succeed); ``env``: variables set for it."""
    began = time.time()
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=None if env is None else {**os.environ, **env})
    wall = time.perf_counter() - t0
    if p.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{p.stderr[-2000:]}")
    return wall, began, p.stdout


def _trial_times(storage: str, study: str) -> tuple[float, float]:
    """The first trial's start and the last one's end in a study (Unix time)."""
    import optuna

    trials = optuna.load_study(study_name=study, storage=optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(storage))).get_trials()
    return (min(t.datetime_start for t in trials).timestamp(), max(t.datetime_complete for t in trials).timestamp())


def command(trials: int, rounds: int, path: Path) -> None:
    """The whole command against the same run's bare episodes and physics (module docstring), to ``path``."""
    sys.path.insert(0, str(Path(__file__).parent))
    from bench_sim import physics_time

    import fabgen
    from fabgen.codegen.build import build_planner
    from fabgen.sim.episode import Simulator
    from fabgen.sim.policy import PlannerPolicy
    from fabgen.scenarios.scenario import make_scenario
    from fabgen.spec import load_robot_for
    from fabgen.tune.selection import VALIDATION_EPISODES, drawable_seeds

    out: dict[str, Any] = {"benchmark": "tune_command", "scenario": "ring", "trials": trials, "rounds": rounds,
                           "targets": COMMAND_TARGETS, "machine": machine()}
    per_round: list[dict[str, Any]] = []
    # the bytecode a user's installed (or second) run reads: an editable install under PYTHONDONTWRITEBYTECODE
    # would compile fabgen's sources anew in every command
    compileall.compile_dir(str(Path(fabgen.__file__).parent), quiet=1)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        os.environ["FABGEN_CACHE_DIR"] = str(tmp / "cache")   # this run's cache: its commands' and episodes'
        planner = str(build_planner("panda", out_dir=tmp / "panda", max_obstacles=10).dir)
        policy = PlannerPolicy(planner)
        robot = load_robot_for(policy.spec)
        # what a rerun finds: its trials' and its validation's scenarios kept (the "cold" rows draw them anew)
        make_scenario("ring", robot, 0, spec=policy.spec)
        drawable_seeds("ring", robot, policy.spec, VALIDATION_EPISODES, [0])
        sims: dict[int, Simulator] = {}
        for r in range(rounds):
            row: dict[str, Any] = {"help_s": statistics.median(_timed([*_fabgen(), "--help"])[0] for _ in range(3))}
            # "cold": no scenario kept from an earlier run (every draw solved again, as in a first run); then
            # one and two workers as a rerun finds them (the first run kept its draws)
            for label, jobs, env in (("cold", 1, {"FABGEN_SCENARIO_CACHE": "0"}), ("jobs 1", 1, None),
                                     ("jobs 2", 2, None)):
                storage = str(tmp / f"round{r}-{label}.journal")
                wall, began, text = _timed([*_fabgen(), "tune", planner, "--trials", str(trials), "--jobs",
                                            str(jobs), "--json", "--quiet", "--storage", storage, "--out",
                                            str(tmp / f"out{r}-{label}")], env)
                result = json.loads(text)
                first, last = _trial_times(storage, result["study"])
                validation = result.get("validation") or {}
                row[label] = {
                    "command_s": wall, "first_trial_s": first - began, "trial_loop_s": last - first,
                    "after_trials_s": wall - (last - began), "trials": result["new_trials"],
                    "validation_episodes": sum(len(v["validation_costs"]) for v in validation.get("sets", {}).values()),
                    "validation_seeds": validation.get("seeds", [])}
            # the bare episodes of the one-worker command: its trials' scene (seed 0) and its validation's seeds
            one = row["jobs 1"]
            sets = max(1, one["validation_episodes"] // max(1, len(one["validation_seeds"])))
            seeds = [0] * one["trials"] + [s for s in one["validation_seeds"] for _ in range(sets)]
            for s in seeds:
                if s not in sims:
                    sims[s] = Simulator(policy.spec, make_scenario("ring", robot, s, spec=policy.spec), robot=robot)
            t0 = time.perf_counter()
            for s in seeds:
                sims[s].run(policy, engine="python")
            row["bare_python_s"] = time.perf_counter() - t0
            walls, physics = [], []
            for s in seeds:   # each C episode, then its physics alone: the same caches as in an episode
                res = sims[s].run(policy, engine="c")
                walls.append(res.wall_time)
                physics.append(physics_time(sims[s], res))
            row.update(bare_c_s=sum(walls), physics_s=sum(physics), trial_physics_s=sum(physics[:one["trials"]]),
                       episodes=len(seeds))
            row["ratios"] = {"command_1_over_bare_python": one["command_s"] / row["bare_python_s"],
                             "command_2_over_bare_python": row["jobs 2"]["command_s"] / row["bare_python_s"],
                             "loop_over_physics": one["trial_loop_s"] / row["trial_physics_s"],
                             "first_trial_s": one["first_trial_s"], "help_s": row["help_s"],
                             "command_1_over_bare_c": one["command_s"] / row["bare_c_s"],
                             "command_2_over_bare_c": row["jobs 2"]["command_s"] / row["bare_c_s"],
                             "loop_2_over_physics": row["jobs 2"]["trial_loop_s"] / row["trial_physics_s"],
                             "cold_command_1_over_bare_python": row["cold"]["command_s"] / row["bare_python_s"],
                             "cold_first_trial_s": row["cold"]["first_trial_s"],
                             "bare_c_over_physics": row["bare_c_s"] / row["physics_s"],
                             "bare_python_over_physics": row["bare_python_s"] / row["physics_s"]}
            per_round.append(row)
            print(f"round {r + 1}: " + ", ".join(f"{k} {v:.2f}" for k, v in row["ratios"].items()), flush=True)

    def median(get) -> float:
        return round(statistics.median(get(row) for row in per_round), 3)

    out["rounds_measured"] = per_round
    out["ratios"] = {k: median(lambda row, k=k: row["ratios"][k]) for k in per_round[0]["ratios"]}
    out["met"] = {k: out["ratios"][k] <= t for k, t in COMMAND_TARGETS.items()}
    out["median"] = {"bare_python_s": median(lambda row: row["bare_python_s"]),
                     "bare_c_s": median(lambda row: row["bare_c_s"]), "physics_s": median(lambda row: row["physics_s"]),
                     "trial_physics_s": median(lambda row: row["trial_physics_s"]), "episodes": per_round[0]["episodes"],
                     **{label: {k: median(lambda row, label=label, k=k: row[label][k])
                                for k in ("command_s", "first_trial_s", "trial_loop_s", "after_trials_s")}
                        for label in ("cold", "jobs 1", "jobs 2")},
                     "trials": per_round[0]["jobs 1"]["trials"],
                     "validation_episodes": per_round[0]["jobs 1"]["validation_episodes"]}
    m = out["median"]
    print(f"\nmedians of {rounds} rounds; {m['episodes']} bare episodes of the same run: Python {m['bare_python_s']:.2f} s, "
          f"C {m['bare_c_s']:.2f} s, physics alone {m['physics_s']:.2f} s (the trials' {m['trial_physics_s']:.2f} s)")
    for label, what in (("cold", "--jobs 1, no kept scenarios"), ("jobs 1", "--jobs 1"), ("jobs 2", "--jobs 2")):
        r = m[label]
        print(f"fabgen tune {what}: {r['command_s']:.2f} s: {r['first_trial_s']:.2f} s to the first trial, trial loop "
              f"{r['trial_loop_s']:.2f} s, after the trials {r['after_trials_s']:.2f} s")
    words = {"command_1_over_bare_python": "whole command, 1 worker / bare Python episodes",
             "command_2_over_bare_python": "whole command, 2 workers / bare Python episodes",
             "loop_over_physics": "trial loop, 1 worker / the trials' physics",
             "first_trial_s": "start to the first trial, 1 worker [s]", "help_s": "fabgen --help [s]"}
    for key, target in COMMAND_TARGETS.items():
        print(f"  {words[key]:50s} {out['ratios'][key]:6.2f}  target <= {target}: {'pass' if out['met'][key] else 'MISS'}")
    for key in ("cold_command_1_over_bare_python", "cold_first_trial_s", "command_1_over_bare_c",
                "command_2_over_bare_c", "loop_2_over_physics", "bare_c_over_physics", "bare_python_over_physics"):
        print(f"  {key:50s} {out['ratios'][key]:6.2f}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--skip-baseline", action="store_true", help="do not run the baseline commit's tuner")
    ap.add_argument("--quality-seeds", type=int, default=3, help="tuning seeds of the pruners' best-cost comparison")
    ap.add_argument("--baseline", default=BASELINE_COMMIT, help="the baseline revision [%(default)s]")
    ap.add_argument("--ab", type=int, default=0, metavar="ROUNDS",
                    help="only compare the defaults with the baseline's (a journal study on both), ROUNDS times")
    ap.add_argument("--command", action="store_true",
                    help="only time the whole command against the same run's bare episodes and physics")
    ap.add_argument("--rounds", type=int, default=COMMAND_ROUNDS,
                    help=f"rounds of --command, medians over them [{COMMAND_ROUNDS}]")
    ap.add_argument("--out", default=None, help="the JSON file of --ab or --command "
                                                "[benchmarks/results/bench_tune_ab.json, bench_tune_command.json]")
    args = ap.parse_args()
    from fabgen.codegen.build import build_planner

    if args.command:
        command(args.trials, args.rounds, Path(args.out) if args.out else RESULTS.with_name("bench_tune_command.json"))
        return
    if args.ab:
        ab(args.baseline, args.trials, args.ab, Path(args.out) if args.out else RESULTS.with_name("bench_tune_ab.json"))
        return

    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        planner = str(build_planner("panda", out_dir=tmp / "panda", max_obstacles=10).dir)
        n = 0

        def study(label: str, jobs: int, suffix: str, undo: str | None = None, pruner: str | None = None,
                  seed: int = 0) -> dict:
            nonlocal n
            n += 1
            with lever_undone(undo or ""):
                r = run(planner, args.trials, jobs, str(tmp / f"s{n}{suffix}"), pruner, seed)
            row = {"study": label, "jobs": jobs, "storage": "journal" if suffix == ".journal" else "sqlite", **r}
            print(f"  {label:28s} jobs {jobs}: {r['wall_s']:6.2f} s", flush=True)
            return row

        for jobs in (1, 2):
            if not args.skip_baseline:
                b = baseline(planner, args.trials, jobs, tmp, args.baseline)
                if b is not None:
                    rows.append({"study": "baseline", "jobs": jobs, "storage": "sqlite", **b})
                    print(f"  {'baseline':28s} jobs {jobs}: {b['wall_s']:6.2f} s", flush=True)
            rows.append(study("fabgen", jobs, ".journal"))
            rows.append(study("fabgen, sqlite", jobs, ".db"))
            rows.append(study("broadphase", jobs, ".journal", "broadphase"))
            rows.append(study("per-parameter writes (sqlite)", jobs, ".db", "per-parameter writes"))
            if jobs > 1:
                rows.append(study("spawn", jobs, ".journal", "spawn"))
                rows.append(study("locked reads (sqlite)", jobs, ".db", "locked reads"))
            for pruner in ("median", "hyperband"):
                rows.append(study(f"pruner {pruner}", jobs, ".journal", pruner=pruner))
        quality = []
        for seed in range(args.quality_seeds):
            for pruner in (None, "median", "hyperband"):
                r = study(f"quality seed {seed} {pruner or 'no pruner'}", 1, ".journal", pruner=pruner, seed=seed)
                quality.append({"seed": seed, "pruner": pruner, **{k: r[k] for k in ("wall_s", "best_cost", "pruned")}})
        episodes = episode_levers(planner)
        start = startup(planner)

    base = {r["jobs"]: r["wall_s"] for r in rows if r["study"] == "baseline"}
    fab = {r["jobs"]: r["wall_s"] for r in rows if r["study"] == "fabgen"}
    for r in rows:
        r["ratio_to_baseline"] = round(r["wall_s"] / base[r["jobs"]], 3) if r["jobs"] in base else None
        r["ratio_to_fabgen"] = round(r["wall_s"] / fab[r["jobs"]], 3)
    targets = {f"jobs {j}": {"target_s": t, "fabgen_s": fab[j], "met": fab[j] <= t,
                             "sqlite_s": next(r["wall_s"] for r in rows if r["study"] == "fabgen, sqlite" and r["jobs"] == j),
                             "baseline_s": base.get(j)} for j, t in TARGETS_S.items()}
    info = machine()
    print(f"\npanda ring, {args.trials} trials of 600-step episodes; {info['cpus']} CPUs ({info['cpu_model']}), load "
          f"{info['load_average']}")
    print(f"{'study':30s} {'jobs':>4s} {'storage':>8s} {'wall [s]':>9s} {'/ baseline':>10s} {'/ fabgen':>9s} "
          f"{'best cost':>10s} {'pruned':>6s}")
    for r in rows:
        ratio = "-" if r["ratio_to_baseline"] is None else f"{r['ratio_to_baseline']:.2f}"
        print(f"{r['study']:30s} {r['jobs']:>4d} {r['storage']:>8s} {r['wall_s']:>9.2f} {ratio:>10s} "
              f"{r['ratio_to_fabgen']:>9.2f} {r['best_cost']:>10.4f} {r['pruned']:>6d}")
    for name, t in targets.items():
        print(f"target {name}: <= {t['target_s']} s: fabgen {t['fabgen_s']:.2f} s ({'met' if t['met'] else 'MISSED'}), "
              f"on sqlite {t['sqlite_s']:.2f} s, baseline {t['baseline_s']}")
    print("\npruner quality (1 worker): best cost of the study, pruned trials, wall")
    for q in quality:
        print(f"  seed {q['seed']} {str(q['pruner']):10s} best {q['best_cost']:.4f} pruned {q['pruned']:3d} "
              f"{q['wall_s']:.2f} s")
    print("\nepisode levers (ring, 20 seeds x 3 parameter sets)")
    for name, e in episodes.items():
        print(f"  {name:18s} {json.dumps(e)}")
    print(f"process start-up: {json.dumps(start)}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"benchmark": "tune", "scenario": "ring", "steps": 600, "trials": args.trials,
                                   "baseline_commit": args.baseline, "machine": info, "targets": targets,
                                   "rows": rows, "pruner_quality": quality, "episode_levers": episodes,
                                   "startup": start}, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
