"""The README's set-up commands are the ones CI runs, and its links and pictures exist."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

FIRST_COMMANDS = ['pip install . && pcpg demo', 'pip install ".[test]" && pytest']


def code_commands(text: str) -> list[str]:
    """Commands in the fenced code blocks (shell blocks only), in order; comments and blank lines
    skipped, a leading ``$ `` removed."""
    out = []
    for lang, body in re.findall(r"^```([\w-]*)\n(.*?)^```", text, flags=re.M | re.S):
        if lang not in ("", "sh", "bash", "shell", "console"):
            continue
        for line in body.splitlines():
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            out.append(line[2:] if line.startswith("$ ") else line)
    return out


def test_the_first_two_commands_are_the_setup_commands():
    assert code_commands(README.read_text(encoding="utf-8"))[:2] == FIRST_COMMANDS


def test_the_readme_picture_and_links_exist():
    text = README.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)\)", text)
    local = [t for t in targets if not re.match(r"[a-z]+://", t)]
    assert any(t.startswith("docs/images/") and t.endswith(".png") for t in local)
    for t in local:
        assert (ROOT / t).exists(), f"README links to {t}, which does not exist"


@pytest.mark.parametrize("page", [README, ROOT / "docs" / "methods.md"], ids=["README", "methods"])
def test_the_learning_methods_table_is_the_measured_one(page):
    """The headline table of the README and of docs/methods.md is the one benchmarks/compare.py wrote."""
    text = page.read_text(encoding="utf-8")
    block = re.search(r"<!-- compare_headline:.*?-->\n(.*?)<!-- /compare_headline -->", text, re.S)
    assert block, f"{page.name} has no compare_headline block"
    source = ROOT / "benchmarks" / "results" / "compare_headline.md"
    assert source.exists(), f"{page.name} quotes benchmarks/results/compare_headline.md, which is missing"
    rows = [ln for ln in source.read_text(encoding="utf-8").splitlines() if ln.startswith("|")]
    assert block.group(1).strip().splitlines() == rows, (
        f"the learning-methods table of {page.name} differs from benchmarks/results/compare_headline.md: copy it")


def test_the_rsl_benchmark_table_is_the_measured_one():
    """The rows of the README's repeated-suggestion-learning table are bench_learning.json's."""
    import json

    result = ROOT / "benchmarks" / "results" / "bench_learning.json"
    if not result.exists():
        pytest.skip("benchmarks/results/bench_learning.json is not in this checkout")
    spec = importlib.util.spec_from_file_location("bench_learning", ROOT / "benchmarks" / "bench_learning.py")
    bench_learning = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench_learning)
    markdown_rows = bench_learning.markdown_rows
    text = README.read_text(encoding="utf-8").splitlines()
    for row in markdown_rows(json.loads(result.read_text())["summary"]):
        assert row in text, f"the README's RSL table lacks the measured row {row}"


def test_the_simulation_speed_table_is_the_measured_one():
    """Each row names its case in bench_sim.json; its numbers are that case's median and worst."""
    import json

    text = README.read_text(encoding="utf-8")
    result = ROOT / "benchmarks" / "results" / "bench_sim.json"
    rows = re.findall(r"^\|[^|\n]*\| `(\w+)` \| ([\d.]+) \| ([\d.]+) \|$", text, re.M)
    assert rows, "no simulation speed rows in the README"
    if not result.exists():
        pytest.skip("benchmarks/results/bench_sim.json is not in this checkout")
    cases = json.loads(result.read_text())["results"]
    for case, median, worst in rows:
        r = cases[case]
        assert (median, worst) == (f"{r['real_time_factor_median']:.3g}", f"{r['real_time_factor_worst']:.3g}"), (
            f"README row {case} quotes {median}/{worst}; bench_sim.json says "
            f"{r['real_time_factor_median']:.3g}/{r['real_time_factor_worst']:.3g}")


def test_the_readme_starts_with_them():
    text = README.read_text(encoding="utf-8")
    before = text[: text.index("```")].strip().splitlines()
    assert len(before) == 1 and before[0].startswith("# "), "only the title comes before the set-up commands"


def test_the_command_line_reference_covers_every_command_and_option():
    import argparse

    from pcpg.cli import build_parser

    text = README.read_text(encoding="utf-8")
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        assert f"pcpg {name}" in text, f"README does not describe pcpg {name}"
        for action in p._actions:
            longs = [o for o in action.option_strings if o.startswith("--")]
            if not longs or longs[0] in ("--help", "--quiet", "--verbose"):
                continue
            assert any(f"{o} " in text or f"{o}]" in text or f"{o}`" in text for o in action.option_strings), \
                f"README does not mention pcpg {name} {longs[0]}"


def test_the_real_recordings_table_is_the_measured_one():
    """The README's real-recordings table is the head of benchmarks/results/bench_real.md."""
    text = README.read_text(encoding="utf-8")
    block = re.search(r"<!-- bench_real:.*?-->\n(.*?)<!-- /bench_real -->", text, re.S)
    assert block, "the README has no bench_real block"
    source = (ROOT / "benchmarks" / "results" / "bench_real.md").read_text(encoding="utf-8")
    head = source.split("\n\n")[0].strip().splitlines()
    assert block.group(1).strip().splitlines() == head, (
        "the README's real-recordings table differs from benchmarks/results/bench_real.md: copy it")


def test_the_recording_variants_table_is_the_measured_one():
    """The README's table of recording variants is benchmarks/results/bench_variants.md."""
    text = README.read_text(encoding="utf-8")
    block = re.search(r"<!-- bench_variants:.*?-->\n(.*?)<!-- /bench_variants -->", text, re.S)
    assert block, "the README has no bench_variants block"
    source = (ROOT / "benchmarks" / "results" / "bench_variants.md").read_text(encoding="utf-8")
    assert block.group(1).strip().splitlines() == source.strip().splitlines(), (
        "the README's variants table differs from benchmarks/results/bench_variants.md: copy it")
