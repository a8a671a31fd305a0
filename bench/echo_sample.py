"""`husp bench echo_sample`: the render-time image's stage 1 alone (`Scanner.sample`: the
three echo volumes in one compiled pass, husp_echo_sample.c, the anisotropy, the look-ups;
docs/image-engine.md §2d), on the wrist's and the femoral case's echo models at their first
target at the console's defaults: the plain plane and through a pressed-looking sampling
map (the pixels displaced smoothly). Printed for each: the CPU ms a call (all threads,
median of REPEAT), the best wall ms and the stage's parts (CPU ms a call). `--baseline
CHECKOUT` runs the same with another checkout's code and kernels first, in the same run
(main's echo sample interpolated the codes in dB; this one sums their power), then this
checkout, then the baseline again, so the machine's load falls on both alike.

    husp bench echo_sample [--cases DIR] [--repeat N] [--baseline CHECKOUT]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASES = ("wrist-carpal-tunnel", "femoral-triangle-sax")


def bench_lines(cases_dir: Path, repeat: int) -> list[str]:
    """The bench's lines (runs in either checkout: Scanner.sample and its clock are in
    both)."""
    import numpy as np

    from husp.cases import load_case
    from husp.cases.engine import ImageEngine
    from husp.cases.reslice import reslice
    from husp.scanner.state import ConsoleSettings
    from husp.tissue.warp import warped_reslice

    lines = []
    for name in CASES:
        if not (cases_dir / name).is_dir():
            continue
        case = load_case(cases_dir / name)
        engine = ImageEngine(case, kernels="fast")
        sc = engine.scanner
        plane = engine.plane(case.targets[0].pose)
        view = sc.view(ConsoleSettings())
        w, h = view.width_px, view.height_px
        v, u = np.mgrid[0:h, 0:w].astype(np.float32)
        mu = u + 3.0 * np.sin(v / 40.0)
        mv = v - 12.0 * np.exp(-(((u - w / 2) / 80.0) ** 2)) * (v / h)
        labels = {
            "plain plane": reslice(case.labels, plane, w, h, order=0, engine="fast"),
            "through a map": warped_reslice(case.labels, plane, mu, mv, order=0, engine="fast"),
        }
        ats = {"plain plane": None, "through a map": (mu, mv)}
        lines.append(f"{name}: {w}x{h} px")
        for label, at in ats.items():
            sc.sample(plane, view, labels[label], at)  # warm: the pool, the volumes' pages
            cpus, walls, clock = [], [], {}
            for _ in range(repeat):
                sc.clock = clock
                c, t = time.process_time(), time.perf_counter()
                sc.sample(plane, view, labels[label], at)
                walls.append((time.perf_counter() - t) * 1e3)
                cpus.append((time.process_time() - c) * 1e3)
                sc.clock = None
            parts = ", ".join(f"{k[len('sample: ') :]} {c * 1e3 / repeat:.2f}"
                              for k, (_, c) in clock.items())  # fmt: skip
            lines.append(f"  {label:14s} cpu {statistics.median(cpus):6.2f} ms (median)  "
                         f"wall best {min(walls):6.2f} ms  [{parts}]")  # fmt: skip
    return lines


def baseline_lines(checkout: Path, cases_dir: Path, repeat: int) -> list[str]:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run by path: bench/ siblings
    from bench._baseline import lines_in_checkout  # the parent's only

    call = f"bench_lines(Path({str(cases_dir)!r}), {repeat})"
    return lines_in_checkout(checkout, Path(__file__), call, timeout_s=1200)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=Path, default=REPO / "cache" / "cases")
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--baseline", type=Path, default=None, metavar="CHECKOUT",
                    help="run the bench with that checkout's code and kernels too")  # fmt: skip
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error(f"--repeat {a.repeat}: must be at least 1")
    if a.baseline is not None and not (a.baseline / "husp" / "cases").is_dir():
        ap.error(f"--baseline {a.baseline}: not a HUSP checkout (no husp/cases)")
    cases_dir = a.cases.resolve()
    runs = [("this checkout", None)]
    if a.baseline is not None:
        runs = [("baseline", a.baseline), ("this checkout", None), ("baseline again", a.baseline)]
    for label, checkout in runs:
        print(f"{label} (load average {os.getloadavg()[0]:.1f})")
        if checkout is None:
            print("\n".join(bench_lines(cases_dir, a.repeat)))
        else:
            print("\n".join(baseline_lines(checkout.resolve(), cases_dir, a.repeat)))
    print(f"(load average {os.getloadavg()[0]:.1f} at the end)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
