"""The task suite: one module per task, each a `Task` subclass; `maple_rl.sim.registry.TASKS` lists them."""
