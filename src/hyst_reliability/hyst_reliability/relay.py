"""A userspace link emulator: delay and drop IP packets passing a TUN device.

For kernels without ``sch_netem`` (``tc qdisc add ... netem`` fails). The
router namespace of :class:`~hyst_reliability.netns.TwoHosts` sends
every packet it forwards between the two hosts into a TUN device (policy
routing by input interface); this program reads each packet from the
device, drops it with probability ``loss``, holds the others for
``delay`` and writes them back into the device, from where the kernel
routes them on to their destination. Every packet between the hosts
crosses it once, so each direction gets the delay and the loss once.

Run as ``python -m hyst_reliability.relay --dev tn0 --delay-ms 1
--loss-percent 1 --seed 1`` inside the router namespace (needs
``/dev/net/tun`` and CAP_NET_ADMIN). It prints one line ``ready`` once it
is attached, and on SIGTERM or SIGINT a JSON line with its counts
(``received``, ``dropped``, ``forwarded``).
"""

from __future__ import annotations

import argparse
import fcntl
import heapq
import json
import os
import random
import select
import signal
import struct
import sys
import time

TUNSETIFF = 0x400454CA
IFF_TUN = 0x0001
IFF_NO_PI = 0x1000


def open_tun(name: str) -> int:
    """Attach to (or make) the TUN device ``name``; returns its file descriptor."""
    fd = os.open("/dev/net/tun", os.O_RDWR)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TUN | IFF_NO_PI))
    return fd


def tun_unavailable() -> str | None:
    """Why a TUN device cannot be opened here, or None when it can."""
    if not os.path.exists("/dev/net/tun"):
        return "/dev/net/tun does not exist (no TUN support)"
    try:
        os.close(os.open("/dev/net/tun", os.O_RDWR))
    except OSError as e:
        return f"/dev/net/tun cannot be opened: {e}"
    return None


def relay(fd: int, delay_s: float, loss: float, rng: random.Random,
          counts: dict[str, int], stop: list[bool]) -> None:
    """Forward packets read from ``fd`` back into it, delayed by ``delay_s``, some dropped.

    Parameters
    ----------
    fd : int
        The TUN device.
    delay_s : float
        Time each packet is held [s].
    loss : float
        Probability that a packet is dropped, in [0, 1].
    rng : random.Random
        Source of the drop decisions (seeded: reproducible drop patterns).
    counts : dict of str to int
        ``received``, ``dropped``, ``forwarded``; updated in place.
    stop : list of bool
        Set ``stop[0]`` to end the loop (from a signal handler).
    """
    queue: list[tuple[float, int, bytes]] = []
    seq = 0
    while not stop[0]:
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            os.write(fd, heapq.heappop(queue)[2])
            counts["forwarded"] += 1
        timeout = 0.1 if not queue else max(0.0, queue[0][0] - now)
        try:
            readable, _, _ = select.select([fd], [], [], timeout)
        except InterruptedError:
            continue
        if not readable:
            continue
        packet = os.read(fd, 65535)
        counts["received"] += 1
        if rng.random() < loss:
            counts["dropped"] += 1
            continue
        heapq.heappush(queue, (time.monotonic() + delay_s, seq, packet))
        seq += 1


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``python -m hyst_reliability.relay``."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dev", required=True, help="TUN device name")
    p.add_argument("--delay-ms", type=float, default=0.0, help="delay per packet [ms]")
    p.add_argument("--loss-percent", type=float, default=0.0, help="packets dropped [%%]")
    p.add_argument("--seed", type=int, default=1, help="seed of the drop decisions")
    args = p.parse_args(argv)
    if not (args.delay_ms >= 0.0 and 0.0 <= args.loss_percent <= 100.0):
        p.error("--delay-ms must be >= 0 and --loss-percent in [0, 100]")
    fd = open_tun(args.dev)
    counts = {"received": 0, "dropped": 0, "forwarded": 0}
    stop = [False]

    def _stop(*_):
        stop[0] = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    print("ready", flush=True)
    relay(fd, args.delay_ms * 1e-3, args.loss_percent / 100.0, random.Random(args.seed),
          counts, stop)
    print(json.dumps(counts), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
