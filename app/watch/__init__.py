"""Watch: the paced agent game, its marks on the board, its panel and the feature that runs them."""
