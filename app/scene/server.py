"""Lifecycle of the viser server: started and stopped by the app's lifespan."""

from __future__ import annotations

import socket


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that is free right now on ``host``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


class SceneServer:
    """Owns one ``viser.ViserServer``; ``port=0`` picks a free port (see ``.port``)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.host = host
        self.port = port if port != 0 else free_port(host)
        self.server = None

    def start(self) -> None:
        import viser

        self.server = viser.ViserServer(host=self.host, port=self.port, verbose=False)
        self.server.scene.add_grid("/ground", width=2.0, height=2.0)

    def stop(self) -> None:
        if self.server is not None:
            self.server.stop()
            self.server = None
