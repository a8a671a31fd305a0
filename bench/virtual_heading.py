"""The virtual probe's heading as a trainee sees it: the server's VirtualProbeSource (huspd
over the chip emulator, fed by its motion feeder process) asked, like the page's keys, for a
90 deg turn, the way back to 0 and a long key hold to 82 deg (2 deg steps at 30 Hz); prints
for each the overshoot of the fused yaw, when it settles within 0.5 and 0.2 deg, and its
error 2, 5, 10 and 20 s later (a creep shows as errors that keep changing), all timed from
the request (for the hold: from the key's release).

    husp bench virtual_heading [--load] [--hold-s 25]

--load runs a thread in this process that holds the interpreter lock for ~20-40 ms every
30 ms (sorting a list), as the server's other work can: the live motion must not depend on
it. About 80 s.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import sys
import threading
import time

import numpy as np

from husp.server.pose import PoseSlot
from husp.server.virtual_source import VirtualProbeSource


def _busy() -> None:
    data = [random.random() for _ in range(300_000)]
    while True:
        sorted(data)
        time.sleep(0.03)


async def _record(hold_s: float) -> tuple[np.ndarray, list[tuple[float, float, float]]]:
    slot = PoseSlot()
    src = VirtualProbeSource(slot)
    task = asyncio.create_task(src.run())
    try:
        while not (src.state == "connected" and src.frames > 30):
            await asyncio.sleep(0.05)
        await asyncio.sleep(3.0)  # the compass has settled on the start
        rec: list[tuple[float, float]] = []
        asks: list[tuple[float, float, float]] = []
        t0 = time.monotonic()

        async def sample(seconds: float) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                rec.append((time.monotonic() - t0, slot.pose.yaw_deg))
                await asyncio.sleep(0.02)

        for goal in (90.0, 0.0):
            t_ask = time.monotonic() - t0
            src.orient(0.0, 0.0, goal)
            await sample(hold_s)
            asks.append((t_ask, goal, time.monotonic() - t0))
        yaw = 0.0
        while yaw < 82.0:  # a key held down: 2 deg per auto-repeat
            yaw = min(yaw + 2.0, 82.0)
            src.orient(0.0, 0.0, yaw)
            await sample(1 / 30)
        t_ask = time.monotonic() - t0  # timed from the key's release
        await sample(hold_s)
        asks.append((t_ask, 82.0, time.monotonic() - t0))
        return np.array(rec), asks
    finally:
        task.cancel()
        await src.close()


def _settle(t: np.ndarray, err: np.ndarray, tol: float) -> float:
    """The last time |err| was above tol (0 if never)."""
    out = np.nonzero(np.abs(err) > tol)[0]
    return float(t[out[-1]]) if len(out) else 0.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="husp bench virtual_heading",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--load", action="store_true", help="hold the interpreter lock meanwhile")
    ap.add_argument("--hold-s", type=float, default=25.0, help="seconds watched per request")
    args = ap.parse_args(argv)
    if args.load:
        threading.Thread(target=_busy, daemon=True).start()
    rec, asks = asyncio.run(_record(args.hold_s))
    print(f"virtual probe heading{' (with --load)' if args.load else ''}:")
    print("| request | overshoot | within 0.5 deg | within 0.2 deg | error 2 / 5 / 10 / 20 s |")
    print("|---|---:|---:|---:|---|")
    prev = 0.0
    names = ("turn to 90", "back to 0", "hold to 82")
    for (t_ask, goal, t_end), name in zip(asks, names, strict=True):
        seg = (rec[:, 0] >= t_ask) & (rec[:, 0] < t_end)
        t, err = rec[seg, 0] - t_ask, rec[seg, 1] - goal
        sign = 1.0 if goal > prev else -1.0
        prev = goal

        at = [float(err[min(np.searchsorted(t, s), len(err) - 1)]) for s in (2, 5, 10, 20)]
        over = max(0.0, float((sign * err).max()))
        s05, s02 = _settle(t, err, 0.5), _settle(t, err, 0.2)
        errs = " / ".join(f"{e:+.2f}" for e in at)
        print(f"| {name} | {over:.2f} deg | {s05:.2f} s | {s02:.2f} s | {errs} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
