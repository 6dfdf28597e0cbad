"""The paper's co-evolution problem (experiment B): genes -> biped body, controller, start.

`CoevolutionProblem` ties together the genome layout, the robot, its morphology edit, the
walking controller and the rollout, and implements `pinojax.problems.Problem`: it evaluates a
population in one batched MJX rollout, scores it with the episode objectives
(`pinojax.objectives`), adds the gait and morphology columns to the history, and writes the
best robot as genome.json, robot.xml and trajectory.npz.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from pinojax import gait, morphology, objectives, replay, rollout
from pinojax.config import MJCF_INTEGRATORS, SimConfig
from pinojax.control import cpg_walker
from pinojax.ga import sanitize_fitness
from pinojax.genome import GenomeLayout, Segment
from pinojax.io import mjcf
from pinojax.problems.base import remembers_recent
from pinojax.robots import BIPED10, Layout, Robot, biped10

#: Objectives the C engine's replay can score (`pinojax.replay.native_episode_metrics`).
NATIVE_OBJECTIVES = ("walk", "distance", "movability", "forward")

LAYOUT = GenomeLayout((
    Segment("thigh_m", 1, 0.04, 0.24, "m", "thigh length (both legs)"),
    Segment("shank_m", 1, 0.04, 0.24, "m",
            "shank length (both legs); upper body = 1.074 - 2 (thigh + shank)"),
    Segment("intra_leg_weights", 12, 0.0, 4.0, "-",
            "w_ij among Hf, He, Kf, Ke of one leg (off-diagonal, row-major), both legs"),
    Segment("inter_leg_weights", 4, 0.0, 3.0, "-",
            "w between the same neuron of the two legs (Hf, He, Kf, Ke)"),
    Segment("time_constant_s", 1, 0.03, 0.1, "s", "T, inner-state time constant (eq. 3)"),
    Segment("adaptation_ratio", 1, 2.0, 6.0, "-",
            "T'/T, adaptation time constant (eq. 4) over T"),
    Segment("beta", 1, 2.5, 5.0, "-", "self-inhibition strength (eq. 3)"),
    Segment("tonic_input", 1, 1.0, 3.0, "-", "U0, constant input (eq. 3)"),
    Segment("slope", 1, 2.0, 10.0, "-", "tau, sigmoid slope (eq. 5)"),
    Segment("hip_gain_rad", 1, 0.0, 0.6, "rad", "p_k of eq. 6 for the hip pitch"),
    Segment("knee_gain_rad", 1, 0.0, 0.6, "rad", "p_k of eq. 6 for the knee"),
    Segment("angle_feedback", 4, -1.0, 1.0, "1/rad", "joint-angle feedback gain per neuron type"),
    Segment("force_feedback", 4, -2.0, 2.0, "-", "foot-force feedback gain per neuron type"),
    Segment("roll_amplitude_rad", 1, 0.0, 0.2, "rad", "sway oscillator amplitude (joints 1, 5, 6, 10)"),
    Segment("roll_frequency_hz", 1, 0.5, 2.5, "Hz", "sway oscillator frequency"),
    Segment("roll_phase_rad", 1, -math.pi, math.pi, "rad",
            "phase of the sway ahead of the oscillator's drive to the hip neurons"),
    Segment("sway_drive", 1, 0.0, 3.0, "-", "input of the sway oscillator to the hip neurons"),
    Segment("ramp_s", 1, 0.3, 2.0, "s", "fade-in time of the oscillation from the initial posture"),
    Segment("initial_knee_rad", 1, 0.0, 0.4, "rad", "initial (and neutral) knee angle, both legs"),
    Segment("initial_hip_ahead_m", 1, -0.01, 0.025, "m",
            "initial (and neutral) posture: hips this far ahead of the ankles (sets the hip pitch)"),
    Segment("initial_vx_m_s", 1, 0.0, 0.15, "m/s", "initial forward velocity v_x"),
    Segment("initial_vy_m_s", 1, -0.05, 0.05, "m/s", "initial lateral velocity v_y"),
))

_OFF_DIAGONAL = np.array([(i, j) for i in range(4) for j in range(4) if i != j])


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Phenotype:
    """What one genome decodes to (add a leading (P,) axis for a population)."""

    lengths_m: jax.Array               # (3,) upper body, thigh, shank
    controller: cpg_walker.CPGWalkerParams
    initial: rollout.InitialState


def hip_pitch_for(hip_ahead_m, thigh_m, shank_m, knee_rad):
    """Hip pitch [rad] that puts the hip `hip_ahead_m` ahead of the ankle (horizontally) for a
    knee bent by `knee_rad`, with the foot flat and the pelvis level.

    The ankle lies thigh sin(h) + shank sin(h + k) behind the hip (a positive pitch swings the
    leg back), which is R sin(h + phi) with R, phi from the knee angle; solved in closed form.
    The upper body stands on the hips, so this places the centre of mass over the foot.
    """
    a = thigh_m + shank_m * jnp.cos(knee_rad)
    b = shank_m * jnp.sin(knee_rad)
    reach = jnp.sqrt(a**2 + b**2)
    return jnp.arcsin(jnp.clip(hip_ahead_m / reach, -1.0, 1.0)) - jnp.arctan2(b, a)


def decode(genes: jax.Array, spec: biped10.Biped10Spec) -> Phenotype:
    """The phenotype of one genome (G,) of the robot described by `spec`."""
    v = {k: (x[0] if x.shape[-1] == 1 else x) for k, x in LAYOUT.decode(genes).items()}
    thigh, shank = v["thigh_m"], v["shank_m"]
    lengths = jnp.stack([spec.total_length_m - 2 * (thigh + shank), thigh, shank])
    intra = jnp.zeros((4, 4), genes.dtype).at[_OFF_DIAGONAL[:, 0], _OFF_DIAGONAL[:, 1]].set(
        v["intra_leg_weights"])
    controller = cpg_walker.CPGWalkerParams(
        intra_leg_weights=intra, inter_leg_weights=v["inter_leg_weights"],
        time_constant_s=v["time_constant_s"],
        adaptation_time_constant_s=v["adaptation_ratio"] * v["time_constant_s"], beta=v["beta"],
        tonic_input=v["tonic_input"], slope=v["slope"], hip_gain_rad=v["hip_gain_rad"],
        knee_gain_rad=v["knee_gain_rad"], angle_feedback=v["angle_feedback"],
        force_feedback=v["force_feedback"], roll_amplitude_rad=v["roll_amplitude_rad"],
        roll_frequency_hz=v["roll_frequency_hz"], roll_phase_rad=v["roll_phase_rad"],
        sway_drive=v["sway_drive"],
        neutral_hip_pitch_rad=hip_pitch_for(v["initial_hip_ahead_m"], thigh, shank,
                                            v["initial_knee_rad"]),
        neutral_knee_rad=v["initial_knee_rad"],
        ramp_s=v["ramp_s"])
    # Both legs start in the same posture, so both soles rest flat on the floor.
    hip, knee = controller.neutral_hip_pitch_rad, controller.neutral_knee_rad
    joints = jnp.tile(cpg_walker.foot_parallel_targets(jnp.zeros_like(hip), hip, knee), 2)
    velocity = jnp.stack([v["initial_vx_m_s"], v["initial_vy_m_s"]])
    return Phenotype(lengths_m=lengths, controller=controller,
                     initial=rollout.InitialState(joint_angles_rad=joints,
                                                  root_velocity_m_s=velocity))


@dataclasses.dataclass(frozen=True, eq=False)
class CoevolutionProblem:
    """The biped co-evolution task: a nominal model, its layout and the rollout settings."""

    sim: SimConfig
    objectives: tuple[str, ...] = ("walk",)
    robot: Robot = BIPED10
    name = "coevolution"
    genome = LAYOUT

    def __post_init__(self):
        object.__setattr__(self, "objectives", objectives.check_names(self.objectives))
        if (self.sim.friction_scale_min, self.sim.friction_scale_max) != (1.0, 1.0):
            raise ValueError("the coevolution problem does not vary the floor friction: leave "
                             "--friction-scale-min and --friction-scale-max at 1")
        mj_model = self.robot.compile()
        object.__setattr__(self, "mj_model", mj_model)
        object.__setattr__(self, "layout", Layout.from_model(self.robot, mj_model))
        object.__setattr__(self, "index", self.robot.morphology_index(mj_model))
        object.__setattr__(self, "model", rollout.configure(mj_model, self.sim))
        object.__setattr__(self, "controller",
                           cpg_walker.make(self.layout.joint_low, self.layout.joint_high))

    @property
    def pd_gains(self) -> dict:
        spec = self.robot.spec
        return dict(kp=spec.kp_nm_per_rad, kd=spec.kd_nms_per_rad,
                    torque_limit=spec.torque_limit_nm)

    def decode(self, genes: jax.Array) -> Phenotype:
        """The phenotype of one genome (G,)."""
        return decode(genes, self.robot.spec)

    def lengths(self, genes: jax.Array) -> jax.Array:
        """(upper body, thigh, shank) lengths [m] of one genome (G,)."""
        return self.decode(genes).lengths_m

    def edited_model(self, lengths: jax.Array):
        """The nominal MJX model with one genome's lengths (3,) [m]."""
        return morphology.edit_model(
            self.model, self.robot.edit_fields(self.model, self.index, lengths))

    # -- what the evolution loop calls (traced) ------------------------------------------------

    def sample_conditions(self, key: jax.Array, count: int) -> rollout.Push | None:
        """`count` random pushes (leading (count,) axis) drawn as `SimConfig.push_max_m_s`
        says, or None when pushes are off."""
        sim, dtype = self.sim, self.model.opt.timestep.dtype
        if not sim.push_max_m_s > 0:
            return None
        return rollout.random_pushes(key, count, sim, dtype)

    def evaluate(self, population: jax.Array,
                 pushes: rollout.Push | None = None) -> rollout.EpisodeMetrics:
        """Episode metrics (P, ...) of a population (P, G): one batched MJX rollout, each robot
        pushed as `pushes` (P,) says (none if None).

        A genome with a gene outside [0, 1] (or not finite), which the GA never makes but a
        caller may, decodes to a body outside the layout's ranges (a negative link length):
        it is flagged `diverged`, so it scores -inf whatever its episode did.
        """
        outside = ~jnp.all((population >= 0) & (population <= 1), axis=-1)  # NaN: False
        phenotype = jax.vmap(self.decode)(population.astype(self.model.opt.timestep.dtype))
        with jax.named_scope("build_models"):
            edit = functools.partial(self.robot.edit_fields, self.model, self.index)
            models, in_axes = morphology.build_models(self.model, edit, phenotype.lengths_m)
        metrics = rollout.simulate_population(models, in_axes, self.layout, self.sim,
                                              self.controller, phenotype.controller,
                                              phenotype.initial, push=pushes, **self.pd_gains)
        return dataclasses.replace(metrics, diverged=metrics.diverged | outside)

    def fitness(self, metrics: rollout.EpisodeMetrics) -> jax.Array:
        """(P, K) scores of the episodes under `self.objectives`; diverged robots get -inf."""
        return objectives.evaluate(self.objectives, metrics, self.sim)

    def summary(self, fitness, metrics: rollout.EpisodeMetrics, population) -> dict:
        """Episode, gait and morphology columns of one generation (of its best genome by the
        first objective, and of the whole population)."""
        best = jnp.argmax(sanitize_fitness(fitness[:, 0]))
        lengths = jax.vmap(self.lengths)(population)
        walking = gait.walks(metrics, self.sim)
        out = {
            "episode/distance_best_m": metrics.distance_m[best],
            "episode/time_alive_best_s": metrics.time_alive_s[best],
            "episode/time_alive_mean_s": jnp.mean(metrics.time_alive_s),
            "episode/fell": jnp.sum(metrics.fell),
            "episode/stalled": jnp.sum(metrics.stalled),
            "episode/diverged": jnp.sum(metrics.diverged),
            "episode/steps_best": metrics.steps[best],
            "gait/walkers": jnp.sum(walking),
            "gait/best_walks": walking[best],
            "gait/walker_distance_best_m": jnp.max(jnp.where(walking, metrics.distance_m, 0.0)),
        }
        for k, name in enumerate(self.robot.length_names):
            out[f"morphology/{name}_best_m"] = lengths[best, k]
            out[f"morphology/{name}_mean_m"] = jnp.mean(lengths[:, k])
        return out

    def memory_bytes(self, count: int) -> int:
        """About twice the simulation state and the edited model of each robot: XLA's buffers
        for the generation step measured 39 KB per genome on the CPU (population 16 -> 64)
        against 24 KB of state and model (`rollout.robot_bytes`), float32."""
        return int(2 * count * rollout.robot_bytes(self.model))

    @property
    def hypervolume_reference(self) -> tuple[float, ...]:
        """The origin: distance, efficiency and stability are all >= 0 (0 = worst)."""
        return (0.0,) * len(self.objectives)

    def fingerprint(self) -> dict:
        return {"genome": self.genome.fingerprint(), **self.robot.fingerprint(),
                "sim": self.sim.fingerprint()}

    def program_settings(self) -> dict:
        """What shapes the traced generation step beyond the fingerprint (`program_cache`)."""
        return {"sim": dataclasses.asdict(self.sim)}

    # -- the run folder --------------------------------------------------------------------------

    @functools.cached_property
    def jit_evaluate(self):
        """`evaluate` jitted once per problem (one compile per batch size)."""
        return jax.jit(self.evaluate)

    def describe(self, genes) -> dict:
        """pareto.csv's columns of genomes (F, G): the link lengths [m] and how each one's
        unpushed episode ends (time alive [s], distance [m], fell, stalled, walks), its `gait`
        class (`pinojax.gait.classify`: walks, falls, stands still or moves), and `trivial`:
        "falls at once" (falls in the first tenth of the episode) or "stands still" (does not
        fall, moves less than 5 cm), else "".

        The episodes are simulated in one batch (`rollout.evaluate_padded`)."""
        m = rollout.evaluate_padded(self.jit_evaluate, genes)
        walks = np.asarray(gait.walks(m, self.sim))
        lengths = np.asarray(jax.vmap(self.lengths)(jnp.asarray(genes)))
        episode_s = self.sim.control_steps * self.sim.control_dt_s
        trivial = np.where(m.fell & (m.time_alive_s < 0.1 * episode_s), "falls at once",
                           np.where(~m.fell & (m.distance_m < 0.05), "stands still", ""))
        out = {f"{name}_m": lengths[:, k] for k, name in enumerate(self.robot.length_names)}
        out.update(time_alive_s=m.time_alive_s, distance_m=m.distance_m, fell=m.fell,
                   stalled=m.stalled, walks=walks, gait=gait.classify(m, self.sim),
                   trivial=trivial)
        return out

    @functools.cached_property
    def jit_trajectory(self):
        """`trajectory` jitted once per problem (full episode), recent calls remembered."""
        return remembers_recent(jax.jit(self.trajectory))

    def warm_up(self, genes) -> None:
        """Compile the recorded episode (`jit_trajectory`) by simulating `genes` (G,) once."""
        jax.block_until_ready(self.jit_trajectory.__wrapped__(jnp.asarray(genes)))

    def trajectory(self, genes: jax.Array, steps: int | None = None):
        """Recorded episode of one genome (G,), unpushed: (record dict of (T, ...), metrics)."""
        phenotype = self.decode(genes.astype(self.model.opt.timestep.dtype))
        return rollout.trajectory(self.edited_model(phenotype.lengths_m), self.layout, self.sim,
                                  self.controller, phenotype.controller, phenotype.initial,
                                  steps=steps, **self.pd_gains)

    def robot_xml(self, lengths) -> str:
        """MJCF of the robot with `lengths` [m], carrying every simulation setting of the run."""
        xml = self.robot.mjcf(tuple(lengths), self.robot.spec, timestep_s=self.sim.timestep_s,
                              integrator=MJCF_INTEGRATORS[self.sim.integrator],
                              name=f"{self.robot.name}_evolved")
        return mjcf.with_settings(xml, self.sim)

    @property
    def replays(self) -> tuple[str, ...]:
        """The replays best/ is chosen by (`replay_fitness`): "alone", the MJX episode that
        best/ records, and "native", the C engine's replay of best/robot.xml that `show` runs,
        when the first objective is one the C engine's metrics can score."""
        return ("alone", "native") if self.objectives[0] in NATIVE_OBJECTIVES else ("alone",)

    def replay_fitness(self, genes, name: str = "alone") -> np.ndarray:
        """Fitness (K,) of one genome (G,) replayed unpushed: "alone", the MJX episode that
        `write_solution` records; "native", the C engine's episode (float64) of the robot.xml it
        writes, ended when the robot stops, NaN for objectives it cannot score."""
        if name == "alone":
            _, metrics = self.jit_trajectory(jnp.asarray(genes))
            return np.asarray(objectives.evaluate(self.objectives, metrics, self.sim), float)
        if name != "native":
            raise ValueError(f"unknown replay {name!r}; choose from alone, native")
        from pinojax import show  # (show builds on this module)

        lengths = np.asarray(self.lengths(jnp.asarray(genes)), dtype=float)
        model = mujoco.MjModel.from_xml_string(self.robot_xml(lengths))
        _, metrics = show.replay_genome(genes, self.sim, mj_model=model, until_stopped=True)
        with jax.enable_x64(True):  # score the float64 episode in float64
            values = objectives.evaluate(self.objectives, replay.native_episode_metrics(metrics),
                                         self.sim)
        scored = [n in NATIVE_OBJECTIVES for n in self.objectives]
        return np.where(scored, np.asarray(values, float), np.nan)

    def write_solution(self, folder: Path, genes, fitness, *, seed: int) -> dict:
        """genome.json, robot.xml and trajectory.npz of one genome in `folder`.

        genome.json's `fitness` and `objectives` are the scores of the episode recorded in
        trajectory.npz (unpushed), the one `show` replays; `evolution_fitness` is `fitness`
        (K,) as given: the score in the evaluation that made the genome the best (under that
        generation's push, if pushes are on, and rounded in its batch).
        """
        genes = np.asarray(genes)
        record, metrics = self.jit_trajectory(jnp.asarray(genes))
        record = {k: np.asarray(v) for k, v in record.items()}
        episode = {k: np.asarray(v).tolist() for k, v in dataclasses.asdict(metrics).items()}
        episode["distance_m"] = float(np.asarray(metrics.distance_m))
        episode["forward_m"] = float(np.asarray(metrics.forward_m))
        episode["speed_m_s"] = float(np.asarray(metrics.speed_m_s))
        episode["walks"] = bool(gait.walks(metrics, self.sim))
        episode_fitness = np.asarray(objectives.evaluate(self.objectives, metrics, self.sim))
        episode["fitness"] = float(episode_fitness[0])
        fitness = np.asarray(fitness, dtype=float)

        lengths = np.asarray(self.lengths(jnp.asarray(genes)), dtype=float)
        best = {
            "fitness": float(episode_fitness[0]),
            "objective": self.objectives[0],
            "objectives": dict(zip(self.objectives, episode_fitness.tolist())),
            "evolution_fitness": dict(zip(self.objectives, fitness.tolist())),
            "seed": seed,
            "genes": genes.tolist(),
            "decoded": self.genome.to_dict(genes),
            "lengths_m": dict(zip(self.robot.length_names, lengths.tolist())),
            "episode": episode,
        }
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "genome.json").write_text(json.dumps(best, indent=2))
        (folder / "robot.xml").write_text(self.robot_xml(lengths))
        np.savez_compressed(folder / "trajectory.npz", **record)
        return best

    def figures(self, out_dir: Path, history: list[dict]) -> None:
        """figures/morphology.png: the best and mean link lengths per generation (seed 0)."""
        from pinojax.viz import plots

        names = self.robot.length_names
        seed0 = [r for r in history if r["seed"] == 0]
        if not seed0:
            return
        generations = np.array([r["generation"] for r in seed0])
        best = np.array([[r[f"morphology/{n}_best_m"] for n in names] for r in seed0])
        mean = np.array([[r[f"morphology/{n}_mean_m"] for n in names] for r in seed0])
        plots.plot_morphology(generations, best, names, Path(out_dir) / "figures" /
                              "morphology.png", mean_lengths=mean)

    def show(self, run_dir: Path, *, video: bool = True, log=print) -> dict:
        """Video, filmstrip, joint plot and C-engine replay of the best robot (`pinojax.show`)."""
        from pinojax import show

        return show.show(run_dir, video=video, log=log)


@functools.lru_cache(maxsize=8)
def problem_for(sim: SimConfig, objectives: tuple[str, ...] = ("walk",)) -> CoevolutionProblem:
    """The co-evolution problem of a simulation setting (shared, so compiles are shared)."""
    return CoevolutionProblem(sim, tuple(objectives))


def make(config) -> CoevolutionProblem:
    """The problem of a `RunConfig` (its simulation setting and objectives)."""
    return problem_for(config.sim, tuple(config.objectives))
