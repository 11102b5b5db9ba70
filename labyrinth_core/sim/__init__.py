"""The simulated Labyrinth: mazes as data (`maze`), 2-D geometry, the pymunk board (`physics`,
`batched` for many boards in lockstep), progress along the marked path, the paper's game
protocol (`game`), the passability check (`maze_check`), a Gymnasium environment (`env`), and
the strict pydantic base of the library's settings and data models (`strict.StrictModel`).

Everything above this layer sees the board only through these modules.
"""
