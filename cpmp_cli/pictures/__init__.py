"""What people look at: the renderer, the figures, `cpmp show` and the summary."""
