"""``fabgen sim``: one MuJoCo episode of a compiled planner; metrics, trajectory (npz), plot (PNG), GIF.

``fabgen/cli.py`` calls :func:`add_parser`; the subcommand's ``func`` (:func:`run`) takes the
parsed Namespace and returns the exit code: 0 when the episode ran (its outcome is in the metrics),
2 for a usage or input error (planner folder, scenario, duration, tolerance, parameter file, a robot whose
scene cannot be built, an output folder that cannot be created or written, rendering unavailable). A collision
mesh the scene replaced by the spec's spheres is one warning line (:func:`scene_warnings`).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from .control import COLLISION_MODELS, CONTROLLERS
from .observation import OBSERVE_MODES
from . import ways
from .ways import ROUTE_MODES, ROUTED_SCENARIOS
from ..scenarios.names import BUILTIN_NAMES, MOBILE_SCENARIOS

#: the camera placements of --camera (fabgen.sim.camera.CAMERA_MODES) and of --render-view
#: (fabgen.sim.render.VIEWS), kept here so that the parser imports no MuJoCo (tests/test_sim_cli.py checks them)
CAMERA_MODES = ("fixed", "wrist")
VIEWS = ("follow", "fixed", "wrist")

EXIT_USAGE = 2
#: contact pairs listed by the table output (the JSON has all)
CONTACT_LINES = 10


@contextmanager
def scene_warnings(command: str) -> Iterator[None]:
    """Show each distinct :class:`~fabgen.sim.scene.SceneWarning` raised inside once, as the line ``fabgen
    COMMAND: warning: ...`` on stderr (a scene is built once per scenario seed, and again in each tuning worker,
    forked ones included); other warnings as Python shows them. A context manager, or a decorator of a
    subcommand's function."""
    from .scene import SceneWarning

    seen: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        if not issubclass(category, SceneWarning):
            python_show(message, category, filename, lineno, file, line)
        elif str(message) not in seen:
            seen.add(str(message))
            print(f"fabgen {command}: warning: {message}", file=sys.stderr, flush=True)

    with warnings.catch_warnings():
        python_show = warnings.showwarning
        warnings.simplefilter("always", SceneWarning)
        warnings.showwarning = show
        yield


def add_route_argument(p: argparse.ArgumentParser, files: bool = True) -> None:
    """``--route`` (``fabgen sim``; ``fabgen tune`` and ``evaluate`` with ``files`` false: fabgen.sim.ways)."""
    p.add_argument("--route", default="auto", choices=ROUTE_MODES,
                   help="a way around what the planner knows: a robot on a mobile base follows a route on the floor "
                        "(fabgen.sim.route), an arm that stalls asks a sampling planner for a joint path and "
                        "follows it (fabgen.sim.arm_route); its episodes run in Python: on, off, or auto: on for "
                        f"{', '.join(ROUTED_SCENARIOS)}" + (" and scenario files" if files else "")
                        + " (an arm's not with --observe camera), off for the paper's scenarios [auto]")


