"""The paper's direct baseline: tabular Q-learning from states to tilt changes (Sutton & Barto §6.5).

- `config.DirectQConfig`: cell widths, actions, α, γ, τ, Qinit and the reward;
- `cells.StateCells`: a state's cell of (x, y, vx, vy, tilt x, tilt y) as one integer key;
- `table.QTable`: the sparse table of many learners (a cell exists once updated), soft-max
  selection and the Q update, vectorised across learners;
- `observed`: the transitions of recorded games, run through the update before practice;
- `lockstep.play_curves`: the trials of a curve playing their games together on the batched game.
"""

from .config import DirectQConfig
from .table import QTable

__all__ = ["DirectQConfig", "QTable"]
