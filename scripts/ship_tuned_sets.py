"""Make the tuned sets fabgen ships (fabgen/tuned/<spec>-<scenario>.yaml, :mod:`fabgen.tune.warm_start`): for each
shipped spec and each built-in scenario of its kind (the fixed-base arms' five, a mobile base's two), build the
planner and run ``fabgen tune`` on it with its defaults (60 trials, the validation) but no warm start, and keep
the ``best.yaml`` it writes (the validation's chosen set) with the scenario and the planner's joint count added
to its ``meta``.

Run: ``.venv/bin/python scripts/ship_tuned_sets.py [--build-dir DIR] [--only SPEC-SCENARIO ...]``; it prints a
line per set (the chosen set, its validation cost against the starting set's) and rewrites the files.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fabgen.codegen.build import build_planner  # noqa: E402
from fabgen.scenarios.names import BUILTIN_NAMES, MOBILE_SCENARIOS  # noqa: E402
from fabgen.spec import load_spec  # noqa: E402
from fabgen.tune.warm_start import NOT_SHIPPED, SHIPPED_DIR  # noqa: E402

SPECS_DIR = ROOT / "fabgen" / "specs"


def pairs() -> list[tuple[str, str]]:
    """(spec, scenario) of every shipped set (all but :data:`fabgen.tune.warm_start.NOT_SHIPPED`)."""
    out = []
    for path in sorted(SPECS_DIR.glob("*.yaml")):
        mobile = load_spec(path.stem).base is not None
        out += [(path.stem, s) for s in BUILTIN_NAMES
                if (s in MOBILE_SCENARIOS) == mobile and (path.stem, s) not in NOT_SHIPPED]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=None, help="where the planners are built [a temporary folder]")
    ap.add_argument("--only", nargs="+", default=None, metavar="SPEC-SCENARIO", help="only these sets")
    args = ap.parse_args()
    fabgen = [str(Path(sys.executable).with_name("fabgen"))]
    SHIPPED_DIR.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        builds = Path(args.build_dir) if args.build_dir else tmp / "builds"
        for spec, scenario in pairs():
            name = f"{spec}-{scenario}"
            if args.only and name not in args.only:
                continue
            planner = build_planner(spec, out_dir=builds / spec).dir
            out = tmp / name
            p = subprocess.run([*fabgen, "tune", str(planner), "--scenario", scenario, "--no-warm-start", "--json",
                                "--quiet", "--no-plots", "--storage", str(tmp / f"{name}.journal"), "--out",
                                str(out)], capture_output=True, text=True)
            if p.returncode:
                raise SystemExit(f"fabgen tune {name} failed:\n{p.stderr[-2000:]}")
            result = json.loads(p.stdout)
            doc = yaml.safe_load((out / "best.yaml").read_text())
            manifest = json.loads((Path(planner) / "manifest.json").read_text())
            doc["meta"].update({"scenario": scenario, "dof": int(manifest["layout"]["dof"])})
            (SHIPPED_DIR / f"{name}.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
            v = result["validation"]
            means = {label: x["validation_mean"] for label, x in v["sets"].items()}
            print(f"{name}: {v['chosen']} ({means[v['chosen']]:.4g} on {len(v['seeds'])} validation episodes; "
                  f"{', '.join(f'{k} {m:.4g}' for k, m in means.items() if k != v['chosen'])}); "
                  f"{result['wall_s']:.1f} s of trials", flush=True)


if __name__ == "__main__":
    main()
