"""Paced sending (MavlinkLink.set_pacing): a burst goes out one message per spacing, in order, and close()
writes out what is still queued (PX4's forwarding buffer loses a burst: companion/service/autopilots.py)."""

import socket
import struct

from companion.mavlink.link import MavlinkLink

SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)


def _peer():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    s.settimeout(3.0)
    return s


def _arrivals(s, n):
    """(kernel arrival time, NAMED_VALUE_FLOAT time_boot_ms) of n datagrams."""
    out = []
    for _ in range(n):
        data, anc, _, _ = s.recvmsg(65535, 64)
        sec, nsec = struct.unpack("qq", anc[0][2][:16])
        out.append((sec + nsec * 1e-9, struct.unpack("<I", data[10:14])[0]))
    return out


def test_a_paced_burst_goes_out_one_message_per_spacing_in_order():
    peer = _peer()
    link = MavlinkLink(f"udpout:127.0.0.1:{peer.getsockname()[1]}", 1, 191)
    try:
        link.set_pacing(0.01)
        for i in range(20):
            assert link.send(link.mav.named_value_float_encode(i, b"NF_T", float(i)))
        got = _arrivals(peer, 20)
        assert [k for _, k in got] == list(range(20))
        gaps = [b - a for (a, _), (b, _) in zip(got, got[1:])]
        assert min(gaps) >= 0.009
    finally:
        link.close()
        peer.close()
    assert link.paced_sent == 20 and link.paced_dropped == 0


def test_unpaced_sends_at_once_and_close_writes_out_the_paced_queue():
    peer = _peer()
    link = MavlinkLink(f"udpout:127.0.0.1:{peer.getsockname()[1]}", 1, 191)
    try:
        for i in range(5):
            link.send(link.mav.named_value_float_encode(i, b"NF_T", float(i)))
        assert link.queued == 0 and link.paced_sent == 0
        fast = _arrivals(peer, 5)
        assert fast[-1][0] - fast[0][0] < 0.009 * 4            # not paced: no spacing between them
        link.set_pacing(0.005)
        for i in range(5, 55):
            link.send(link.mav.named_value_float_encode(i, b"NF_T", float(i)))
        assert link.queued > 0
        link.close()
        assert [k for _, k in _arrivals(peer, 50)] == list(range(5, 55))
    finally:
        peer.close()
