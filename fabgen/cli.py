"""Command line: ``fabgen robots | check | build | spheres | sim | tune | evaluate | experiments | ros | ros-sim``.

Exit codes: 0 on success, 2 for a usage or input error (an invalid spec, robot, formula, a failed build, an
output path that cannot be written), 130 after Ctrl-C. Errors are one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import atexit
import ctypes
import json
import os
import sys
import threading

from .codegen.compile import DEFAULT_OPT, NATIVE_FLAGS, BuildError
from .fabric.errors import FormulaError
from .robot import RobotError
from .spec import MAX_BOXES, MAX_OBSTACLES, MAX_PLANES, SPECS_DIR, SpecError
from .spheres.options import SpheresError


def _robots(args: argparse.Namespace) -> int:
    """fabgen's own robot models and every example-robot-data URDF by group (:func:`fabgen.robot.describe_robot`
    states the rules), with the shipped specs that use it: an arm with its chain's joint count (the gripper's
    apart) and its tool frames, any other robot with its movable joints and leaf links."""
    import yaml

    from .robot import ROBOT_GROUPS, available_robots, describe_robot, shipped_robots
    from .spec import SPECS_DIR

    specs: dict[str, list[str]] = {}
    for f in sorted(SPECS_DIR.glob("*.yaml")):   # the package's own files
        specs.setdefault(str(yaml.safe_load(f.read_text())["robot"]), []).append(f.stem)
    rows = []
    own = shipped_robots()
    for source, robots in (("fabgen", own), ("example-robot-data", available_robots())):
        for name, path in robots.items():
            if source != "fabgen" and name in own:   # a fabgen model of that name is the one a spec gets
                continue
            d = describe_robot(path)
            rows.append({"name": name, "group": d.group, "actuated_joints": d.actuated_joints,
                         "arm_joints": list(d.arm_joints), "gripper_joints": list(d.gripper_joints),
                         "tool_frames": list(d.tool_frames), "joint_count": d.joint_count,
                         "end_effectors": list(d.end_effectors), "specs": specs.get(name, []), "path": str(path),
                         "source": source, **({"note": d.note} if d.note else {})})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    titles = {"arm": "fixed-base arms: joints of the chain to the tool (+ the gripper's), tool frames best first",
              "multi_arm": "humanoid upper bodies and multi-arm robots (fixed base, branching chains)",
              "mobile": "mobile bases", "legged": "legged robots (humanoids with legs included)",
              "aerial": "aerial robots and flying arms", "hand": "hands",
              "other": "other: not an arm, or not usable as a planner's robot"}
    print("name, movable joints, shipped spec, end-effector candidates (an arm's tool frames; otherwise leaf links "
          "behind a movable joint)")
    for group in ROBOT_GROUPS:
        members = [r for r in rows if r["group"] == group]
        print(f"\n{titles[group]} ({len(members)}):")
        for r in members:
            spec = f"spec: {','.join(r['specs'])}" if r["specs"] else ""
            ends = r["tool_frames"] or r["end_effectors"]
            what = ", ".join(ends[:6]) + (f", ... ({len(ends) - 6} more)" if len(ends) > 6 else "")
            what = "; ".join(x for x in (what, r.get("note", "")) if x)
            mark = " (fabgen's model)" if r["source"] == "fabgen" else ""
            print(f"  {r['name'] + mark:28s} {r['joint_count']:>14s}  {spec:12s} {what}"
                  + (f"\n      {r['path']}" if args.paths else ""))
    return 0


def _check(args: argparse.Namespace) -> int:
    from .fabric import build_tree
    from .spec import load_spec

    tree = build_tree(load_spec(args.spec))
    info = {"name": tree.spec.name, "robot": tree.robot.name, "joints": tree.robot.joint_names,
            "collision_spheres": len(tree.spec.collision_spheres), "max_obstacles": tree.layout.max_obstacles,
            "max_planes": tree.layout.max_planes, "max_boxes": tree.layout.max_boxes,
            "goal_size": tree.layout.goal_size, "sx_instructions": tree.n_instructions,
            "build_s": round(tree.timings["total"], 3)}
    print(json.dumps(info, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in info.items()))
    return 0


def _build(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .codegen.build import build_planner
    from .codegen.compile import LONG_COMPILE_S
    from .spec import load_spec
    from .validation import output_folder

    spec = load_spec(args.spec)
    # the folder is checked before the (long) build; generated/<name>/ is build_planner's default too
    out = output_folder(args.out or Path.cwd() / "generated" / (args.name or spec.name), error=BuildError)
    opt = f"{args.opt} {' '.join(NATIVE_FLAGS)}" if args.native else args.opt

    def say_long(c_bytes: int, seconds: float) -> None:
        if seconds >= LONG_COMPILE_S:
            minutes = f"{seconds / 60:.0f} min" if seconds >= 90 else f"{seconds:.0f} s"
            print(f"fabgen build: compiling {c_bytes / 1e6:.1f} MB of C with {opt}: about {minutes} (machines differ "
                  "by 2x or more); fewer spheres or pairs make less C (fabgen spheres --per-link, docs/spheres.md), "
                  "--opt=-O1 compiles in about half the time", file=sys.stderr, flush=True)

    res = build_planner(spec, out_dir=out, name=args.name, opt=opt, cc=args.cc,
                        max_obstacles=args.max_obstacles, max_planes=args.max_planes, max_boxes=args.max_boxes,
                        force=args.force, on_compile=say_long)
    if args.json:
        print(json.dumps({"dir": str(res.dir), "name": res.name, "cached": res.cached, "timings": res.timings,
                          "library": str(res.library), "c_bytes": res.c_bytes,
                          "n_instructions": res.n_instructions, "spec_hash": res.spec_hash}, indent=2))
    else:
        print(res.summary())
    return 0


def _spheres(args: argparse.Namespace) -> int:
    """Fit collision spheres, propose pairs and the goal, write the spec, and check that it loads."""
    from pathlib import Path

    from .spec import load_spec
    from .spheres import PAIR_SAMPLES, fit_robot, spec_yaml, table

    out = Path(args.out)
    if out.suffix not in (".yaml", ".yml"):
        raise SpheresError(f"--out: {args.out!r} is not a .yaml file; name the spec file to write, e.g. --out "
                           f"{Path(args.out).stem or 'robot'}.yaml")
    if out.exists() and not args.force:
        raise SpheresError(f"--out: {out} exists; give another path, or --force to replace it")
    if not out.parent.is_dir():
        raise SpheresError(f"--out: the folder {out.parent} does not exist; create it or write elsewhere")
    result = fit_robot(args.robot, tolerance=args.tolerance, per_link=args.per_link, links=args.links,
                       goal=args.goal, seed=args.seed)
    for warning in result.warnings:
        print(f"fabgen spheres: warning: {warning}", file=sys.stderr)
    out.write_text(spec_yaml(result, out, PAIR_SAMPLES))
    spec = load_spec(out)   # the written spec is one load_spec accepts
    print("\n".join(table(result)))
    print(f"wrote {out}: {len(spec.collision_spheres)} spheres, {len(spec.self_collision_pairs)} self-collision pairs, "
          f"goal {spec.goal.link}; next: fabgen check {out}")
    return 0


def _shipped_specs() -> str:
    """The names of the shipped specs (``fabgen/specs/*.yaml``), for help texts."""
    return ", ".join(sorted(f.stem for f in SPECS_DIR.glob("*.yaml")))


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fabgen", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("robots", help="list the robots that specs can name",
                       description="Lists the robot names a spec's `robot:` field accepts (fabgen's own models and "
                                   "every example-robot-data URDF), grouped: fixed-base arms (the joints of the "
                                   "chain to the tool, a gripper's counted apart, and the tool frames, best first), "
                                   "humanoid upper bodies and multi-arm robots, mobile bases, legged, aerial, hands, "
                                   "other (with the reason), and the shipped specs of each; a spec may also give a "
                                   "URDF path instead.")
    r.add_argument("--paths", action="store_true", help="also print each URDF path")
    r.add_argument("--json", action="store_true", help="print a JSON list (name, group, actuated_joints, arm_joints, "
                   "gripper_joints, tool_frames, joint_count, end_effectors, specs, path, source, note)")
    r.set_defaults(func=_robots)
    c = sub.add_parser("check", help="validate a spec and build its symbolic tree (no C)",
                       description="Validates a planner spec (every error names its field and the fix), builds "
                                   "its symbolic tree of fabrics without generating or compiling C, and prints "
                                   "its size: joints, collision spheres, obstacle slots, SX instructions and "
                                   "the time it took.")
    c.add_argument("spec", help=f"spec YAML path or shipped spec name ({_shipped_specs()})")
    c.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    c.set_defaults(func=_check)
    b = sub.add_parser("build", help="generate and compile the C planner library of a spec",
                       description="Builds the symbolic tree of a spec, generates its C library, header, "
                                   "manifest.json and CMake files and compiles the shared library into --out; "
                                   "an identical build already there is reused (the cache key is the spec hash).")
    b.add_argument("spec", help=f"spec YAML path or shipped spec name ({_shipped_specs()})")
    b.add_argument("--out", help="output folder [generated/<name>/]")
    b.add_argument("--name", help="planner name, the C prefix [the spec's name]")
    b.add_argument("--opt", default=DEFAULT_OPT, help=f"C compiler optimization flags [{DEFAULT_OPT}]")
    b.add_argument("--native", action="store_true",
                   help="also compile for this machine's CPU (-march=native); the library then runs only on CPUs "
                        "with the same instruction set extensions")
    b.add_argument("--cc", help="C compiler [$CC, else cc, else gcc]")
    b.add_argument("--max-obstacles", type=int,
                   help=f"override the spec's number of sphere obstacle slots, 0 .. {MAX_OBSTACLES}")
    b.add_argument("--max-planes", type=int, help=f"override the spec's number of plane slots, 0 .. {MAX_PLANES}")
    b.add_argument("--max-boxes", type=int, help=f"override the spec's number of box slots, 0 .. {MAX_BOXES}")
    b.add_argument("--force", action="store_true", help="rebuild even if an identical build exists")
    b.add_argument("--json", action="store_true", help="print the build result as JSON on stdout")
    b.set_defaults(func=_build)
    _add_spheres_parser(sub)
    _add_stage_parsers(sub)
    return p


def _add_spheres_parser(sub) -> None:
    """``fabgen spheres``: collision spheres and a spec for a robot."""
    from .robot import shipped_robots
    from .spheres.options import DEFAULT_TOLERANCE, MAX_PER_LINK, TOLERANCE_MAX, TOLERANCE_MIN

    s = sub.add_parser("spheres", help="fit collision spheres to a robot's links and write a spec",
                       description="Fits spheres to the collision geometry of each link of a robot (every sampled "
                                   "surface point inside a sphere, no sphere more than the tolerance beyond the "
                                   "geometry; the fewest spheres a greedy set cover finds), proposes self-collision "
                                   "pairs (links that are not adjacent and whose spheres overlap in sampled "
                                   "configurations but not in the neutral pose) and the goal link, writes a complete, "
                                   "commented spec and checks that it loads. docs/spheres.md explains the fit.")
    s.add_argument("robot", help=f"robot name ({', '.join(shipped_robots())}, or an example-robot-data name: "
                   "`fabgen robots`) or URDF path")
    how = s.add_mutually_exclusive_group()
    how.add_argument("--tolerance", type=float, metavar="M",
                     help=f"how far a sphere may reach beyond the geometry [m], {TOLERANCE_MIN:g} .. {TOLERANCE_MAX:g} "
                          f"[{DEFAULT_TOLERANCE:g}]; smaller: more spheres")
    how.add_argument("--per-link", type=int, metavar="N",
                     help=f"at most N spheres per link (1 .. {MAX_PER_LINK}), with the smallest tolerance found")
    s.add_argument("--links", nargs="+", metavar="LINK",
                   help="fit only these links [every link with collision geometry]")
    s.add_argument("--goal", metavar="LINK", help="the goal link [a link named like a tool frame at the end of the "
                   "longest chain]; the joints up to it are actuated, the others locked")
    s.add_argument("--seed", type=int, default=0, help="seed of the random samples [0]")
    s.add_argument("--out", required=True, help="the spec file to write (.yaml)")
    s.add_argument("--force", action="store_true", help="replace --out if it exists")
    s.set_defaults(func=_spheres)


def _add_stage_parsers(sub) -> None:
    """Subcommands of the simulation and tuning stages."""
    from .ros.cli import add_parsers as add_ros_parsers
    from .sim.cli import add_parser as add_sim_parser
    from .tune.cli import add_evaluate_parser, add_experiments_parser, add_tune_parser

    add_sim_parser(sub)
    add_tune_parser(sub)
    add_evaluate_parser(sub)
    add_experiments_parser(sub)
    add_ros_parsers(sub)


def main(argv: list[str] | None = None) -> int:
    from .ros.cli import split_ros_args

    argv, ros_args = split_ros_args(sys.argv[1:] if argv is None else list(argv))
    args = _parser().parse_args(argv)
    args.ros_args = ros_args
    try:
        return int(args.func(args) or 0)
    except (SpecError, RobotError, FormulaError, BuildError, SpheresError) as e:
        print(f"fabgen {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:   # an output path that cannot be written: a read-only folder, a file in the way
        hint = "; pass a writable folder as --out" if args.command == "build" and e.filename else ""
        print(f"fabgen {args.command}: error: {e.filename or 'a file'}: {e.strerror or e}{hint}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fabgen {args.command}: interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """The ``fabgen`` command: :func:`main`, then the exit without the interpreter's teardown.

    A finished command has closed its files and joined its processes; what Python's finalization would still do
    is free every module and object, which for MuJoCo's bindings alone takes about 0.16 s (SciPy's 0.3 s), and the
    user waits for it. So the command waits for its non-daemon threads (``threading._shutdown``, with its
    ``_register_atexit`` hooks) and runs the ``atexit`` handlers (logging's shutdown, multiprocessing's, the
    journal's sync) as a normal exit does, flushes Python's and C's standard streams and leaves with
    ``os._exit``. Objects whose cleanup only the final garbage collection would run must be closed by the
    command itself (``fabgen tune --backend ros`` closes its ROS context). :func:`main` itself returns normally (tests and embedders call it in process), and so does
    ``python -m fabgen.cli`` (a profiler or coverage run around it still writes its results at exit)."""
    code = main()
    threading._shutdown()   # what a normal exit runs first: joins the non-daemon threads
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # a closed pipe (``fabgen ... | head``): nothing more can be written
            pass
    try:   # C's stdio buffers too (MuJoCo's warnings print there)
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
    os._exit(code)


if __name__ == "__main__":
    sys.exit(main())
