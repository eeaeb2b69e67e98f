"""The live view's port (hhel_bringup.foxglove), apart from the bridge so the orchestrator can
check it without importing foxglove-sdk (0.15-0.19 s of a run's start-up)."""

from __future__ import annotations

import socket

DEFAULT_PORT = 8765
"""Foxglove's default WebSocket port."""


def port_in_use(host: str, port: int) -> bool:
    """Whether a TCP server could not listen on host:port now."""
    with socket.socket() as probe:
        try:
            probe.bind((host, port))
        except OSError:
            return True
    return False
