"""cpmp: Combining Planning and Motion Planning (Choi & Amir) as a command-line toolchain."""

__version__ = "0.1.0"
