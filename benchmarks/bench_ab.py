"""A/B benchmark of the C step: the working tree against a baseline git revision, side by side in one run.

Builds the Panda planner (``--slots`` sphere obstacle slots, all in use, no plane or box slots, static states as
in ``bench_planner.py``) once from
a checkout of ``--baseline`` (a temporary ``git worktree``, removed afterwards) and once from the working tree,
each in its own Python process (the checkout's ``fabgen`` comes first on ``sys.path``), then times both C
libraries with the same C timing program, interleaved (A B A B ...), and reports the medians and their ratio.
Machines differ by 2x in absolute speed; the ratio is the figure to read.

    python benchmarks/bench_ab.py [--baseline HEAD] [--slots 10] [--rounds 200] [--repeats 5]

Prints a table and writes benchmarks/results/bench_ab.json.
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
out, n = Path(sys.argv[2]), int(sys.argv[3])
import dataclasses
from fabgen.spec import load_spec
spec = load_spec("panda")
if hasattr(spec, "max_planes"):   # sphere slots only, so that revisions before plane and box slots compare
    spec = dataclasses.replace(spec, max_planes=0, max_boxes=0)
build = build_planner(spec, out_dir=out, max_obstacles=n, force=True)
planner = Planner(build.dir)
bp.make_states(planner, n).astype("float64").tofile(out / "bench_states.bin")
(out / "bench.c").write_text(render_template("bench_planner.c.j2", planner.manifest))
print(build.name, build.n_instructions)
"""


def _prepare(checkout: Path, out: Path, slots: int, cc: str) -> dict:
    """Build the planner of ``checkout`` into ``out`` and compile its timing program."""
    res = subprocess.run([sys.executable, "-c", _BUILD, str(checkout), str(out), str(slots)], check=True,
                         capture_output=True, text=True, cwd=checkout)
    name, n_instr = res.stdout.split()[-2:]
    exe = out / "bench"
    subprocess.run([cc, "-std=c99", "-O1", f"-I{out}", "-o", str(exe), str(out / "bench.c"), f"-L{out}",
                    f"-l{name}", f"-Wl,-rpath,{out}"], check=True)
    return {"exe": exe, "states": out / "bench_states.bin", "sx_instructions": int(n_instr)}


def _time(build: dict, slots: int, rounds: int) -> float:
    out = subprocess.run([str(build["exe"]), str(build["states"]), str(slots), str(rounds)], check=True,
                         capture_output=True, text=True).stdout
    return float(json.loads(out)["median_us"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="HEAD", help="git revision of the baseline [HEAD]")
    ap.add_argument("--slots", type=int, default=10, help="obstacle slots, all in use [10]")
    ap.add_argument("--rounds", type=int, default=200, help="timing rounds of 64 calls per measurement [200]")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved measurements of each [5]")
    args = ap.parse_args()
    cc = os.environ.get("CC", "cc")
    rev = subprocess.run(["git", "rev-parse", "--short", args.baseline], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="fabgen-ab-") as tmp:
        tmp = Path(tmp)
        worktree = tmp / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(worktree), rev], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            builds = {"baseline": _prepare(worktree, tmp / "a", args.slots, cc),
                      "working tree": _prepare(ROOT, tmp / "b", args.slots, cc)}
            times: dict[str, list[float]] = {k: [] for k in builds}
            for _ in range(args.repeats):
                for k, b in builds.items():
                    times[k].append(_time(b, args.slots, args.rounds))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=ROOT, check=False,
                           capture_output=True)
    best = {k: float(np.min(v)) for k, v in times.items()}
    ratio = best["working tree"] / best["baseline"]
    print(f"Panda, {args.slots} obstacle slots in use, C step (best of {args.repeats} interleaved medians)")
    for k, b in builds.items():
        print(f"  {k:13s} {best[k]:7.2f} us   SX instructions {b['sx_instructions']}   all: "
              + " ".join(f"{t:.2f}" for t in times[k]))
    print(f"  ratio working tree / baseline {rev}: {ratio:.3f}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "compiler": cc},
        "baseline": rev, "slots": args.slots, "rounds": args.rounds, "times_us": times, "best_us": best,
        "ratio": ratio, "sx_instructions": {k: b["sx_instructions"] for k, b in builds.items()}}, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
