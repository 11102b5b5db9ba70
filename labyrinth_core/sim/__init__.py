"""The simulated Labyrinth: mazes as data (`maze`), 2-D geometry, the pymunk board (`physics`,
`batched` for many boards in lockstep), progress along the marked path, the paper's game
protocol (`game`), the passability check (`maze_check`) and a Gymnasium environment (`env`).

Everything above this layer sees the board only through these modules.
"""
