"""Locally Weighted Projection Regression (Vijayakumar, D'Souza & Schaal 2005), one model or many at once.

- `config.LWPRConfig`: the reference implementation's settings and defaults;
- `model.LWPR`: one incremental regressor (its receptive fields per output), `LWPRDivergedError`;
- `fields`: the receptive fields' state rows, their layout and folded predictors;
- `update`, `kernel`: the fields' incremental update, in numpy around compiled (numba) kernels;
- `predict`: the compiled prediction loops and the folding of fields into predictor matrices;
- `batch`: updating and asking many models in one pass, bit for bit as one at a time;
- `pool.PredictorPool`: many models' folded fields kept in one matrix, refolded after each update.

The modules of this package import one another by module, never through this file.
"""

from .config import LWPRConfig
from .model import LWPR, LWPRDivergedError

__all__ = ["LWPR", "LWPRConfig", "LWPRDivergedError"]
