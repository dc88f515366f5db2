"""UR5 Studio service: FastAPI REST API, run workers, viser scene and the dashboard."""

__all__: list[str] = []  # nothing re-exported: import the modules themselves
