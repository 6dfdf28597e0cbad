"""The notebooks run top to bottom (nbclient, a fresh kernel each) with tiny settings.

Each runs in a temporary working directory; both make a tiny run there (population 8,
2 generations, 0.3 s episodes). They share the test run's JAX compilation cache folder, so the
second one loads the compiled generation step instead of compiling it again.
"""

from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # separate processes: deselect with -m "not slow"

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
TINY_SETTINGS = {"PINOJAX_NB_POPULATION": "8", "PINOJAX_NB_GENERATIONS": "2",
                 "PINOJAX_NB_EPISODE_S": "0.3"}
CELL_TIMEOUT_S = 300


@pytest.fixture(scope="module")
def environment():
    """Tiny settings in the environment kernels inherit (with the run's compilation cache)."""
    with pytest.MonkeyPatch.context() as patch:
        for name, value in TINY_SETTINGS.items():
            patch.setenv(name, value)
        patch.delenv("PINOJAX_NB_RUN_DIR", raising=False)
        yield patch


def execute(name: str, cwd: Path):
    """Run notebooks/<name>.ipynb in `cwd`; a cell's error fails the test with its traceback."""
    notebook = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    nbclient.NotebookClient(notebook, timeout=CELL_TIMEOUT_S, kernel_name="python3",
                            resources={"metadata": {"path": str(cwd)}}).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    return notebook, outputs


def _non_empty(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 1000


def test_explore_notebook(environment, tmp_path):
    _, outputs = execute("explore", tmp_path)
    run = tmp_path / "runs" / "explore"
    for name in ("best/genome.json", "best/replay.json", "videos/best.mp4",
                 "figures/filmstrip.png", "figures/joints.png", "figures/fitness.png"):
        assert _non_empty(run / name) or name.endswith(".json") and (run / name).is_file(), name
    html = [o.data["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert any("<video" in h and "base64" in h for h in html)  # the video, embedded
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 4  # still, fitness, filmstrip, joints
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "native replay" in text and "total mass" in text


def test_paper_figures_notebook_makes_a_tiny_run_when_none_exists(environment, tmp_path):
    environment.setenv("PINOJAX_NB_RUN_DIR", str(tmp_path / "paper"))
    _, outputs = execute("paper_figures", tmp_path)
    figures = tmp_path / "paper" / "paper_figures"
    for name in ("fig7_fitness.png", "fig8_filmstrip.png", "fig9_joints.png", "morphology.png"):
        assert _non_empty(figures / name), name
    assert len([o for o in outputs if "image/png" in o.get("data", {})]) == 4
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "making a tiny one" in text and "paper (m)" in text
