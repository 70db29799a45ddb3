"""The web app's one settings object (``KINEFIT_`` environment variables or arguments).

Pipeline classes never see it: the worker hands each stage its own small config. Unsafe
combinations are refused here, before anything listens: without a token the app serves this
machine only (``host`` must be a loopback address), because anyone who can reach it could
otherwise change templates and sessions.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

LOOPBACK_NAMES = {"localhost"}
MIN_TOKEN_CHARS = 16


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and ``localhost``; ``0.0.0.0`` and names are not."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class Settings(BaseSettings):
    """Where the app listens, who may change it, where it keeps its data, how much it takes."""

    model_config = SettingsConfigDict(env_prefix="KINEFIT_", frozen=True)

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)  # 0: any free port
    viser_port: int = Field(8081, ge=0, le=65535)  # taken → viser picks the next free one
    data_dir: Path = Path("kinefit-data")
    source: str = "sim"  # the first source: sim|replay|video|webcam|realsense (app/sources.py)
    source_arg: str | None = None  # replay/video/realsense file, webcam device number
    exercise: str = "deep_squat"  # the simulator's exercise at start
    pose_model: Path | None = None  # a plug-in 2D model's TOML file (RGB-D sources), else BlazePose
    enroll_defaults: bool = True  # enrol every simulator exercise on first start
    frame_queue: int = Field(8, ge=1, le=1024)  # worker → web process, frames dropped when full
    client_queue: int = Field(4, ge=1, le=1024)  # per websocket client, drop-oldest frames
    avatar_hz: float = Field(30.0, gt=0, le=60)  # viser scene updates per second at most
    avatar: bool = True  # run the viser server (off in API tests)
    worker: bool = True  # run the worker process (off in API tests)
    # ---- security (README "Security model") ----
    token: SecretStr | None = None  # Bearer token for every state-changing request
    token_file: Path | None = None  # or read it from this file (a docker/compose secret)
    private: bool = False  # reads and the live view need the token too
    cors_origins: list[str] = []  # other origins allowed to call the API (none by default)
    # ---- input limits (README "Limits") ----
    max_upload_mb: float = Field(16.0, gt=0, le=1024)  # any request body, MiB
    max_frames: int = Field(36_000, ge=2)  # frames in a scored file (20 min at 30 fps)
    max_template_frames: int = Field(1_800, ge=2)  # frames in one template (a rep ≤ 60 s)
    # ---- fault tolerance ----
    worker_silent_s: float = Field(20.0, gt=0)  # no message for this long: the worker is hung

    @model_validator(mode="after")
    def _safe(self) -> Settings:
        token = self.bearer_token()
        if token is not None and len(token) < MIN_TOKEN_CHARS:
            raise ValueError(f"KINEFIT_TOKEN must be at least {MIN_TOKEN_CHARS} characters")
        if token is None and not is_loopback(self.host):
            raise ValueError(
                f"refusing to listen on {self.host} without a token: anyone who can reach it"
                " could change templates and sessions. Set KINEFIT_TOKEN (or"
                " KINEFIT_TOKEN_FILE), or listen on 127.0.0.1"
            )
        if self.private and token is None:
            raise ValueError("KINEFIT_PRIVATE=1 needs a token (KINEFIT_TOKEN or _TOKEN_FILE)")
        return self

    def bearer_token(self) -> str | None:
        """The token from ``token`` or ``token_file`` (stripped), None when neither is set."""
        if self.token is not None and self.token.get_secret_value().strip():
            return self.token.get_secret_value().strip()
        if self.token_file is not None:
            try:
                text = self.token_file.read_text().strip()
            except OSError as exc:
                raise ValueError(f"KINEFIT_TOKEN_FILE {self.token_file}: {exc.strerror}") from None
            return text or None
        return None

    @property
    def max_upload_bytes(self) -> int:
        return int(self.max_upload_mb * 2**20)

    @property
    def templates_dir(self) -> Path:
        return self.data_dir / "templates"

    @property
    def database(self) -> Path:
        return self.data_dir / "kinefit.sqlite3"
