"""Settings of the service, read from environment variables with the prefix ``UR5_``."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict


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
    static_dir: Path | None = Field(
        None, description="Folder of the dashboard files (default: the checkout's static/)."
    )
    guide_dir: Path | None = Field(
        None,
        description="Folder of the built documentation site served at /guide/ "
        "(default: the checkout's site/, written by make docs).",
    )
    log_level: Literal["debug", "info", "warning", "error", "critical"] = Field(
        "info", description="Log level (debug, info, warning, error, critical)."
    )
    log_format: Literal["text", "json"] = Field(
        "text", description="Log line format: text (key=value pairs) or json (one object a line)."
    )
    # -- REST API and run service (app/api, app/runs) -----------------------------------------
    workers: int = Field(2, ge=1, le=32, description="Worker processes that execute runs.")
    queue_size: int = Field(
        16, ge=0, le=10_000, description="Runs that may wait for a worker; beyond: 429."
    )
    max_duration: float = Field(60.0, gt=0, le=3600, description="Longest run [s].")
    max_samples: int = Field(
        120_001, ge=10, le=10_000_000, description="Budget of output_rate x duration samples."
    )
    max_control_samples: int = Field(
        120_000,
        ge=10,
        le=100_000_000,
        description="Budget of control_rate x duration control steps of a run; beyond: 422.",
    )
    max_output_rate: float = Field(2000.0, gt=0, description="Highest run output rate [Hz].")
    max_batch: int = Field(1000, ge=1, le=1_000_000, description="Longest batch request.")
    max_body_bytes: int = Field(
        1 << 20, ge=1024, description="Largest request body [bytes]; beyond: 413."
    )
    api_token: str | None = Field(
        None, description="If set, creating or deleting runs needs 'Authorization: Bearer ...'."
    )
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="Origins allowed by CORS (comma-separated)."
    )
    min_free_mb: float = Field(
        50.0, ge=0, description="Free space the run store's disk needs [MiB]; below: 507."
    )
    run_timeout: float = Field(
        120.0, gt=0, le=86_400, description="Wall-clock limit of one run [s]; then timed_out."
    )
    run_chunk_duration: float = Field(
        0.1, gt=0, le=10, description="Simulated time per streamed chunk of samples [s]."
    )
    # -- connections (app/connections.py, the scene's gate) -----------------------------------
    header_timeout: float = Field(
        10.0,
        gt=0,
        le=600,
        description="A connection that has not sent a whole request head by then is closed [s].",
    )
    max_connections: int = Field(
        1000, ge=1, le=1_000_000, description="Concurrent connections (and requests); beyond: 503."
    )
    allowed_hosts: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Host header values accepted (comma-separated, '*.example.org' allowed); "
        "none: any (loopback use).",
    )

    # -- studies on Dask (app/studies) ---------------------------------------------------------
    dask_scheduler: str | None = Field(
        None,
        description="Address of an existing Dask scheduler (tcp://host:8786) for studies; "
        "unset: an embedded local cluster.",
    )
    dask_workers: int | None = Field(
        None,
        ge=1,
        le=256,
        description="Worker processes of the embedded Dask cluster (default: the core count).",
    )
    max_study_runs: int = Field(
        10_000, ge=1, le=1_000_000, description="Most member runs of one study; beyond: 422."
    )
    study_queue_size: int = Field(
        4, ge=1, le=1000, description="Studies that may wait for the cluster; beyond: 429."
    )

    @field_validator("cors_origins", "allowed_hosts", mode="before")
    @classmethod
    def _split_origins(cls, value: object) -> object:
        if isinstance(value, str):
            return [o.strip() for o in value.split(",") if o.strip()]
        return value

    @field_validator("log_level", "log_format", mode="before")
    @classmethod
    def _lower(cls, value: object) -> object:
        return value.strip().lower() if isinstance(value, str) else value


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings (read once)."""
    return Settings()
