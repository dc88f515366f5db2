"""UR5 Studio service: FastAPI REST API, run workers, viser scene and the dashboard."""
