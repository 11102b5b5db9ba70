"""Practice sessions (issue 13): one learner practising on one maze, kept in SQLite.

- `config`: `SessionConfig`, what a session is asked to do;
- `store`: `SessionStore`, the database every process shares (sessions, games, checkpoints);
  `rows`: what it hands out; `schema`: its tables and version;
- `lock`: `ServerLock`, so that two servers never run one database's queue;
- `arrays`: named arrays as npz bytes for the database, without pickle;
- `learners` (the primitive learners and `make_learner`) and `direct` (the direct ones) play a
  session's games on what `world` gives them both (the maze, the rules, the checkpoint envelope);
  `runner` runs a session, `service` the queue.
"""

from .config import SessionConfig, SessionConfigError, session_config
from .errors import SessionDatabaseError
from .lock import ServerLock
from .store import Checkpoint, GameRow, SessionRow, SessionStore, default_sessions_db

__all__ = [
    "Checkpoint",
    "GameRow",
    "ServerLock",
    "SessionConfig",
    "SessionConfigError",
    "SessionDatabaseError",
    "SessionRow",
    "SessionStore",
    "default_sessions_db",
    "session_config",
]
