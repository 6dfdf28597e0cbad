"""The best robot of every seed of a run: does it walk, in MJX and in the C engine?

    python experiments/analysis/walkers.py runs/walkers --out experiments/results/B-walking/walkers
    python experiments/analysis/walkers.py runs/robust --out experiments/results/robust/lineages --episode-s 15

For a run of several seeds (`coevolve --seeds S`, which writes seeds/seed-<k>/), this copies
each seed's genome.json, robot.xml and trajectory.npz into OUT/seed-<k>/, replays the genome in
the C engine (float64) on that robot.xml (replay.json), draws filmstrip.png and stride.png
(one stride, close up from the side), and checks the gait a second time from the recorded qpos
alone: the feet's and the centre of mass's heights come from the C engine's forward kinematics
of each recorded pose, and the steps are counted from those (`pinojax.engine.gait`). With --episode-s
each robot is recorded again in MJX (unpushed) for that long instead of copied, and replayed
in the C engine for as long; with --rechoose K as well, each seed's robot is first chosen
again for that episode among K of its genomes (`rechosen`). It prints a table and writes OUT/summary.json and OUT/summary.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from pinojax import problems
from pinojax.engine import gait, replay
from pinojax.engine import mjcf
from pinojax.io import results
from pinojax.io.checkpoint import CheckpointError
from pinojax.problems.coevolution import PAPER_BODY_M, show
from pinojax.robots import BIPED10, Layout

PAPER_LENGTHS_M = dict(zip(BIPED10.length_names, PAPER_BODY_M))


def check_from_qpos(run: show.Run) -> dict:
    """The gait of the recorded episode, from its qpos only (C-engine kinematics)."""
    import mujoco  # here, not above: `import pinojax` first picks the renderer's GL backend

    model, sim = run.mj_model, run.config.sim
    layout = Layout.from_model(BIPED10, model)
    data = mujoco.MjData(model)
    counter = gait.start_counter(np)
    com, first_stop = [], None
    alive = np.asarray(run.trajectory["alive"], bool)
    for i, qpos in enumerate(run.trajectory["qpos"]):
        if not alive[i]:
            first_stop = i
            break
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        com.append(data.subtree_com[layout.root_body].copy())
        counter = gait.count_steps(counter, replay.native_foot_heights(model, data, layout),
                                   sim, np)
    com = np.asarray(com)
    walked = len(com) if first_stop is None else first_stop
    time_s = np.asarray(run.trajectory["time_s"])
    return {"time_alive_s": float(time_s[walked - 1]) if walked else 0.0,
            "steps": int(counter.steps),
            "com_height_min_m": float(com[:, 2].min()),
            "com_height_start_m": float(com[0, 2]),
            "forward_m": float(com[-1, 0] - com[0, 0])}


def recorded_again(run: show.Run, episode_s: float, out: Path) -> show.Run:
    """`run`'s robot recorded again in MJX, unpushed, for an episode of `episode_s` [s]:
    genome.json, robot.xml (which records that episode length) and trajectory.npz written to
    `out`, and loaded as a Run whose settings are the run's but for the episode length."""
    sim = dataclasses.replace(run.config.sim, episode_s=episode_s)
    config = dataclasses.replace(run.config, sim=sim)
    problem = problems.make(config)
    best = problem.write_solution(out, np.asarray(run.best["genes"]),
                                  np.asarray(list(run.best["evolution_fitness"].values())),
                                  seed=run.best["seed"])
    trajectory = results.load_trajectory(
        out / "trajectory.npz",
        ("time_s", "qpos", "joint_angles_rad", "foot_force_per_weight", "alive"))
    return dataclasses.replace(run, config=config, best=best, trajectory=trajectory,
                               mj_model=mjcf.load_model(out / "robot.xml"), best_dir=out)


