"""``fabgen tune``, ``fabgen evaluate`` and ``fabgen experiments``: argparse wiring and output.

``fabgen/cli.py`` calls :func:`add_tune_parser`, :func:`add_evaluate_parser` and
:func:`add_experiments_parser`; each subcommand's ``func`` takes the parsed Namespace and returns an exit code.
A collision mesh that a scene replaced by the spec's spheres is one warning line in ``tune`` and ``evaluate``
(:func:`fabgen.sim.cli.scene_warnings`), however many scenes the objective builds.
"""

from __future__ import annotations

import argparse
import json
import re
import signal
import sys
from pathlib import Path
from typing import Any

from fabgen.sim.cli import add_collision_argument, add_route_argument, scene_warnings
from fabgen.sim.control import CONTROLLERS
from fabgen.sim.observation import OBSERVE_MODES
from fabgen.scenarios.names import BUILTIN_NAMES
from fabgen.tune.objective import (DEFAULT_SAMPLER, DEFAULT_TEST_SEEDS, OBJECTIVES, PRUNERS, REPORT_EVERY_S,
                                   SAMPLERS, TEST_SEED_OFFSET, TUNING_PROTOCOLS, ObjectiveError, Weights)
from fabgen.tune.selection import VALIDATION_CANDIDATES, VALIDATION_EPISODES, VALIDATION_SEED_OFFSET

#: exit code of a usage or input error (as the rest of fabgen)
EXIT_USAGE = 2
#: exit code after Ctrl-C (SIGINT); a signal N gives 128 + N (SIGTERM: 143)
EXIT_INTERRUPTED = 130
#: where a trial's episode runs (``fabgen tune --backend``): fabgen's simulation, or a robot through ROS 2
BACKENDS = ("mujoco", "ros")


