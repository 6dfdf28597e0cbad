"""How a robot task simulates one episode: `SimConfig`, its ranges and its named settings.

The settings of the MJX robot tasks (the co-evolved biped, PINO): the integrator and timestep,
how long an episode lasts and when it ends (a fall, a stall, a divergence), what counts as a
step and as a walk, and the conditions of evolution (pushes, floor friction, slopes, link masses, a rough floor). A run
holds them as `RunConfig.sim` (config.json's "sim"), the command line is generated from their
field docstrings, and an exported robot.xml records them (`pinojax.engine.mjcf`). A task that
simulates nothing (the test functions) has no `sim`. A new setting is one field here.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated

from pinojax._fields import aliases, check_ranges

#: Longest episode, in control steps, that the int32 step counters can count.
MAX_CONTROL_STEPS = 2**31 - 1

#: Integrator names here -> their spelling in MJCF (`<option integrator=...>`).
MJCF_INTEGRATORS = {"euler": "Euler", "rk4": "RK4", "implicitfast": "implicitfast"}
INTEGRATORS = tuple(MJCF_INTEGRATORS)


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """How one episode is simulated."""

    timestep_s: float = 0.001
    """Physics timestep [s]."""
    integrator: str = "euler"
    """MuJoCo integrator: euler, rk4 or implicitfast (MJX has no 'implicit')."""
    episode_s: float = 5.0
    """Longest episode [s]; a robot that falls or stalls stops earlier."""
    control_every: int = 1
    """Physics steps per controller update (1: control at the physics rate)."""
    chunk_s: float = 0.05
    """Simulated time between checks whether every robot of the batch has stopped [s]."""
    solver_iterations: int = 1
    """Constraint-solver (Newton) iterations per step. One is the measured choice: evolved
    robots walk as far (within 5%, median) as in a converged reference, at a third of the cost
    of four (experiments/PERF.md)."""
    line_search_iterations: Annotated[int, aliases("--ls-iterations")] = 4
    """Line-search iterations per solver iteration."""
    stall_time_s: float = 0.5
    """A robot whose centre of mass stays within `stall_distance_m` this long has stalled."""
    stall_distance_m: float = 0.01
    """... the stall clock restarts whenever the centre of mass has moved this far [m]."""
    fall_clearance_m: float = 0.001
    """A part other than the feet closer than this to the floor counts as touching it."""
    initial_penetration_m: float = 0.0003
    """The lowest foot sphere starts this far into the floor: about the resting penetration of
    the standing robot, so it neither drops nor jolts, and no contact starts at distance 0,
    where round-off would decide whether it is active."""
    max_speed: float = 1000.0
    """Any joint or root velocity above this (rad/s or m/s), or a NaN, marks a diverged robot."""
    upright_tilt_deg: float = 30.0
    """The robot is upright while its upper body is within this angle of vertical [deg] (and
    its centre of mass high enough, below); the `walk` objective stops counting after that."""
    upright_height_fraction: float = 0.75
    """... and while its centre of mass is at least this fraction of its starting height."""
    step_clearance_m: float = 0.005
    """A foot must rise this far off the floor between two touchdowns for a step to count [m]."""
    touchdown_height_m: float = 0.001
    """A foot whose lowest point is this close to the floor has touched down [m]."""
    walk_min_steps: int = 4
    """Alternating steps an episode needs to count as a walk (with the other conditions of
    `pinojax.engine.gait`)."""
    walk_min_speed_m_s: float = 0.02
    """Mean forward speed of the centre of mass an episode needs to count as a walk [m/s]."""
    push_max_m_s: float = 0.04
    """During evolution every robot is pushed once per episode: its root's horizontal velocity
    changes by up to this much [m/s], in a random direction (uniform over the disc), at a
    random time between the two fractions of the episode below. 0: no pushes. Recorded and
    replayed episodes are not pushed."""
    push_earliest_fraction: float = 0.3
    """Earliest time of the push, as a fraction of the episode."""
    push_latest_fraction: float = 0.8
    """Latest time of the push, as a fraction of the episode."""
    friction_scale_min: float = 1.0
    """During evolution every robot's floor friction is scaled by a uniform random factor
    between this and `friction_scale_max` (1, 1: the robot's own friction). Experiment A
    varies it; the co-evolution problem does not (it refuses another range)."""
    friction_scale_max: float = 1.0
    """The largest factor on the floor friction during evolution (see friction_scale_min)."""
    slope_max_deg: float = 0.0
    """During evolution every episode is on a floor that descends along +x (the walking
    direction) by a uniform random angle between -this and this [deg] (negative: uphill),
    simulated as gravity tilted by that angle about the lateral axis, which on a rigid plane
    is the same physics (distances are then measured along the floor). 0: flat."""
    mass_scale_max: float = 0.0
    """During evolution every episode's robot has each link's mass and inertia scaled by its
    own uniform random factor in [1 - this, 1 + this] (0.1: +-10 %), with the constants MuJoCo
    derives from them recomputed, as a robot built that way would be. 0: the robot's own."""
    rough_max_m: float = 0.0
    """During evolution every episode is on a rough floor (`pinojax.engine.floor`): a heightfield of
    vertices 5 cm apart whose heights are independent and uniform between 0 and the episode's
    roughness, itself uniform between 0 and this [m], flat where the robot starts. 0: the
    plane. Recorded and replayed episodes are on the flat floor (its elevation 0)."""
    conditions_seed: int = -1
    """>= 0: every generation is evaluated under one fixed set of conditions (the pushes,
    frictions, slopes, link masses and floors above, `episodes_per_genome` of them), drawn
    from this seed: the same for every genome, every generation and after a resume (a
    robustness set). -1: a new draw of the conditions each generation."""
    episodes_per_genome: int = 1
    """During evolution each genome is simulated this many times a generation, under as many
    draws of the conditions above (a push, a floor friction), the same draws for every genome
    of the generation (common random numbers), and scored by its mean fitness over them.
    1: one episode, under a draw of its own. The history's episode columns describe the first
    episode of the set."""
    walk_pace_m_s: float = 0.1
    """The walk objective credits forward distance up to this mean speed over the episode
    [m/s]: a faster gait scores no more, so lasting the episode is what pays. pino_walk
    credits a second of walking for each pace x 1 s walked forward while upright."""
    walk_step_credit_s: float = 1.0
    """pino_walk: each alternating step credits at most this much time walked [s] (a robot
    that moves forward without lifting its feet is not walking)."""
    compaction: int = 0
    """Stages of batch compaction in a population's rollout: once at most a quarter of the
    batch is still running, those robots go on alone in a batch of a quarter the size (then a
    sixteenth, ...; this many stages), so a generation costs about what its robots live rather
    than the longest life times the population. 0: the whole batch runs to the end. Each
    stage is one more rollout in the compiled program. How a run computes, not what: a
    resumed run may change it (float32 results move as in any other batch)."""

    def __post_init__(self):
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; choose one of "
                             f"{', '.join(INTEGRATORS)}")
        check_ranges(self, SIM_RANGES)
        if self.friction_scale_min > self.friction_scale_max:
            raise ValueError(f"friction_scale_min ({self.friction_scale_min}) is above "
                             f"friction_scale_max ({self.friction_scale_max})")
        if self.push_earliest_fraction > self.push_latest_fraction:
            raise ValueError(f"push_earliest_fraction ({self.push_earliest_fraction}) is after "
                             f"push_latest_fraction ({self.push_latest_fraction})")
        if self.control_steps > MAX_CONTROL_STEPS:
            raise ValueError(f"an episode of {self.episode_s} s at {self.control_dt_s} s per "
                             f"control step has {self.control_steps} steps, more than "
                             f"{MAX_CONTROL_STEPS}")

    def fingerprint(self) -> dict:
        """The settings a checkpoint must share to be resumed: all but `compaction`, which
        changes how the rollout is batched, not the episode, and those of `ADDED_LATER` at
        their default (so folders saved before they existed still resume)."""
        out = dataclasses.asdict(self)
        del out["compaction"]
        for name in ADDED_LATER:
            if out[name] == _SIM_DEFAULTS[name]:
                del out[name]
        return out

    def compaction_sizes(self, population_size: int) -> tuple[int, ...]:
        """The batch sizes of the compaction stages after the first (the full batch):
        P/4, P/16, ... rounded up, `compaction` of them, distinct and smaller than P."""
        sizes = []
        for stage in range(1, self.compaction + 1):
            size = -(-population_size // 4**stage)
            if size < (sizes[-1] if sizes else population_size):
                sizes.append(size)
        return tuple(sizes)

    @property
    def control_dt_s(self) -> float:
        return self.timestep_s * self.control_every

    @property
    def control_steps_per_chunk(self) -> int:
        return max(1, round(self.chunk_s / self.control_dt_s))

    @property
    def num_chunks(self) -> int:
        """Chunks per episode (the episode is rounded up to whole chunks)."""
        steps = max(1, round(self.episode_s / self.control_dt_s))
        return -(-steps // self.control_steps_per_chunk)

    @property
    def control_steps(self) -> int:
        return self.num_chunks * self.control_steps_per_chunk

    @property
    def episode_length_s(self) -> float:
        """The simulated length of an episode [s]: `episode_s` rounded up to whole chunks of
        control steps, what every time share and pace of the episode is measured against."""
        return self.control_steps * self.control_dt_s


#: SimConfig fields added after run folders had been saved without them.
ADDED_LATER = ("walk_step_credit_s", "friction_scale_min", "friction_scale_max",
                "episodes_per_genome", "slope_max_deg", "conditions_seed", "mass_scale_max",
                "rough_max_m")
_SIM_DEFAULTS = {f.name: f.default for f in dataclasses.fields(SimConfig)}

SIM_RANGES = {
    "timestep_s": (1e-6, 0.1), "episode_s": (1e-3, 3600.0), "control_every": (1, 1000),
    "chunk_s": (1e-6, 3600.0), "solver_iterations": (1, 1000), "compaction": (0, 8),
    "line_search_iterations": (1, 1000), "stall_time_s": (1e-3, 1e12),
    "stall_distance_m": (0.0, 100.0), "fall_clearance_m": (-1e12, 1.0),
    "initial_penetration_m": (-0.1, 0.1), "max_speed": (1e-3, 1e12),
    "upright_tilt_deg": (0.0, 180.0), "upright_height_fraction": (0.0, 1.0),
    "step_clearance_m": (0.0, 1.0), "touchdown_height_m": (0.0, 1.0),
    "walk_min_steps": (0, 10**6), "walk_min_speed_m_s": (-10.0, 10.0),
    "push_max_m_s": (0.0, 10.0), "push_earliest_fraction": (0.0, 1.0),
    "push_latest_fraction": (0.0, 1.0), "walk_pace_m_s": (1e-6, 100.0),
    "walk_step_credit_s": (0.0, 3600.0), "friction_scale_min": (0.01, 100.0),
    "friction_scale_max": (0.01, 100.0), "episodes_per_genome": (1, 10**4),
    "slope_max_deg": (0.0, 45.0), "conditions_seed": (-1, 2**31 - 1),
    "mass_scale_max": (0.0, 0.9), "rough_max_m": (0.0, 0.2),
}
"""The closed range every numeric SimConfig field must lie in (finite, physically sane, and
countable by the rollout's int32 counters)."""

SIM_PRESETS = {
    # The paper's setting: RK4 at 0.2 ms for 5 s.
    "paper": SimConfig(timestep_s=0.0002, integrator="rk4", episode_s=5.0, control_every=5),
    "default": SimConfig(),
    # Short episodes at a coarse step, for tests and looks (too short for walking to count).
    "short": SimConfig(timestep_s=0.002, episode_s=2.0),
}

