# The sampled-data closed loop (docs/closed-loop.md).
control_rate: 500.0     # controller samples per second; input held in between
substeps: 2             # RKMK4 steps of the plant per control period (jax and numpy engines)
engine: jax             # jax (compiled, autodiff) | numpy (the readable reference) | scipy (the per-run solve_ivp oracle)
duration: null          # seconds to simulate; null: up to the reference's t_f
bound: 1000.0           # |p|, |v| or |Omega| beyond this marks a run diverged
body_radius: 0.0        # a run collides when closer than this to a wall [m]
rtol: 1.0e-12           # the scipy engine's DOP853 tolerances
atol: 1.0e-12
max_memory_gb: 4.0      # refuse a run, batch or table that would hold more float64 arrays than this
max_plant_steps: 1.0e8  # refuse a flight of more plant steps (duration x control_rate x substeps) than this
horizon_block: 0        # jax: scan to a multiple of this many samples, runs frozen past their own (0: exactly; docs/engine.md)
