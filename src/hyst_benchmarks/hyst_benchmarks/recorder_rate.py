"""Recorder throughput: messages per second that reach the bag without loss.

The recorder runs as its own process (``recorder``, as in a bench run). This
process publishes sensor-shaped ``JointState`` vectors (4 channels, the bench
QoS: reliable, keep-last 1000) on ``/bench/sensors`` at a given rate, paced
by the monotonic clock in bursts of one millisecond, for a given wall time;
then it announces the count in a final ``hyst_plant`` status on
``/diagnostics``, as the plant does at the end of a run. The recorder waits
for the announced count, finishes the bag and exits; the bag is read back
and the messages in it counted.

The publisher stands in for the plant, so the recorder runs with
``publisher_check: false``: with the check on it names this process a
foreign publisher of ``/bench/sensors`` and ``/diagnostics`` (it is no
``hyst_plant`` node) and, rightly, ignores its final status, so it never
ends by itself. The publisher also offers ``/bench/command`` and
``/controller/internals`` (never publishing, announcing 0 commands), so the
recorder's wait for the controller's writers before it subscribes to the
samples passes at once. The announced count covers ``/bench/truth`` too (a
plant publishes one truth per sample), which this benchmark does not
publish: the recorder finishes ``end_timeout_s`` after the last message it
received (it keeps waiting while a backlog drains) and exits 5, the bag
marked incomplete for the truth alone; any other exit is the row's error.

``python -m hyst_benchmarks.recorder_rate`` prints, per rate, the achieved
publish rate, the messages lost and the bag's bytes per message;
:func:`measure` returns the figures for ``make bench``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState

from hyst_experiments.runner import _executable
from hyst_common import topics
from hyst_common.domains import isolate_run
from hyst_common.ros_edge import VectorCodec, make_executor, qos_profile, ros_session
from hyst_common.topics import QosSpec
from hyst_recorder.bag.reader import read_messages

CHANNELS = (topics.ENCODER_POSITION, topics.ACCELEROMETER, topics.COIL1_CURRENT,
            topics.COIL2_CURRENT)


@dataclass(frozen=True)
class RecorderResult:
    """One rate's measurement.

    Attributes
    ----------
    rate_hz : float
        Requested publish rate [msg/s].
    published : int
        Messages published.
    publish_rate_hz : float
        Achieved publish rate [msg/s].
    recorded : int
        Messages of the stream found in the bag.
    lost : int
        ``published - recorded``.
    message_bytes : int
        Serialised size of one message [B].
    bag_bytes_per_message : float
        Size of the bag's MCAP file over its messages [B] (zstd chunks).
    error : str
        What went wrong, empty when it ran.
    """

    rate_hz: float
    published: int
    publish_rate_hz: float
    recorded: int
    lost: int
    message_bytes: int
    bag_bytes_per_message: float
    error: str = ""


class _Source(Node):
    def __init__(self) -> None:
        super().__init__("benchmark_recorder_source")
        qos = qos_profile(QosSpec())
        self.pub = self.create_publisher(JointState, topics.SENSORS, qos)
        self.diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, qos)
        # the controller's topics, offered and never published (see the module docstring)
        self.silent = [self.create_publisher(JointState, topic, qos)
                       for topic in (topics.COMMAND, topics.INTERNALS)]

    def final_status(self, n: int) -> None:
        values = {"state": topics.STATE_FINISHED, "samples": n, "clock_messages": 0,
                  "commands": 0}
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name="hyst_plant", message="finished",
                              values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        self.diag.publish(DiagnosticArray(status=[st]))


def _count_in_bag(bag: Path) -> tuple[int, float]:
    n = sum(1 for _ in read_messages(bag, topics=[topics.SENSORS]))
    total = sum(1 for _ in read_messages(bag))
    size = sum(f.stat().st_size for f in bag.glob("*.mcap"))
    return n, size / max(1, total)


def measure(rate_hz: float, duration_s: float = 3.0, end_timeout_s: float = 2.0) -> RecorderResult:
    """Publish at ``rate_hz`` for ``duration_s`` to a recorder process; count the bag.

    Parameters
    ----------
    rate_hz : float
        Messages per second [1/s].
    duration_s : float
        Publishing wall time [s].
    end_timeout_s : float
        The recorder's wait for the announced count, counted from the last
        message it received [s].
    """
    codec = VectorCodec(CHANNELS)
    domain = isolate_run()
    with domain or contextlib.nullcontext(), \
            tempfile.TemporaryDirectory(prefix="hyst_benchmark_rec_") as tmp:
        params = Path(tmp) / "params.yaml"
        params.write_text(
            "hyst_recorder:\n  ros__parameters:\n"
            f"    output_dir: {tmp}\n    run_name: bag\n    end_timeout_s: {end_timeout_s}\n"
            "    publisher_check: false\n")
        rec = subprocess.Popen([_executable("hyst_recorder", "recorder"), "--ros-args",
                                "--params-file", str(params)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        published, t_pub, error = 0, 0.0, ""
        try:
            with ros_session():
                node = _Source()
                executor = make_executor("single_threaded")
                executor.add_node(node)
                deadline = time.monotonic() + 30.0
                while (node.pub.get_subscription_count() < 1
                       or node.diag.get_subscription_count() < 1):
                    executor.spin_once(timeout_sec=0.01)
                    if time.monotonic() > deadline:
                        raise TimeoutError("the recorder did not subscribe")
                time.sleep(0.3)
                n_total = int(rate_hz * duration_s)
                burst_s = 0.001
                t0 = time.monotonic()
                k = 0
                while k < n_total:
                    due = min(n_total, int((time.monotonic() - t0) * rate_hz) + 1)
                    while k < due:
                        node.pub.publish(codec.encode(k * 100_000, (k * 1e-9, 0.1, 0.2, 0.3)))
                        k += 1
                    pause = t0 + k / rate_hz - time.monotonic()
                    if pause > 0:
                        time.sleep(min(pause, burst_s))
                t_pub = time.monotonic() - t0
                published = k
                node.final_status(published)
                node.diag.wait_for_all_acked()
                node.pub.wait_for_all_acked()
                node.destroy_node()
                executor.shutdown()
            code = rec.wait(timeout=end_timeout_s + 30)
            if code != topics.EXIT_INCOMPLETE:  # 5: the truth it was not sent (docstring)
                error = f"the recorder exited {code}, not {topics.EXIT_INCOMPLETE}"
        except (TimeoutError, subprocess.TimeoutExpired) as e:
            error = str(e) or type(e).__name__
        finally:
            if rec.poll() is None:
                rec.terminate()
                rec.wait()
        bag = Path(tmp) / "bag"
        recorded, bpm = _count_in_bag(bag) if (bag / "metadata.yaml").exists() else (0, 0.0)
    return RecorderResult(rate_hz, published, published / t_pub if t_pub else 0.0, recorded,
                          published - recorded, codec.size, bpm, error)


def main(argv: list[str] | None = None) -> int:
    """Print the recorder's throughput at each rate."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rates", type=float, nargs="+", default=[5000, 10000, 20000, 40000])
    p.add_argument("--duration", type=float, default=3.0, help="publishing time per rate [s]")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    results = [measure(r, a.duration) for r in a.rates]
    if a.json:
        print(json.dumps([asdict(r) for r in results], indent=2))
    else:
        print(f"{'rate':>8} {'achieved':>9} {'published':>9} {'recorded':>9} {'lost':>6} "
              f"{'B/msg':>6} {'bag B/msg':>9}")
        for r in results:
            print(f"{r.rate_hz:>8.0f} {r.publish_rate_hz:>9.0f} {r.published:>9} "
                  f"{r.recorded:>9} {r.lost:>6} {r.message_bytes:>6} "
                  f"{r.bag_bytes_per_message:>9.1f}" + (f"  ({r.error})" if r.error else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
