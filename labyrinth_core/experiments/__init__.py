"""The paper's experiments (observe.py: learning from observation, Figures 4 and 5) and the
benchmarks that time the simulators and the learner (bench_sim.py, bench_agent.py).

Each is a library function that takes its settings and returns plain figures; the command
line (labyrinth_core.cli.experiment, labyrinth_core.cli.bench) declares the commands."""