def _add_objective_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("planner_dir", help="planner folder written by `fabgen build`")
    p.add_argument("--scenario", default="ring", help=f"{', '.join(BUILTIN_NAMES)} or a scenario YAML file [ring]")
    p.add_argument("--weights", default=None, metavar="dist=W,path=W,clear=W",
                   help="weights of the cost terms [the paper's dist=0.7,path=0.1,clear=0.2]")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="episode length in seconds [the scenario's, 30 s = 600 steps]")
    p.add_argument("--controller", default="ideal", choices=CONTROLLERS,
                   help="low-level controller of the episodes: ideal (a stiff velocity servo) or hardware (a proxy of "
                        "a real arm's interface: torque limits, a PI controller's gains, one period of latency, "
                        "measurement noise, friction; docs/tuning.md) [ideal]")
    add_collision_argument(p)
    add_route_argument(p, files=False)
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def add_tune_parser(subparsers: Any) -> argparse.ArgumentParser:
    """The ``tune`` subcommand."""
    p = subparsers.add_parser(
        "tune", help="autotune a compiled planner's parameters with Optuna (TPE) in MuJoCo",
        description="Optuna TPE over the planner's search space (Table 1; a mobile base adds its weights); "
                    "objective: the paper's weighted cost of MuJoCo episodes, or with --objectives two or more of "
                    "its terms at once (a multi-objective study and its Pareto front; pick a set from it with "
                    "--pick or --pick-trial). The study lives in a journal file (or an SQLite file, any Optuna RDB URL): "
                    "rerunning the same command resumes it, --trials is the study's total. Trial 0 is the manual "
                    "parameter set, trial 1 a warm start (--init, else the closest tuned set shipped with fabgen). "
                    "Inspect with `optuna-dashboard PATH/TO/studies.journal`.")
    _add_objective_args(p)
    p.add_argument("--protocol", default="measured", choices=list(TUNING_PROTOCOLS),
                   help="the defaults of --episodes, --trials and --validation-episodes: measured (K = "
                        f"{TUNING_PROTOCOLS['measured'][0]} tuning episodes a trial on a randomized built-in scenario, "
                        f"{TUNING_PROTOCOLS['measured'][1]} trials, validated; chosen by benchmarks/bench_protocol.py) "
                        f"or paper (one fixed scenario, {TUNING_PROTOCOLS['paper'][1]} trials, the lowest tuning cost "
                        "unvalidated) [measured]")
    p.add_argument("--trials", type=int, default=None,
                   help="total trials of the study [the --protocol's]")
    p.add_argument("--seed", type=int, default=0, help="seed of the tuning scenario(s), and of the sampler [0]")
    p.add_argument("--sampler-seed", type=int, default=None,
                   help="seed of the TPE sampler [--seed]; workers on several machines sharing one study need "
                        "different sampler seeds, or their first random trials coincide")
    p.add_argument("--episodes", type=int, default=None, metavar="K",
                   help="1: the fixed scenario of --seed (as in the paper); K: mean over K randomized scenarios "
                        "(seeds SEED .. SEED+K-1) [the --protocol's; 1 for a scenario file and --backend ros]")
    p.add_argument("--observe", default="state", choices=OBSERVE_MODES,
                   help="what the planner observes of moving obstacles and goals: the true state, positions with "
                        "finite-difference velocities (a camera), or positions at rest (a static-world planner) "
                        "[state]")
    p.add_argument("--storage", default=None,
                   help="a journal file (*.journal, *.log: Optuna's journal storage), an SQLite file (any other path) "
                        "or an Optuna RDB URL (postgresql://...) [PLANNER_DIR/tune/studies.journal; "
                        "PLANNER_DIR/tune/studies.db where an earlier version made one]")
    p.add_argument("--study", default=None,
                   help="study name [PLANNER-SCENARIO-sSEED-kK; a scenario file adds 8 hex digits of its content's "
                        "SHA-256, so an edited file starts a new study]")
    p.add_argument("--jobs", type=int, default=1, help="worker processes on this machine [1]")
    p.add_argument("--resume-anyway", action="store_true", help=RESUME_ANYWAY_HELP)
    p.add_argument("--sampler", default=DEFAULT_SAMPLER, choices=list(SAMPLERS),
                   help="what proposes the trials: " + "; ".join(f"{k}: {v}" for k, v in SAMPLERS.items())
                        + f" [{DEFAULT_SAMPLER}]")
    p.add_argument("--pruner", default=None, choices=PRUNERS,
                   help=f"stop trials whose intermediate cost (every {REPORT_EVERY_S:g} simulated seconds) is worse "
                        "than the other trials' (Optuna's MedianPruner or HyperbandPruner); a pruned trial counts "
                        "towards --trials [none]")
    p.add_argument("--heartbeat", type=int, default=None, metavar="S",
                   help="seconds between two heartbeats of a running trial; a trial silent for 3 heartbeats "
                        "belongs to a dead worker and is retried; use the same value on every machine [10]")
    p.add_argument("--objectives", default=None, metavar="NAME,NAME[,...]",
                   help=f"minimize two or more objectives at once (a multi-objective study; each minimized): "
                        f"{'; '.join(f'{k}: {v}' for k, v in OBJECTIVES.items())}. Writes the Pareto front "
                        f"(pareto.json, pareto.csv, pareto.png); no --weights")
    pick = p.add_mutually_exclusive_group()
    pick.add_argument("--pick", default=None, metavar="NAME=W,...",
                      help="run no trial: from the Pareto front of the multi-objective study these options name, "
                           "write the trial of least weighted score (weights normalized to sum 1, objectives left "
                           "out weigh 0; e.g. dist=0.7,path=0.1,clear=0.2, the paper's cost) as best.yaml and "
                           "best_params.h")
    pick.add_argument("--pick-trial", type=int, default=None, metavar="N",
                      help="as --pick, for trial N of the front")
    p.add_argument("--validation-episodes", type=int, default=None, metavar="N",
                   help=f"before writing best.yaml, re-run the best trials and the starting set on N fresh "
                        f"episodes (seeds from {VALIDATION_SEED_OFFSET}, never a tuning or a test seed) and write the "
                        f"set of lowest validation cost, the starting set unless a tuned one is lower; 0: the "
                        f"trial of lowest tuning cost, unvalidated (the paper's protocol); a scenario file and a "
                        f"multi-objective study are not validated [{VALIDATION_EPISODES}; 0 with --protocol paper]")
    p.add_argument("--validation-candidates", type=int, default=VALIDATION_CANDIDATES, metavar="K",
                   help=f"the trials of lowest tuning cost that the validation re-runs [{VALIDATION_CANDIDATES}]")
    p.add_argument("--backend", default="mujoco", choices=BACKENDS,
                   help="where a trial's episode runs: fabgen's MuJoCo simulation, or the robot behind a running "
                        "bridge (`fabgen ros`; its robot a real one or `fabgen ros-sim --serve`; fabgen[ros]) "
                        "[mujoco]")
    p.add_argument("--bridge", default="fabgen_bridge", help="--backend ros: the bridge node's name [fabgen_bridge]")
    p.add_argument("--robot-timeout", type=float, default=5.0, metavar="S",
                   help="--backend ros: seconds without a joint state after which the robot is lost and the trial "
                        "fails [5]")
    p.add_argument("--return-timeout", type=float, default=60.0, metavar="S",
                   help="--backend ros: seconds the planner has to bring the robot back to the start pose before a "
                        "trial (then a simulated robot is reset, a robot's trial fails) [60]")
    p.add_argument("--out", default=None, help="folder of the outputs [PLANNER_DIR/tune/STUDY]")
    p.add_argument("--no-manual", action="store_true", help="do not enqueue the manual parameters as trial 0")
    start = p.add_mutually_exclusive_group()
    start.add_argument("--init", nargs="+", default=None, metavar="FILE",
                       help="warm starts: parameter files (best.yaml of an earlier study) that a new study runs first, "
                            "in order, after the manual trial [the closest tuned set shipped with fabgen: the same "
                            "robot and scenario, else the same scenario and joint count, else the same scenario, "
                            "else the Panda's]")
    start.add_argument("--no-warm-start", action="store_true",
                       help="start a new study from the manual parameters alone (no shipped tuned set)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_tune)
    return p


def add_evaluate_parser(subparsers: Any) -> argparse.ArgumentParser:
    """The ``evaluate`` subcommand."""
    p = subparsers.add_parser(
        "evaluate", help="compare parameter sets on randomized test episodes",
        description=f"Runs every parameter set on the same randomized test episodes, scenario seeds "
                    f"{TEST_SEED_OFFSET} + i (disjoint from the tuning seeds), and reports mean and spread of the "
                    f"cost and each metric, success and contact rates, and a box plot. A scenario file is one "
                    f"fixed scenario (the format describes no randomization): it is evaluated once per set. A "
                    f"parameter file tuned for another planner (best.yaml records the planner's name and spec "
                    f"hash) is refused unless --allow-transfer.")
    _add_objective_args(p)
    p.add_argument("--params", nargs="+", default=["manual"], metavar="SET",
                   help="manual, random:N (N random sets from the search space) or parameter files [manual]")
    p.add_argument("--seeds", type=int, default=None,
                   help=f"number of test episodes of a built-in scenario [{DEFAULT_TEST_SEEDS}]; a scenario file is "
                        f"evaluated once")
    p.add_argument("--seed-offset", type=int, default=None,
                   help=f"first test scenario seed of a built-in scenario [{TEST_SEED_OFFSET}]")
    p.add_argument("--allow-transfer", action="store_true",
                   help="use parameter files tuned for another planner (another name or spec hash), with a note "
                        "(a transfer across robots or specs)")
    p.add_argument("--out", default=None,
                   help="folder of the box plot and JSON [PLANNER_DIR/evaluate/NAME, one per evaluation: "
                        "SCENARIO-SETS-nN-HASH]")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_evaluate)
    return p


