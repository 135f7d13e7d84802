"""The robot's C-space: the scene and its simulator, OMPL exploration per mode, IK, the audit."""
