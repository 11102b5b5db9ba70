"""Segmentation: the overlay on the board, the panel and its report, and the feature that runs them."""