def add_experiments_parser(subparsers: Any) -> argparse.ArgumentParser:
    """The ``experiments`` subcommand (the paper's experiments, see :mod:`fabgen.tune.experiments`)."""
    from fabgen.tune.experiment_plan import DEFAULTS

    p = subparsers.add_parser(
        "experiments", help="run the paper's tuning experiments and write results.md with its figures",
        description="Tunes the Panda on ring and table and the UR5 and xArm7 on ring (one study each, resumable "
                    "in BUILD_DIR/experiments.db) under --protocol, evaluates the tuned, manual and random "
                    "parameter sets on held-out test episodes, compares both protocols on the Panda in ring and "
                    "table (--tuning-seeds studies per protocol and scenario), and writes results.md and "
                    "figures/ into --out, by default the build folder. The repository's results page is "
                    "regenerated deliberately: `fabgen experiments --out docs`.")
    p.add_argument("--out", default=None, help="folder of results.md and the figures [--build-dir]")
    p.add_argument("--build-dir", default="generated/experiments", help="planner builds [generated/experiments]")
    p.add_argument("--trials", type=int, default=DEFAULTS.trials, help=f"trials per study [{DEFAULTS.trials}]")
    p.add_argument("--test-seeds", type=int, default=DEFAULTS.test_seeds,
                   help=f"test episodes per comparison [{DEFAULTS.test_seeds}]")
    p.add_argument("--random-sets", type=int, default=DEFAULTS.random_sets,
                   help=f"random parameter sets [{DEFAULTS.random_sets}]")
    p.add_argument("--duration", type=float, default=DEFAULTS.duration, help="episode length [s] [30]")
    p.add_argument("--jobs", type=int, default=DEFAULTS.jobs, help=f"workers per study [{DEFAULTS.jobs}]")
    p.add_argument("--seed", type=int, default=DEFAULTS.seed, help=f"tuning seed [{DEFAULTS.seed}]")
    p.add_argument("--protocol", default=DEFAULTS.protocol, metavar="paper|robust",
                   help="objective of the studies of experiments 1-3: paper (the fixed scenario of --seed, as in "
                        "the paper) or robust (the mean over --episodes seeded scenarios, for deployment); the "
                        f"protocol comparison always runs both [{DEFAULTS.protocol}]")
    p.add_argument("--episodes", type=int, default=DEFAULTS.episodes, metavar="K",
                   help=f"scenarios of one robust objective, seeds SEED .. SEED+K-1 (>= 2) [{DEFAULTS.episodes}]")
    p.add_argument("--tuning-seeds", type=int, default=DEFAULTS.tuning_seeds, metavar="N",
                   help="studies per protocol and scenario in the protocol comparison, for the spread across "
                        f"tuning seeds [{DEFAULTS.tuning_seeds}]")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--resume-anyway", action="store_true", help=RESUME_ANYWAY_HELP)
    p.set_defaults(func=run_experiments)
    return p


