"""The shape of the package: no import cycles, generic modules that import neither the engine
nor a task and name no robot quantity, small modules, and a new task that is a new package plus
one registry line."""

import ast
import csv
import json
import re
import sys
import textwrap
from pathlib import Path

import pytest

from pinojax import cli, problems

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import import_cycles  # noqa: E402


def test_pinojax_has_no_import_cycle(capsys):
    assert import_cycles.main([str(ROOT / "pinojax")]) == 0
    assert "0 cycle(s)" in capsys.readouterr().out


def test_the_cycle_check_finds_a_deferred_import_cycle(tmp_path, capsys):
    package = tmp_path / "loop"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from loop import b\n")
    (package / "b.py").write_text("def f():\n    from loop.a import g\n")
    (package / "c.py").write_text("import loop.a\n")  # imports a, no cycle
    assert import_cycles.main([str(package)]) == 1
    assert "cycle: loop.a <-> loop.b" in capsys.readouterr().out


#: Words of a robot's body and gait that only the tasks and the engine may use (also as the
#: start of a longer word: walks, gaits, qpos0).
ROBOT_WORDS = ("biped", "gait", "walk", "filmstrip", "stride", "qpos", "upper_body", "thigh",
               "shank", "lengths_m")
#: The generic modules: the evolution loop, its settings, command line, cache and files.
GENERIC = ("evolve.py", "config.py", "cli.py", "_tyro.py", "_fields.py", "_faults.py",
           "_stops.py", "jax_setup.py", "program_cache.py", "runner/**/*.py", "io/**/*.py",
           "ga/**/*.py")


def _generic_files() -> list[Path]:
    return sorted({f for pattern in GENERIC for f in (ROOT / "pinojax").glob(pattern)})


def _params(files) -> list:
    """`files` as pytest params, each named by its path in the package."""
    return [pytest.param(f, id=str(f.relative_to(ROOT / "pinojax"))) for f in files]


def _docstrings(tree) -> set[int]:
    """ids of the string statements of `tree` that document (docstrings and attribute
    docstrings: a string standing alone as a statement)."""
    return {id(node.value) for node in ast.walk(tree) if isinstance(node, ast.Expr)
            and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)}


def _names_and_strings(tree) -> list[tuple[int, str]]:
    """(line, text) of every identifier and string of the code of `tree`, documentation and
    comments aside."""
    documented = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            found.append((node.lineno, node.id))
        elif isinstance(node, ast.Attribute):
            found.append((node.lineno, node.attr))
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            found.append((node.lineno, node.name))
        elif isinstance(node, ast.arg):
            found.append((node.lineno, node.arg))
        elif isinstance(node, ast.keyword) and node.arg:
            found.append((node.value.lineno, node.arg))
        elif isinstance(node, ast.alias):
            found.append((node.lineno, node.asname or node.name))
        elif (isinstance(node, ast.Constant) and isinstance(node.value, str)
              and id(node) not in documented):
            found.append((node.lineno, node.value))
    return found


