"""Replay: the Demonstrations panel, the play head over a recorded game, and the feature that runs them."""
