"""A writer process for tests/test_assess_db.py: stores attempts into the history given as
argv[1] as fast as it can and prints each one's id once its transaction has committed (the
test kills it with SIGKILL at a random moment). Attempt k has k % 7 + 300 poses, so the
test can tell a whole track from a cut one."""

import sys

from husp.assess.db import Attempt, History


def attempt(k: int) -> Attempt:
    n = k % 7 + 300
    track = [
        {"t_s": i / 100, "x_mm": i * 0.1, "y_mm": k, "roll_deg": 0, "pitch_deg": 1, "yaw_deg": 2}
        for i in range(n)
    ]
    metrics = {"poses": float(n), "k": float(k), "path_length_mm": n * 0.1}
    return Attempt(f"trainee-{k % 3}", "wrist", "t1", "find_view", "practice", track, metrics)


def main() -> None:
    with History(sys.argv[1]) as h:
        k = len(h.attempts())
        while True:
            aid = h.add_attempt(attempt(k))
            print(aid, k, flush=True)
            k += 1


if __name__ == "__main__":
    main()