def add_collision_argument(p: argparse.ArgumentParser) -> None:
    """``--collision urdf|spheres`` (:attr:`fabgen.sim.control.ControlConfig.collision`), shared by sim, tune and
    evaluate."""
    p.add_argument("--collision", default="urdf", choices=COLLISION_MODELS,
                   help="the robot's collision geometry in MuJoCo: the URDF's <collision> elements (the spec's "
                        "spheres where a mesh is missing or unreadable, with a warning), or the spec's collision "
                        "spheres on every link, the planner's own model of the robot [urdf]")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """The ``sim`` subcommand."""
    p = subparsers.add_parser(
        "sim", help="run one MuJoCo episode of a compiled planner and report the paper's metrics",
        description="Simulates the planner's robot in MuJoCo in a scenario (for an arm: the paper's reaching-in-ring "
                    "or reaching-on-table, the dynamic world's crossing spheres, shelf or moving-goal tracking; for "
                    "a mobile manipulator such as boxer_panda: mobile_reach, driving to a shelf 3-3.9 m away past "
                    "obstacles, or mobile_picking, the same with the goal moving along the shelf; randomized by "
                    "--seed, or a scenario YAML file), prints the metrics and writes the trajectory (npz) and a plot "
                    "(PNG) to --out.")
    p.add_argument("planner_dir", help="planner folder written by `fabgen build`")
    p.add_argument("--scenario", default=None,
                   help=f"{', '.join(BUILTIN_NAMES)} or a scenario YAML file [ring; {MOBILE_SCENARIOS[0]} for a "
                        "robot on a mobile base]")
    p.add_argument("--seed", type=int, default=0, help="seed of a generated scenario [0]")
    p.add_argument("--params", default=None, metavar="FILE",
                   help="YAML/JSON file of parameters by name (fabgen tune's best.yaml) [the manual values]")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="episode length, > 0 and at most 3600 s [the scenario's, 30 s]")
    p.add_argument("--tolerance", type=float, default=None, metavar="M",
                   help="goal tolerance of success, > 0 [0.05 m]")
    add_route_argument(p)
    p.add_argument("--observe", default="state", choices=OBSERVE_MODES,
                   help="what the planner sees of moving obstacles and a moving goal: their true state (position, "
                        "velocity, acceleration), or positions only, velocity and acceleration then being "
                        "finite-difference estimates, as from a camera; static: positions at rest; camera: a depth "
                        "camera's point cloud, from which a planner built with distance_field: true builds its "
                        "field (needs an offscreen GL backend) [state]")
    p.add_argument("--camera", default=None, choices=CAMERA_MODES,
                   help="with --observe camera: a fixed camera above and behind the arm's base, or one on the "
                        "goal link [fixed]")
    p.add_argument("--camera-rate", type=float, default=None, metavar="HZ", help="captures per second [15]")
    p.add_argument("--camera-latency", type=int, default=None, metavar="N",
                   help="camera periods before a capture reaches the planner [1]")
    p.add_argument("--depth-noise", type=float, default=None, metavar="M",
                   help="standard deviation of the depth at 1 m, growing with the distance squared [0.002]")
    p.add_argument("--field-resolution", type=float, default=None, metavar="M",
                   help="spacing of the distance field the camera's cloud is turned into [0.02]")
    p.add_argument("--controller", default="ideal", choices=CONTROLLERS,
                   help="low-level controller: ideal (a stiff velocity servo) or hardware (a proxy of a real arm's "
                        "interface: torque limits, a PI controller's gains, one period of latency, measurement noise, "
                        "friction; docs/tuning.md) [ideal]")
    add_collision_argument(p)
    p.add_argument("--out", default=None, help="output folder [PLANNER_DIR/sim]")
    p.add_argument("--render", action="store_true",
                   help="also write an animated GIF (needs an offscreen GL backend: MUJOCO_GL=egl or osmesa)")
    p.add_argument("--no-spheres", action="store_true",
                   help="do not draw the spec's collision spheres (the planner's model of the robot) in the plot and "
                        "the GIF [drawn: at the start and the end in the plot, in every frame of the GIF]")
    p.add_argument("--render-every", type=int, default=5, metavar="K", help="one GIF frame every K control steps [5]")
    p.add_argument("--render-view", default="follow", choices=VIEWS,
                   help="the GIF's camera: follow (the whole robot in every frame), fixed (the arm's workspace) or "
                        "wrist (from the goal link along its tool axis) [follow]")
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.set_defaults(func=run)
    return p


