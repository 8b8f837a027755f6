"""The measured figures of the README and docs/, rendered from ``benchmarks/results/*.json``.

Every table of measurements and every sentence that quotes one sits between the markers

    <!-- numbers: NAME -->...<!-- end numbers -->

and this script rewrites what lies between them from the results files: ``NAME`` is one of :data:`BLOCKS`. A
block whose content starts with a line break is a block of lines (a table, a paragraph); otherwise it is inline,
part of a sentence. ``docs/results.md`` is written by ``fabgen experiments --out docs`` with its benchmark blocks
empty (``fabgen.tune.results_page.benchmark_section``): run this script after it.

    python scripts/docs_numbers.py            # rewrite the blocks of README.md and docs/*.md
    python scripts/docs_numbers.py --check    # exit 1, naming each stale block, where a block differs

After a benchmark writes its results file, run the first command and commit both.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import textwrap
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
#: the page ``fabgen experiments --out docs`` writes: its figures outside its benchmark blocks are that run's own
EXPERIMENTS_PAGE = "results.md"
BLOCK = re.compile(r"<!-- numbers: ([a-z][a-z0-9-]*) -->(.*?)<!-- end numbers -->", re.S)
WIDTH = 115


def documents(root: Path = ROOT) -> list[Path]:
    """README.md and docs/*.md (the experiments page among them: its benchmark blocks)."""
    return [root / "README.md"] + sorted((root / "docs").glob("*.md"))


class Results:
    """The results files of one folder, each read once: ``results["bench_sim"]`` is bench_sim.json."""

    def __init__(self, folder: Path = RESULTS) -> None:
        self.folder = Path(folder)
        self._cache: dict[str, dict] = {}

    def __getitem__(self, name: str) -> dict:
        if name not in self._cache:
            path = self.folder / f"{name}.json"
            if not path.exists():
                raise FileNotFoundError(f"{path}: no such results file; run the benchmark that writes it")
            self._cache[name] = json.loads(path.read_text())
        return self._cache[name]


# --------------------------------------------------------------------------------------------------------------
# formatting
# --------------------------------------------------------------------------------------------------------------
def g3(v: float) -> str:
    """Three significant digits, no exponent (``3.01``, ``20.1``, ``366``)."""
    if v == 0:
        return "0"
    digits = max(0, 2 - int(math.floor(math.log10(abs(v)))))
    return f"{v:.{digits}f}"


def g2(v: float) -> str:
    """Two significant digits, no exponent."""
    if v == 0:
        return "0"
    digits = max(0, 1 - int(math.floor(math.log10(abs(v)))))
    return f"{v:.{digits}f}"


def thousands(n: int) -> str:
    """``7 141``: thousands apart by a space."""
    return f"{n:,}".replace(",", " ")


def sci(v: float) -> str:
    """One significant digit in exponent form: ``3e-8``."""
    return re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{v:.0e}").replace("e+", "e")


def e1(v: float) -> str:
    """Two significant digits in exponent form: ``2.5e-8``."""
    return re.sub(r"e([+-])0*(\d)", r"e\1\2", f"{v:.1e}").replace("e+", "e")


def ratio(v: float) -> str:
    return f"{v:.2f}x"


def span(values: list[float], fmt: Callable[[float], str] = g2) -> str:
    """``a-b`` (or ``a`` where both ends print the same)."""
    lo, hi = fmt(min(values)), fmt(max(values))
    return lo if lo == hi else f"{lo}-{hi}"


def verdict(ok: bool) -> str:
    return "pass" if ok else "**miss**"


def table(head: list[str], rows: list[list[str]]) -> str:
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
                     + ["| " + " | ".join(r) + " |" for r in rows])


def paragraph(text: str) -> str:
    return textwrap.fill(text, WIDTH, break_on_hyphens=False, break_long_words=False)


def seeds_text(seeds: list[int]) -> str:
    return ("seed " if len(seeds) == 1 else "seeds ") + ", ".join(map(str, seeds))


# --------------------------------------------------------------------------------------------------------------
# bench_planner.json
# --------------------------------------------------------------------------------------------------------------
def _planner_rows(r: Results) -> dict:
    rows = r["bench_planner"]["rows"]
    static = {x["obstacles"]: x for x in rows if x["row"] == "static"}
    one = {x["row"]: x for x in rows if x["row"] != "static"}
    native = {x["obstacles"]: x for x in rows if x["row"] == "native"}
    baseline = {x["obstacles"]: x for x in r["bench_planner"]["baseline"]}
    return {"static": static, "row": one, "native": native, "baseline": baseline}


def planner_table(r: Results) -> str:
    p = _planner_rows(r)
    labels = [(p["static"][n], str(n)) for n in sorted(p["static"]) if n != 15]
    labels += [(p["row"]["large"], "1000"), (p["row"]["used 10/1000"], "1000 compiled, 10 in use"),
               (p["row"]["world"], "world: 10 moving spheres, 1 plane, 4 boxes, moving goal")]
    if "boxer_panda" in p["row"]:
        labels.append((p["row"]["boxer_panda"], "boxer_panda: 10 moving spheres, floor, 2 boxes, moving goal"))
    rows = []
    for x, label in labels:
        c = x["c_step_us"]
        py = x["ctypes_step_world_us"] or x["ctypes_compute_us"]
        rows.append([label, thousands(x["sx_instructions"]), f"{x['c_bytes'] / 1024:.0f} KiB", f"{x['build_s']:.1f} s",
                     f"{g3(c)} us", "" if py is None else f"{g3(py)} us ({ratio(py / c)})",
                     "" if x["casadi_python_us"] is None else f"{x['casadi_python_us']:.0f} us"])
    return table(["obstacle slots", "SX instructions", "C size", "build (symbolic + codegen + gcc)", "step in C",
                  "via ctypes `compute()`", "via CasADi from Python"], rows)


def targets_table(targets: list[tuple[str, str, bool]], source: str) -> str:
    """``| target | measured | result |`` and a line counting the misses."""
    missed = [t for t in targets if not t[2]]
    head = (f"Targets ({source}): {len(targets) - len(missed)} of {len(targets)} met"
            + (f", {len(missed)} missed." if missed else "."))
    return head + "\n\n" + table(["target", "measured", "result"], [[f"`{n}`", v, verdict(ok)] for n, v, ok in targets])


def planner_targets(r: Results) -> str:
    return targets_table([(name, g3(t["value"]), t["pass"]) for name, t in r["bench_planner"]["targets"].items()],
                         "`bench_planner.json`")


def planner_prose(r: Results) -> str:
    p, ratios = _planner_rows(r), r["bench_planner"]["ratios"]
    base, ten, large = p["baseline"], p["static"][10], p["row"]["large"]
    per_slot = (large["c_step_us"] - ten["c_step_us"]) / (large["obstacles"] - ten["obstacles"])
    rev = base[10]["revision"]
    return paragraph(
        f"In the same run the planner before the staged step (`{rev}`, built and timed by the script beside the rows "
        f"above) took {g3(base[10]['c_step_us'])} us at 10 slots and {g3(base[50]['c_step_us'])} us at 50: the "
        f"staged step is **{ratio(ratios['c_step_10 / baseline_10'])}** and "
        f"**{ratio(ratios['c_step_50 / baseline_50'])}** of it. The step grows linearly (per slot "
        f"{g2(per_slot)} us from 10 to 1000 slots, {ratio(ratios['per_slot_10_1000 / per_slot_10_50'])} the "
        f"per-slot cost from 10 to 50), 10 slots in use of 1000 compiled cost "
        f"{ratio(ratios['used_10_of_1000 / static_10'])} a 10-slot build, the work area is "
        f"{thousands(ten['work_bytes'])} bytes at 10 and {thousands(large['work_bytes'])} at 1000 slots, and a "
        f"1000-slot build takes {large['build_s']:.1f} s. `--native` (`-march=native`) gives "
        f"{ratio(ratios['native_10 / c_step_10'])} at 10 slots and {ratio(ratios['native_50 / c_step_50'])} at 50. "
        f"Moving obstacles cost {ratio(ratios['dynamic_inputs_10 / static_10 (C step)'])} the static step at 10 "
        f"slots (same build, moving vs resting values), the whole world "
        f"{ratio(ratios['world_10+1+4 / static_15 (C step)'])} a build with the same number (15) of static sphere "
        "slots.")


def python_overhead(r: Results) -> str:
    p = _planner_rows(r)
    ten, world = p["static"][10], p["row"]["world"]
    return (f"{g2(ten['ctypes_compute_us'] - ten['c_step_us'])} us with spheres at rest at 10 slots and about "
            f"{g2(world['ctypes_step_world_us'] - world['c_step_us'])} us for `step_world` with every family and a "
            "moving goal (`bench_planner.json`: the ctypes call less the C step)")


def work_area(r: Results) -> str:
    p = _planner_rows(r)
    return (f"{thousands(p['static'][10]['work_bytes'])} bytes for the Panda at 10 slots and "
            f"{thousands(p['row']['large']['work_bytes'])} at 1000")


def build_1000(r: Results) -> str:
    return f"1000 slots build in {_planner_rows(r)['row']['large']['build_s']:.1f} s"


# --------------------------------------------------------------------------------------------------------------
# compare_reference.json
# --------------------------------------------------------------------------------------------------------------
def _reference_sets(r: Results, name: str, errors: str = "errors") -> list[dict]:
    """Per stage, the errors of parameter set ``name`` against the aligned reference (Jdot flipped, inv(M))."""
    return [st["sets"][name][errors]["Jdot flipped, inv(M)"] for st in r["compare_reference"]["stages"]]


def reference_agreement(r: Results) -> str:
    d = r["compare_reference"]
    manual, random = _reference_sets(r, "manual"), _reference_sets(r, "random")
    installed = [st["sets"]["manual"]["errors"]["as installed"] for st in d["stages"]]
    cond = max(st["sets"]["random"]["max_cond_M_f"] for st in d["stages"])
    return (f"its `qddot` equals fabgen's fabric acceleration (before the output cap, below) to a median relative "
            f"difference of at most {sci(max(e['median_rel'] for e in manual))} with Table 1's manual values and "
            f"{sci(max(e['median_rel'] for e in random))} with random Table 1 vectors, both passed as runtime "
            f"parameters, on limits, attractors, obstacles and self-collision ({d['options']['states']} seeded "
            f"states per stage, each with both sets); on the worst state at most "
            f"{sci(max(e['max_rel'] for e in manual))} with the manual values and "
            f"{sci(max(e['max_rel'] for e in random))} with random ones (forced metrics with condition numbers up "
            f"to {sci(cond)}); as installed it differs by a median {span([100 * e['median_rel'] for e in installed])} "
            f"% of `|qddot|` with the manual values (up to {ratio(max(e['max_rel'] for e in installed))})")


def _dynamic(r: Results) -> dict:
    return {d["case"]: d for d in r["compare_reference"]["dynamic"]}


def reference_moving_obstacles(r: Results) -> str:
    d = _dynamic(r)
    moving, rest = d["moving obstacles"]["errors"], d["obstacles at rest, dynamic leaves"]["errors"]
    return (f"with both, fabgen's fabric acceleration differs from the reference's with dynamic obstacle leaves by "
            f"a median {100 * moving['median_rel']:.0f} % of `|qddot|` (up to {ratio(moving['max_rel'])}) on the "
            f"comparison's states with every obstacle moving, and by a median {sci(rest['median_rel'])} with the "
            f"same leaves at rest (`benchmarks/results/compare_reference.md`, dynamic world)")


def reference_moving_goal(r: Results) -> str:
    d = _dynamic(r)
    moving, rest = d["moving goal"]["errors"], d["goal at rest, dynamic attractor"]
    return (f"The two departures together make fabgen's fabric acceleration differ from the reference's with its "
            f"dynamic attractor by a median "
            f"{100 * moving['median_rel']:.0f} % of `|qddot|` (up to {ratio(moving['max_rel'])}) on the "
            f"comparison's states with a moving goal; with the goal at rest the reference's dynamic attractor "
            f"differs from its own static one by a median {100 * rest['reference_vs_static']['median_rel']:.0f} % "
            f"(up to {100 * rest['reference_vs_static']['max_rel']:.0f} %), where fabgen's damping is the static "
            f"planner's exactly (`benchmarks/results/compare_reference.md`, dynamic world)")


def reference_conventions(r: Results) -> str:
    d, leaf = _dynamic(r), r["compare_reference"]["leaf_energy"]
    goal = d["moving goal"]["errors_reference_conventions"]
    one, every = (d[c]["errors_reference_conventions"] for c in ("one moving obstacle", "moving obstacles"))
    return (f"a moving leaf's energy terms agree with the reference's dynamic leaves, leaf by leaf, to a median "
            f"{sci(leaf['median_rel'])} (at most {sci(leaf['max_rel'])}); the whole planner with a moving goal to a "
            f"median {sci(goal['median_rel'])} (at most {sci(goal['max_rel'])} on the worst state, the static "
            f"comparison's); with moving obstacles it differs from the reference by a median "
            f"{100 * one['median_rel']:.0f} % of `|qddot|` (up to {ratio(one['max_rel'])}) with one obstacle "
            f"moving and {100 * every['median_rel']:.0f} % (up to {ratio(every['max_rel'])}) with every obstacle "
            f"moving (`benchmarks/results/compare_reference.md`, dynamic world)")


def reference_cap(r: Results) -> str:
    d = r["compare_reference"]
    last = d["stages"][-1]["sets"]
    rand, man = last["random"]["cap"], last["manual"]["cap"]
    return (f"against the reference, which has no cap, it changes {rand['changed']} of {rand['states']} random-"
            f"parameter states of the whole Panda planner (`benchmarks/results/compare_reference.md`; their largest "
            f"`|a_i|` up to {sci(rand['largest_uncapped'])}) by a median {100 * rand['change_median']:.0f} % of "
            f"`|qddot|` (up to {100 * rand['change_max']:.0f} %), and none of the manual-value states (largest "
            f"`|a_i|` {sci(man['largest_uncapped'])})")


def reference_summary(r: Results) -> str:
    d = r["compare_reference"]
    last = d["stages"][-1]
    f, ref = last["fabgen"], last["reference"]
    return paragraph(
        f"Against the reference implementation (`fabrics` {d['reference']['fabrics']}, same machine, same run; "
        f"`benchmarks/results/compare_reference.md`), on the whole Panda planner with "
        f"{d['options']['obstacles']} obstacles: the reference's `compute_action` from Python, its parameters "
        f"passed as runtime inputs, takes "
        f"{ref['compute_action_us']:.0f} us a step, fabgen's C step {g3(f['c_step_us'])} us and its ctypes "
        f"`compute()` {g3(f['ctypes_compute_us'])} us; fabgen builds the planner, gcc included, in "
        f"{f['build_s']:.1f} s (the reference's symbolic build: {ref['build_s']:.1f} s).")


# --------------------------------------------------------------------------------------------------------------
# bench_sim.json, bench_tune.json, bench_storage.json, bench_pareto_*.json
# --------------------------------------------------------------------------------------------------------------
def _sim(r: Results, scenario: str, contacts: str = "pairs") -> dict:
    return next(x for x in r["bench_sim"]["rows"] if x["scenario"] == scenario and x["contacts"] == contacts)


def sim_summary(r: Results) -> str:
    ring, dyn, t = _sim(r, "ring"), _sim(r, "dynamic"), r["bench_sim"]["targets"]
    return paragraph(
        f"One 600-step Panda ring episode in MuJoCo takes {ring['episode_s']:.3f} s (`bench_sim.json`; planner "
        f"{1e3 * ring['planner_s']:.1f} ms with the shipped spec's 10 sphere, 1 plane and 4 box slots, physics "
        f"{1e3 * ring['physics_s']:.0f} ms; target {t['target_s']:g} s: {verdict(t['pass'])}), a `dynamic` episode "
        f"(mocap obstacles moved every physics step) {dyn['episode_s']:.3f} s, {ratio(dyn['ratio_to_ring'])} the "
        "ring episode in the same run.")


def sim_dynamic(r: Results) -> str:
    ring, dyn = _sim(r, "ring"), _sim(r, "dynamic")
    return paragraph(
        f"`python benchmarks/bench_sim.py` (`bench_sim.json`): one 600-step `dynamic` episode takes "
        f"{dyn['episode_s']:.3f} s against {ring['episode_s']:.3f} s for the static ring episode of the same run "
        f"(ratio {dyn['ratio_to_ring']:.2f}: two moving spheres against ten static ones); planner step "
        f"{g2(dyn['planner_step_us'])} us against {g2(ring['planner_step_us'])} us.")


def contact_pairs(r: Results) -> str:
    ms = {(s, c): 1e3 * _sim(r, s, c)["episode_s"] for s in ("ring", "table", "dynamic")
          for c in ("pairs", "broadphase")}
    return (f"a ring episode takes {ms['ring', 'pairs']:.0f} ms instead of {ms['ring', 'broadphase']:.0f} ms "
            f"(`bench_sim.json`: table {ms['table', 'pairs']:.0f} against {ms['table', 'broadphase']:.0f} ms, "
            f"dynamic {ms['dynamic', 'pairs']:.0f} against {ms['dynamic', 'broadphase']:.0f} ms)")


def _tune(r: Results, study: str, jobs: int) -> dict:
    return next(x for x in r["bench_tune"]["rows"] if x["study"] == study and x["jobs"] == jobs)


def tune_headline(r: Results) -> str:
    t = r["bench_tune"]["targets"]
    one, two = _tune(r, "fabgen", 1), _tune(r, "fabgen", 2)
    return (f"60 Panda ring trials take {one['wall_s']:.2f} s with one worker and {two['wall_s']:.2f} s with two on "
            f"this 2-core machine (`bench_tune.json`: {ratio(one['ratio_to_baseline'])} and "
            f"{ratio(two['ratio_to_baseline'])} the tuner before the faster-trial levers in the same run; targets "
            f"{t['jobs 1']['target_s']:g} s: {verdict(t['jobs 1']['met'])}, {t['jobs 2']['target_s']:g} s: "
            f"{verdict(t['jobs 2']['met'])})")


#: bench_tune.json's study names as the table of docs/tuning.md words them
TUNE_STUDIES = (("baseline", "baseline (SQLite, spawned workers, broadphase, ...)"),
                ("fabgen", "fabgen (journal, forked workers, contact pairs, ...)"),
                ("fabgen, sqlite", "on SQLite instead of the journal"),
                ("broadphase", "with every contact through the broadphase"),
                ("spawn", "with spawned workers"),
                ("locked reads (sqlite)", "SQLite reads with the write lock"),
                ("per-parameter writes (sqlite)", "SQLite, one transaction per parameter"),
                ("pruner median", "`--pruner median`"),
                ("pruner hyperband", "`--pruner hyperband`"))


def tune_table(r: Results) -> str:
    d = r["bench_tune"]
    walls = {(x["study"], x["jobs"]): x["wall_s"] for x in d["rows"]}
    targets = {1: d["targets"]["jobs 1"], 2: d["targets"]["jobs 2"]}
    rows = []
    for study, label in TUNE_STUDIES:
        cells = []
        for jobs in (1, 2):
            w = walls.get((study, jobs))
            if w is None:
                cells.append("-")
            elif study == "fabgen":
                t = targets[jobs]
                cells.append(f"**{w:.2f}** (target {t['target_s']:g}: {verdict(t['met'])})")
            else:
                cells.append(f"{w:.2f}")
        rows.append([label, *cells])
    m = d["machine"]
    return (f"One run (`bench_tune.json`: {m['cpus']} CPUs, {m['cpu_model']}, load average "
            f"{m['load_average'][0]:.2f}; baseline `{d['baseline_commit']}`):\n\n"
            + table(["study", "1 worker [s]", "2 workers [s]"], rows))


def startup(r: Results) -> str:
    s = r["bench_tune"]["startup"]
    return f"{s['import_s']:.2f} s, then {s['build_objective_s']:.2f} s to build the objective"


def physics_step(r: Results) -> str:
    lev = r["bench_tune"]["episode_levers"]
    five, ten, quarter = lev["pairs, 5 ms"], lev["pairs, 10 ms"], lev["pairs, 25 ms"]
    return (f"10 ms instead of 5 ms makes an episode {ten['episode_ms']:.0f} ms instead of {five['episode_ms']:.0f} ms "
            f"with costs within {e1(ten['max_abs_cost_change'])} and the same servo tracking error "
            f"({ten['max_tracking_error']:.4f} rad/s at the end of a period against {five['max_tracking_error']:.4f}); "
            f"25 ms: {quarter['episode_ms']:.0f} ms, costs within {e1(quarter['max_abs_cost_change'])}, tracking error "
            f"{quarter['max_tracking_error']:.4f} rad/s (`bench_tune.json`, {five['episodes']} episodes)")


def rest_stop(r: Results) -> str:
    rest = r["bench_tune"]["episode_levers"]["rest stop"]
    return (f"of the {rest['episodes']} episodes (manual and random sets, 20 seeds) "
            f"{rest['episodes_at_rest_before_the_end'] or 'none'} is at rest before the end, the robots still creep "
            f"towards the goal at a median {rest['final_speed_median']:.3f} rad/s at the end of the episode")


def pruning(r: Results) -> str:
    d = r["bench_tune"]
    q = d["pruner_quality"]
    seeds = sorted({x["seed"] for x in q})
    by = {(x["seed"], x["pruner"]): x for x in q}
    out = []
    for pruner in ("median", "hyperband"):
        pruned = [by[s, pruner]["pruned"] for s in seeds]
        saved = [100 * (1 - by[s, pruner]["wall_s"] / by[s, None]["wall_s"]) for s in seeds]
        same = sum(by[s, pruner]["best_cost"] == by[s, None]["best_cost"] for s in seeds)
        worse = max(by[s, pruner]["best_cost"] - by[s, None]["best_cost"] for s in seeds)
        out.append(f"{pruner} pruned {span(pruned, str)} of the {d['trials']} trials and saved "
                   f"{span(saved, lambda v: f'{v:.0f}')} % of the wall time, with the same best cost on {same} of "
                   f"{len(seeds)} seeds" + ("" if same == len(seeds) else f" (at most {worse:.5f} higher)"))
    hb, ref = _tune(r, "pruner hyperband", 2), _tune(r, "fabgen", 2)
    return (f"With one worker on {len(seeds)} tuning seeds (`bench_tune.json`), " + "; ".join(out)
            + f". With two workers in one run hyperband pruned {hb['pruned']} and its best cost was "
            f"{hb['best_cost']:.4f} against {ref['best_cost']:.4f} without a pruner")


def storage_summary(r: Results) -> str:
    d = r["bench_storage"]
    rows = {x["storage"]: x for x in d["rows"]}
    pg = rows.get("postgresql (fabgen)")
    tune = {(s, j): _tune(r, s, j)["wall_s"] for s in ("fabgen", "fabgen, sqlite") for j in (1, 2)}
    return paragraph(
        f"**The storage on one machine.** `benchmarks/bench_storage.py` measures Optuna's cost per trial "
        f"({d['parameters']}-parameter TPE, trivial objective, {d['trials']} trials, median of {d['repeats']} runs, "
        f"this 2-core machine; `bench_storage.json`): {rows['memory']['ms_per_trial']:.1f} ms in memory; overhead "
        f"above that {rows['journal file']['overhead_ms']:.0f} ms for Optuna's journal file "
        f"(`JournalStorage(JournalFileBackend)`), {rows['sqlite (fabgen)']['overhead_ms']:.0f} ms for SQLite as "
        f"fabgen opens it (WAL, `synchronous=NORMAL`), {rows['sqlite (Optuna defaults)']['overhead_ms']:.0f} ms "
        "for SQLite with Optuna's defaults"
        + (f" and {pg['overhead_ms']:.0f} ms for a local PostgreSQL" if pg else "")
        + f". With real trials and two workers the difference grows (`bench_tune.json`: 60 Panda ring trials take "
        f"{tune['fabgen', 2]:.2f} s on a journal against {tune['fabgen, sqlite', 2]:.2f} s on SQLite with "
        f"`--jobs 2`, {tune['fabgen', 1]:.2f} s against {tune['fabgen, sqlite', 1]:.2f} s with one worker), "
        "because SQLite serializes the workers' writes with a lock that a waiting writer polls in steps of 1 ms "
        "and more.")


def pareto_table(r: Results) -> str:
    small, large = r["bench_pareto_40"], r["bench_pareto_100"]
    names = {"TPE multivariate": "TPE, multivariate (fabgen)",
             "TPE independent": "TPE, independent (Optuna's default for several objectives)",
             "NSGA-II (population 50)": "NSGA-II, population 50 (Optuna's default)",
             "NSGA-II (population 10)": "NSGA-II, population 10", "random": "random search"}
    big = {x["sampler"]: x for x in large["rows"]}
    rows = [[names.get(x["sampler"], x["sampler"]), f"{x['hypervolume_mean']:.3f} ± {x['hypervolume_sd']:.3f}",
             f"{big[x['sampler']]['hypervolume_mean']:.3f} ± {big[x['sampler']]['hypervolume_sd']:.3f}"]
            for x in small["rows"]]
    return table(["sampler", f"{small['trials']} trials ({small['seeds']} seeds)",
                  f"{large['trials']} trials ({large['seeds']} seeds)"], rows)


def pareto_cost(r: Results) -> str:
    d = r["bench_pareto_100"]
    rows = {x["sampler"]: x for x in d["rows"]}
    return (f"a {d['trials']}-trial study takes {rows['TPE independent']['wall_s_mean']:.1f} s with it against "
            f"{rows['TPE multivariate']['wall_s_mean']:.1f} s with the multivariate mode, episodes included "
            f"(`bench_pareto_{d['trials']}.json`, mean over {d['seeds']} seeds)")


def pareto_front(r: Results) -> str:
    d = r["bench_pareto_40"]
    mv = next(x for x in d["rows"] if x["sampler"] == "TPE multivariate")
    return (f"over the {d['seeds']} sampler seeds of `bench_pareto.py` the front holds "
            f"{span(mv['front_size'], str)} of the {d['trials']} trials, and the paper's weights pick a front trial "
            f"of weighted cost {span(mv['best_weighted'], lambda v: f'{v:.4f}')}")


# --------------------------------------------------------------------------------------------------------------
# scenario_success.json
# --------------------------------------------------------------------------------------------------------------
SCENARIO_LABELS = {"tracking": "tracking (peak 0.1 m/s)",
                   "dynamic, static world": "dynamic, static world (`--observe static`: positions at rest)",
                   "circle 0.1 m/s": "circle 0.1 m/s (r = 0.1 m)", "circle 0.3 m/s": "circle 0.3 m/s (r = 0.15 m)",
                   "line 0.1 m/s": "line 0.1 m/s (6 s, lag over the last 3 s)"}


def scenario_table(r: Results) -> str:
    rows = []
    for x in r["scenario_success"]["rows"]:
        clear = "" if not math.isfinite(x["min_clearance"]) else f"{x['min_clearance']:.3f}"
        lag = "" if x["lag_mean"] is None else f"{1e3 * x['lag_mean']:.1f} / {1e3 * x['lag_max']:.1f}"
        rows.append([SCENARIO_LABELS.get(x["row"], x["row"]), f"{x['ok']}/{x['n']}", str(x["contacts"]), clear, lag])
    return table(["row", "ok", "episodes with contact", "min clearance [m]", "lag mean / max [mm]"], rows)


def scenario_targets(r: Results) -> str:
    d = r["scenario_success"]
    t = d["targets"]
    rows = {x["row"]: x for x in d["rows"]}
    targets = [(f"{name}: ok >= {t[name]['need']} of {rows[name]['n']}", f"{t[name]['ok']}/{rows[name]['n']}",
                t[name]["pass"]) for name in ("dynamic", "shelf", "table")]
    tr = t["tracking"]
    targets.append((f"tracking: mean lag < {1e3 * tr['target']:g} mm", f"{1e3 * tr['lag_mean']:.1f} mm", tr["pass"]))
    return targets_table(targets, "`scenario_success.json`")


def scenario_misses(r: Results) -> str:
    d = r["scenario_success"]
    rows = {x["row"]: x for x in d["rows"]}
    parts = []
    for name in ("dynamic", "shelf", "table", "tracking"):
        missed = [e for e in rows[name]["episodes"] if not e["ok"]]
        for e in missed:
            why = (f"contact in {e['contact_steps']} physics step{'s' * (e['contact_steps'] != 1)}, "
                   f"{1e3 * e['max_penetration']:.1f} mm deep"
                   if e["contact_steps"] else f"{1e2 * e['final_distance']:.1f} cm from the goal at the end")
            parts.append(f"{name} seed {e['seed']} ({why})")
    lag = rows["tracking"]
    worst = max(lag["episodes"], key=lambda e: e["tracking_lag"])
    static, state = rows["dynamic, static world"], rows["dynamic"]
    return paragraph(
        "Misses: " + ("; ".join(parts) or "none") + f". Tracking lag at 0.1 m/s: "
        f"{1e3 * lag['lag_mean']:.1f} mm as the mean over the seeds, the worst seed {worst['seed']} at "
        f"{1e3 * worst['tracking_lag']:.1f} mm. The static-world row shows what the obstacles' velocity buys: "
        f"{static['ok']}/{static['n']} against {state['ok']}/{state['n']}.")


# --------------------------------------------------------------------------------------------------------------
# circle_tracking.json
# --------------------------------------------------------------------------------------------------------------
def circle_table(r: Results) -> str:
    d = r["circle_tracking"]
    labels = {"circle": "circle (r 0.15 m, 0.2 m/s)", "tracking": "tracking (peak 0.1 m/s)"}
    rows = [[labels[name], f"{1e3 * x['lag_mean']:.1f} / {1e3 * x['lag_max']:.1f}", f"{1e3 * x['second_half_max']:.1f}",
             f"{x['within_targets']}/{x['episodes']}", f"{x['command_share_max']:.3f}",
             f"{x['steps_at_limit']} of {thousands(x['steps'])}"] for name, x in d["scenarios"].items()]
    t = d["targets"]
    return "\n".join([
        table(["scenario", "lag mean / max [mm]", "second half's largest distance [mm]",
               "lag <= 10 mm and largest <= 25 mm", "largest command / limit", "steps at a limit"], rows), "",
        paragraph(f"Seeds {d['first_seed']}-{d['first_seed'] + d['scenarios']['circle']['episodes'] - 1}, the manual "
                  f"parameters (`benchmarks/results/circle_tracking.json`). Targets: every circle within the lag "
                  f"targets: {verdict(t['circle_lag']['pass'])}; every command within the URDF velocity limits: "
                  f"{verdict(t['velocity_limits']['pass'])}.")])


def circle_headline(r: Results) -> str:
    c = r["circle_tracking"]["scenarios"]["circle"]
    return (f"on the `circle` scenario (a goal going round 0.15 m at 0.2 m/s) the lag is {1e3 * c['lag_mean']:.1f} mm "
            f"(worst seed {1e3 * c['lag_max']:.1f} mm, largest distance over the second half "
            f"{1e3 * c['second_half_max']:.1f} mm) on {c['episodes']} held-out seeds, every command within the "
            f"velocity limits (`benchmarks/results/circle_tracking.json`)")


# --------------------------------------------------------------------------------------------------------------
# arm_trap.json
# --------------------------------------------------------------------------------------------------------------
def arm_trap_table(r: Results) -> str:
    d = r["arm_trap"]

    def misses(x: dict) -> str:
        missed = [e for e in x["episodes"] if not e["ok"]]
        short = sum(not e["contacts"] for e in missed)
        touched = [f"{e['seed']} ({', '.join(e['contacts'])})" for e in missed if e["contacts"]]
        return "; ".join(touched + ([f"{short} stop short without contact"] if short else [])) or "none"

    rows = [[x["row"], f"{x['ok']}/{x['n']}", " ".join(f"{k}/10" for k in x["ok_per_ten"]), str(x["contacts"]),
             "-" if not x["routed"] else str(sum(e["plans"] for e in x["episodes"])),
             "-" if not x["routed"] else str(sum(e["found"] for e in x["episodes"])), g2(x["wall_time_mean"]),
             misses(x)] for x in d["rows"]]
    t = d["target"]
    held = d["held_out"]
    return "\n".join([
        table(["row", "reach without contact", "per ten seeds", "episodes with contact", "plans", "paths found",
               "wall [s]", "missed (links in contact)"], rows), "",
        paragraph(f"Seeds 0-9 (development) and {held[0]}-{held[-1]} (held out), manual parameters "
                  f"(`benchmarks/results/arm_trap.json`). Target: at least {t['need']} of each ten held-out seeds "
                  f"with the way around on the shipped spec: {verdict(t['pass'])}.")])


def arm_trap_headline(r: Results) -> str:
    rows = {x["row"]: x for x in r["arm_trap"]["rows"]}
    held, react = rows["shipped panda spec, held out, way around"], rows["shipped panda spec, held out, reactive"]
    fitted = rows["fitted spec (fabgen spheres panda), held out, way around"]
    return (f"on {held['n']} held-out seeds of `arm_trap` the shipped Panda planner reaches the goal without contact "
            f"in {held['ok']} with the way around ({react['ok']} reactive), on the spec `fabgen spheres` fits in "
            f"{fitted['ok']} (`benchmarks/results/arm_trap.json`)")


# --------------------------------------------------------------------------------------------------------------
# mobile_success.json
# --------------------------------------------------------------------------------------------------------------
def _mobile(r: Results) -> dict:
    return {x["row"]: x for x in r["mobile_success"]["rows"]}


def mobile_headline(r: Results) -> str:
    rows = _mobile(r)
    reach, pick = rows["mobile_reach, diff drive"]["all"], rows["mobile_picking, diff drive"]["all"]
    return (f"manual parameters, differential drive: {reach['ok']} of {reach['n']} seeds of `mobile_reach` and "
            f"{pick['ok']} of {pick['n']} of `mobile_picking` reach the goal without contact")


def _cm(v: float) -> str:
    return f"{1e2 * v:.1f} cm"


def mobile_table(r: Results) -> str:
    d = r["mobile_success"]
    out = []
    for x in d["rows"]:
        ten, every, eps = x["first_10"], x["all"], x["episodes"]
        contacts = [e for e in eps if e["contact_steps"] > 0]
        contact = str(len(contacts)) + (f" ({seeds_text([e['seed'] for e in contacts])}; "
                                        f"{', '.join(_cm(e['max_penetration']) for e in contacts)})" if contacts else "")
        slip = ("" if every["slip_max_without_contact"] is None else
                f"{e1(every['slip_max_without_contact'])} / "
                + ("-" if every["slip_max_with_contact"] is None else e1(every["slip_max_with_contact"])) + " m/s")
        label = f"`{x['scenario']}`, " + ("Panda (fixed base)" if x["planner"] == "panda" else x["row"].split(", ")[1])
        out.append([label, f"{ten['ok']}/{ten['n']}", f"{every['ok']}/{every['n']}", contact,
                    f"{1e3 * every['final_distance_mean']:.1f} mm", slip,
                    "-" if every["time_to_goal_mean"] is None else f"{every['time_to_goal_mean']:.1f} s",
                    f"{every['wall_time_mean']:.3f} s"])
    t = d["target"]
    return (table(["scenario, base", "seeds 0-9", f"seeds {d['seeds'][0]}-{d['seeds'][-1]}", "contact",
                   "mean final distance", "slip max (no contact / contact)", "time to goal", "episode wall time"], out)
            + f"\n\nTarget: at least {t['need']} of 10 seeds of `mobile_reach` with the differential drive: "
            f"{t['ok']}, {verdict(t['pass'])}.")


def mobile_steps(r: Results) -> str:
    rows = _mobile(r)
    per_step = {k: x["all"]["wall_time_mean"] / x["episodes"][0]["steps"] for k, x in rows.items()}
    planner = {k: 1e6 * sum(e["planner_time_mean"] for e in x["episodes"]) / len(x["episodes"])
               for k, x in rows.items()}
    dd, hol, ring = "mobile_reach, diff drive", "mobile_reach, holonomic", "ring, Panda (fixed base)"
    steps = rows[dd]["episodes"][0]["steps"], rows[ring]["episodes"][0]["steps"]
    return paragraph(
        f"The mobile episodes are {steps[0]} control steps, the ring's {steps[1]}: a differential drive's step costs "
        f"{per_step[dd] / per_step[ring]:.1f} times a fixed arm's ({1e3 * per_step[dd]:.2f} ms against "
        f"{1e3 * per_step[ring]:.2f} ms: the base's command and slip in Python every physics step), a holonomic "
        f"base's {per_step[hol] / per_step[ring]:.1f} times. The planner's step: {planner[dd]:.0f} us "
        f"(differential drive), {planner[hol]:.0f} us (holonomic), {planner[ring]:.0f} us (Panda, 10 sphere slots).")


def mobile_misses(r: Results) -> str:
    parts = []
    for x in r["mobile_success"]["rows"]:
        for e in x["episodes"]:
            if e["ok"]:
                continue
            why = f"contact, {_cm(e['max_penetration'])} deep" if e["contact_steps"] else "no contact"
            end = "at the goal" if e["success"] else f"{e['final_distance']:.2f} m from the goal"
            parts.append(f"{x['row']} seed {e['seed']} ({why}, {end} at the end)")
    pick = _mobile(r)["mobile_picking, diff drive"]
    lags = [e for e in pick["episodes"] if e["ok"] and e["tracking_lag"] is not None]
    close = [e for e in lags if e["tracking_lag"] <= 0.005]
    return paragraph(
        "The misses: " + ("; ".join(parts) or "none") + f". In `mobile_picking` (differential drive) the product "
        f"is followed within 5 mm (the mean distance over the episode's last half) in {len(close)} of the "
        f"{len(lags)} successes" + (f", at most {1e3 * max(e['tracking_lag'] for e in lags):.1f} mm behind."
                                    if lags else "."))


# --------------------------------------------------------------------------------------------------------------
# bench_spheres.json, robot_matrix.json, bench_scene.json
# --------------------------------------------------------------------------------------------------------------
def _fit_label(fit: dict) -> str:
    return f"{fit['tolerance']:g} m" if "tolerance" in fit else f"{fit['per_link']} per link"


def spheres_table(r: Results) -> str:
    d = r["bench_spheres"]
    rows = [[x["robot"], _fit_label(x["fit"]), f"{x['spheres']} ({x['obstacle_spheres']})", str(x["most_on_a_link"]),
             f"{x['pairs']} ({x['pair_leaves']})", f"{x['excess_max']:.3f}", f"{x['uncovered_max']:.3f}",
             f"{x['fit_s']:.1f}", thousands(x["sx_instructions"])] for x in d["rows"]]
    return (table(["robot", "fit", "spheres (obstacle)", "max/link", "pairs (leaves)", "excess [m]", "uncovered [m]",
                   "fit [s]", "SX instructions"], rows)
            + f"\n\nTarget: the excess within the tolerance on every link: {verdict(d['targets']['pass'])}.")


def _matrix(r: Results) -> dict:
    return {x["robot"]: x for x in r["robot_matrix"]["rows"]}


def coverage_table(r: Results) -> str:
    rows = []
    for x in r["coverage"]["rows"]:
        rows.append([x["spec"], f"{x['spheres']} / {x['capsules']}", ", ".join(x["links_without_primitives"]) or "-",
                     f"{1e3 * x['worst_m']:.1f} ({x['worst_link']})",
                     f"{100 * x['share_of_vertices_beyond_target']:.0f} %", verdict(x["pass"])])
    return (table(["spec", "spheres / capsules", "moving links without a primitive", "worst point outside [mm] "
                   "(link)", "vertices > 5 mm out", "target"], rows)
            + "\n\nTarget: every moving link's mesh vertices at most 5 mm outside the obstacle primitives that move "
            "with it (`benchmarks/coverage.py`, `coverage.json`).")


def spheres_builds(r: Results) -> str:
    rows = [x for x in r["robot_matrix"]["rows"] if x["fit"]["tolerance"] == 0.04]
    panda = _matrix(r)["panda"]["build_O2"]
    return (f"the 0.04 m specs of the matrix below take {span([x['build_O2']['build_s'] for x in rows])} s at "
            f"`-O2` (Panda {panda['build_s']:.0f} s, {panda['c_bytes'] / 2 ** 20:.1f} MiB of C; "
            "`robot_matrix.json`)")


def matrix_panda(r: Results) -> str:
    p = r["robot_matrix"]["panda_handmade"]
    return (f"{p['spheres']} spheres, {p['pairs']} pairs, {thousands(p['build_O2']['sx_instructions'])} SX "
            f"instructions, {g3(p['step']['c_step_us'])} us")


def matrix_table(r: Results) -> str:
    d = r["robot_matrix"]
    rows = []
    for x in d["rows"]:
        f, o2, o1, s = x["fit"], x["build_O2"], x["build_O1"], x["step"]
        cells = [x["robot"], f"{f['tolerance']:g} m", f"{f['spheres']} ({f['obstacle_spheres']})", str(f["pairs"]),
                 thousands(o2["sx_instructions"]), f"{o2['build_s']:.1f} / {o1['build_s']:.1f}",
                 f"{g3(s['c_step_us'])} ({s['ratio_to_panda_handmade']:.1f})"]
        for sc in ("ring", "table"):
            cells.append(f"{x[sc]['ok']} / {x[sc]['n']} ({verdict(x[sc]['ok'] >= d['need'])})")
        slow = [x[sc]["time_to_goal_max"] for sc in ("ring", "table") if x[sc]["time_to_goal_max"] is not None]
        cells.append(f"{max(slow):.1f}" if slow else "-")
        rows.append(cells)
    return (table(["robot", "tolerance", "spheres (obstacle)", "pairs", "SX instructions", "build -O2 / -O1 [s]",
                   "C step [us] (x Panda's)", "ring", "table", "slowest [s]"], rows)
            + f"\n\nTarget: at least {d['need']} of {len(d['seeds'])} seeds of each scenario reach the goal without "
            "contact (pass or **miss** beside each count).")


def matrix_tiago(r: Results) -> str:
    x = next(b for b in r["robot_matrix"]["build_only"] if b["robot"] == "tiago")
    f, o1, o2, t = x["fit"], x["build_O1"], x["build_O2"], x["targets"]
    return (f"{f['spheres']} spheres ({f['obstacle_spheres']} avoid obstacles), {f['pairs']} pairs, "
            f"{o1['c_bytes'] / 2**20:.2f} MiB of C ({verdict(t['c_bytes_at_most_2_MiB'])}: at most 2 MiB), built in "
            f"{o1['build_s']:.0f} s at `-O1` ({verdict(t['O1_build_at_most_60_s'])}: at most 60 s; "
            f"{t['O1_build_ratio_to_panda_handmade']:.1f}x the hand-made Panda's `-O2` build in the same run) and "
            f"{o2['build_s']:.0f} s at `-O2`")


def matrix_ur(r: Results) -> str:
    m = _matrix(r)
    ur5, ur10 = m["ur5"], m["ur10"]
    return (f"{ur5['table']['ok']} and {ur10['table']['ok']} of {ur5['table']['n']}, at the price of the step "
            f"({g3(ur5['step']['c_step_us'])} and {g3(ur10['step']['c_step_us'])} us)")


def matrix_ur3(r: Results) -> str:
    t = _matrix(r)["ur3"]["table"]
    missed = [e["seed"] for e in t["episodes"] if not e["ok"]]
    return f"{t['ok']} of {t['n']}: the misses ({seeds_text(missed)})"


def matrix_slowest(r: Results) -> str:
    reached = [e["time_to_goal"] for x in r["robot_matrix"]["rows"] for sc in ("ring", "table")
               for e in x[sc]["episodes"] if e["ok"]]
    quick = sum(t <= 5 for t in reached)
    slow = sorted(((x[sc]["time_to_goal_max"], x["robot"], sc) for x in r["robot_matrix"]["rows"]
                   for sc in ("ring", "table") if (x[sc]["time_to_goal_max"] or 0) > 10), reverse=True)
    return (f"{quick} of the {len(reached)} episodes that count reach the goal within 5 s; the slowest take "
            + ", ".join(f"{t:.1f} s ({robot}, {sc})" for t, robot, sc in slow))


def scene_builds(r: Results) -> str:
    d = r["bench_scene"]
    rows = [[b["robot"], "URDF geometry" if b["collision"] == "urdf" else "`--collision spheres`",
             f"{b['meshes']} ({thousands(b['mesh_vertices'])} vertices)" if b["meshes"] else "-",
             f"{b['first_s']:.3f} s", f"{b['again_s']:.3f} s"] for b in d["builds"]]
    return table(["scene build (ring world)", "collision", "meshes", "first in a process", f"again (median of "
                  f"{d['repeats']})"], rows)


def scene_contact(r: Results) -> str:
    ep = {e["scenario"]: e for e in r["bench_scene"]["episodes"]}
    ring, through = ep["ring"], ep["table through the arm"]
    return (f"a Panda episode in contact at every one of its {through['physics_steps']} physics steps takes "
            f"{through['episode_s']:.3f} s against {ring['episode_s']:.3f} s for a ring episode without contact "
            "(`bench_scene.json`, medians)")


# --------------------------------------------------------------------------------------------------------------
# bench_ros.json, ros_transfer.json
# --------------------------------------------------------------------------------------------------------------
def ros_latency(r: Results) -> str:
    b = r["bench_ros"]
    rows = []
    for x in b["rows"]:
        rt, est = x["round_trip"], x["estimate"]
        rows.append([f"{x['rate_hz']:g} Hz", f"{x['states']} ({x['missed']} missed)",
                     f"{g3(rt['median_ms'])} / {g3(rt['p99_ms'])} / {g3(rt['worst_ms'])} ms",
                     f"{g3(x['echo']['delivery']['median_ms'])} ms", f"{g3(est['median_ms'])} ms"])
    m = b["machine"]
    lines = [table(["joint states", "sent", "round trip: median / p99 / worst", "DDS one-way (echo)",
                    "arrival to publication, median (estimate)"], rows), "",
             paragraph(f"Baseline of the same run: the planner step {g3(b['baseline']['step_us'])} us, the bridge's "
                       f"core (the joint state and the plan) {g3(b['baseline']['core_plan_us'])} us; "
                       f"{m['cpus']} cores, load average {m['load_average'][0]:g} before the run, "
                       f"{m.get('rmw', 'the default RMW')}."), "",
             targets_table([(n, g3(t["value"]), t["met"]) for n, t in b["targets"].items()], "`bench_ros.json`")]
    return "\n".join(lines)


def ros_transfer(r: Results) -> str:
    t = r["ros_transfer"]
    s, st = t["settings"], t["studies"]
    rows = [[name, f"{x['cost_mean']:.4f} ± {x['cost_std']:.4f}", f"{x['success_rate']:.0%}",
             f"{x['contact_rate']:.0%}", "" if name == "manual" else f"{st[name]['wall_s']:.0f} s"]
            for name, x in t["sets"].items()]
    p = t["paired_ros_minus_sim"]
    servo = "the hardware proxy" if s["controller"] == "hardware" else "the ideal servo"
    text = (f"Panda, ring of seed {s['seed']}, {s['trials']} trials of {s['duration_s']:g} s episodes on {servo} each "
            f"(`benchmarks/ros_transfer.py`; the ROS study in real time); held out: {len(s['held_out_seeds'])} ring "
            f"episodes on {servo}, in process. ros - sim = {p['mean']:+.4f} ± {p['se']:.4f} (paired, standard "
            f"error), ros lower on {p['ros_lower']} of {p['episodes']}. Between the ROS trials, the planner brought "
            f"the robot back to the start pose within {s['return_timeout_s']:g} s "
            f"{st['ros']['trials'] - t['ros_resets']} times; the other {t['ros_resets']} returns did not settle and "
            f"reset the simulated robot. The joints' distance to the start configuration was "
            f"{t['ros_start_error']['median']:.2g} rad at the median, "
            f"{t['ros_start_error']['max']:.2f} rad at most.")
    return table(["tuned", "held-out cost", "success", "contact", "study wall time"], rows) + "\n\n" + \
        paragraph(text)




# --------------------------------------------------------------------------------------------------------------
# bench_broad_phase.json
# --------------------------------------------------------------------------------------------------------------
def broad_phase_steps(r: Results) -> str:
    b = r["bench_broad_phase"]
    rows = [[x["world"], thousands(x["obstacles"]), x["planner"], f"{g3(x['c_step_us'])} us",
             ratio(x["ratio_to_10_slots"])] for x in b["rows"]]
    m = b["machine"]
    return "\n".join([
        table(["world", "sphere slots in use", "planner", "step in C", "/ 10-slot step"], rows), "",
        paragraph(f"`every`: no influence (every slot acts); `broad`: influence {b['influence']:g} m. Both have "
                  f"{thousands(max(x['obstacles'] for x in b['rows']))} sphere slots and a work area of "
                  f"{thousands(b['work_bytes']['broad'])} bytes ({thousands(b['work_bytes']['every'])} without the "
                  f"broad phase); {b['states']} states, {m['cpus']} cores, `{' '.join(m['opt'])}`."), "",
        targets_table([(n, ratio(t["value"]), t["pass"]) for n, t in b["targets"].items()],
                      "`bench_broad_phase.json`")])


def broad_phase_errors(r: Results) -> str:
    b = r["bench_broad_phase"]
    rows = [[f"{e['influence']:g} m", e["params"], e["states"], "C library" if e["source"] == "C" else "tree",
             sci(e["max"]) if e["max"] > 0 else "0", sci(e["median"]) if e["median"] > 0 else "0"]
            for e in b["errors"]]
    return table(["influence", "parameters", "states", "from", "largest error", "median error"], rows)


def broad_phase_episodes(r: Results) -> str:
    b = r["bench_broad_phase"]
    rows = []
    for e in b["episodes"]:
        d = e["cost_minus_every"]
        rows.append(["every slot" if e["influence"] is None else f"{e['influence']:g} m", e["scenario"],
                     f"{e['reached']}/{e['episodes']}", str(e["contacts"]), f"{1e3 * e['min_clearance']:.1f} mm",
                     f"{e['cost_mean']:.4f}", "" if e["influence"] is None else f"{d['mean']:+.4f} ({d['max_abs']:.4f})"])
    return table(["influence", "scenario", "reached without contact", "episodes in contact", "least clearance",
                  "mean cost", "cost - every slot: mean (largest)"], rows)


# --------------------------------------------------------------------------------------------------------------
# bench_episode.json, bench_tune_command.json, bench_sampling.json
# --------------------------------------------------------------------------------------------------------------
def episode_engines(r: Results) -> str:
    b = r["bench_episode"]
    rows = [[name, f"{x['identical']}/{x['episodes']}", f"{x['contact_free']}",
             "0" if x["max_cost_difference"] == 0 else sci(x["max_cost_difference"]),
             f"{x['flags_agree']}/{x['episodes']}", f"{x['python_ms']:.1f} ms", f"{x['c_ms']:.1f} ms",
             f"{x['speedup']:.2f}x", verdict(x["pass"])] for name, x in b["rows"].items()]
    m = b["machine"]
    return "\n".join([
        table(["row", "identical to the bit", "contact-free", "largest cost difference", "success and contact agree",
               "Python episode", "C episode", "speed-up", "target"], rows), "",
        paragraph(f"`bench_episode.json`: {b['seeds']} scenario seeds per row, the manual parameters, medians of the "
                  f"episodes' wall times; {m['cpus']} CPUs, load average {m['load_average'][0]:.2f}. Target: costs "
                  f"within {sci(b['cost_tolerance'])} on contact-free episodes and the same success and contact flags "
                  f"on all: {verdict(b['pass'])}.")])


def tune_command(r: Results) -> str:
    b = r["bench_tune_command"]
    m, ratios, met, t = b["median"], b["ratios"], b["met"], b["targets"]
    one, two = m["jobs 1"], m["jobs 2"]
    rows = [["`fabgen tune`, 1 worker: start to exit", f"{one['command_s']:.2f} s",
             f"{ratios['command_1_over_bare_python']:.2f}x the bare Python episodes",
             f"<= {t['command_1_over_bare_python']}x", verdict(met["command_1_over_bare_python"])],
            ["`fabgen tune --jobs 2`: start to exit", f"{two['command_s']:.2f} s",
             f"{ratios['command_2_over_bare_python']:.2f}x the bare Python episodes",
             f"<= {t['command_2_over_bare_python']}x", verdict(met["command_2_over_bare_python"])],
            ["trial loop, 1 worker", f"{one['trial_loop_s']:.2f} s",
             f"{ratios['loop_over_physics']:.2f}x the trials' physics", f"<= {t['loop_over_physics']}x",
             verdict(met["loop_over_physics"])],
            ["start to the first trial, 1 worker", f"{one['first_trial_s']:.2f} s", "", f"<= {t['first_trial_s']} s",
             verdict(met["first_trial_s"])],
            ["`fabgen --help`", f"{ratios['help_s']:.2f} s", "", f"<= {t['help_s']} s", verdict(met["help_s"])]]
    cold = m["cold"]
    rows += [["`fabgen tune`, 1 worker, no kept scenarios: start to exit", f"{cold['command_s']:.2f} s",
              f"{ratios['cold_command_1_over_bare_python']:.2f}x the bare Python episodes", "", ""],
             ["start to the first trial, no kept scenarios", f"{cold['first_trial_s']:.2f} s", "", "", ""]]
    mach = b["machine"]
    return "\n".join([
        table(["measured", "wall", "ratio", "target", "result"], rows), "",
        paragraph(f"`bench_tune_command.json`: medians of {b['rounds']} rounds; {m['trials']} ring trials and "
                  f"{m['validation_episodes']} validation episodes (`--trials {m['trials']}`, the command's other defaults, plots included), as a "
                  f"rerun finds them (fabgen's bytecode compiled, the trials' and validation's scenarios kept, as a first run keeps them); "
                  f"the last two rows: the same one-worker command with nothing kept (`FABGEN_SCENARIO_CACHE=0`, "
                  f"every draw solved as on a first run). The same "
                  f"rounds' {m['episodes']} bare episodes took {m['bare_python_s']:.2f} s in Python and "
                  f"{m['bare_c_s']:.2f} s in C, their physics alone {m['physics_s']:.2f} s (the trials' "
                  f"{m['trial_physics_s']:.2f} s). After the trials, one worker's command took {one['after_trials_s']:.2f} s "
                  f"(the validation, the plots meanwhile, the files), two workers' {two['after_trials_s']:.2f} s; the "
                  f"whole command is {ratios['command_1_over_bare_c']:.2f}x the bare C episodes with one worker and "
                  f"{ratios['command_2_over_bare_c']:.2f}x with two, whose trial loop is "
                  f"{ratios['loop_2_over_physics']:.2f}x the trials' physics. Over the rounds the ratios moved "
                  f"with the machine's speed: two workers' whole command from "
                  f"{min(x['ratios']['command_2_over_bare_python'] for x in b['rounds_measured']):.2f}x to "
                  f"{max(x['ratios']['command_2_over_bare_python'] for x in b['rounds_measured']):.2f}x, one worker's "
                  f"trial loop from {min(x['ratios']['loop_over_physics'] for x in b['rounds_measured']):.2f}x to "
                  f"{max(x['ratios']['loop_over_physics'] for x in b['rounds_measured']):.2f}x. {mach['cpus']} CPUs, "
                  f"{mach['cpu_model']}, load average {mach['load_average'][0]:.2f}.")])


def sampling_cost(r: Results) -> str:
    b = r["bench_sampling"]
    windows = list(next(iter(b["sampling_ms"].values())))
    rows = [[name] + [f"{c[w]:.1f} ms" for w in windows] for name, c in b["sampling_ms"].items()]
    out = [table(["sampler"] + [f"trials {w}" for w in windows], rows), "",
           paragraph(f"`bench_sampling.json`: `study.ask` and the trial's suggestions, in memory, on a cheap "
                     f"objective; a ring episode of the same run takes {b['episode_ms']['c']:.1f} ms in C and "
                     f"{b['episode_ms']['python']:.1f} ms in Python.")]
    if b.get("quality_summary"):
        q = b["quality_summary"]
        out += ["", table(["sampler", "held-out cost", "- fabgen's (paired)", "60-trial study"],
                          [[name, f"{x['held_out_mean']:.4f}",
                            "" if name == "fabgen" else f"{x['paired_difference']:+.4f} +- {x['paired_se']:.4f}",
                            "-" if "ahead" in name else f"{x['study_s']:.1f} s"] for name, x in q.items()]), "",
                paragraph(f"Held out: {b['held_out']} ring seeds from 1000, "
                          f"{len(next(iter(b['quality'].values())))} sampler seeds per row, paired over every (sampler "
                          "seed, held-out seed). Sampling ahead is emulated in one thread here (each next trial asked "
                          "before the current one is told), so its study time is not the tuner's; the whole command's "
                          "table below has that.")]
    return "\n".join(out)


def warm_start(r: Results) -> str:
    b = r["bench_warm_start"]

    def reached(study: dict) -> str:
        return "-" if study["reached"] is None else str(study["reached"])

    rows = []
    for row in b["rows"]:
        s = row["studies"]
        rows.append([f"{row['robot']} {row['scenario']}", " ".join(reached(x) for x in s["cold"]),
                     " ".join(reached(x) for x in s["own"]), f"{row['median_saved']['own']:+g}",
                     f"{' '.join(reached(x) for x in s['transfer'])} ({row['transfer_set'].split(':')[1]})",
                     f"{row['median_saved']['transfer']:+g}"])
    return "\n".join([
        table(["robot, scenario", "cold: its best at trial", "own set: the cold best at trial", "saved (median)",
               "another robot's set (which)", "saved (median)"], rows), "",
        paragraph(f"`bench_warm_start.json`: {b['trials']}-trial studies of each row's scenario at tuning seed "
                  f"{b['scenario_seed']} (the shipped sets were tuned at seed 0), sampler seeds 1 to {b['seeds']}, one "
                  f"number per seed; a warm study's number is the trial (the manual trial is 0, the warm start 1) at "
                  f"which its best cost first reaches the cold study's final best of the same seed, `-` where it does "
                  f"not within {b['trials']} trials (counted as {b['trials']} in the median); saved: the cold study's "
                  f"median minus the warm one's. {b['machine']['cpus']} CPUs.")])


def protocol_sweep(r: Results) -> str:
    b = r["bench_protocol"]
    rows = []
    for row in b["rows"]:
        for c in row["configs"]:
            v = c["vs_best"]
            rows.append([row["scenario"], str(c["episodes"]), str(c["trials"]), f"{c['wall_s']:.0f} s",
                         f"{c['held_out_cost']:.4f}",
                         "best" if f"K{c['episodes']}-N{c['trials']}" == row["best"] else
                         f"{v['mean']:+.4f} +- {v['se']:.4f}",
                         "yes" if c["within_se"] else "no", f"{c['held_out_clean']}/{b['held_out']}",
                         "start" if (c["validation"] or {}).get("is_start") else "tuned"])
    d = b["default"]
    manual = "; ".join(f"{row['scenario']} {row['manual_cost']:.4f}" for row in b["rows"])
    return "\n".join([
        table(["scenario", "K", "trials", "wall", "held-out cost", "- best of the sweep (paired)", "within 1 SE",
               "clean", "best.yaml"], rows), "",
        paragraph(f"`bench_protocol.json`: `fabgen tune --episodes K --trials N --jobs {b['jobs']} --no-warm-start` "
                  f"(the study grown through the budgets), each `best.yaml` and the manual set on {b['held_out']} "
                  f"held-out seeds (paired); clean: episodes that reach the goal without contact; best.yaml: the "
                  f"validation kept the starting set or took a tuned trial. The manual set's held-out cost: {manual}. "
                  f"The default, the cheapest (K, N) within one paired standard error of the best on the most "
                  f"scenarios: K = {d['episodes']}, {d['trials']} trials (within on {d['within_se_on']} of "
                  f"{d['scenarios']}, {d['wall_s']:.0f} s over them). {b['machine']['cpus']} CPUs, "
                  f"{b['total_s'] / 60:.0f} minutes in all.")])


def tune_defaults(r: Results) -> str:
    b = r["tune_defaults"]
    rows = []
    for row in b["rows"]:
        d = row["minus_manual"]
        rows.append([row["scenario"], row["robot"], f"{row['command_s']:.0f} s", str(row["chosen"]),
                     f"{row['manual_cost']:.4f}", f"{row['best_cost']:.4f}",
                     f"{d['mean']:+.4f} +- {d['se']:.4f}", f"{d['lower_on']}/{d['n']}",
                     f"{row['clean']['best.yaml']}/{d['n']} vs {row['clean']['manual']}/{d['n']}",
                     "yes" if row["wins"] else "no"])
    n = len(b["rows"])
    return "\n".join([
        table(["scenario", "robot", "command", "best.yaml", "manual", "best.yaml (held out)",
               "best.yaml - manual (paired)", "lower on", "clean: best.yaml vs manual", "wins by > 1 SE"], rows), "",
        paragraph(f"`tune_defaults.json`: `fabgen tune PLANNER --scenario S` with every other option at its default "
                  f"({b['trials']} trials, K = {b['episodes']}, one worker, the warm start, the validation), timed "
                  f"from start to exit; `best.yaml` and the manual set on {b['held_out']} held-out seeds, paired; "
                  f"clean: episodes that reach the goal without contact. `best.yaml` is at most the manual set's "
                  f"held-out cost on {b['not_worse']} of {n} scenarios, as clean on {b['clean_not_worse']} of {n}, "
                  f"and a tuned set wins by more than the paired standard error on {b['wins']} of {n}. "
                  f"{b['machine']['cpus']} CPUs.")])


def sampler_comparison(r: Results) -> str:
    b = r["bench_samplers"]
    names = [e["sampler"] for e in b["ranking"]]
    rows = []
    for row in b["rows"]:
        for name, e in row["samplers"].items():
            if "not_run" in e:
                rows.append([f"{row['robot']} {row['scenario']}", name, "-", "-", "-", "not run"])
                continue
            d = e.get("minus_tpe")
            rows.append([f"{row['robot']} {row['scenario']}", name,
                         " / ".join(f"{c:.4f}" for c in e["by_checkpoint"]), f"{e['over_manual']:.3f}",
                         f"{e['wall_s']:.1f} s", "" if d is None else f"{d['mean']:+.4f} +- {d['se']:.4f}"])
    ranked = "; ".join(f"{e['sampler']} {e['over_manual']:.3f} ({e['wall_s']:.1f} s a study)" for e in b["ranking"])
    cps = ", ".join(f"{round(f * b['trials'])}" for f in b["checkpoints"])
    return "\n".join([
        table(["robot, scenario", "sampler", f"held-out cost at trials {cps}", "/ manual", "study wall",
               "- tpe at the budget (paired)"], rows), "",
        paragraph(f"`bench_samplers.json`: {b['trials']}-trial studies (K = {b['episodes']}), sampler seeds 1 to "
                  f"{b['seeds']}, one worker; the best trial so far (feasible first) on {b['held_out']} held-out "
                  f"seeds, mean over the sampler seeds; paired over every (sampler seed, held-out seed). Ranking by "
                  f"the held-out cost at the budget over the manual set's, mean over the rows: {ranked}. "
                  f"{len(names)} samplers ran on every row. {b['machine']['cpus']} CPUs.")])


# --------------------------------------------------------------------------------------------------------------
# bench_field.json, perceived.json
# --------------------------------------------------------------------------------------------------------------
def field_bench(r: Results) -> str:
    b = r["bench_field"]
    steps = b["steps_us"]
    clouds = table(["grid", "spacing", "cloud to field", "SciPy's transform alone"],
                   [[f"{c['samples']}^3", f"{1e3 * c['resolution_m']:.1f} mm", f"{g3(c['median_ms'])} ms",
                     f"{g3(c['scipy_transform_median_ms'])} ms"] for c in b["clouds"]])
    grid = b["grid"]["samples"]
    step_rows = table(["step (Panda, C)", "time", "/ 10 sphere slots"],
                      [["10 sphere slots", f"{g3(steps['spheres'])} us", "1.00x"],
                       [f"field samples from a {grid[0]}^3 grid, then the step on them", f"{g3(steps['field'])} us",
                        ratio(steps["field"] / steps["spheres"])],
                       ["field samples alone", f"{g3(steps['samples'])} us", ratio(steps["samples"] / steps["spheres"])]])
    targets = targets_table([(k, ratio(t["value"]) if k.endswith("step") else f"{g3(t['value'])} ms", t["pass"])
                             for k, t in b["targets"].items()], "`bench_field.json`")
    return "\n".join([clouds, "", step_rows, "",
                      paragraph(f"{b['points']} points, the median of {b['repeats']} builds; the steps the smallest of "
                                f"3 medians over {b['rounds']} rounds of 64 states; {b['machine']['cpus']} CPUs."),
                      "", targets])


def perceived(r: Results) -> str:
    p = r["perceived"]
    rows = [[c["world"], c["params"], f"{c['clean']}/{c['episodes']}", f"{c['first_10']['clean']}/10",
             str(c["with_contact"]), f"{1e3 * c['min_clearance_median']:.1f} mm", f"{1e3 * c['min_clearance_min']:.1f} mm",
             f"{c['cost_mean']:.3f}"] for c in p["cases"]]
    seeds = p["seeds"]
    targets = targets_table([(k, str(t["value"]), t["pass"]) for k, t in p["targets"].items()], "`perceived.json`")
    return "\n".join([
        table(["world", "parameters", "reached without contact", "of the first 10", "episodes with contact",
               "smallest clearance (median)", "(minimum)", "mean cost"], rows), "",
        paragraph(f"Seeds {seeds[0]}-{seeds[-1]} ({len(seeds)} held-out seeds), {p['duration_s']:g} s episodes; "
                  f"tuned: `fabgen/tuned/{p['tuned_file']}`; {p['wall_s']:.0f} s of episodes on "
                  f"{p['machine']['cpus']} CPUs."), "", targets])


def broad_phase_sweep(r: Results) -> str:
    b = r["bench_broad_phase_sweep"]
    rows = [[thousands(x["in_use"]), f"{g3(x['every_us'])} us ({ratio(x['every_ratio'])})",
             f"{g3(x['broad_us'])} us ({ratio(x['broad_ratio'])})"] for x in b["rows"]]
    f = b["field"]
    return "\n".join([
        table(["sphere slots in use", "every slot acts", f"broad phase (influence {b['influence']:g} m)"], rows), "",
        paragraph(f"{thousands(b['slots'])} sphere slots compiled; 20 of the spheres in use near the robot (all, below "
                  f"20), the rest over a room; ratios to the 10-slot step of the same run ({g3(b['baseline_us'])} us). "
                  f"A distance field of a cloud on the largest world's sphere surfaces ({f['samples']}^3 grid, sampled and "
                  f"planned in C): "
                  f"{g3(f['us'])} us ({ratio(f['ratio'])}), whatever their number. {b['states']} states, "
                  f"{b['machine']['cpus']} CPUs.")])


#: block name -> its renderer
BLOCKS: dict[str, Callable[[Results], str]] = {
    "field-bench": field_bench, "perceived": perceived, "broad-phase-sweep": broad_phase_sweep,
    "episode-engines": episode_engines, "tune-command": tune_command, "sampling-cost": sampling_cost,
    "warm-start": warm_start, "protocol-sweep": protocol_sweep, "tune-defaults": tune_defaults,
    "sampler-comparison": sampler_comparison,
    "ros-latency": ros_latency, "ros-transfer": ros_transfer, "broad-phase-steps": broad_phase_steps,
    "broad-phase-errors": broad_phase_errors, "broad-phase-episodes": broad_phase_episodes,
    "planner-table": planner_table, "planner-targets": planner_targets, "planner-prose": planner_prose,
    "python-overhead": python_overhead, "work-area": work_area, "build-1000": build_1000,
    "reference-agreement": reference_agreement, "reference-summary": reference_summary,
    "reference-cap": reference_cap, "reference-moving-obstacles": reference_moving_obstacles,
    "reference-moving-goal": reference_moving_goal, "reference-conventions": reference_conventions,
    "sim-summary": sim_summary, "sim-dynamic": sim_dynamic, "contact-pairs": contact_pairs,
    "tune-headline": tune_headline, "tune-table": tune_table, "startup": startup, "physics-step": physics_step,
    "rest-stop": rest_stop, "pruning": pruning, "storage-summary": storage_summary,
    "pareto-table": pareto_table, "pareto-cost": pareto_cost, "pareto-front": pareto_front,
    "scenario-table": scenario_table, "scenario-targets": scenario_targets, "scenario-misses": scenario_misses,
    "arm-trap-table": arm_trap_table, "arm-trap-headline": arm_trap_headline,
    "mobile-headline": mobile_headline, "mobile-table": mobile_table, "mobile-steps": mobile_steps,
    "mobile-misses": mobile_misses, "spheres-table": spheres_table, "spheres-builds": spheres_builds,
    "coverage-table": coverage_table,
    "matrix-panda": matrix_panda, "matrix-table": matrix_table, "matrix-ur": matrix_ur, "matrix-ur3": matrix_ur3,
    "matrix-tiago": matrix_tiago,
    "matrix-slowest": matrix_slowest, "scene-builds": scene_builds, "scene-contact": scene_contact,
    "circle-table": circle_table, "circle-headline": circle_headline,
}


def render(text: str, results: Results, where: str = "text") -> str:
    """``text`` with every block rewritten from ``results``; an unknown block name is a ValueError naming it."""
    def one(m: re.Match) -> str:
        name, body = m.group(1), m.group(2)
        if name not in BLOCKS:
            raise ValueError(f"{where}: unknown numbers block {name!r}; known: {', '.join(sorted(BLOCKS))}")
        new = BLOCKS[name](results)
        new = f"\n{new}\n" if body.startswith("\n") else new
        return f"<!-- numbers: {name} -->{new}<!-- end numbers -->"
    return BLOCK.sub(one, text)


def stale_blocks(path: Path, results: Results) -> list[str]:
    """The blocks of ``path`` whose text differs from what ``results`` renders: ``path: block NAME``."""
    text = path.read_text()
    fresh = BLOCK.findall(render(text, results, str(path)))
    return [f"{path}: block {name} differs from what benchmarks/results renders"
            for (name, old), (_, new) in zip(BLOCK.findall(text), fresh) if old != new]


def check(paths: list[Path], results: Results) -> list[str]:
    """Every stale block of ``paths`` (empty: each generated number matches its results file)."""
    return [problem for p in paths for problem in stale_blocks(p, results)]


def write(paths: list[Path], results: Results) -> list[Path]:
    """Rewrite the blocks of ``paths``; the files that changed."""
    changed = []
    for p in paths:
        text = p.read_text()
        new = render(text, results, str(p))
        if new != text:
            p.write_text(new)
            changed.append(p)
    return changed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check; exit 1 naming each stale block")
    ap.add_argument("--results", default=str(RESULTS), help="folder of the results files [benchmarks/results]")
    ap.add_argument("files", nargs="*", help="markdown files [README.md and docs/*.md]")
    args = ap.parse_args()
    paths = [Path(f) for f in args.files] or documents()
    results = Results(Path(args.results))
    if args.check:
        problems = check(paths, results)
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print("run python scripts/docs_numbers.py to regenerate them", file=sys.stderr)
        return 1 if problems else 0
    for p in write(paths, results):
        print(f"rewrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
