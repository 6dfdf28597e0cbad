"""Write each committed robot.xml's solver settings into its `<option>`.

    python scripts/robot_xml_options.py           # rewrite what lacks them
    python scripts/robot_xml_options.py --check   # exit 1 if any robot.xml lacks them

A robot.xml exported before `<option>` carried the solver and line-search iterations loads in
plain MuJoCo with MuJoCo's defaults (100 / 50) instead of the run's (1 / 4 by default), and then
walks differently. For every robot.xml under experiments/results this sets `iterations` and
`ls_iterations` (and checks `timestep` and `integrator`) from the config.json of the run that
made it: the nearest config.json above the file, or the run named in RUN_OF (a file that has
both and no committed run config is left as it is). Nothing else in the file changes.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "experiments" / "results"

#: Folders of exported robots whose run folder is elsewhere (results/<experiment>/<run>).
RUN_OF = {"B-walking/walkers": "B-walking/h100_run"}

INTEGRATORS = {"euler": "Euler", "rk4": "RK4", "implicit": "implicit",
               "implicitfast": "implicitfast"}


def run_config(xml: Path) -> dict | None:
    """The `sim` settings of the run that exported `xml` (its config.json), None if no
    config.json of it is committed."""
    folder = xml.parent
    for name, run in RUN_OF.items():
        if folder.is_relative_to(RESULTS / name):
            folder = RESULTS / run
    for parent in [folder, *folder.parents]:
        if (parent / "config.json").is_file():
            config = json.loads((parent / "config.json").read_text())["config"]
            return config["sim"]
        if parent == RESULTS:
            break
    return None


def with_options(text: str, sim: dict, where: Path) -> str:
    """`text` with the run's iterations in its `<option .../>` (one such tag)."""
    (option,) = re.findall(r"<option [^>]*/>", text)
    expected = {"timestep": f"{sim['timestep_s']:.12g}",
                "integrator": INTEGRATORS[sim["integrator"]]}
    for attribute, value in expected.items():
        found = re.search(rf'{attribute}="([^"]*)"', option)
        if found is None or found.group(1) != value:
            raise SystemExit(f"{where}: <option> {attribute} is not the run's {value}")
    settings = {"iterations": sim["solver_iterations"],
                "ls_iterations": sim["line_search_iterations"]}
    new = option
    for attribute, value in settings.items():
        if re.search(rf' {attribute}="', new):
            new = re.sub(rf' {attribute}="[^"]*"', f' {attribute}="{value}"', new)
        else:
            new = re.sub(r"\s*/>$", f' {attribute}="{value}" />', new)
    return text.replace(option, new)


def main(argv: list[str]) -> int:
    check = argv == ["--check"]
    if argv and not check:
        print("usage: python scripts/robot_xml_options.py [--check]", file=sys.stderr)
        return 2
    stale = []
    for xml in sorted(RESULTS.rglob("robot.xml")):
        text, sim = xml.read_text(), run_config(xml)
        if sim is None:
            if not all(f' {a}="' in text for a in ("iterations", "ls_iterations")):
                raise SystemExit(f"{xml}: no config.json of the run that made it")
            continue
        new = with_options(text, sim, xml)
        if new != text:
            stale.append(xml)
            if not check:
                xml.write_text(new)
    for xml in stale:
        print(("lacks its run's solver settings: " if check else "rewrote ")
              + str(xml.relative_to(ROOT)))
    return 1 if check and stale else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
