"""The engine: MuJoCo MJX and the C engine, for tasks that simulate a robot.

    sim_config   the simulation settings (`SimConfig`): physics, episode rules, conditions
    rollout      the batched MJX episode of a population, and one recorded episode
    episode      the rules of an episode (falls, stalls, the metrics), shared by both engines
    replay       the same episode in the C engine (float64), from a robot.xml
    conditions   an evaluation's conditions (pushes, friction, slopes, masses, rough floors)
                 applied to a batch of models: `randomize -> (models, in_axes)`
    floor        the floor: flat, sloped by gravity, or a rough height field
    morphology   per-genome edits of one MJX model, with what MuJoCo derives from them
    gait         steps, uprightness and walks, read from an episode's contacts
    mjcf         the simulation settings written into and read from an MJCF
    _mjx, _cpu_linalg, _gl   shims: MJX's import, its linear algebra on the CPU, MuJoCo's GL

The generic evolution (`pinojax.evolve`, `pinojax.runner`, `pinojax.ga`, `pinojax.io`) never
imports it; the robot tasks (`pinojax.problems`) do.
"""
