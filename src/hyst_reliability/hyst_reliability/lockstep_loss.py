"""``hyst_lockstep_loss``: does the recorder get every message of short lockstep runs?

Runs the nominal lockstep trial of :mod:`hyst_reliability.faults`
(plant, controller and recorder as three processes, 0.25 s of the
reluctance force-tracking scenario) ``--runs`` times, with the bench's Fast
DDS profile (:data:`hyst_common.domains.BENCH_PROFILES`) or without it
(``--profile none``: a profile file that changes nothing, Fast DDS's defaults), optionally
beside ``--load`` CPU-bound processes. Per run it prints the messages the
bag lacks against the plant's final announcement, the recorder's exit code,
the UDP datagrams the kernel dropped for a full receive buffer during the
run (``RcvbufErrors`` of ``/proc/net/snmp``, machine-wide) and whether
every subscriber had acknowledged every message when the plant ended, and
how long the plant waited for that; then the counts over the runs. A plant
that ends before every acknowledgement came may take with it the repair of
a sample its recorder lacks.

Example: ``hyst_lockstep_loss --runs 16 --profile none`` against
``hyst_lockstep_loss --runs 16``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import re
import statistics
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hyst_common.console import console_main
from hyst_common.domains import isolate_run

#: An XML profile file that changes nothing (one profile, not a default one, that no
#: entity uses: Fast DDS's defaults; a file without any profile logs an error).
_EMPTY_PROFILES = ('<?xml version="1.0" encoding="UTF-8" ?>\n'
                   '<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">'
                   '<profiles><participant profile_name="hyst_unused"><rtps/></participant>'
                   '</profiles></dds>\n')
#: The plant's last log line says whether its final wait for acknowledgements ended
#: with all of them ("every subscriber acknowledged in") and how long it took.
_ACK = re.compile(r"(every|not every) subscriber acknowledged (?:in|after) ([0-9.]+) s")


@dataclass(frozen=True)
class LossRun:
    """One nominal lockstep run.

    Attributes
    ----------
    lost : int
        Messages the bag lacks against the plant's final status (-1: no status).
    recorder_exit : int or None
        The recorder's exit code (None: it did not end within 15 s).
    rcvbuf_errors : int
        UDP datagrams dropped for a full receive buffer on this machine during the run.
    acknowledged : bool
        Every subscriber had acknowledged every message when the plant ended.
    final_ack_s : float or None
        The plant's final wait for acknowledgements [s] (None: not logged).
    """

    lost: int
    recorder_exit: int | None
    rcvbuf_errors: int
    acknowledged: bool
    final_ack_s: float | None

    @property
    def bad(self) -> bool:
        """True when the bag lacks messages or the recorder did not end cleanly."""
        return self.lost != 0 or self.recorder_exit != 0


def udp_rcvbuf_errors() -> int:
    """The kernel's count of UDP datagrams dropped for a full receive buffer."""
    rows = [line.split() for line in Path("/proc/net/snmp").read_text().splitlines()
            if line.startswith("Udp:")]
    return int(rows[1][rows[0].index("RcvbufErrors")])


def run_once(workdir: Path, env: dict[str, str]) -> LossRun:
    """One nominal lockstep run in ``workdir`` with ``env`` for the three processes."""
    # heavy import: rclpy and the ROS messages, only when used (imports without them)
    from hyst_reliability.processes import BenchProcesses
    from hyst_reliability.faults import PLANT, RECORDER, SCENARIO, _lost

    before = udp_rcvbuf_errors()
    with BenchProcesses(SCENARIO, ["hyst_plant.duration_s=0.25"], workdir, "lockstep",
                        env=env) as b:
        b.wait(PLANT, 60)
        recorder = b.wait(RECORDER, 15)
    dropped = udp_rcvbuf_errors() - before
    found = _ACK.findall((workdir / f"{PLANT}.log").read_text(errors="replace"))
    acked, wait_s = found[-1] if found else ("not every", None)
    return LossRun(_lost(b.bag), recorder, dropped, acked == "every",
                   float(wait_s) if wait_s is not None else None)


def _isolated(env: dict[str, str], empty_profile_dir: Path | None):
    """Reserve a domain in ``env`` with the bench's DDS defaults (:func:`isolate_run`);
    with ``empty_profile_dir``, a profile file there that changes nothing comes first."""
    if empty_profile_dir is not None:
        empty = empty_profile_dir / "empty_profiles.xml"
        empty.write_text(_EMPTY_PROFILES)
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(empty)
    return isolate_run(env)


def _spin() -> None:
    while True:
        pass


@console_main
def main(argv: list[str] | None = None) -> int:
    """Run the trials and print one line per run and a summary; 1 when a run lost messages."""
    p = argparse.ArgumentParser(prog="hyst_lockstep_loss", description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=16, help="lockstep runs (default 16)")
    p.add_argument("--profile", choices=("bench", "none"), default="bench",
                   help="the bench's Fast DDS profile, or none (Fast DDS defaults)")
    p.add_argument("--load", type=int, default=0,
                   help="CPU-bound processes running beside the bench (default 0)")
    args = p.parse_args(argv)
    if args.runs < 1 or args.load < 0:
        p.error("--runs must be >= 1 and --load >= 0")
    hogs = [multiprocessing.Process(target=_spin, daemon=True) for _ in range(args.load)]
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)  # a domain of its own, reserved below
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    with tempfile.TemporaryDirectory(prefix="hyst_loss_") as tmp, \
            _isolated(env, Path(tmp) if args.profile == "none" else None):
        print(f"{args.runs} lockstep runs of 0.25 s, profile "
              f"{Path(env['FASTRTPS_DEFAULT_PROFILES_FILE']).name}, {args.load} CPU-bound "
              f"processes beside them", flush=True)
        for h in hogs:
            h.start()
        try:
            runs = []
            for i in range(args.runs):
                r = run_once(Path(tmp) / f"run_{i}", env)
                runs.append(r)
                ack = f"{r.final_ack_s:.3f} s" if r.final_ack_s is not None else "n/a"
                print(f"run {i:2d}: lost {r.lost:4d}, recorder exit {r.recorder_exit}, "
                      f"UDP receive-buffer drops {r.rcvbuf_errors}, all acknowledged "
                      f"{'yes' if r.acknowledged else 'no'}, plant's final wait {ack}",
                      flush=True)
        finally:
            for h in hogs:
                h.terminate()
    waits = [r.final_ack_s for r in runs if r.final_ack_s is not None]
    median = f"{statistics.median(waits):.3f} s" if waits else "n/a"
    bad = sum(r.bad for r in runs)
    acked = sum(r.acknowledged for r in runs)
    print(f"{bad} of {len(runs)} runs lost messages or ended the recorder uncleanly; "
          f"{acked} of {len(runs)} ended with every message acknowledged; "
          f"median final wait {median}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
