"""cdem: cohesive discrete element method for fracture of granular rocks (2D NSCD)."""

__version__ = "0.1.0"

__all__ = ["Scene", "__version__"]


def __getattr__(name):
    # Lazy import keeps `cdem --version` and spec validation free of Numba start-up.
    if name == "Scene":
        from cdem.scene import Scene

        return Scene
    raise AttributeError(f"module 'cdem' has no attribute {name!r}")