def _print_table(info: dict[str, Any]) -> None:
    m = info["metrics"]
    print(f"planner {info['planner']}, scenario {info['scenario']} (seed {info['seed']}), "
          f"{m['steps']} steps of {info['dt']} s, {info['controller']} controller, {info['collision']} collision "
          "geometry")
    if info["draws"] is not None:
        print(f"  {info['setup']} setup; the world was drawn {info['draws']} time(s) until a collision-free goal "
              "pose existed for the planner's spheres")
    if info["route"] is not None and "handed_over" in info["route"]:
        r = info["route"]
        print(f"  the base followed a route (planned {r['plans']} time(s)), "
              + ("then the goal itself" if r["handed_over"] else "to the end of the episode"))
    elif info["route"] is not None:
        r = info["route"]
        print("  the arm did not stall" if not r["plans"] else
              f"  the arm stalled and asked the sampling planner for a way {r['plans']} time(s); it found "
              f"{r['found']}" + (f" (its process failed: {r['error']})" if r["error"] else ""))
    rows = [("cost", m["cost"]), ("c_dist", m["c_dist"]), ("c_path", m["c_path"]), ("c_clear", m["c_clear"]),
            ("success", m["success"]), ("failure", m["failure"]), ("final distance [m]", m["final_distance"]),
            ("time to goal [s]", m["time_to_goal"]), ("min clearance [m]", m["min_clearance"]),
            ("final axis error [rad]", m["final_axis_error"]), ("contact steps", m["contact_steps"]),
            ("max penetration [m]", m["max_penetration"]),
            ("planner step mean / max [us]", f"{1e6 * m['planner_time_mean']:.1f} / {1e6 * m['planner_time_max']:.1f}"),
            ("episode wall time [s]", info["wall_time"])]
    if m["tracking_lag"] is not None:   # a moving goal
        rows.insert(8, ("tracking lag [m]", m["tracking_lag"]))
    if m["max_slip"] is not None:   # a differential drive
        rows.insert(-1, ("base lateral slip max [m/s]", m["max_slip"]))
    for name, value in rows:
        if isinstance(value, float):
            value = f"{value:.4g}"
        print(f"  {name:30s} {value}")
    pairs = m["contact_pairs"]
    if pairs:
        print("  contacts (robot link / what it touched: physics steps)")
        for pair in pairs[:CONTACT_LINES]:
            print(f"    {pair['link'] + ' / ' + pair['other']:40s} {pair['steps']}")
        if len(pairs) > CONTACT_LINES:
            print(f"    and {len(pairs) - CONTACT_LINES} more pairs")
    for kind, path in info["files"].items():
        print(f"  {kind:30s} {path}")


def camera_config(args: argparse.Namespace):
    """The :class:`~fabgen.sim.camera.CameraConfig` of ``--observe camera`` and the camera options, or None
    without it (a ScenarioError for a camera option without it; a CameraError, a ValueError, names a bad one)."""
    options = {"mode": args.camera, "rate": args.camera_rate, "latency": args.camera_latency,
               "depth_noise": args.depth_noise}
    given = {k: v for k, v in options.items() if v is not None}
    if args.observe != "camera":
        if given or args.field_resolution is not None:
            from ..scenarios.scenario import ScenarioError

            raise ScenarioError("--camera, --camera-rate, --camera-latency, --depth-noise and --field-resolution "
                                "are options of --observe camera")
        return None
    from .camera import CameraConfig

    return CameraConfig(**given)


def camera_policy(planner_dir: Path, args: argparse.Namespace):
    """The :class:`~fabgen.sim.perception.FieldPolicy` of ``--observe camera``: the planner against the field of
    the camera's cloud (ValueError for a planner without a distance field)."""
    from .perception import DEFAULT_RESOLUTION, CloudField, FieldPolicy

    resolution = DEFAULT_RESOLUTION if args.field_resolution is None else args.field_resolution
    return FieldPolicy(planner_dir, CloudField(resolution=resolution))


