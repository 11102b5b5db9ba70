"""Practice: sessions started from the page, their live learning curves, Compare, and the board's replay of their games."""
