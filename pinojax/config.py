"""Configuration: frozen dataclasses for everything that fixes shapes or compiled code.

Values that may change between genomes or be swept (GA rates, controller parameters) are traced
arrays elsewhere; what is here is static: changing it recompiles.
"""

from __future__ import annotations

import dataclasses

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
    line_search_iterations: int = 4
    """Line-search iterations per solver iteration."""
    stall_time_s: float = 0.5
    """A robot whose centre of mass stays within `stall_distance_m` this long has stalled."""
    stall_distance_m: float = 0.01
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
    """Alternating steps an episode needs to count as a walk (with the conditions of
    `pinojax.gait.walks`)."""
    walk_min_speed_m_s: float = 0.02
    """Mean forward speed of the centre of mass an episode needs to count as a walk [m/s]."""
    push_max_m_s: float = 0.04
    """During evolution every robot is pushed once per episode: its root's horizontal velocity
    changes by up to this much [m/s], in a random direction (uniform over the disc), at a
    random time between the two fractions of the episode below. 0: no pushes. Recorded and
    replayed episodes are not pushed."""
    push_earliest_fraction: float = 0.3
    push_latest_fraction: float = 0.8
    walk_pace_m_s: float = 0.1
    """The walk objective credits forward distance up to this mean speed over the episode
    [m/s]: a faster gait scores no more, so lasting the episode is what pays."""

    def __post_init__(self):
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; choose one of "
                             f"{', '.join(INTEGRATORS)}")
        for name in ("timestep_s", "episode_s", "chunk_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        for name in ("control_every", "solver_iterations", "line_search_iterations"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")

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


SIM_PRESETS = {
    # The paper's setting: RK4 at 0.2 ms for 5 s.
    "paper": SimConfig(timestep_s=0.0002, integrator="rk4", episode_s=5.0, control_every=5),
    "default": SimConfig(),
    # Short episodes at a coarse step, for tests and looks (too short for walking to count).
    "short": SimConfig(timestep_s=0.002, episode_s=2.0),
}