def _imports(tree) -> set[str]:
    """The pinojax modules `tree` imports (at the top or inside a function), as dotted names:
    `from pinojax.x import y` counts as pinojax.x.y."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out |= {f"{node.module}.{alias.name}" for alias in node.names}
    return {name for name in out if name.startswith("pinojax")}


def test_the_guard_covers_every_generic_module():
    names = {str(f.relative_to(ROOT / "pinojax")) for f in _generic_files()}
    assert {"evolve.py", "config.py", "cli.py", "program_cache.py", "runner/loop.py",
            "io/results.py", "io/checkpoint.py", "ga/algorithms.py", "ga/strategies.py"} <= names


@pytest.mark.parametrize("path", _params(_generic_files()))
def test_a_generic_module_imports_neither_the_engine_nor_a_task(path):
    """Only the command line reaches the task registry (pinojax.problems), and no generic module
    the engine or a task package (pinojax.problems.<task>)."""
    imported = _imports(ast.parse(path.read_text()))
    registry = {"pinojax.problems", "pinojax.problems.make", "pinojax.problems.presets"}
    refused = sorted(name for name in imported if name.startswith("pinojax.engine")
                     or (name.startswith("pinojax.problems")
                         and not (path.name == "cli.py" and name in registry)))
    assert refused == []


@pytest.mark.parametrize("path", _params(_generic_files()))
def test_a_generic_module_names_no_robot_quantity(path):
    found = [f"{line}: {text!r}" for line, text in _names_and_strings(ast.parse(path.read_text()))
             for word in ROBOT_WORDS if re.search(rf"(?<![a-z]){word}", text.lower())]
    assert found == []


def test_the_word_guard_reads_code_not_documentation():
    tree = ast.parse('"""A biped."""\ndef f(gait):\n    """walks"""\n    return "stride"\n')
    texts = [text for _, text in _names_and_strings(tree)]
    assert "gait" in texts and "stride" in texts and "A biped." not in texts
    assert "walks" not in texts


#: The most lines of one module and of one function in pinojax/.
MODULE_LINES, FUNCTION_LINES = 400, 80


@pytest.mark.parametrize("path", _params(sorted((ROOT / "pinojax").rglob("*.py"))))
def test_no_module_is_over_400_lines_nor_a_function_over_80(path):
    text = path.read_text()
    long = [f"{node.name}: {node.end_lineno - node.lineno + 1} lines"
            for node in ast.walk(ast.parse(text))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > FUNCTION_LINES]
    assert len(text.splitlines()) <= MODULE_LINES, f"{len(text.splitlines())} lines"
    assert long == []


TASK = '''
"""A task of its own: minimize the squared distance of three genes to 0.25."""
import dataclasses
import json

import jax.numpy as jnp
import numpy as np

from pinojax.config import GAConfig, RunConfig
from pinojax.genome import GenomeLayout, Segment
from pinojax.problems import Problem


class Quadratic(Problem):
    name = "demo_quadratic"
    genome = GenomeLayout((Segment("x", 3, 0.0, 1.0, "-", "the point"),))
    objectives = ("closeness",)
    hypervolume_reference = (-3.0,)

    def evaluate(self, population, conditions=None):
        return jnp.sum((population - 0.25) ** 2, axis=-1)

    def fitness(self, metrics):
        return -metrics[:, None]

    def summary(self, fitness, metrics, population):
        return {"demo/closest": jnp.min(metrics)}

    def memory_bytes(self, count):
        return 64 * count

    def write_solution(self, folder, genes, fitness, *, seed):
        folder.mkdir(parents=True, exist_ok=True)
        best = {"fitness": float(np.asarray(fitness)[0]), "objective": "closeness",
                "seed": seed, "genes": np.asarray(genes).tolist()}
        (folder / "genome.json").write_text(json.dumps(best))
        return best

    def summary_lines(self, best):
        return [f"closest point {best['genes']}"]


def make(config):
    return Quadratic()


def presets(name):
    base = RunConfig(problem=name, objectives=("closeness",), generations=4,
                     ga=GAConfig(population_size=8, selection="tournament"), sim=None,
                     preset="default")
    return {"default": base, "quick": dataclasses.replace(base, generations=3, preset="quick")}
'''


@pytest.fixture
def demo_task(tmp_path, monkeypatch):
    """The task package above, on the path and registered as demo_quadratic."""
    package = tmp_path / "demo_task"
    package.mkdir()
    (package / "__init__.py").write_text(textwrap.dedent(TASK))
    monkeypatch.syspath_prepend(str(tmp_path))
    problems.register("demo_quadratic", "demo_task:make", presets="demo_task:presets")
    yield "demo_quadratic"
    problems._REGISTRY.pop("demo_quadratic", None)
    problems._PRESETS.pop("demo_quadratic", None)


def test_a_new_task_is_a_package_and_one_registry_line(demo_task, tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.coevolve_main(["--problem", "demo_quadratic", "--preset", "quick",
                              "--out", str(out), "--no-progress", "--no-render"]) == 0
    config = json.loads((out / "config.json").read_text())["config"]
    assert config["problem"] == "demo_quadratic"
    assert config["sim"] is None  # a task without a simulation has no simulation settings
    assert config["generations"] == 3 and config["ga"]["population_size"] == 8
    history = (out / "history.csv").read_text().splitlines()
    assert "demo/closest" in history[0] and len(history) == 1 + 3
    best = json.loads((out / "best" / "genome.json").read_text())
    assert len(best["genes"]) == 3 and best["fitness"] <= 0
    assert "closest point" in capsys.readouterr().out


def test_a_task_without_a_simulation_has_no_simulation_flags(capsys):
    """The command line is the task's: the test functions' presets have no simulation
    settings, so a simulation flag is refused in one line and --help lists none; a robot task
    given no simulation settings says so in one line."""
    from pinojax.config import RunConfig
    from pinojax.engine.sim_config import SimConfig

    with pytest.raises(SystemExit) as exit_:
        cli.coevolve_main(["--problem", "sphere", "--timestep-s", "0.01", "--generations", "1"])
    assert exit_.value.code == 2
    error = capsys.readouterr().err.strip()
    assert len(error.splitlines()) == 1 and "--timestep-s" in error
    with pytest.raises(SystemExit):
        cli.coevolve_main(["--problem", "sphere", "--help"])
    help_text = capsys.readouterr().out
    assert "--pop" in help_text and "--timestep-s" not in help_text
    with pytest.raises(SystemExit):
        cli.coevolve_main(["--help"])
    assert "--timestep-s" in capsys.readouterr().out  # the co-evolution simulates
    with pytest.raises(ValueError, match="needs simulation settings"):
        problems.make(RunConfig(problem="coevolution", objectives=("walk",)))
    with pytest.raises(ValueError, match="does not vary the floor friction"):
        problems.make(RunConfig(problem="coevolution", objectives=("walk",),
                                sim=SimConfig(friction_scale_min=0.5)))


def test_the_loop_reports_progress_through_a_callback(demo_task, tmp_path):
    from pinojax import runner

    config = problems.presets(demo_task)["quick"]
    seen = []
    runner.run(config, tmp_path / "run", problem=problems.make(config), progress=False,
               progress_fn=lambda generation, rows: seen.append((generation, rows)),
               log=lambda *args: None)
    assert [generation for generation, _ in seen] == [1, 2, 3]
    assert all(len(rows) == 1 and "demo/closest" in rows[0] for _, rows in seen)
    with open(tmp_path / "run" / "history.csv", newline="") as f:  # the rows it was given
        written = [float(row["demo/closest"]) for row in csv.DictReader(f)]
    assert written == pytest.approx([rows[0]["demo/closest"] for _, rows in seen])


def test_progress_in_a_log_is_lines_not_frames():
    from pinojax.runner import ProgressLines

    lines = []
    bar = ProgressLines(0, 25, lines.append)
    for _ in range(25):
        bar.set_postfix_str("best 1.000")
        bar.update(1)
    assert lines[0] == "generation 2/25: best 1.000"
    assert lines[-1] == "generation 25/25: best 1.000" and len(lines) == 13
    assert not any("\r" in line for line in lines)


@pytest.mark.parametrize("name", ["coevolution", "pino_controller"])
def test_the_robot_tasks_share_one_base(name):
    from pinojax.config import RunConfig
    from pinojax.problems.robot import RobotProblem

    preset = problems.presets(name)["default"]
    problem = problems.make(preset)
    assert isinstance(problem, RobotProblem)
    assert problem.replays[0] == "alone"
    assert problem.hypervolume_reference == (0.0,) * len(problem.objectives)


def test_the_paper_body_task_evolves_the_controller_on_the_papers_body():
    """`coevolution_paper_body`: every genome has the paper's body, in MJX and in the C
    engine's replay, and its runs cannot be resumed as co-evolution runs."""
    import jax
    import numpy as np

    from pinojax.config import RunConfig
    from pinojax.problems import coevolution
    from pinojax.engine.sim_config import SimConfig

    sim = SimConfig(episode_s=0.01)
    body = problems.make(RunConfig(problem="coevolution_paper_body", objectives=("walk",),
                                     sim=sim))
    free = problems.make(RunConfig(problem="coevolution", objectives=("walk",), sim=sim))
    assert body.genome.size == free.genome.size
    genes = np.asarray(jax.random.uniform(jax.random.key(0), (4, body.genome.size)))
    np.testing.assert_allclose(np.asarray(jax.vmap(body.lengths)(genes)),
                               np.tile(coevolution.PAPER_BODY_M, (4, 1)), atol=1e-12)
    assert not np.allclose(np.asarray(jax.vmap(free.lengths)(genes))[:, 1], 0.1309)
    assert body.fingerprint()["genome"] != free.fingerprint()["genome"]
    # The C engine's replay decodes with the task's own genome: another body, another start.
    _, ours = body.native_episode(genes[0], steps=2)
    _, theirs = free.native_episode(genes[0], steps=2)
    assert not np.allclose(ours.metrics.com_start_m, theirs.metrics.com_start_m)


