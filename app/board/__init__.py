"""The board in a tab's scene: the view that draws it and is grabbed, the drag-to-tilt mapping,
and the shapes the features draw on it."""
