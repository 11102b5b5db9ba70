"""The paper's direct baseline: tabular Q-learning from states to tilt changes (Sutton & Barto §6.5).

- `config.DirectQConfig`: cell widths, actions, α, γ, τ, Qinit and the reward;
- `cells.StateCells`: a state's cell of (x, y, vx, vy, tilt x, tilt y) as one integer key;
- `table.QTable`: the sparse table of many learners (a cell exists once updated; `cellindex`: its hash
  table of cells), and the soft-max selection and the Q update as numba functions of one step;
- `observed`: the transitions of recorded games, run through the update before practice;
- `lockstep.play_curves`: the trials of a curve playing their games together on the batched game (a
  step: two numba kernels around the game's step).
"""

from .config import DirectQConfig
from .table import QTable

__all__ = ["DirectQConfig", "QTable"]
