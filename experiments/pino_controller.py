"""Experiment A: evolve a walking controller (eq. 1) for the PINO-like humanoid, then compare it
with a hand-designed gait over perturbed starts.

    python experiments/pino_controller.py --preset quick --out runs/pino_quick
    python experiments/pino_controller.py --preset paper --out runs/pino      # table 1
    python experiments/pino_controller.py --resume runs/pino                 # continue exactly
    python experiments/pino_controller.py --compare-only runs/pino           # the comparison
    python experiments/pino_controller.py --hand-search --out hand.json      # the reference gait

A run is `coevolve --problem pino_controller --objectives pino --episode-s 10` (the same run
folder, progress, checkpoints, exact resume, `python -m pinojax show`) with table 1's GA:
crossover 0.9, mutation 0.02, and for `paper` population 100 and 300 generations; any other
coevolve flag may follow. When it has finished, the best evolved controller and the hand-designed
gait (`pinojax.problems.pino_controller.hand_designed_params`) are each simulated from the same
`--starts` perturbed starts (a push of `--push-m-s` in a random direction at a random time
between 30 % and 80 % of the episode, the floor's friction scaled uniformly in 0.5-1.5), and
comparison.csv (mean, standard deviation and quartiles of every metric per gait),
comparison.json (every start) and figures/comparison.png are written into the run folder.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

#: Flags every run of this experiment starts from (table 1 and eq. 2 over 10 s).
BASE_FLAGS = ["--problem", "pino_controller", "--objectives", "pino", "--episode-s", "10",
              "--crossover-rate", "0.9", "--mutation-rate", "0.02"]
PRESET_FLAGS = {
    "paper": ["--pop", "100", "--generations", "300"],
    "quick": ["--pop", "16", "--generations", "6", "--checkpoint-every", "2"],
}
METRICS = (("time_walked_s", "time walked (s)"), ("distance_m", "distance (m)"),
           ("head_tilt_max_deg", "head tilt, max (deg)"),
           ("angular_velocity_integral_rad", "upper-body angular velocity integral (rad)"),
           ("energy_j", "energy (J)"), ("fitness_eq2", "eq. 2 fitness"))


def _take(argv: list[str], flag: str, default=None, has_value=True):
    """Remove `flag` (and its value) from argv; return the value (or True), else default."""
    if flag not in argv:
        return default
    i = argv.index(flag)
    if not has_value:
        del argv[i]
        return True
    if i + 1 >= len(argv):
        raise SystemExit(f"pino_controller: error: {flag} needs a value")
    value = argv[i + 1]
    del argv[i:i + 2]
    return value


def compare(run_dir: Path, starts: int, push_m_s: float, seed: int = 0, log=print) -> dict:
    """Simulate the run's best controller and the hand-designed gait from the same perturbed
    starts and write comparison.csv, comparison.json and figures/comparison.png."""
    import jax

    from pinojax.config import RunConfig
    from pinojax.io import results
    from pinojax.problems import pino_controller as pc

    config = RunConfig.load(run_dir)
    problem = pc.make(config)
    best = results.load_best(run_dir)
    gaits = {"evolved": np.asarray(best["genes"]),
             "hand-designed": pc.encode(pc.hand_designed_params())}
    perturbation = problem.perturbations(jax.random.key(seed), starts, push_m_s)
    measured = problem.compare(gaits, perturbation)
    rows = []
    for gait, values in measured.items():
        for name, _ in METRICS:
            v = np.asarray(values[name], float)
            rows.append({"gait": gait, "metric": name, "mean": v.mean(), "std": v.std(),
                         "q25": np.quantile(v, 0.25), "median": np.median(v),
                         "q75": np.quantile(v, 0.75), "starts": len(v)})
        rows.append({"gait": gait, "metric": "falls", "mean": float(np.mean(values["fell"])),
                     "std": float(np.std(values["fell"])), "q25": "", "median": "", "q75": "",
                     "starts": len(values["fell"])})
    with (run_dir / "comparison.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (run_dir / "comparison.json").write_text(json.dumps({
        "starts": starts, "push_m_s": push_m_s, "friction_scale": [0.5, 1.5], "seed": seed,
        "push_time_s": np.asarray(perturbation.push.time_s).tolist(),
        "friction": np.asarray(perturbation.friction_scale).tolist(),
        "gaits": {g: {k: np.asarray(v).tolist() for k, v in m.items()}
                  for g, m in measured.items()}}, indent=1))
    _plot(measured, run_dir / "figures" / "comparison.png", starts, push_m_s)
    for row in rows:
        if row["metric"] in ("time_walked_s", "distance_m", "head_tilt_max_deg", "falls"):
            log(f"{row['gait']:>14}  {row['metric']:<22} mean {row['mean']:.3f}  "
                f"std {row['std']:.3f}")
    log(f"wrote {run_dir / 'comparison.csv'} and {run_dir / 'figures' / 'comparison.png'}")
    return measured


def _plot(measured: dict, path: Path, starts: int, push_m_s: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(1, len(METRICS), figsize=(2.2 * len(METRICS), 2.8))
    names = list(measured)
    for ax, (metric, label) in zip(axes, METRICS):
        ax.boxplot([np.asarray(measured[g][metric], float) for g in names], widths=0.6)
        ax.set_xticks(range(1, len(names) + 1), names, rotation=20, fontsize=7)
        ax.set_title(label, fontsize=8)
        ax.tick_params(labelsize=7)
    figure.suptitle(f"evolved vs hand-designed gait, {starts} perturbed starts "
                    f"(push {push_m_s} m/s, friction 0.5-1.5x)", fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    plt.close(figure)


#: The search grid. A first, coarser one (0.8-1.25 Hz, sway 0.05-0.1, stride 0.1-0.2, knee
#: 0.1-0.2 rad) found no gait that stays up for 3 s: every stride of 0.1 rad or more tipped
#: the robot within 2.4 s. This one is finer and smaller (108 gaits, 36 s on the 2-core CPU).
GRID = {"step_hz": (0.6, 1.0, 1.5), "sway_rad": (0.0, 0.02, 0.04),
        "stride_rad": (0.0, 0.04, 0.08), "knee_rad": (0.0, 0.05),
        "stride_phase_rad": (1.5707963267948966, 4.71238898038469)}


def hand_search(out: Path | None, log=print, grid: dict = GRID) -> dict:
    """The small search behind the hand-designed gait's defaults: every combination of the
    grid below, unperturbed, for 10 s in the C engine (with eq. 1 and the PD law written out
    in NumPy, fast on a CPU); the best is the one that walks farthest forward among those that
    stay up longest (time walked to 0.1 s, then forward distance). The chosen gait is then
    scored in MJX like any genome."""
    import itertools

    import mujoco

    from pinojax import replay, rollout
    from pinojax.config import SimConfig
    from pinojax.problems import pino_controller as pc

    sim = SimConfig(episode_s=pc.EPISODE_S, push_max_m_s=0.0)
    problem = pc.problem_for(sim, ("pino",))
    layout, spec = problem.layout, problem.robot.spec
    kp, kd = spec.pd_gains()
    limit = spec.torque_limits_nm()
    model = rollout.with_options(problem.mj_model, sim)
    walking = problem.walking_index
    table = []
    for values in itertools.product(*grid.values()):
        combo = dict(zip(grid, values))
        p = pc.hand_designed_params(**combo)
        a, b = np.asarray(p.sin_gain_rad_s), np.asarray(p.cos_gain_rad_s)
        p1, p2, w = np.asarray(p.sin_phase_rad), np.asarray(p.cos_phase_rad), float(p.frequency_rad_s)
        data = replay.initial_state_native(model, layout, problem.posture_rad, np.zeros(2),
                                           sim.initial_penetration_m)
        start_x = data.subtree_com[layout.root_body][0]
        targets = problem.posture_rad.copy()
        base = problem.posture_rad[walking]
        time_walked = sim.episode_s
        for _ in range(sim.control_steps):
            t = data.time
            targets[walking] = (base + a / w * (np.cos(p1) - np.cos(w * t + p1))
                                + b / w * (np.sin(w * t + p2) - np.sin(p2)))
            q, v = data.qpos[layout.joint_qpos], data.qvel[layout.joint_dof]
            data.ctrl[:] = np.clip(kp * (targets - q) - kd * v, -limit, limit)
            mujoco.mj_step(model, data)
            fell, diverged = replay.native_health(model, data, layout, sim)
            if fell or diverged:
                time_walked = float(data.time)
                break
        forward = float(data.subtree_com[layout.root_body][0] - start_x)
        table.append({**combo, "time_walked_s": time_walked, "forward_m": forward})
    table.sort(key=lambda r: (-round(r["time_walked_s"], 1), -r["forward_m"]))
    for row in table[:10]:
        log(json.dumps(row))
    if out:
        Path(out).write_text(json.dumps({"grid": grid, "ranked": table}, indent=1))
    return table[0]


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    starts = int(_take(argv, "--starts", 20))
    push_m_s = float(_take(argv, "--push-m-s", 0.1))
    if _take(argv, "--hand-search", False, has_value=False):
        out = _take(argv, "--out")
        hand_search(Path(out) if out else None)
        return 0
    only = _take(argv, "--compare-only")
    if only:
        compare(Path(only), starts, push_m_s)
        return 0
    from pinojax import cli

    if "--resume" in argv:
        run_dir = Path(argv[argv.index("--resume") + 1])
        flags = argv
    else:
        preset = _take(argv, "--preset", "paper")
        if preset not in PRESET_FLAGS:
            raise SystemExit(f"pino_controller: error: unknown preset {preset!r}; choose one of "
                             f"{', '.join(PRESET_FLAGS)}")
        flags = BASE_FLAGS + PRESET_FLAGS[preset] + argv
        run_dir = Path(_take(list(flags), "--out", f"runs/pino_{preset}"))
        if "--out" not in flags:
            flags += ["--out", str(run_dir)]
    status = cli.coevolve_main(flags)
    if status == 0 and (run_dir / "best" / "genome.json").is_file():
        compare(run_dir, starts, push_m_s)
    return status


if __name__ == "__main__":
    sys.exit(main())
