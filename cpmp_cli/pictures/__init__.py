"""What people look at: the renderer, the figures, `cpmp show` and the summary.

The choices the command line offers for pictures live here, where listing them
imports neither MuJoCo (``view``) nor matplotlib (``figures``).
"""

# --plane NAME -> the world axis normal to it (view.scene_plane).
PLANE_NORMALS = {"xy": 2, "yz": 0, "xz": 1}

# --drawer NAME for the decomposition (figures.partition_picture): auto picks dot for small trees.
DRAWERS = ("auto", "dot", "matplotlib")
