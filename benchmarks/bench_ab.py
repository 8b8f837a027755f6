"""A/B benchmark of the C step: the working tree against a baseline git revision, side by side in one run.

Builds the Panda planner (``--slots`` sphere obstacle slots, all in use, no plane or box slots, static states as
in ``bench_planner.py``; with ``--world`` also the shipped plane and box slots, 1 and 4, in use, with moving
spheres and a moving goal: ``bench_planner.py``'s ``world`` row) once from
a checkout of ``--baseline`` (a temporary ``git worktree``, removed afterwards) and once from the working tree,
each in its own Python process (the checkout's ``fabgen`` comes first on ``sys.path``), then times both C
libraries with the same C timing program, interleaved (A B A B ...), and reports the medians and their ratio.
Machines differ by 2x in absolute speed; the ratio is the figure to read.

    python benchmarks/bench_ab.py [--baseline HEAD] [--slots 10] [--world] [--rounds 200] [--repeats 5] [--out FILE]

Prints a table with the target (the working tree's step at most :data:`TARGET` times the baseline's) and writes
benchmarks/results/bench_ab.json (``bench_ab_world.json`` with ``--world``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "bench_ab.json"
#: a change of the code generator's structure leaves the C step within this ratio of the baseline's
TARGET = 1.03

#: run in a fresh interpreter with the checkout to measure first on sys.path: build the planner, write the
#: packed states and render the C timing program (bench_planner.py's states and template)
_BUILD = r"""
import sys
sys.path.insert(0, sys.argv[1]); sys.path.insert(1, sys.argv[1] + "/benchmarks")
from pathlib import Path
import fabgen, bench_planner as bp
from fabgen.codegen import build_planner
from fabgen.codegen.render import render_template
from fabgen.runtime import Planner
assert Path(fabgen.__file__).resolve().is_relative_to(Path(sys.argv[1]).resolve()), fabgen.__file__
out, n, planes, boxes = Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
import dataclasses
from fabgen.spec import load_spec
spec = load_spec("panda")
if hasattr(spec, "max_planes"):   # sphere slots only, so that revisions before plane and box slots compare
    spec = dataclasses.replace(spec, max_planes=planes, max_boxes=boxes)
build = build_planner(spec, out_dir=out, max_obstacles=n, force=True)
planner = Planner(build.dir)
world = dict(dynamic=True, n_planes=planes, n_boxes=boxes) if planes or boxes else {}
bp.make_states(planner, n, **world).astype("float64").tofile(out / "bench_states.bin")
(out / "bench.c").write_text(render_template("bench_planner.c.j2", planner.manifest))
print(build.name, build.n_instructions)
"""


def _prepare(checkout: Path, out: Path, slots: int, world: tuple[int, int], cc: str) -> dict:
    """Build the planner of ``checkout`` into ``out`` (``world``: its plane and box slots, all in use) and compile
    its timing program."""
    res = subprocess.run([sys.executable, "-c", _BUILD, str(checkout), str(out), str(slots), *map(str, world)],
                         check=True, capture_output=True, text=True, cwd=checkout)
    name, n_instr = res.stdout.split()[-2:]
    exe = out / "bench"
    subprocess.run([cc, "-std=c99", "-O1", f"-I{out}", "-o", str(exe), str(out / "bench.c"), f"-L{out}",
                    f"-l{name}", f"-Wl,-rpath,{out}"], check=True)
    return {"exe": exe, "states": out / "bench_states.bin", "sx_instructions": int(n_instr)}


def _time(build: dict, slots: int, world: tuple[int, int], rounds: int) -> float:
    out = subprocess.run([str(build["exe"]), str(build["states"]), str(slots), str(rounds), *map(str, world)],
                         check=True, capture_output=True, text=True).stdout
    return float(json.loads(out)["median_us"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="HEAD", help="git revision of the baseline [HEAD]")
    ap.add_argument("--slots", type=int, default=10, help="obstacle slots, all in use [10]")
    ap.add_argument("--rounds", type=int, default=200, help="timing rounds of 64 calls per measurement [200]")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved measurements of each [5]")
    ap.add_argument("--world", action="store_true", help="also 1 plane and 4 box slots in use, moving spheres and goal")
    ap.add_argument("--out", default=None, help="the JSON file to write [benchmarks/results/bench_ab(_world).json]")
    args = ap.parse_args()
    world = (1, 4) if args.world else (0, 0)
    results = Path(args.out) if args.out else RESULTS.with_name("bench_ab_world.json" if args.world else RESULTS.name)
    cc = os.environ.get("CC", "cc")
    rev = subprocess.run(["git", "rev-parse", "--short", args.baseline], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="fabgen-ab-") as tmp:
        tmp = Path(tmp)
        worktree = tmp / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(worktree), rev], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            builds = {"baseline": _prepare(worktree, tmp / "a", args.slots, world, cc),
                      "working tree": _prepare(ROOT, tmp / "b", args.slots, world, cc)}
            times: dict[str, list[float]] = {k: [] for k in builds}
            for _ in range(args.repeats):
                for k, b in builds.items():
                    times[k].append(_time(b, args.slots, world, args.rounds))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=ROOT, check=False,
                           capture_output=True)
    best = {k: float(np.min(v)) for k, v in times.items()}
    ratio = best["working tree"] / best["baseline"]
    what = f"{args.slots} sphere slots" + (f", {world[0]} plane and {world[1]} box slots" if args.world else "")
    print(f"Panda, {what} in use, C step (best of {args.repeats} interleaved medians)")
    for k, b in builds.items():
        print(f"  {k:13s} {best[k]:7.2f} us   SX instructions {b['sx_instructions']}   all: "
              + " ".join(f"{t:.2f}" for t in times[k]))
    print(f"  ratio working tree / baseline {rev}: {ratio:.3f} (target <= {TARGET}: "
          f"{'met' if ratio <= TARGET else 'MISSED'})")
    results.parent.mkdir(parents=True, exist_ok=True)
    results.write_text(json.dumps({
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "compiler": cc},
        "baseline": rev, "slots": args.slots, "planes": world[0], "boxes": world[1], "rounds": args.rounds,
        "times_us": times, "best_us": best, "ratio": ratio, "target_ratio": TARGET, "met": ratio <= TARGET,
        "sx_instructions": {k: b["sx_instructions"] for k, b in builds.items()}}, indent=2) + "\n")
    print(f"wrote {results}")


if __name__ == "__main__":
    main()
