"""Closing a TCP link delivers what was sent last, even with unread input pending (ArduSub SITL lost the
service's final STATUSTEXT when the socket was closed with a reset)."""

import socket
import threading
import time

from companion.mavlink.link import MavlinkLink


def test_the_last_statustext_arrives_although_the_peer_kept_sending():
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = server.getsockname()[1]
    got = bytearray()
    peer_ready = threading.Event()

    def peer():
        conn, _ = server.accept()
        conn.sendall(b"\x00" * 20_000)
        peer_ready.set()
        time.sleep(0.3)
        try:
            while chunk := conn.recv(65536):
                got.extend(chunk)
        except ConnectionResetError:
            got.extend(b"<reset>")
        conn.close()

    t = threading.Thread(target=peer)
    t.start()
    link = MavlinkLink(f"tcp:127.0.0.1:{port}", source_system=1, source_component=191)
    assert peer_ready.wait(5.0)
    time.sleep(0.1)
    link.send(link.mav.statustext_encode(4, b"NF: stopped; autopilot yaw now unaided"))
    link.close()
    t.join(5.0)
    server.close()
    assert b"NF: stopped; autopilot yaw now unaided" in got and b"<reset>" not in got