#: the help of --resume-anyway (fabgen tune and fabgen experiments)
RESUME_ANYWAY_HELP = ("resume a study whose trials were measured by other fabgen code (another version, or changed "
                      "planner, scenario, episode or objective sources), recording where the code changed; without "
                      "it such a study is refused")


def _error(command: str, message: str) -> int:
    print(f"fabgen {command}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def default_study_name(planner: str, scenario: str, seed: int, episodes: int, weights: Weights,
                       observe: str = "state", objectives: tuple[str, ...] = (), controller: str = "ideal",
                       collision: str = "urdf", route: bool = False) -> str:
    """``PLANNER-SCENARIO-sSEED-kK`` (plus the weights when they are not the paper's, ``-oMODE`` when the
    planner observes other than the true state, ``-mNAME_NAME..`` for the objectives of a multi-objective
    study, ``-cCONTROLLER`` for another controller than the ideal one, ``-gspheres`` for the spec's spheres as
    the robot's collision geometry, and ``-route`` for episodes with the way around); for a scenario file,
    ``SCENARIO`` is its stem and the first 8 hex digits of its content's SHA-256, so that a file edited in
    place gives a new study, as an edited spec gives a new build."""
    from fabgen.tune.objective import scenario_sha256

    digest = scenario_sha256(scenario)
    scen = re.sub(r"[^A-Za-z0-9_.]+", "_", Path(scenario).stem if scenario.endswith((".yaml", ".yml")) else scenario)
    if digest is not None:
        scen += f"-{digest[:8]}"
    name = f"{planner}-{scen}-s{seed}-k{episodes}"
    if weights != Weights.paper():
        name += f"-w{weights.dist:g}_{weights.path:g}_{weights.clear:g}"
    if observe != "state":
        name += f"-o{observe}"
    if objectives:
        name += "-m" + "_".join(objectives)
    if controller != "ideal":
        name += f"-c{controller}"
    if collision != "urdf":
        name += f"-g{collision}"
    if route:
        name += "-route"
    return name


def _routed(args: argparse.Namespace, planner_dir: Path) -> bool:
    """Whether the episodes give the planner its way around (``--route``: fabgen.sim.ways.routed)."""
    from fabgen.sim.ways import routed
    from fabgen.spec import load_spec
    from fabgen.tune.objective import is_fixed_scenario

    mobile = load_spec(planner_dir / "spec.yaml").base is not None
    return routed(args.route, args.scenario, is_fixed_scenario(args.scenario), mobile,
                  getattr(args, "observe", "state"), files=False)


def default_storage(planner_dir: Path) -> str:
    """``PLANNER_DIR/tune/studies.journal``, Optuna's journal file (docs/tuning.md: about half SQLite's cost per
    trial, with heartbeats); ``PLANNER_DIR/tune/studies.db`` where an earlier version made that SQLite file and
    no journal exists, so that rerunning a command resumes its study."""
    journal, sqlite = planner_dir / "tune" / "studies.journal", planner_dir / "tune" / "studies.db"
    return str(sqlite if sqlite.is_file() and not journal.exists() else journal)