def rechosen(run_dir: Path, episode_s: float, count: int) -> dict[int, dict]:
    """Each seed's robot chosen again, as best/ is chosen (`results.replay_candidates`) but
    among that seed's genomes only and for an episode of `episode_s` [s]: the seed's best of
    the evolution and its final population (the run's last checkpoint), scored unpushed in one
    MJX batch of that length, up to `count` distinct ones replayed alone in MJX and in the C
    engine, the best by the worse of the two. {seed index: {"genes", "fitness", "scores"}}."""
    from pinojax import runner
    from pinojax.io.checkpoint import Checkpointer

    config = problems.load_config(run_dir)
    problem = problems.make(config)
    with Checkpointer(run_dir, config.fingerprint(problem.fingerprint())) as checkpointer:
        _, state = checkpointer.restore(runner.initial_state(config, problem))
    sim = dataclasses.replace(config.sim, episode_s=episode_s)
    long = problems.make(dataclasses.replace(config, sim=sim))
    population = np.asarray(state.population)  # (S, P, G)
    metrics = long.jit_evaluate(jnp.asarray(population.reshape(-1, population.shape[-1])))
    screen = np.asarray(long.fitness(metrics)).reshape(*population.shape[:2], -1)
    chosen = {}
    for seed in range(population.shape[0]):
        one = dataclasses.replace(state, population=state.population[seed:seed + 1],
                                  best_genome=state.best_genome[seed:seed + 1],
                                  best_fitness=state.best_fitness[seed:seed + 1])
        candidates = results.best_candidates(one, screen[seed:seed + 1], count)
        scores, pick = results.replay_candidates(candidates, long.replay_fitness, long.replays)
        chosen[seed] = {"genes": candidates[pick].genes, "fitness": candidates[pick].fitness,
                        "scores": [{k: np.asarray(v).tolist() for k, v in score.items()}
                                   for score in scores],
                        "sources": [f"{c.source} {c.row}" for c in candidates], "chosen": pick}
        print(f"seed {config.seed + seed}: candidate {pick} of {len(candidates)} "
              f"({candidates[pick].source} {candidates[pick].row}); replays "
              f"{scores[pick]}", flush=True)
    return chosen


def seed_report(run_dir: Path, best_dir: str, out: Path, episode_s: float | None = None,
                pick: dict | None = None) -> dict:
    """Copy one seed's best robot into `out` (or, given `episode_s`, record it again for that
    long: `recorded_again`; given `pick` too, `rechosen`'s genome of the seed instead of its
    best), replay it natively, draw it; returns its row."""
    from pinojax.viz.render import RenderError

    run = show.load_run(run_dir, best_dir)
    out.mkdir(parents=True, exist_ok=True)
    if episode_s is None:
        for name in ("genome.json", "robot.xml", "trajectory.npz"):
            shutil.copy2(run.best_dir / name, out / name)
    else:
        if pick is not None:
            fitness = dict(zip(run.best["evolution_fitness"],
                               np.asarray(pick["fitness"], float).tolist()))
            run = dataclasses.replace(run, best={**run.best, "evolution_fitness": fitness,
                                                 "genes": np.asarray(pick["genes"]).tolist()})
        run = recorded_again(run, episode_s, out)
    report = show.engines_report(run)
    (out / "replay.json").write_text(json.dumps(report, indent=2))
    try:
        show.write_filmstrip(run, out / "filmstrip.png")
        show.write_stride_filmstrip(run, out / "stride.png")
    except RenderError as error:
        print(f"{best_dir}: no filmstrip ({error})")
    episode, native = run.best["episode"], report["native"]
    return {
        "seed": run.best["seed"], "fitness": run.best["fitness"],
        "walks_mjx": episode["walks"], "walks_native": native["walks"],
        "steps": episode["steps"], "distance_m": episode["distance_m"],
        "forward_m": episode["forward_m"], "speed_m_s": episode["speed_m_s"],
        "time_alive_s": episode["time_alive_s"], "tilt_max_deg": episode["tilt_max_deg"],
        "native_distance_m": native["distance_m"], "native_time_alive_s": native["time_alive_s"],
        "native_steps": native["steps"],
        "native_distance_error": (native["distance_m"] - episode["distance_m"])
        / max(episode["distance_m"], 1e-9),
        "from_qpos": check_from_qpos(run),
        "lengths_m": run.best["lengths_m"],
    }


