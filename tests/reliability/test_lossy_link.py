"""Mission upload and download through a link that drops 25 % of datagrams each way.

A small UDP relay in the test sits between a pymavlink ground station and the real
vehicle and drops each datagram with probability 0.25 in each direction (a seeded numpy
Generator); the plan read back equals the plan sent, item for item.
"""

from __future__ import annotations

import selectors
import socket
import threading
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from tests.integration.vehicle_process import free_udp_port, start_vehicle
from tests.reliability.mission_peer import Peer, item_key, plan_items

LOSS = 0.25


class LossyRelay:
    """Vehicle <-> relay <-> client over loopback, dropping datagrams at random."""

    def __init__(self, vehicle_side_port: int, client_port: int, seed: int) -> None:
        # one stream per direction: a direction's i-th datagram meets the same draw however
        # the two directions interleave in time
        up, down = np.random.SeedSequence(seed).spawn(2)
        self.rng = {"up": np.random.default_rng(up), "down": np.random.default_rng(down)}
        self.to_vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.to_vehicle.bind(("127.0.0.1", vehicle_side_port))  # the vehicle sends here
        self.to_client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.to_client.bind(("127.0.0.1", 0))  # the client hears the vehicle from here
        self.client = ("127.0.0.1", client_port)
        self.vehicle: tuple[str, int] | None = None
        self.passed = {"up": 0, "down": 0}
        self.dropped = {"up": 0, "down": 0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> LossyRelay:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.to_vehicle.close()
        self.to_client.close()

    def _keep(self, direction: str) -> bool:
        if self.rng[direction].random() < LOSS:
            self.dropped[direction] += 1
            return False
        self.passed[direction] += 1
        return True

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self.to_vehicle, selectors.EVENT_READ)
        sel.register(self.to_client, selectors.EVENT_READ)
        while not self._stop.is_set():
            for key, _ in sel.select(timeout=0.05):
                sock = key.fileobj
                assert isinstance(sock, socket.socket)
                data, addr = sock.recvfrom(65536)
                if sock is self.to_vehicle:  # from the vehicle, down to the client
                    self.vehicle = addr
                    if self._keep("down"):
                        self.to_client.sendto(data, self.client)
                elif self.vehicle is not None and self._keep("up"):
                    self.to_vehicle.sendto(data, self.vehicle)
        sel.close()


def test_upload_and_download_survive_25_percent_loss_each_way(tmp_path: Path) -> None:
    relay_port, client_port = free_udp_port(), free_udp_port()
    gcs = Peer(client_port, 245)
    vp = start_vehicle(tmp_path, client_port=relay_port, speedup="1", log_dir=None)
    try:
        with LossyRelay(relay_port, client_port, seed=11) as relay:
            gcs.wait_heartbeat()
            items = plan_items(8)
            start = dict(relay.dropped)
            assert gcs.upload(items, timeout_s=12.0) == mavlink2.MAV_MISSION_ACCEPTED
            got = gcs.download(timeout_s=12.0)
            sent = [item_key(mavlink2.MAVLink_mission_item_int_message(1, 1, *it)) for it in items]
            assert [item_key(m) for m in got] == sent
            # the link really was lossy during the transfers, both ways
            assert relay.dropped["up"] > start["up"] and relay.dropped["down"] > start["down"]
            total = {d: relay.dropped[d] + relay.passed[d] for d in ("up", "down")}
            for d in ("up", "down"):  # the loss rate within 4 binomial sigmas of 25 %
                n = total[d]
                sigma = (LOSS * (1 - LOSS) / n) ** 0.5
                assert abs(relay.dropped[d] / n - LOSS) < 4 * sigma, (d, relay.dropped, total)
    finally:
        gcs.close()
        assert vp.stop() == 0, vp.console()
