"""batchrender: headless batch rendering of JSON scenes with moderngl on EGL.

See README.md for the command line, docs/scene-format.md for the scene format and
docs/architecture.md for the module map.
"""

__version__ = "0.1.0"