@scene_warnings("tune")
def run_tune(args: argparse.Namespace) -> int:
    """``fabgen tune``: exit 0 when the study has its total, 2 on bad input, 128 + N after signal N."""
    from fabgen.codegen.manifest import load_manifest
    from fabgen.runtime import PlannerLoadError
    from fabgen.tune.objective import (EpisodeRecipe, check_planner_dir, is_fixed_scenario, parse_objectives,
                                       planner_table)
    from fabgen.tune.report import finite_complete
    from fabgen.tune.storage import StudyError, dashboard_argument
    from fabgen.tune.study import StudyConfig, run_study
    from fabgen.tune.warm_start import WarmStartError
    from fabgen.tune.workflow import BackgroundPlots, OutputError, prepare_folder, write_outputs

    helper: BackgroundPlots | None = None
    try:
        planner_dir = check_planner_dir(args.planner_dir)
        _protocol_defaults(args, is_fixed_scenario(args.scenario))
        objectives = () if args.objectives is None else parse_objectives(args.objectives)
        if objectives and args.weights is not None:
            raise ObjectiveError("--weights weighs the terms of the single objective; a multi-objective study "
                                 "(--objectives) minimizes them apart: leave out --weights and weigh the front "
                                 "afterwards with --pick NAME=W,...")
        weights = Weights.parse(args.weights)
        if args.episodes < 1:
            raise ObjectiveError(f"--episodes must be at least 1, got {args.episodes}")
        if args.validation_episodes < 0:
            raise ObjectiveError(f"--validation-episodes must be at least 0 (0: no validation), got "
                                 f"{args.validation_episodes}")
        if args.validation_candidates < 1:
            raise ObjectiveError(f"--validation-candidates must be at least 1, got {args.validation_candidates}")
        if args.episodes > 1 and is_fixed_scenario(args.scenario):
            raise ObjectiveError(f"--episodes {args.episodes}: scenario file {args.scenario} is one fixed scenario "
                                 f"(a scenario file describes no randomization), so its {args.episodes} episodes "
                                 f"would be identical; leave out --episodes, or tune on a built-in scenario "
                                 f"({', '.join(BUILTIN_NAMES)})")
        picking = args.pick is not None or args.pick_trial is not None
        if not (args.no_plots or objectives or picking):   # its Matplotlib import runs beside the start-up
            helper = BackgroundPlots()
        built = None
        route = args.backend != "ros" and _routed(args, planner_dir)
        if args.backend == "ros":
            recipe = _ros_recipe(args, planner_dir, weights, objectives)
        else:
            recipe = EpisodeRecipe(str(planner_dir), args.scenario, args.seed, args.episodes, weights, args.duration,
                                   args.observe, objectives, args.controller, args.collision, route)
            if not picking:   # fail fast on a bad scenario or planner, before any worker starts
                built = recipe.build()
        manifest = load_manifest(planner_dir)
        name = manifest["name"]
        study_name = args.study or default_study_name(
            name, args.scenario, args.seed, args.episodes, weights, args.observe, objectives, args.controller,
            args.collision, route) + ("-ros" if args.backend == "ros" else "")
        storage = args.storage or default_storage(planner_dir)
        if "://" not in storage:
            prepare_folder(Path(storage).expanduser().resolve().parent, "--storage")
        out = Path(args.out) if args.out else planner_dir / "tune" / study_name
        prepare_folder(out, "--out")  # before tuning, not after
        sampler_seed = args.seed if args.sampler_seed is None else args.sampler_seed
        table = planner_table(planner_dir)
        initial = () if picking else _warm_starts(args, manifest, table)
        config = StudyConfig(storage=storage, study_name=study_name, n_trials=args.trials, seed=sampler_seed,
                             jobs=args.jobs, enqueue_manual=not args.no_manual, initial=initial,
                             progress=not (args.quiet or args.json),
                             heartbeat=StudyConfig.heartbeat if args.heartbeat is None else args.heartbeat,
                             table=table, objectives=objectives, pruner=args.pruner, sampler=args.sampler,
                             resume_anyway=args.resume_anyway, ahead=args.backend != "ros")
        if picking:
            return _pick(args, config, recipe, out, name, manifest["spec_hash"])
        outcome = run_study(config, recipe, built)
        if outcome.interrupted:
            print(f"fabgen tune: interrupted by {signal.Signals(outcome.signal).name}: "
                  f"{outcome.complete} of {args.trials} trials complete ({outcome.new_trials} new); rerun "
                  f"the same command to resume", file=sys.stderr)
            if not finite_complete(outcome.study):
                return 128 + outcome.signal
        selection, why_not = None, _why_not_validated(args, objectives, outcome)
        plots: bool | BackgroundPlots = not args.no_plots
        if helper is not None:
            plots = helper.draw(outcome.study, out)   # drawn by another process while the validation runs
        if why_not is None:
            from fabgen.tune.selection import select_best

            if not (args.quiet or args.json):
                print(f"fabgen tune: validating the {args.validation_candidates} best trials and the starting set "
                      f"on {args.validation_episodes} episodes", file=sys.stderr, flush=True)
            selection = select_best(outcome.study, recipe, args.validation_episodes, args.validation_candidates,
                                    jobs=args.jobs)
        summary = write_outputs(outcome.study, out, name, manifest["spec_hash"], plots=plots,
                                selection=selection, not_validated=why_not)
    except (ObjectiveError, StudyError, PlannerLoadError, OutputError, WarmStartError) as e:
        return _error("tune", str(e))
    finally:
        if helper is not None:
            helper.stop()
    warm = _warm_start_summary(outcome.study, initial, table)
    summary.update({"storage": storage, "sampler": args.sampler, "new_trials": outcome.new_trials,
                    "wall_s": round(outcome.wall_s, 3),
                    "interrupted": outcome.interrupted, "warm_starts": warm})
    missing = [w["set"] for w in warm if w["trial"] is None]
    if args.init and missing:
        print(f"fabgen tune: study {study_name} existed before this run, so {', '.join(missing)} did not run: "
              f"--init enqueues into a new study only (pass --study NAME for one)", file=sys.stderr)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        from fabgen.tune.pareto import front_table
        from fabgen.tune.report import counts_line, summary_table

        if objectives:
            print(counts_line(summary))
            print(f"Pareto front of {len(summary['front'])} trials (objectives {', '.join(objectives)}, each "
                  f"minimized); pick one with --pick NAME=W,... or --pick-trial N:")
            print(front_table(summary))
        else:
            print(summary_table(summary, config.table))
            print("\n".join(selection.lines()) if selection is not None else f"not validated: {why_not}")
            if args.pruner is not None:
                print(f"pruner {args.pruner}: {summary['pruned']} of the {summary['trials']} trials pruned (stopped "
                      f"early; they count towards --trials)")
        for w in summary["warm_starts"]:
            if w["trial"] is not None:
                print(f"warm start: trial {w['trial']} ran {w['set']}"
                      + ("" if w["values"] is None else f" ({', '.join(f'{v:.4g}' for v in w['values'])})"))
        print(f"{outcome.new_trials} new trials in {outcome.wall_s:.1f} s (sampler {args.sampler})"
              + (" (interrupted: rerun the command to resume)" if outcome.interrupted else ""))
        for k, v in summary["files"].items():
            print(f"{k:12s} {v}")
        print(f"dashboard    optuna-dashboard {dashboard_argument(storage)}")
    return 128 + outcome.signal if outcome.interrupted else 0


