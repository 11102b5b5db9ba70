"""Learning from observation with primitives (the paper's three-part framework).

- `memory.PrimitiveMemory`: observed primitive instances indexed by their start state, the
  scaled weighted metric of Eq. 1, and per-experience distance scale factors for practice;
- `selection`: the primitive type of the nearest experience;
- `subgoal`: kernel regression over the N nearest experiences of that type (Eq. 2);
- `frames`, `actions`: canonical wall/corner frames and the learned action generator (LWR);
- `agent.PrimitiveAgent`: the policy that plays a whole maze with them (`--policy agent:...`).
"""

from . import policy  # noqa: F401 - registers `--policy agent:...`
from .config import LearnerConfig
from .memory import PrimitiveMemory
from .selection import select_primitive
from .subgoal import decide

__all__ = ["LearnerConfig", "PrimitiveMemory", "decide", "select_primitive"]
