"""save_case(overwrite=True) replaces a case in one step: a kill at any moment leaves the whole
old case or the whole new one at the path, never none (the library would drop it)."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time

import numpy as np

from husp import REPO_ROOT
from husp.cases import load_case
from husp.cases.format import save_case
from tests.cases_fixtures import tiny_case

SAVER = r"""
import dataclasses, sys
from pathlib import Path
from husp.cases.format import save_case
from tests.cases_fixtures import tiny_case
case = tiny_case()
out = Path(sys.argv[1])
print("ready", flush=True)
n = 0
while True:
    n += 1
    save_case(dataclasses.replace(case, title=f"version {n}"), out, overwrite=True)
"""


def test_a_kill_during_an_overwrite_leaves_a_whole_case(tmp_path):
    out = tmp_path / "lib" / "tiny"
    save_case(tiny_case(), out)
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    titles = set()
    for delay in np.random.default_rng(4).uniform(0.0, 0.5, 12):
        proc = subprocess.Popen(
            [sys.executable, "-c", SAVER, str(out)], stdout=subprocess.PIPE, env=env
        )
        assert proc.stdout.readline().strip() == b"ready"
        time.sleep(0.3 + float(delay))  # somewhere in the middle of some save
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        titles.add(load_case(out).title)  # raises if the path holds no whole case
    assert len(titles) > 2  # the kills did land after some saves went through


def test_an_overwrite_replaces_the_case_and_leaves_no_temporary_folder(tmp_path):
    out = tmp_path / "tiny"
    save_case(tiny_case(), out)
    save_case(dataclasses.replace(tiny_case(), title="second"), out, overwrite=True)
    assert load_case(out).title == "second"
    assert [p.name for p in tmp_path.iterdir()] == ["tiny"]
