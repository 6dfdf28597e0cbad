"""Every file or folder that the README and the experiment pages name exists."""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *ROOT.glob("docs/*.md"), *ROOT.glob("experiments/*.md"),
                *ROOT.glob("experiments/log/*.md"), ROOT / "experiments" / "results" / "README.md"])

#: A path from the repository's root, or from experiments/ to its results.
NAMED = re.compile(r"(?<![\w./-])((?:experiments|pinojax|tests|notebooks|scripts|docs)/[\w./+-]*"
                   r"|results/(?:A-pino|B-walking|C-fronts|robust|optimizers|refine|perf)"
                   r"(?:/[\w./+-]*)?)")


def named_paths(text: str) -> set[str]:
    """The repository paths written in `text`, without trailing punctuation; a path written
    with a placeholder (`seed-<k>`, `*.json`) or wrapped across lines is not one."""
    found = set()
    for match in NAMED.finditer(text):
        end = text[match.end():match.end() + 1]
        if end and end in "<*{$":
            continue
        found.add(match.group(1).rstrip(".,:;").split("::")[0])
    return found


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_path_a_page_names_exists(page):
    missing = sorted(path for path in named_paths(page.read_text())
                     if not (ROOT / path).exists()
                     and not (ROOT / "experiments" / path).exists())
    assert not missing, f"{page.relative_to(ROOT)} names paths that do not exist: {missing}"


def test_a_missing_path_is_found():
    assert named_paths("see experiments/results/B-walking/nowhere/, and tests/x.py::t.") == {
        "experiments/results/B-walking/nowhere/", "tests/x.py"}
    assert named_paths("each seed-k in experiments/results/A-pino/seeds/seed-<k>/") == set()


def test_the_results_index_lists_every_folder_and_each_run_says_how_it_was_made():
    results = ROOT / "experiments" / "results"
    rows = {}
    for line in (results / "README.md").read_text().splitlines():
        match = re.match(r"\| \[([\w./-]+)/\]", line)
        if match:
            rows[match.group(1)] = line
    runs = sorted(str(p.relative_to(results)) for p in results.glob("*/*") if p.is_dir())
    assert sorted(rows) == runs
    for run in runs:
        made = json.loads((results / run / "run.json").read_text())
        assert {"command", "commit", "machine", "date"} <= set(made), run
        for folder in (results / run).rglob("*"):
            if folder.is_dir():
                assert f"`{folder.relative_to(results / run)}/`" in rows[run], folder
    assert not [p for p in results.rglob("*") if p.suffix in {".py", ".sh"}]


def test_the_readme_is_short_and_its_test_command_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.encode()) <= 12_000
    assert len(re.findall(r"\b20\d\d-\d\d-\d\d\b", readme)) <= 2
    blocks = re.findall(r"```bash\n(.*?)\n```", readme, re.S)
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert blocks[1] == ci
    assert blocks[0].endswith("experiments/coevolve.py --preset quick --out runs/quick")
    for experiment in "ABC":
        assert re.search(rf"^\| {experiment} \| .*`python experiments/\w+\.py ", readme, re.M)