def markdown(rows: list[dict]) -> str:
    """The per-seed table and the body statistics as Markdown."""
    lines = ["| seed | walks (MJX / C) | steps | distance m | speed m/s | alive s | C distance m "
             "(error) | upper body / thigh / shank m |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lengths = " / ".join(f"{r['lengths_m'][k]:.4f}" for k in PAPER_LENGTHS_M)
        lines.append(
            f"| {r['seed']} | {'yes' if r['walks_mjx'] else 'no'} / "
            f"{'yes' if r['walks_native'] else 'no'} | {r['steps']} | {r['distance_m']:.3f} | "
            f"{r['speed_m_s']:.3f} | {r['time_alive_s']:.2f} | {r['native_distance_m']:.3f} "
            f"({r['native_distance_error']:+.1%}) | {lengths} |")
    lengths = np.array([[r["lengths_m"][k] for k in PAPER_LENGTHS_M] for r in rows])
    lines.append("")
    lines.append("| length | mean m | std m | paper m |")
    lines.append("|---|---|---|---|")
    for k, (name, paper) in enumerate(PAPER_LENGTHS_M.items()):
        lines.append(f"| {name} | {lengths[:, k].mean():.4f} | {lengths[:, k].std():.4f} | "
                     f"{paper} |")
    walkers = sum(r["walks_mjx"] for r in rows)
    lines.append(f"\n{walkers} of {len(rows)} seeds' best robots walk the whole episode in MJX, "
                 f"{sum(r['walks_native'] for r in rows)} in the C engine.")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--out", type=Path, required=True, help="folder for seed-<k>/ and the summary")
    parser.add_argument("--episode-s", type=float, default=None,
                        help="record and replay each robot for this long [s] (default: the "
                             "run's episode, as its seeds/ folders hold it)")
    parser.add_argument("--rechoose", type=int, default=0, metavar="K",
                        help="with --episode-s: choose each seed's robot again among up to K "
                             "of its genomes by replays of that length (`rechosen`)")
    args = parser.parse_args(argv)
    if args.episode_s is not None and not 0 < args.episode_s <= 3600:
        parser.error(f"--episode-s must be in (0, 3600], got {args.episode_s}")
    if args.rechoose and (args.episode_s is None or args.rechoose < 1):
        parser.error("--rechoose K needs --episode-s and K >= 1")
    seeds = sorted((args.run_dir / "seeds").glob("seed-*"),
                   key=lambda p: int(p.name.split("-")[1]))
    if not seeds:
        print(f"walkers: error: {args.run_dir} has no seeds/seed-<k>/ folders (a run of "
              "--seeds 2 or more writes them)", file=sys.stderr)
        return 2
    rows = []
    try:
        chosen = rechosen(args.run_dir, args.episode_s, args.rechoose) if args.rechoose else {}
        for index, folder in enumerate(seeds):
            pick = chosen.get(index)
            rows.append(seed_report(args.run_dir, f"seeds/{folder.name}", args.out / folder.name,
                                    args.episode_s, pick))
            if pick is not None:
                rows[-1]["rechosen"] = {k: v for k, v in pick.items() if k != "genes"}
                rows[-1]["rechosen"]["fitness"] = np.asarray(pick["fitness"]).tolist()
            r = rows[-1]
            print(f"{folder.name}: walks {r['walks_mjx']} (C engine {r['walks_native']}), "
                  f"{r['steps']} steps, {r['distance_m']:.3f} m in {r['time_alive_s']:.2f} s, "
                  f"C engine {r['native_distance_m']:.3f} m", flush=True)
    except (CheckpointError, OSError) as error:
        print(f"walkers: error: {error}", file=sys.stderr)
        return 2
    (args.out / "summary.json").write_text(json.dumps(rows, indent=2))
    text = markdown(rows)
    (args.out / "summary.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