def _warm_starts(args: argparse.Namespace, manifest: dict[str, Any], table: Any) -> tuple[Any, ...]:
    """The warm starts of a new study (:mod:`fabgen.tune.warm_start`): ``--init``'s sets, none with
    ``--no-warm-start``, else the closest shipped set (where one is in the planner's table)."""
    from fabgen.tune.warm_start import closest, given_sets

    if args.init:
        return tuple(given_sets(args.init, table))
    if args.no_warm_start:
        return ()
    found = closest(manifest["name"], str(args.scenario), int(manifest["layout"]["dof"]), table,
                    spec_hash=manifest["spec_hash"])
    return () if found is None else (found,)


def _warm_start_summary(study: Any, initial: tuple[Any, ...], table: Any) -> list[dict[str, Any]]:
    """Per set of ``initial``, in order, the study's trial of its values (``{"set", "trial", "values"}``;
    ``trial`` ``None`` where the study has none, a study that existed before; the manual trial for a set equal
    to the manual one; ``values`` ``None`` until the trial completes)."""
    from fabgen.tune.search_space import tuned_values

    trials = sorted(study.get_trials(deepcopy=False), key=lambda t: t.number)
    out = []
    for start in initial:
        values = tuned_values(start.vector, table)
        ran = next((t for t in trials if t.user_attrs.get("warm_start") == start.label
                    or (t.user_attrs.get("source") == "manual" and t.params == values)), None)
        out.append({"set": start.label, "trial": None if ran is None else ran.number,
                    "values": None if ran is None or ran.values is None else list(ran.values)})
    return out