@scene_warnings("sim")
def run(args: argparse.Namespace) -> int:
    """Run the episode and write its outputs."""
    from ..runtime import PlannerLoadError
    from ..spec import load_robot_for
    from .control import ControlConfig
    from .episode import simulator_for
    from .metrics import DEFAULT_TOLERANCE
    from ..params_file import ParamsFileError, load_params_file
    from .plot import plot_episode
    from .policy import PlannerPolicy
    from .render import RenderUnavailable, render_episode
    from ..scenarios.scenario import ScenarioError, make_scenario
    from ..scenarios.setups import robot_setup
    from ..validation import output_folder

    try:
        planner_dir = Path(args.planner_dir)
        if not (planner_dir / "manifest.json").is_file() or not (planner_dir / "spec.yaml").is_file():
            raise PlannerLoadError(f"{planner_dir} is not a planner folder (no manifest.json / spec.yaml); pass "
                                   "the folder that `fabgen build` wrote")
        camera = camera_config(args)
        policy = PlannerPolicy(planner_dir) if camera is None else camera_policy(planner_dir, args)
        params = load_params_file(args.params) if args.params else None
        robot = load_robot_for(policy.spec)
        default = "ring" if robot.base is None else MOBILE_SCENARIOS[0]
        scenario = make_scenario(args.scenario or default, robot, args.seed, args.duration, spec=policy.spec,
                                 strict=False)
        routed = ways.routed(args.route, scenario.name, scenario.seed is None, robot.base is not None, args.observe)
        if routed:
            policy = ways.way_around(policy, seed=args.seed)
        if scenario.unreachable:   # a file's scenario: run it anyway, the episode shows what happens
            print(f"fabgen sim: warning: {args.scenario}: infeasible for the planner's collision spheres: "
                  f"{scenario.unreachable}", file=sys.stderr)
        if args.render_every < 1:
            raise ScenarioError("--render-every must be >= 1")
        out = output_folder(args.out or planner_dir / "sim")
        out.mkdir(parents=True, exist_ok=True)
        sim = simulator_for(policy.spec, scenario, ControlConfig(controller=args.controller,
                                                                 collision=args.collision))
        result = sim.run(policy, params, tolerance=DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance,
                         observe=args.observe, camera=camera)
        name = re.sub(r"[^A-Za-z0-9_.-]+", "_", scenario.name)   # a file's name: any text, made a file name
        stem = f"{policy.planner.name}_{name}" + ("" if scenario.seed is None else f"_s{scenario.seed}")
        files = {"trajectory": out / f"{stem}.npz", "plot": out / f"{stem}.png"}
        result.save_npz(files["trajectory"])
        spheres = (None if args.no_spheres else
                   robot.sphere_states(policy.spec.collision_spheres, result.q[[0, -1]]))
        plot_episode(result, files["plot"], spheres=spheres)
        render_error = None
        if args.render:
            try:
                files["render"] = render_episode(sim.scene, result, out / f"{stem}.gif", every=args.render_every,
                                                 spheres=not args.no_spheres, view=args.render_view)
            except RenderUnavailable as e:   # the episode's results are still reported below
                render_error = str(e)
    except RenderUnavailable as e:   # --observe camera without a GL backend: one line
        print(f"fabgen sim: error: --observe camera: {str(e).splitlines()[0]}", file=sys.stderr)
        return EXIT_USAGE
    except (PlannerLoadError, ScenarioError, ParamsFileError, ValueError) as e:
        print(f"fabgen sim: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:   # an output file that cannot be written (read-only folder, full disk)
        print(f"fabgen sim: error: {e.filename or 'an output file'}: {e.strerror or e}; pass a writable folder as "
              "--out", file=sys.stderr)
        return EXIT_USAGE
    info = {"planner": policy.planner.name, "planner_dir": str(planner_dir), "scenario": scenario.name,
            "seed": scenario.seed, "setup": robot_setup(robot, spec=policy.spec).source, "draws": scenario.draws,
            "route": None if not routed else ({"plans": policy.plans, "handed_over": policy.handed_over}
                                              if robot.base is not None else
                                              {"plans": policy.plans, "found": policy.found,
                                               "error": policy.error}),
            "unreachable": scenario.unreachable, "dt": result.dt, "params": args.params, "observe": args.observe,
            "controller": args.controller, "collision": args.collision,
            "metrics": result.metrics.to_dict(),
            "wall_time": result.wall_time, "files": {k: str(v) for k, v in files.items()}}
    if render_error:
        info["render_error"] = render_error
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        _print_table(info)
    if render_error:
        print(f"fabgen sim: error: --render: {render_error}", file=sys.stderr)
        return EXIT_USAGE
    return 0
