"""PPLC_CPU pins the numerical libraries' instruction set before they load (pplc.cpu)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

from pplc import cpu


def _run(code: str, **env) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in cpu.AVX2 and k != "PPLC_CPU"}
    return subprocess.run(
        [sys.executable, *code], cwd=ROOT, env={**clean, **env}, capture_output=True, text=True, timeout=120
    )


@pytest.mark.skipif("avx2" not in Path("/proc/cpuinfo").read_text(), reason="needs an AVX2 processor")
def test_avx2_reaches_torch_and_mkl_when_pinned_before_they_load():
    probe = "from pplc import cpu; cpu.pin(); import os, torch; "
    probe += "print(torch.backends.cpu.get_cpu_capability(), os.environ['MKL_CBWR'], "
    probe += "os.environ['ONEDNN_MAX_CPU_ISA'])"
    out = _run(["-c", probe], PPLC_CPU="avx2")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["AVX2", "AVX2,STRICT", "AVX2"]
    # another machine's choice, emulated by the variables the pin sets: the pin wins
    other = _run(["-c", probe], PPLC_CPU="avx2", ATEN_CPU_CAPABILITY="default", MKL_CBWR="COMPATIBLE")
    assert other.returncode == 0 and other.stdout.split() == ["AVX2", "AVX2,STRICT", "AVX2"], other.stderr
    free = _run(["-c", "from pplc import cpu; cpu.pin(); import os; print(os.environ.get('MKL_CBWR'))"])
    assert free.returncode == 0 and free.stdout.split() == ["None"], free.stderr  # native: left free


def test_native_sets_nothing_and_the_pin_wins_over_a_value_set_otherwise():
    assert cpu.pin("native", environ={}) == {}
    assert cpu.pin(environ={"PPLC_CPU": "native", "MKL_CBWR": "AUTO"}) == {}
    mine = {k: "mine" for k in cpu.AVX2}
    mine["MKL_CBWR"] = cpu.AVX2["MKL_CBWR"]
    changed = cpu.pin("avx2", environ=mine)
    assert set(changed) == set(cpu.AVX2) - {"MKL_CBWR"} and mine == cpu.AVX2
    assert cpu.pin("avx2", environ=mine) == {}  # pinned already: nothing to change


def test_pinning_after_numpy_loaded_is_refused_and_an_unknown_choice_too(monkeypatch):
    assert "numpy" in sys.modules  # pytest's plugins load it
    for name in cpu.AVX2:
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(RuntimeError, match="before numpy"):
        cpu.pin("avx2")
    with pytest.raises(ValueError, match="not one of native, avx2"):
        cpu.pin("avx512", environ={})


def test_the_cli_refuses_an_unknown_choice_in_one_line():
    out = _run(["-m", "pplc", "--help"], PPLC_CPU="fastest")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip().splitlines() == ["error: PPLC_CPU='fastest' is not one of native, avx2"]
    ok = _run(["-m", "pplc", "--help"], PPLC_CPU="avx2")
    assert ok.returncode == 0 and "STAGE" in ok.stdout