def _protocol_defaults(args: argparse.Namespace, fixed_scenario: bool) -> None:
    """Fill in ``--episodes``, ``--trials`` and ``--validation-episodes`` where they were not given, from
    ``--protocol`` (:data:`fabgen.tune.objective.TUNING_PROTOCOLS`)."""
    episodes, trials = TUNING_PROTOCOLS[args.protocol]
    if args.episodes is None:
        args.episodes = 1 if fixed_scenario or args.backend == "ros" else episodes
    if args.trials is None:
        args.trials = trials
    if args.validation_episodes is None:
        args.validation_episodes = 0 if args.protocol == "paper" else VALIDATION_EPISODES


def _why_not_validated(args: argparse.Namespace, objectives: tuple[str, ...], outcome: Any) -> str | None:
    """Why ``fabgen tune`` writes the trial of lowest tuning cost without validating it (None: it validates)."""
    from fabgen.tune.objective import is_fixed_scenario

    if objectives:
        return "a multi-objective study has a front, not one best trial"
    if args.validation_episodes == 0:
        return "--validation-episodes 0: the trial of lowest tuning cost (the paper's protocol)"
    if args.backend == "ros":
        return ("--backend ros: the episodes run in the robot's own world, which fresh scenario seeds do not "
                "change; validate on the robot with more trials of the best sets")
    if is_fixed_scenario(args.scenario):
        return (f"scenario file {args.scenario} is one fixed scenario: a trial's tuning cost is its exact cost "
                f"there, and the file allows no other episode to validate on")
    if outcome.interrupted:
        return "interrupted: rerun the command to finish the study, which then validates"
    from fabgen.tune.selection import ranked_trials

    if not ranked_trials(outcome.study, 1)[1]:
        return "the study has no completed trial besides the starting set"
    return None


def _ros_recipe(args: argparse.Namespace, planner_dir: Path, weights: Weights, objectives: tuple[str, ...]) -> Any:
    """The objective of ``--backend ros`` (:class:`fabgen.ros.tuning.RosRecipe`); options that only the simulation
    has are refused, naming why."""
    import importlib.util

    for flag, given in (("--episodes", args.episodes != 1), ("--observe", args.observe != "state"),
                        ("--controller", args.controller != "ideal"), ("--collision", args.collision != "urdf"),
                        ("--route", args.route == "on"),
                        ("--pruner", args.pruner is not None)):
        if given:
            raise ObjectiveError(f"{flag} is an option of the simulation; with --backend ros the robot's world, "
                                 "controller and geometry are the robot's own: leave it out")
    if args.jobs != 1:
        raise ObjectiveError(f"--jobs {args.jobs}: --backend ros runs one episode at a time on one robot; use "
                             "--jobs 1")
    if importlib.util.find_spec("rclpy") is None:
        raise ObjectiveError("--backend ros: the ROS 2 wheels are not installed: pip install 'fabgen[ros]'")
    from fabgen.ros.tuning import RosRecipe

    for flag, value in (("--robot-timeout", args.robot_timeout), ("--return-timeout", args.return_timeout)):
        if not 0 < value < float("inf"):
            raise ObjectiveError(f"{flag} must be a number of seconds > 0, got {value}")
    recipe = RosRecipe(str(planner_dir), args.scenario, args.seed, weights, args.duration, args.bridge,
                       return_timeout=args.return_timeout, state_timeout=args.robot_timeout, objectives=objectives)
    recipe.check()   # before any trial: the planner, a fixed base, the scenario
    return recipe


