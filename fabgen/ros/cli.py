"""``fabgen ros PLANNER_DIR`` (the bridge node) and ``fabgen ros-sim PLANNER_DIR`` (a simulated robot on the same
topics). Both need the ROS 2 wheels (``pip install 'fabgen[ros]'``); without them the command says so in one line.
ROS arguments follow ``--ros-args`` as for any ROS 2 node (``--ros-args -p command:=trajectory``).

Exit codes: 0 after Ctrl-C or SIGTERM (the bridge) or a finished episode (ros-sim), 2 for a usage or input error
(planner folder, a bridge parameter, a scenario, the ROS wheels missing).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

EXIT_USAGE = 2
ROS_HINT = "the ROS 2 wheels are not installed: pip install 'fabgen[ros]'"


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """The command line before ``--ros-args`` and the ROS arguments (``--ros-args`` and what follows it)."""
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i + 1], argv[i:]
    return argv, []


def _rclpy_args(args: argparse.Namespace) -> list[str] | None:
    return ["fabgen", *args.ros_args] if getattr(args, "ros_args", None) else None


def _planner_dir(value: str) -> str:
    d = Path(value)
    if not (d / "manifest.json").is_file() or not (d / "spec.yaml").is_file():
        raise ValueError(f"{d} is not a planner folder (no manifest.json / spec.yaml); pass the folder that "
                         "`fabgen build` wrote")
    return str(d)


def _import_ros() -> None:
    if importlib.util.find_spec("rclpy") is None:
        raise ValueError(ROS_HINT)


def _ros(args: argparse.Namespace) -> int:
    from ..runtime import PlannerLoadError

    try:
        planner_dir = _planner_dir(args.planner_dir)
        _import_ros()
        from .node import spin
        return spin(planner_dir, _rclpy_args(args), args.name)
    except SystemExit as e:
        if isinstance(e.code, str):
            print(e.code if e.code.startswith("fabgen ros") else f"fabgen ros: error: {e.code}", file=sys.stderr)
            return EXIT_USAGE
        raise
    except (ValueError, PlannerLoadError) as e:
        print(f"fabgen ros: error: {e}", file=sys.stderr)
        return EXIT_USAGE


def _ros_sim(args: argparse.Namespace) -> int:
    try:
        planner_dir = _planner_dir(args.planner_dir)
        _import_ros()
        from ..scenarios.scenario import ScenarioError
        from .sim import run
        try:
            out = run(planner_dir, args.scenario, args.seed, timing=args.timing, command=args.command,
                      controller=args.controller, duration=args.duration, command_timeout=args.command_timeout,
                      wait_for_bridge=args.wait, args=_rclpy_args(args), serve=args.serve)
        except ScenarioError as e:
            raise ValueError(str(e)) from None
    except SystemExit as e:
        if isinstance(e.code, str):
            print(f"fabgen ros-sim: error: {e.code}", file=sys.stderr)
            return EXIT_USAGE
        raise
    except ValueError as e:
        print(f"fabgen ros-sim: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    if not out:   # served, and interrupted before an episode finished
        return 0
    line = json.dumps(out)
    print(line, flush=True)
    if args.out:
        Path(args.out).write_text(line + "\n")
    return 0


def add_parsers(sub: Any) -> None:
    from ..sim.control import CONTROLLERS
    from .parameters import COMMAND_MODES, SIM_TIMINGS

    r = sub.add_parser("ros", help="run the planner as a ROS 2 node on a robot's topics (fabgen[ros])",
                       description="The compiled planner on ROS 2 topics: joint states (and odometry) in, goals and "
                                   "obstacle markers in, joint velocity commands (and a base twist) out. Topics, "
                                   "modes and the tuning parameters (fabric.<name>) are ROS parameters: "
                                   "--ros-args -p name:=value. README, section ROS 2, lists them.")
    r.add_argument("planner_dir", help="folder written by `fabgen build`")
    r.add_argument("--name", default="fabgen_bridge", help="the node's name [fabgen_bridge]")
    r.add_argument("--ros-args", dest="ros_marker", action="store_true",
                   help="the rest of the line: ROS 2 arguments (-p name:=value, -r from:=to, ...)")
    r.set_defaults(func=_ros)
    s = sub.add_parser("ros-sim", help="a simulated robot in MuJoCo on the topics a driver offers (fabgen[ros])",
                       description="Runs one MuJoCo episode of a scenario whose robot is commanded over ROS 2: it "
                                   "publishes /clock, /joint_states (and /odom), the goal and the obstacles as "
                                   "markers, applies the velocity commands it receives, and prints the episode's "
                                   "metrics as one JSON line.")
    s.add_argument("planner_dir", help="folder written by `fabgen build` (its spec and joints)")
    s.add_argument("--scenario", default=None, help="a built-in scenario or a scenario file [ring; mobile_reach "
                                                    "for a mobile base]")
    s.add_argument("--seed", type=int, default=0, help="the scenario's seed [0]")
    s.add_argument("--duration", type=float, default=None, help="episode length [s] [the scenario's]")
    s.add_argument("--timing", choices=SIM_TIMINGS, default="lockstep",
                   help="lockstep: each period waits for its command; realtime: periods of dt wall time [lockstep]")
    s.add_argument("--command", choices=COMMAND_MODES, default="velocity", help="the command it takes [velocity]")
    s.add_argument("--controller", choices=CONTROLLERS, default="ideal", help="the joints' controller [ideal]")
    s.add_argument("--command-timeout", type=float, default=5.0,
                   help="lockstep: wall seconds a period waits for its command before the episode fails [5]")
    s.add_argument("--wait", type=float, default=30.0, help="seconds to wait for the bridge to appear [30]")
    s.add_argument("--serve", action="store_true",
                   help="a robot that is always there (for fabgen tune --backend ros): no goal of its own, held "
                        "still without commands, episodes one after another until Ctrl-C")
    s.add_argument("--out", default=None, help="also write the metrics JSON to this file")
    s.add_argument("--ros-args", dest="ros_marker", action="store_true",
                   help="the rest of the line: ROS 2 arguments (-p name:=value, -r from:=to, ...)")
    s.set_defaults(func=_ros_sim)
