"""`husp bench echo_sample` times the formed image's stage 1 on a real (coarse) case, plain
and through a map, with its parts (the echo sample in power, the anisotropy, the look-ups);
a baseline that is not a checkout is refused by name."""

import runpy
from pathlib import Path

import pytest

from tests.tissue_fixtures import femoral_case

BENCH = Path(__file__).resolve().parents[1] / "bench" / "echo_sample.py"


def _main():
    return runpy.run_path(str(BENCH))["main"]


def test_bench_echo_sample_prints_the_stage_and_its_parts(capsys):
    case = femoral_case()
    assert _main()(["--cases", str(Path(case.path).parent), "--repeat", "2"]) == 0
    out = capsys.readouterr().out
    assert "femoral-triangle-sax:" in out and "load average" in out
    for label in ("plain plane", "through a map"):
        line = next((x for x in out.splitlines() if x.startswith(f"  {label} ")), None)
        assert line is not None, label
        for part in ("cpu", "echo reslices", "anisotropy", "look-ups"):
            assert part in line, (part, line)


def test_bench_echo_sample_refuses_a_baseline_that_is_no_checkout(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        _main()(["--baseline", str(tmp_path)])
    assert e.value.code == 2
    assert "not a HUSP checkout" in capsys.readouterr().err
