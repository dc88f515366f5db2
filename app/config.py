"""Settings of the service, read from environment variables with the prefix ``UR5_``."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Every setting of UR5 Studio; ``UR5_<NAME>`` in the environment overrides the default."""

    model_config = SettingsConfigDict(env_prefix="UR5_", extra="ignore")

    host: str = Field("127.0.0.1", description="Address the dashboard/API binds to.")
    port: int = Field(8000, ge=0, le=65535, description="Dashboard and API port.")
    scene_port: int = Field(
        8080, ge=0, le=65535, description="3D scene (viser) port; 0 picks a free one."
    )
    scene_enabled: bool = Field(True, description="Start the viser scene with the app.")
    scene_public_url: str | None = Field(
        None,
        description="Where browsers reach the scene (e.g. behind a proxy: /scene/). "
        "Default: the host the browser used, on scene_port.",
    )
    data_dir: Path = Field(Path("data"), description="Folder of the SQLite run store.")
    log_level: str = Field("info", description="Log level (debug, info, warning, error).")


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings (read once)."""
    return Settings()
