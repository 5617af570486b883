"""The strings each client library wants for "listen where the vehicle sends"."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ConnectionUrls"]


@dataclass(frozen=True, slots=True)
class ConnectionUrls:
    """How a client reaches one vehicle's API link.

    The vehicle sends from ``vehicle_port`` to ``client_port``; a client listens on
    ``client_port`` (the ``udpin`` forms: the vehicle replies to whoever talks to it) or
    sends to ``vehicle_port`` (the ``udpout`` form). One client per link at a time."""

    host: str
    client_port: int
    vehicle_port: int

    @property
    def mavsdk(self) -> str:
        """MAVSDK ≥ 2 (the native ``mavsdk`` 4.x binding, mavsdk-grpc ≥ 2):
        ``add_any_connection`` / ``System.connect(system_address=...)``."""
        return f"udpin://0.0.0.0:{self.client_port}"

    @property
    def mavsdk_legacy(self) -> str:
        """MAVSDK 1.x's spelling of the same listening address."""
        return f"udp://:{self.client_port}"

    @property
    def pymavlink(self) -> str:
        """``mavutil.mavlink_connection(urls.pymavlink)``: listen for the vehicle."""
        return f"udpin:{self.host}:{self.client_port}"

    @property
    def pymavlink_out(self) -> str:
        """``mavutil.mavlink_connection(urls.pymavlink_out)``: send to the vehicle's port."""
        return f"udpout:{self.host}:{self.vehicle_port}"

    @property
    def mavproxy_master(self) -> str:
        """MAVProxy's ``--master`` argument (``mavproxy.py --master=...``)."""
        return f"--master=udpin:{self.host}:{self.client_port}"
