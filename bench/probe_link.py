"""The virtual probe end to end, for a while: huspd with the chip emulator, fed by a
simulator profile, writes to its pseudo-terminal; this reads it with pyserial and
husp.probe.wire and prints what the line carried (frames the probe sent, received, lost,
CRC/COBS errors), the loop's timing as the probe reported it (overruns, skipped ticks,
spacing of the sample timestamps) and the attitude error against the stream's truth.

    husp bench probe_link [--profile scan] [--seconds 30] [--rate 30] [--mode attitude]
                          [--priority N]
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
from pathlib import Path

import numpy as np

from husp.probe import wire
from husp.probe.link import ProbeLink
from husp.probe.virtual import VirtualProbe
from husp.rotations import wrap_rad
from husp.sim.stream import MIN_RATE_HZ, export_stream


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="husp bench probe_link",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--profile", default="scan", help="simulator profile (scan)")
    ap.add_argument("--ideal", action="store_true", help="no sensor errors in the stream")
    ap.add_argument("--seconds", type=float, default=30.0, help="how long to read (30)")
    ap.add_argument("--rate", type=float, default=30.0, help="huspd loop rate, Hz (30)")
    ap.add_argument("--mode", default="attitude", choices=["attitude", "raw", "both"])
    ap.add_argument(
        "--priority", type=int, default=0, help="huspd --priority (SCHED_FIFO; needs root)"
    )
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "motion.csv"
        export_stream(args.profile, MIN_RATE_HZ, csv, ideal=args.ideal, seed=1)
        stream = np.loadtxt(csv, delimiter=",", skiprows=1)
        extra = ("--priority", str(args.priority)) if args.priority else ()
        probe = VirtualProbe(stream=csv, rate_hz=args.rate, mode=args.mode, extra_args=extra)
        with probe:
            with ProbeLink(probe.port, flush=False) as link:
                msgs = link.read_for(args.seconds)
                probe.process.send_signal(signal.SIGTERM)
                msgs += link.read_for(3.0)  # up to the final STATUS and the hang-up
            code = probe.stop()

    status = [m for m in msgs if isinstance(m, wire.StatusReport)]
    final = status[-1] if status else None
    att = [m for m in msgs if isinstance(m, wire.Attitude)]
    s = link.stats
    first = msgs[0].seq if msgs else 0
    print(
        f"virtual probe, profile {args.profile}{' (ideal)' if args.ideal else ''}, "
        f"{args.rate:g} Hz, mode {args.mode}, {args.seconds:g} s"
        f"{f', SCHED_FIFO {args.priority}' if args.priority else ''}; huspd exit {code}"
    )
    if final is not None:
        print(
            f"probe   frames sent {final.frames_sent} (from seq {first} on: "
            f"{final.frames_sent - first}), dropped at its buffer {final.tx_dropped}, "
            f"ticks {final.ticks}, overruns {final.overruns}, skipped {final.ticks_skipped}, "
            f"read errors {final.read_errors}"
        )
    d = s.decoder
    print(
        f"host    frames received {s.frames} {dict(s.by_type)}, lost (seq gaps) {s.dropped}, "
        f"CRC errors {d.crc_errors}, COBS errors {d.cobs_errors}, bytes dropped "
        f"{d.bytes_dropped}, hung up {link.hung_up}"
    )
    if len(att) > 2:
        t = np.array([m.t_us for m in att]) / 1e6
        dt = np.diff(t) * 1e3
        print(
            f"timing  sample spacing {np.median(dt):.3f} ms median, {dt.min():.3f}-"
            f"{dt.max():.3f} ms, {np.sum(dt > 1.5e3 / args.rate)} gaps > 1.5 periods"
        )
        ang = np.unwrap(np.radians(stream[:, 10:13]), axis=0)
        truth = np.stack([np.interp(t, stream[:, 0], ang[:, i]) for i in range(3)], axis=1)
        est = np.array([[m.roll, m.pitch, m.yaw] for m in att])
        err = np.degrees(wrap_rad(est - truth))[t > 1.0]
        rms = np.sqrt(np.mean(err**2, axis=0))
        print(
            f"attitude error vs truth after 1 s (deg): RMS roll {rms[0]:.2f} pitch "
            f"{rms[1]:.2f} yaw {rms[2]:.2f}; max {np.abs(err).max(axis=0).round(2)}"
        )
    return 0 if code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
