"""The simulated Labyrinth: mazes as data (`maze`), 2-D geometry, the pymunk board (`physics`,
`batched` for many boards in lockstep), progress along the marked path, the paper's game
protocol (`game`, and `batched_game` for many games in lockstep), the passability check (`maze_check`),
Gymnasium environments: one game (`env`) and many on the batched game (`vector_env`), and the strict
pydantic base of the library's settings and data models (`strict.StrictModel`).

Everything above this layer sees the board only through these modules.
"""
