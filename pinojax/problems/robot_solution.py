"""What every robot task does with one genome: its recorded episode, its replays, best/'s files.

`RobotSolution` holds the members of `pinojax.problems.robot.RobotProblem` that act on one
genome (G,) on the host: the unpushed MJX episode that best/trajectory.npz records, the C
engine's replay of best/robot.xml, genome.json, pareto.csv's columns, the lines the command
line prints and the show (`pinojax.problems.robot_show`). A task overrides a member where it
has more to say: the biped its body's columns, PINO its eq. 2 terms.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from pinojax.engine import gait, mjcf, replay, rollout
from pinojax.engine.sim_config import MJCF_INTEGRATORS
from pinojax.problems import objectives, robot_show
from pinojax.problems.base import remembers_recent
from pinojax.robots import Layout


class RobotSolution:
    """One genome of a robot task, on the host (mixed into `RobotProblem`)."""

    replay_keys: tuple[str, ...] = robot_show.COMPARED
    """The episode keys (of `episode_record`) replay.json compares between the engines."""
    view_distance_m: float = 2.0
    """How far the camera of the video and filmstrip is from the robot [m]."""

    @property
    def evolves_body(self) -> bool:
        """Whether a genome sets the robot's lengths (`Robot.length_names`)."""
        return bool(self.robot.length_names)

    def lengths(self, genes: jax.Array) -> jax.Array:
        """The robot's lengths (L,) [m] of one genome (G,), in `Robot.length_names`' order;
        none for a robot whose body is not evolved."""
        return jnp.zeros((0,), genes.dtype)

    @functools.cached_property
    def jit_evaluate(self):
        """`evaluate` jitted once per problem (one compile per batch size)."""
        return jax.jit(self.evaluate)

    @functools.cached_property
    def jit_trajectory(self):
        """`trajectory` jitted once per problem (full episode), recent calls remembered."""
        return remembers_recent(jax.jit(self.trajectory))

    def warm_up(self, genes) -> None:
        """Compile the recorded episode (`jit_trajectory`) by simulating `genes` (G,) once."""
        jax.block_until_ready(self.jit_trajectory.__wrapped__(jnp.asarray(genes)))

    def trajectory(self, genes: jax.Array, steps: int | None = None):
        """Recorded episode of one genome (G,), unpushed: (record dict of (T, ...), metrics)."""
        model, params, initial = self.genome_inputs(genes.astype(self.dtype))
        return rollout.trajectory(self.episode, model, params, initial, steps=steps)

    # -- the C engine ----------------------------------------------------------------------------

    @property
    def replays(self) -> tuple[str, ...]:
        """The replays best/ is chosen by (`replay_fitness`): "alone", the MJX episode that
        best/ records, and "native", the C engine's replay of best/robot.xml that `show` runs,
        when the first objective is one the C engine's metrics can score."""
        return (("alone", "native") if self.objectives[0] in self.native_objectives
                else ("alone",))

    def native_model(self, genes) -> mujoco.MjModel:
        """The C engine's model of one genome (G,): its robot.xml, compiled."""
        return mujoco.MjModel.from_xml_string(self.solution_xml(genes))

    @property
    def native_pd_gains(self) -> dict:
        """The servos' gains of the C engine's episode (float64): `pd_gains` by default."""
        return self.pd_gains

    def native_episode(self, genes, *, mj_model: mujoco.MjModel | None = None, **options):
        """One genome (G,) in the C engine, float64: (record of (T, ...), the episode's tally,
        whose `metrics` are its `EpisodeMetrics`), on `mj_model` (e.g. a run's best/robot.xml;
        default: the robot compiled with the genome's lengths). `options` are
        `pinojax.engine.replay.native_episode`'s: steps, until_stopped, push, slope_rad,
        friction_scale, mass_scale, floor_elevation."""
        with jax.enable_x64(True):
            genes = jnp.asarray(genes, jnp.float64)
            if mj_model is None:
                lengths = tuple(np.asarray(self.lengths(genes)).tolist()) or None
                mj_model = (self.robot.compile(lengths, rough_floor_m=self.sim.rough_max_m)
                            if lengths else self.mj_model)
            params, initial = self.controller_inputs(genes)
            return replay.native_episode(
                mj_model, Layout.from_model(self.robot, mj_model), self.sim, self.controller,
                params, np.asarray(initial.joint_angles_rad),
                np.asarray(initial.root_velocity_m_s), **options, **self.native_pd_gains)

    def replay_fitness(self, genes, name: str = "alone") -> np.ndarray:
        """Fitness (K,) of one genome (G,) replayed unpushed: "alone", the MJX episode that
        `write_solution` records; "native", the C engine's episode (float64) of the robot.xml
        it writes, ended when the robot stops, NaN for objectives it cannot score."""
        if name == "alone":
            _, metrics = self.jit_trajectory(jnp.asarray(genes))
            return np.asarray(objectives.evaluate(self.objectives, metrics, self.sim), float)
        if name != "native":
            raise ValueError(f"unknown replay {name!r}; choose from alone, native")
        _, tally = self.native_episode(genes, mj_model=self.native_model(genes),
                                       until_stopped=True)
        with jax.enable_x64(True):  # score the float64 episode in float64
            values = objectives.evaluate(self.objectives, tally.metrics, self.sim)
        scored = [n in self.native_objectives for n in self.objectives]
        return np.where(scored, np.asarray(values, float), np.nan)

    def native_report(self, run_dir, best_dir: str = "best", *, write: bool = True) -> dict:
        """The C engine's replay of best/ (or `best_dir`, e.g. seeds/seed-1) on its robot.xml
        beside its MJX episode (`robot_show.engines_report`), written as replay.json there
        (with `write`)."""
        best, trajectory, model = robot_show.load_best(self, run_dir, best_dir)
        record, tally = self.native_episode(np.asarray(best["genes"]), mj_model=model)
        with jax.enable_x64(True):
            fitness = np.full(len(self.objectives), np.nan)
            native = {**self.episode_record(tally.metrics, fitness),
                      **replay.native_summary(tally, self.sim)}
        report = robot_show.engines_report(best["episode"], native, trajectory, record,
                                           self.sim, self.replay_keys)
        if write:
            robot_show.write_report(run_dir, Path(run_dir) / best_dir, report)
        return report

    # -- the run folder --------------------------------------------------------------------------

    def robot_xml(self, lengths=None) -> str:
        """MJCF of the robot with `lengths` [m] (None: its own body), carrying every simulation
        setting of the run."""
        evolved = lengths is not None
        xml = self.robot.mjcf(tuple(lengths) if evolved else None, self.robot.spec,
                              timestep_s=self.sim.timestep_s,
                              integrator=MJCF_INTEGRATORS[self.sim.integrator],
                              rough_floor_m=self.sim.rough_max_m,
                              name=f"{self.robot.name}_evolved" if evolved else self.robot.name)
        return mjcf.with_settings(xml, self.sim)

    def solution_xml(self, genes) -> str:
        """robot.xml of one genome (G,): the robot with its lengths."""
        if not self.evolves_body:
            return self.robot_xml()
        return self.robot_xml(np.asarray(self.lengths(jnp.asarray(genes)), dtype=float))

    def solution_fields(self, genes) -> dict:
        """What genome.json says of a genome beyond its genes: `lengths_m`, the body's
        lengths [m] (where the body is evolved)."""
        if not self.evolves_body:
            return {}
        lengths = np.asarray(self.lengths(jnp.asarray(genes)), dtype=float)
        return {"lengths_m": dict(zip(self.robot.length_names, lengths.tolist()))}

    def episode_record(self, metrics, fitness) -> dict:
        """genome.json's `episode` of one episode's metrics: every episode metric, the distances
        and speed [m, m/s], whether it walks and its fitness (K,) under the first objective."""
        episode = {k: np.asarray(v).tolist() for k, v in dataclasses.asdict(metrics).items()}
        episode["distance_m"] = float(np.asarray(metrics.distance_m))
        episode["forward_m"] = float(np.asarray(metrics.forward_m))
        episode["speed_m_s"] = float(np.asarray(metrics.speed_m_s))
        episode["walks"] = bool(gait.walks(metrics, self.sim))
        episode["fitness"] = float(fitness[0])
        return episode

    def write_solution(self, folder: Path, genes, fitness, *, seed: int) -> dict:
        """genome.json, robot.xml and trajectory.npz of one genome in `folder`.

        genome.json's `fitness` and `objectives` are the scores of the episode recorded in
        trajectory.npz (unpushed), the one `show` replays; `evolution_fitness` is `fitness`
        (K,) as given: the score in the evaluation that made the genome the best (under that
        generation's conditions, and rounded in its batch); `episode` is `episode_record`'s.
        """
        genes = np.asarray(genes)
        record, metrics = self.jit_trajectory(jnp.asarray(genes))
        record = {k: np.asarray(v) for k, v in record.items()}
        episode_fitness = np.asarray(objectives.evaluate(self.objectives, metrics, self.sim))
        best = {
            "fitness": float(episode_fitness[0]),
            "objective": self.objectives[0],
            "objectives": dict(zip(self.objectives, episode_fitness.tolist())),
            "evolution_fitness": dict(zip(self.objectives,
                                          np.asarray(fitness, float).tolist())),
            "seed": seed,
            "genes": genes.tolist(),
            "decoded": self.genome.to_dict(genes),
            **self.solution_fields(genes),
            "episode": self.episode_record(metrics, episode_fitness),
        }
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "genome.json").write_text(json.dumps(best, indent=2))
        (folder / "robot.xml").write_text(self.solution_xml(genes))
        np.savez_compressed(folder / "trajectory.npz", **record)
        return best

    def describe(self, genes) -> dict:
        """pareto.csv's columns of genomes (F, G), all of one unpushed MJX episode each (the
        objective columns before them are the fitness evolution scored, under the pushes of
        its generation): the lengths [m] of an evolved body, `unpushed_<objective>` (each
        objective's score in that episode), how it ends (time alive [s], distance [m], fell,
        stalled, walks), its `gait` class (`pinojax.engine.gait.classify`: walks, falls, stands
        still or moves), and `trivial`: "falls at once" (falls in the first tenth of the
        episode) or "stands still" (does not fall, moves less than 5 cm), else "". One batch
        (`rollout.evaluate_padded`)."""
        m = rollout.evaluate_padded(self.jit_evaluate, genes)
        walks = np.asarray(gait.walks(m, self.sim))
        out = {}
        if self.evolves_body:
            lengths = np.asarray(jax.vmap(self.lengths)(jnp.asarray(genes)))
            out = {f"{name}_m": lengths[:, k] for k, name in enumerate(self.robot.length_names)}
        scores = np.asarray(objectives.evaluate(self.objectives, m, self.sim))
        out.update({f"unpushed_{name}": scores[:, k] for k, name in enumerate(self.objectives)})
        episode_s = self.sim.episode_length_s
        trivial = np.where(m.fell & (m.time_alive_s < 0.1 * episode_s), "falls at once",
                           np.where(~m.fell & (m.distance_m < 0.05), "stands still", ""))
        out.update(time_alive_s=m.time_alive_s, distance_m=m.distance_m, fell=m.fell,
                   stalled=m.stalled, walks=walks, gait=gait.classify(m, self.sim),
                   trivial=trivial)
        return out

    front_kept = "walks"
    """pareto.csv's boolean column whose members `write_front` also writes to front/."""
    front_kept_end = "walking_end"
    """The folder in front/ where `write_front` writes the first member kept (of the highest
    first objective)."""
    front_label = "gait"
    """pareto.csv's column that labels the points of the front's figure."""

    def front_summary(self, rows: list[dict]) -> str:
        """What the command line and the front's figure add to their line on a multi-objective
        run's final front (pareto.csv's `rows`, as read or as written): how many walk."""
        if not rows or "walks" not in rows[0]:
            return ""
        return f", {sum(str(row['walks']) == 'True' for row in rows)} of them walk"

    def summary_lines(self, best: dict) -> list[str]:
        """What the command line prints of best/genome.json at the end of a run: its score,
        body, how far it walked, and whether it walks."""
        body = "".join(f"{k} {v:.4f} m, " for k, v in best.get("lengths_m", {}).items())
        ep = best["episode"]
        alive = ep.get("time_alive_s", ep.get("time_walked_s"))
        lines = [f"best {best['objective']} {best['fitness']:.3f} (seed {best['seed']}); "
                 f"{body}walked {ep['distance_m']:.3f} m in {alive:.2f} s"
                 f"{' then fell' if ep['fell'] else ''}"]
        if "walks" in ep:
            lines.append(f"the best robot {'walks' if ep['walks'] else 'does not walk'}: "
                         f"{ep['steps']} alternating steps, mean forward speed "
                         f"{ep['speed_m_s']:.3f} m/s, upper body tilted "
                         f"{ep['tilt_max_deg']:.1f} deg at most")
        return lines

    def write_filmstrip(self, folder: Path, path: Path) -> str:
        """The filmstrip (`robot_show.write_filmstrip`) of the episode recorded in `folder`
        (best/, say) at `path`, inside `folder`'s parent (a run folder or an export's)."""
        _, trajectory, model = robot_show.load_best(self, Path(folder).parent,
                                                     Path(folder).name)
        return robot_show.write_filmstrip(model, trajectory, path, folder=Path(folder).parent,
                                          track_body=self.robot.root_body,
                                          distance_m=self.view_distance_m)

    def show(self, run_dir: Path, *, video: bool = True, log=print) -> dict:
        """Video, filmstrip and C-engine replay of the best robot (`robot_show.show`)."""
        return robot_show.show(self, run_dir, video=video, log=log)