def _random_search():
    """An algorithm of a test's own: every generation a fresh uniform population, counting its
    steps in its state."""
    import jax
    import jax.numpy as jnp

    from pinojax.ga.algorithms import Algorithm
    from pinojax.ga.bred import Bred

    def init(population_size, genome_size, num_objectives, dtype, ga):
        return {"steps": jnp.zeros((), jnp.int32)}

    def step(key, state, fitness, ga):
        population = jax.random.uniform(key, state.population.shape, state.population.dtype)
        return Bred(fitness, population, {"steps": state.archive["steps"] + 1}, fitness)

    return Algorithm("random_search", init, step)


def test_the_loop_takes_an_algorithm_object_and_carries_its_state(demo_task, tmp_path):
    """`runner.run(config, out, algorithm=...)` breeds with the object given: its state is
    checkpointed and resumed, config.json records its name, and one that the config does not
    name is refused."""
    import dataclasses

    from pinojax import runner
    from pinojax.io.checkpoint import Checkpointer

    search = _random_search()
    config = problems.presets(demo_task)["quick"]
    config = dataclasses.replace(config, ga=dataclasses.replace(config.ga,
                                                                algorithm="random_search"))
    folder = tmp_path / "run"
    quiet = dict(progress=False, log=lambda *args: None)
    runner.run(config, folder, problem=problems.make(config), algorithm=search, **quiet)
    assert json.loads((folder / "config.json").read_text())["config"]["ga"]["algorithm"] \
        == "random_search"
    runner.run(dataclasses.replace(config, generations=5), folder,
               problem=problems.make(config), algorithm=search, resume=True, **quiet)
    template = runner.initial_state(config, problems.make(config), search)
    metadata = config.fingerprint(problems.make(config).fingerprint())
    generation, state = Checkpointer(folder, metadata).restore(template)
    assert generation == 5 and int(state.archive["steps"][0]) == 5
    with pytest.raises(ValueError, match="the algorithm given is 'random_search', the config "
                                         "names 'ga'"):
        other = problems.presets(demo_task)["quick"]
        runner.run(other, tmp_path / "other", problem=problems.make(other), algorithm=search,
                   **quiet)
    with pytest.raises(ValueError, match="unknown algorithm 'random_search'"):
        # by name: not registered
        runner.run(config, tmp_path / "unregistered", problem=problems.make(config), **quiet)


