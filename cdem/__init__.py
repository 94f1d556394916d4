"""cdem: cohesive discrete element method for fracture of granular rocks (NSCD, 2D and 3D)."""

__version__ = "0.1.0"

__all__ = ["CohesionParams", "ContactParams", "Scene", "Scene3D", "__version__"]


def __getattr__(name):
    # Lazy import keeps `cdem --version` and spec validation free of Numba start-up.
    if name == "Scene":
        from cdem.scene import Scene

        return Scene
    if name == "CohesionParams":
        from cdem.engine.laws.cohesion import CohesionParams

        return CohesionParams
    if name == "ContactParams":
        from cdem.engine.laws.contact import ContactParams

        return ContactParams
    if name == "Scene3D":
        from cdem.scene3d import Scene3D

        return Scene3D
    raise AttributeError(f"module 'cdem' has no attribute {name!r}")
