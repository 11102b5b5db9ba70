"""Play: the tab's own game (session), its panel and the feature that runs them."""
