"""The graded push test of a robot task's committed robots, in the C engine (float64).

Each robot (a folder with genome.json and robot.xml, as a run's best/ or an exported seed) is
replayed from its robot.xml, with the settings recorded there, for an episode of the task's
`push_test_episode_s` (15 s for the co-evolution's biped, 10 s for experiment A's humanoid):

- once unpushed on its own body and floor (the *nominal* episode), which also gives its
  stride period, two alternating steps: 2 x time alive / steps;
- for each push size (0 included: the draws alone) the same `per_size` episodes: episode j
  changes the root's horizontal velocity by the size towards direction d = j mod D (D
  directions evenly round the circle, d = 0 forward) at time
  episode / 2 + (p / P) x stride period, p = (j + j // D) mod P (so that D x P episodes hold
  every direction at every phase once, and D of them every direction once with the phases
  spread), its links' masses and inertias scaled by draw j of `draws` and the floor's
  friction by draw j too (the same draws for every robot and size).

Each is run at the robot.xml's solver setting ("run") and at MuJoCo's converged setting
("converged": 100 Newton iterations, 50 line-search iterations, the model's tolerance, MuJoCo's
default 1e-8). An episode *survives* when it ends without a fall, stall or divergence and
*walks* as `pinojax.engine.gait.walks` says. `push_report` tabulates and draws them.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

#: The push sizes of the test [m/s]: 0 (the draws alone), then the sizes legged-robot work
#: pushes its robots by.
SIZES_M_S = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5)
#: The solver settings: None is the robot.xml's own, else (Newton iterations, line-search
#: iterations).
SOLVERS = {"run": None, "converged": (100, 50)}
#: The draws' seed: none the evolutions used.
DRAW_SEED = 3000


@dataclasses.dataclass(frozen=True)
class Grid:
    """What each robot is put through: `sizes` [m/s], `per_size` episodes a size over
    `directions` x `phases`, links' masses scaled in [1 - mass_scale, 1 + mass_scale], the
    floor's friction in `friction` (low, high), seeded by `seed`."""

    sizes: tuple[float, ...] = SIZES_M_S
    directions: int = 8
    phases: int = 4
    per_size: int = 32
    mass_scale: float = 0.1
    friction: tuple[float, float] = (0.5, 1.5)
    seed: int = DRAW_SEED
    solvers: tuple[str, ...] = tuple(SOLVERS)

    def check(self) -> None:
        """A one-line ValueError for a grid the test cannot run."""
        if not self.sizes or any(not 0 <= s <= 10 for s in self.sizes):
            raise ValueError("push sizes must be in [0, 10] m/s")
        if self.directions < 1 or self.phases < 1 or self.per_size < 1:
            raise ValueError("directions, phases and episodes a size must be at least 1")
        if not 0 <= self.mass_scale < 1:
            raise ValueError(f"the mass scale must be in [0, 1), got {self.mass_scale}")
        low, high = self.friction
        if not 0 < low <= high:
            raise ValueError(f"the friction range must be 0 < low <= high, got {low}, {high}")
        unknown = [s for s in self.solvers if s not in SOLVERS]
        if unknown or not self.solvers:
            raise ValueError(f"unknown solver {unknown[0] if unknown else ''!r}; choose from "
                             f"{', '.join(SOLVERS)}")

    def direction(self, j: int) -> tuple[float, float]:
        """Unit horizontal direction (x forward, y left) of episode j's push."""
        angle = 2 * math.pi * (j % self.directions) / self.directions
        return (round(math.cos(angle), 12), round(math.sin(angle), 12))

    def phase(self, j: int) -> int:
        """Which of the `phases` push times episode j's push comes at."""
        return (j + j // self.directions) % self.phases


def draws(grid: Grid, nbody: int) -> tuple[np.ndarray, np.ndarray]:
    """(per_size,) friction factors and (per_size, nbody) factors on each body's mass and
    inertia (the world's, body 0, 1): the same for every robot (the friction whatever its
    bodies, the masses for any of `nbody` bodies)."""
    friction = np.random.default_rng(grid.seed).uniform(*grid.friction, grid.per_size)
    masses = np.random.default_rng(grid.seed + 1).uniform(
        1 - grid.mass_scale, 1 + grid.mass_scale, (grid.per_size, nbody))
    masses[:, 0] = 1.0
    return friction, masses


def problem_name(genome: dict) -> str:
    """The registered task of an exported genome.json: experiment A's (by its `gait`) or the
    co-evolution's."""
    from pinojax.problems.pino_controller import GAITS

    name = genome.get("gait")
    if name is None:
        return "coevolution"
    if name not in GAITS:
        raise ValueError(f"a genome of an unknown gait {name!r}")
    return GAITS[name].problem


def members(path: Path) -> list[Path]:
    """The robots of `path`: itself if it holds genome.json and robot.xml; a run folder's
    best/ and seeds/seed-<k>/; else each sub-folder that holds both, in name order. A
    one-line ValueError if there are none."""
    def robot(folder: Path) -> bool:
        return (folder / "genome.json").is_file() and (folder / "robot.xml").is_file()

    path = Path(path)
    if not path.is_dir():
        raise ValueError(f"{path} is not a folder")
    if robot(path):
        return [path]
    found = [path / "best"] if robot(path / "best") else []
    found += sorted(f for f in (path / "seeds").glob("seed-*") if robot(f))
    if not found:
        found = sorted(f for f in path.iterdir() if f.is_dir() and robot(f))
    if not found:
        raise ValueError(f"{path} holds no robot (a folder with genome.json and robot.xml)")
    return found


def _setting(folder: Path, solver: str, episode_s: float | None):
    """(MjModel of folder/robot.xml, its task, the SimConfig of the episode at `solver`)."""
    from pinojax import problems
    from pinojax.engine import mjcf
    from pinojax.engine.sim_config import SimConfig

    genome = json.loads((folder / "genome.json").read_text())
    name = problem_name(genome)
    model = mjcf.load_model(folder / "robot.xml")
    try:
        sim = mjcf.read_settings(model)
    except KeyError:  # an MJCF written before the settings were recorded in it
        sim = dataclasses.replace(SimConfig(), solver_iterations=int(model.opt.iterations),
                                  line_search_iterations=int(model.opt.ls_iterations))
    task = problems.make(dataclasses.replace(problems.presets(name)["default"], sim=sim))
    length = task.push_test_episode_s if episode_s is None else episode_s
    sim = dataclasses.replace(sim, episode_s=length)
    if SOLVERS[solver] is not None:
        iterations, line_search = SOLVERS[solver]
        sim = dataclasses.replace(sim, solver_iterations=iterations,
                                  line_search_iterations=line_search)
    task = problems.make(dataclasses.replace(problems.presets(name)["default"], sim=sim))
    return model, task, sim, np.asarray(genome["genes"])


def episode(job: dict) -> dict:
    """One C-engine episode of `job` (folder, solver, episode_s, and for a pushed one size_m_s,
    time_s, direction, friction, masses): its row (how it ended, distance, head tilt)."""
    from pinojax.engine import gait
    from pinojax.engine.rollout import Push

    model, task, sim, genes = _setting(Path(job["folder"]), job["solver"], job["episode_s"])
    push = None
    if job.get("size_m_s"):
        push = Push(time_s=np.float64(job["time_s"]),
                    velocity_m_s=job["size_m_s"] * np.asarray(job["direction"], np.float64))
    masses = job.get("masses")
    _, tally = task.native_episode(genes, mj_model=model, until_stopped=True, push=push,
                                   friction_scale=float(job.get("friction", 1.0)),
                                   mass_scale=None if masses is None else np.asarray(masses))
    m = tally.metrics
    row = {k: v for k, v in job.items() if k not in ("masses", "folder")}
    row.update(folder=str(job["folder"]), nbody=int(model.nbody),
               episode_length_s=sim.episode_s,
               survived=not (bool(m.fell) or bool(m.stalled) or bool(m.diverged)),
               walks=bool(gait.walks(m, sim)), fell=bool(m.fell), stalled=bool(m.stalled),
               diverged=bool(m.diverged), time_alive_s=float(m.time_alive_s),
               forward_m=float(m.forward_m), steps=int(m.steps),
               head_tilt_max_deg=float(m.tilt_max_deg))
    return row


def stride_period_s(row: dict, fallback_s: float = 1.0) -> float:
    """Two alternating steps of a nominal episode's row [s] (`fallback_s` for a robot that
    took fewer than two), at most a quarter of the episode, so that every push time lies in
    its second half."""
    period = 2 * row["time_alive_s"] / row["steps"] if row["steps"] >= 2 else fallback_s
    return min(period, row["episode_length_s"] / 4)


def nominal_jobs(sets: dict[str, list[Path]], grid: Grid, episode_s) -> list[dict]:
    """The unpushed episode of every robot of `sets` {label: robots} at every solver."""
    return [{"set": label, "folder": str(folder), "member": folder.name, "solver": solver,
             "episode_s": episode_s, "condition": "nominal"}
            for label, robots in sets.items() for folder in robots for solver in grid.solvers]


def pushed_jobs(nominal: list[dict], grid: Grid) -> list[dict]:
    """Every size's `per_size` episodes of each nominal row's robot and solver, its push times
    spread over the stride period measured at the run's solver (or the first solver run)."""
    period = {}
    for row in nominal:
        if row["solver"] == grid.solvers[0] or row["folder"] not in period:
            period[row["folder"]] = stride_period_s(row)
    jobs = []
    for row in nominal:
        nbody = row["nbody"]
        friction, masses = draws(grid, nbody)
        middle = row["episode_length_s"] / 2
        for size in grid.sizes:
            for j in range(grid.per_size):
                jobs.append({
                    "set": row["set"], "folder": row["folder"], "member": row["member"],
                    "solver": row["solver"], "episode_s": row["episode_s"],
                    "condition": "pushed", "size_m_s": float(size), "draw": j,
                    "direction": grid.direction(j), "phase": grid.phase(j),
                    "time_s": middle + grid.phase(j) / grid.phases * period[row["folder"]],
                    "friction": float(friction[j]), "masses": masses[j].tolist()})
    return jobs

