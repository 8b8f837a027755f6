"""Every published number has a source: the measured figures of README.md and docs/ are rendered from
benchmarks/results/*.json by scripts/docs_numbers.py, and none stands outside its generated blocks."""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
_spec = importlib.util.spec_from_file_location("docs_numbers", ROOT / "scripts" / "docs_numbers.py")
docs_numbers = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(docs_numbers)

#: a measured figure: a time (us, ms, s, min) or size (KiB, MiB, KB, MB, GB) with its number, a ratio such as
#: 0.67x, or a count of successes such as "35 of 40", "35 of the 40" or 9/10
FIGURE = re.compile(r"(?<![\w.])(?:\d[\d ]*(?:\.\d+)?(?:-\d+(?:\.\d+)?)?\s?(?:us|µs|ms|s|min|KiB|MiB|KB|MB|GB)\b(?!/)"
                    r"|\d+(?:\.\d+)?x\b|\b\d+ of (?:the )?\d+\b|\b\d+/\d+\b)")
#: phrases whose figures are settings or limits, not measurements (each with its reason); a figure inside one
#: of these phrases is allowed outside the generated blocks
ALLOWED = {
    "physics step 5 ms (10 substeps)": "the simulation's physics step, a setting",
    "after 10 ms (doubling up to 0.2 s)": "a waiting worker's poll intervals (END_POLL_S, POLL_S), settings",
    "physics step (5 ms)": "the simulation's physics step, a setting",
    "so the 5 ms physics step stays stable": "the simulation's physics step, a setting",
    "per 5 ms step": "the physics step, a setting",
    "5 ms, 10 s of": "the mobile scene test's physics step and ramp length, settings",
    "Episodes last 30 s": "the default episode length, a setting",
    "lasts 30 s (600 control steps of 0.05 s)": "the episode length and control period, settings",
    "default 30 s = 600 steps": "the default episode length, a setting",
    "in the scenarios' 30 s": "the default episode length, a setting",
    "at most 3600 s": "the longest episode a scenario may ask for, a limit",
    "held over the 50 ms control period": "the control period, a setting",
    "1 period (50 ms)": "the proxy's latency, a model value",
    "= 0.05 s": "the control period, a setting",
    "= 20 s at the paper's": "the mobile scenarios' episode length, a setting",
    "in 20 s episodes: at least 8 of 10 must reach the goal": "the matrix test's episode length and its target",
    "in 15 s episodes": "the episode length of a described experiment, a setting",
    "the same 2 s episode": "a test's episode length, a setting",
    "pose after 10 s vs the integral": "the mobile scene test's length, a setting",
    "still alive after 10 s is killed": "the tuner's kill timeout, a setting",
    "grace period (30 s": "the heartbeat and journal-lock grace periods, settings",
    "at most 1 MiB": "the scenario file's size limit",
}


def _prose(path: Path) -> str:
    """The text outside generated blocks, fenced code and inline code, whitespace collapsed."""
    text = docs_numbers.BLOCK.sub(" ", path.read_text())
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"`[^`\n]*`", "``", text)
    return re.sub(r"\s+", " ", text)


def _loose_figures(text: str) -> list[str]:
    allowed = [(m.start(), m.end()) for phrase in ALLOWED for m in re.finditer(re.escape(phrase), text)]
    return [text[max(0, m.start() - 50):m.end() + 20] for m in FIGURE.finditer(text)
            if not any(a <= m.start() and m.end() <= b for a, b in allowed)]


def test_every_generated_block_matches_the_results_files():
    paths = docs_numbers.documents()
    assert ROOT / "README.md" in paths and ROOT / "docs" / docs_numbers.EXPERIMENTS_PAGE in paths
    assert docs_numbers.check(paths, docs_numbers.Results()) == []


def test_every_block_name_is_known_and_every_renderer_is_used():
    used = {name for p in docs_numbers.documents() for name, _ in docs_numbers.BLOCK.findall(p.read_text())}
    assert used == set(docs_numbers.BLOCKS)


def test_check_fails_on_a_number_edited_by_hand(tmp_path):
    copy = tmp_path / "README.md"
    text = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- numbers: planner-table -->.*?<!-- end numbers -->", text, re.S)
    edited_block = re.sub(r"\d+\.\d+ us", "1.23 us", block.group(0), count=1)
    assert edited_block != block.group(0)
    copy.write_text(text.replace(block.group(0), edited_block))
    problems = docs_numbers.check([copy], docs_numbers.Results())
    assert len(problems) == 1 and "planner-table" in problems[0] and str(copy) in problems[0]
    assert docs_numbers.write([copy], docs_numbers.Results()) == [copy] and copy.read_text() == text


def test_check_fails_when_a_results_file_changes(tmp_path):
    results = tmp_path / "results"
    shutil.copytree(docs_numbers.RESULTS, results)
    sim = json.loads((results / "bench_sim.json").read_text())
    sim["rows"][0]["episode_s"] *= 2
    (results / "bench_sim.json").write_text(json.dumps(sim))
    problems = docs_numbers.check([ROOT / "README.md"], docs_numbers.Results(results))
    assert any("sim-summary" in p for p in problems)


def test_an_unknown_block_is_an_error_naming_it():
    with pytest.raises(ValueError, match="no-such-block"):
        docs_numbers.render("<!-- numbers: no-such-block -->x<!-- end numbers -->", docs_numbers.Results(), "t.md")


def test_the_scanner_finds_measured_figures():
    found = _loose_figures("takes 12 ms and 8.6 MB, 0.67x the old one, 35 of 40 seeds, 3/10 and 35 of the 40")
    assert len(found) == 6


def test_no_measured_figure_outside_the_generated_blocks():
    loose, used = [], set()
    for path in docs_numbers.documents():
        if path.name == docs_numbers.EXPERIMENTS_PAGE:   # written by `fabgen experiments` from what it measured
            continue
        text = _prose(path)
        loose += [f"{path.relative_to(ROOT)}: ...{c}..." for c in _loose_figures(text)]
        used |= {phrase for phrase in ALLOWED if phrase in text}
    assert loose == [], "measured figures outside <!-- numbers: NAME --> blocks:\n" + "\n".join(loose)
    assert used == set(ALLOWED), f"allow-list entries no document has: {set(ALLOWED) - used}"
