"""The viser 3D scene, served on its own port by the app's lifespan."""

__all__: list[str] = []  # nothing re-exported: import the modules themselves