def test_each_seed_may_start_from_a_population_of_its_own(tmp_path):
    """`--initial-population` with genes (seeds, N, G): seed k's first generation is its own N
    rows repeated to the population size; genes (N, G) start every seed alike; a file of
    another number of seeds is a one-line error."""
    import dataclasses

    import numpy as np

    from pinojax import runner
    from pinojax.config import GAConfig, RunConfig
    from pinojax.io import results

    config = RunConfig(problem="sphere", sim=None, objectives=("f",), seeds=3,
                       ga=GAConfig(population_size=4))
    problem = problems.make(config)
    own = np.random.default_rng(0).uniform(0, 1, (3, 2, problem.genome.size))
    path = tmp_path / "population.json"
    results.write_population(path, own, problem.genome)
    state = runner.initial_state(dataclasses.replace(config, initial_population=str(path)),
                                 problem)
    population = np.asarray(state.population)
    assert population.shape == (3, 4, problem.genome.size)
    for seed in range(3):
        np.testing.assert_allclose(population[seed], own[seed][[0, 1, 0, 1]], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(state.best_genome), own[:, 0], rtol=1e-6)
    results.write_population(path, own[0], problem.genome)
    shared = np.asarray(runner.initial_state(
        dataclasses.replace(config, initial_population=str(path)), problem).population)
    assert np.all(shared == shared[:1])
    results.write_population(path, own[:2], problem.genome)
    with pytest.raises(ValueError, match="holds the populations of 2 seeds; the run has 3"):
        runner.initial_state(dataclasses.replace(config, initial_population=str(path)), problem)


def test_a_factory_that_makes_no_problem_is_refused():
    """A plug-in factory must return a `Problem` subclass: the loop reads its members, with the
    base's defaults, instead of probing for them."""
    from pinojax.config import RunConfig

    with pytest.raises(ValueError, match="made a RunConfig, not a problem"):
        problems.make(RunConfig(problem="copy:copy", objectives=("f1",)))
