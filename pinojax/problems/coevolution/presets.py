"""The co-evolution's run configs (`--preset`): table 2's GA, the paper's or the default
simulation, and a quick one; its default objective, `walk`."""

from __future__ import annotations

import dataclasses

from pinojax.config import GAConfig, RunConfig
from pinojax.engine.sim_config import SIM_PRESETS, SimConfig

#: The default run: the paper's GA (table 2), the default simulation (Euler, 1 ms, 5 s).
DEFAULT = RunConfig(problem="coevolution", objectives=("walk",), sim=SimConfig(),
                    preset="default")

PRESETS = {
    # Table 2 of the paper and its simulation setting (RK4, 0.2 ms, 5 s).
    "paper": dataclasses.replace(DEFAULT, sim=SIM_PRESETS["paper"], preset="paper"),
    "default": DEFAULT,
    # A few minutes on a 2-core laptop: a small population, the default simulation (a walk
    # needs the whole 5 s episode).
    "quick": dataclasses.replace(DEFAULT, ga=GAConfig(population_size=32), generations=15,
                                 checkpoint_every=5, preset="quick"),
}
"""Named configs: `--preset NAME` starts from one, flags then change single fields."""


def presets(problem: str = "coevolution") -> dict[str, RunConfig]:
    """`PRESETS` for the co-evolution task `problem` (its own or the paper body's)."""
    return {name: dataclasses.replace(config, problem=problem)
            for name, config in PRESETS.items()}