def _pick(args: argparse.Namespace, config: Any, recipe: Any, out: Path, planner: str, spec_hash: str) -> int:
    """``fabgen tune --pick`` / ``--pick-trial``: write the chosen front trial of the stored multi-objective
    study; no trial runs."""
    from fabgen.tune.pareto import front_table, multi_objectives, parse_pick, pick_trial, pick_weighted, values_of
    from fabgen.tune.pareto import weighted_score
    from fabgen.tune.storage import StudyError
    from fabgen.tune.study import load_existing_study
    from fabgen.tune.workflow import OutputError, write_pick

    try:
        study = load_existing_study(config, recipe)
        objectives = multi_objectives(study)
        if args.pick is not None:
            weights = parse_pick(args.pick, objectives)
            trial = pick_weighted(study, weights)
            how: dict[str, Any] = {"weights": weights, "score": weighted_score(values_of(trial, objectives), weights)}
        else:
            trial = pick_trial(study, args.pick_trial)
            how = {"trial": trial.number}
        summary = write_pick(study, trial, how, out, planner, spec_hash, plots=not args.no_plots)
    except (StudyError, OutputError) as e:
        return _error("tune", str(e))
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    what = (f"least weighted score {how['score']:.4g} with weights "
            + ",".join(f"{k}={w:.3g}" for k, w in how["weights"].items()) if "weights" in how else "by number")
    print(f"picked trial {trial.number} of the Pareto front of {study.study_name} ({what}):")
    print(front_table(summary, picked=trial.number))
    for k, v in summary["files"].items():
        print(f"{k:12s} {v}")
    return 0


@scene_warnings("evaluate")
def run_evaluate(args: argparse.Namespace) -> int:
    """``fabgen evaluate``: a tqdm bar per episode on stderr (not with --quiet or --json), notes on stderr."""
    from fabgen.codegen.manifest import load_manifest
    from fabgen.params_file import ParamsFileError
    from fabgen.runtime import PlannerLoadError
    from fabgen.tune.evaluate import evaluation_seeds, parse_param_sets
    from fabgen.tune.objective import check_planner_dir, planner_table
    from fabgen.tune.workflow import OutputError, evaluate_and_plot, evaluation_name, prepare_folder

    bar = None
    try:
        planner_dir = check_planner_dir(args.planner_dir)
        weights = Weights.parse(args.weights)
        manifest = load_manifest(planner_dir)
        seeds = evaluation_seeds(args.scenario, args.seeds, args.seed_offset)
        sets = parse_param_sets(args.params, manifest["name"], manifest["spec_hash"], args.allow_transfer,
                                planner_table(planner_dir))
        for note in sets.notes:
            print(f"fabgen evaluate: {note}", file=sys.stderr)
        route = _routed(args, planner_dir)
        out = Path(args.out) if args.out else planner_dir / "evaluate" / evaluation_name(
            args.scenario, args.params, sets, seeds, weights, args.duration, args.controller, args.collision, route)
        prepare_folder(out, "--out")
        if not (args.quiet or args.json):
            from tqdm.auto import tqdm

            bar = tqdm(total=len(sets.vectors) * (1 if seeds is None else len(seeds)), desc="evaluate",
                       unit="episode", dynamic_ncols=True)
        report = evaluate_and_plot(planner_dir, args.scenario, sets, seeds, weights, args.duration, out,
                                   on_episode=None if bar is None else bar.update, controller=args.controller,
                                   collision=args.collision, route=route)
    except (ObjectiveError, ParamsFileError, PlannerLoadError, OutputError) as e:
        return _error("evaluate", str(e))
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        from fabgen.tune.evaluate import results_table

        if seeds is None:
            print(f"{args.scenario}: a fixed scenario (a scenario file describes no randomization): 1 episode "
                  f"per set, {args.controller} controller, {args.collision} collision geometry")
        else:
            print(f"{args.scenario}: {len(seeds)} test episodes, seeds {seeds[0]}..{seeds[-1]}, {args.controller} "
                  f"controller, {args.collision} collision geometry")
        print(results_table(report["sets"]))
        for k, v in report["files"].items():
            print(f"{k:12s} {v}")
    return 0


def run_experiments(args: argparse.Namespace) -> int:
    """``fabgen experiments``: one line on stderr per study and evaluation (not with --quiet)."""
    from fabgen.tune.experiment_plan import ExperimentConfig
    from fabgen.tune.experiments import run_all

    def progress(line: str) -> None:
        print(f"fabgen experiments: {line}", file=sys.stderr, flush=True)

    try:
        config = ExperimentConfig(trials=args.trials, test_seeds=args.test_seeds, random_sets=args.random_sets,
                                  duration=args.duration, jobs=args.jobs, seed=args.seed, protocol=args.protocol,
                                  episodes=args.episodes, tuning_seeds=args.tuning_seeds,
                                  resume_anyway=args.resume_anyway)
        build_dir = Path(args.build_dir)
        path = run_all(config, Path(args.out) if args.out else build_dir, build_dir,
                       progress=None if args.quiet else progress)
    except (ObjectiveError, RuntimeError) as e:
        return _error("experiments", str(e))
    print(f"wrote {path}")
    return 0
