"""eventdc bench latency: exact parameter and MAC counts, a latency, memory in a fresh process."""

import json

import pytest

import trainkit
from trainkit import one_thread  # noqa: F401  (autouse)
from eventdc.bench import count_macs, parse_size, run_all
from eventdc.runtime.batch import synthetic_batch
from eventdc.cli import main
from eventdc.errors import EventDCError


def test_macs_and_params_are_exact_for_a_known_net(tmp_path, capsys):
    assert main(["bench", "latency", "--model", trainkit.TEST_MODEL, "nearest", "--size", "64x32", "96x64",
                 "--runs", "2", "--warmup", "1", "--no-isolate", "--imports", "trainkit",
                 "--json", str(tmp_path / "b.json")]) == 0
    printed = capsys.readouterr().out
    assert "| trainkit-net | 64x32 | torch |" in printed and "MACs = FLOPs / 2" in printed
    rows = json.loads((tmp_path / "b.json").read_text())["rows"]
    assert [(r["model"], r["size"]) for r in rows] == [
        ("trainkit-net", "64x32"), ("trainkit-net", "96x64"), ("nearest", "64x32"), ("nearest", "96x64")]
    net = rows[0]
    width, inputs = 8, 3 + 1 + 5
    assert net["params"] == (inputs * 9 + 1) * width + (width * 9 + 1)
    pixels = 64 * 32
    assert net["macs"] == pixels * width * inputs * 9 + pixels * width * 9  # conv1 + conv2
    assert rows[1]["macs"] == net["macs"] * 3  # 96x64 has 3x the pixels
    assert rows[2]["params"] == rows[2]["macs"] == 0  # non-learned
    assert all(r["latency_ms"] > 0 for r in rows)


def test_isolated_run_reports_peak_memory():
    (row,) = run_all(["nearest"], [(64, 32)], ["torch"], isolate=True, progress=False, runs=2, warmup=1, threads=1,
                     imports=("trainkit",))
    assert row["peak_mem_mib"] is not None and row["peak_mem_mib"] >= 0


def test_onnx_backend_and_bad_sizes():
    (row,) = run_all([trainkit.TEST_MODEL], [(64, 32)], ["onnx"], isolate=False, progress=False, runs=2,
                     warmup=1, imports=("trainkit",))
    assert row["backend"] == "onnx" and row["latency_ms"] > 0 and row["params"] > 0
    assert parse_size("320x256") == (320, 256)
    for bad in ("320", "axb", "0x256"):
        with pytest.raises(EventDCError, match="size"):
            parse_size(bad)
    assert count_macs(trainkit.TrainkitNet(), synthetic_batch(32, 32)) > 0


def test_dcn_backend_option_selects_the_kernel(capsys, monkeypatch):
    """--dcn-backend torch: the model's deformable convs run the pure-PyTorch path, and the row says
    so; the default (numba) runs the numba kernels."""
    import eventdc.ops.deform_conv_numba as numba_path
    from eventdc.ops import get_default_backend

    calls = []
    apply = numba_path.NumbaDeformConv2d.apply
    monkeypatch.setattr(numba_path.NumbaDeformConv2d, "apply", lambda *a: calls.append(1) or apply(*a))
    assert get_default_backend() == "numba"
    command = ["bench", "latency", "--model", "eventdc-tiny", "--size", "64x64", "--runs", "1", "--warmup", "0",
               "--no-isolate"]
    assert main(command + ["--dcn-backend", "torch"]) == 0
    assert not calls and "| eventdc-tiny | 64x64 | torch (torch DCN) |" in capsys.readouterr().out
    assert get_default_backend() == "numba"  # restored after the in-process measurement
    assert main(command) == 0
    printed = capsys.readouterr().out
    assert calls and "| eventdc-tiny | 64x64 | torch |" in printed  # the default kernel goes unnamed
    assert '"dcn_backend": "numba"' in json.dumps(run_all(["eventdc-tiny"], [(64, 64)], ["torch"], isolate=False,
                                                         progress=False, runs=1, warmup=0))


def test_cpu_name_reads_the_model_and_falls_back(tmp_path, monkeypatch):
    import os
    import platform

    from eventdc.runtime.device import cpu_name

    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 9R45\nflags\t: fpu\n\n"
                       "processor\t: 1\nmodel name\t: AMD EPYC 9R45\n")
    suffix = f" ({platform.machine()}, {os.cpu_count()} cores)"
    assert cpu_name(cpuinfo) == "AMD EPYC 9R45" + suffix
    monkeypatch.setattr(platform, "processor", lambda: "")
    assert cpu_name(tmp_path / "missing") == "CPU" + suffix
    (tmp_path / "blank").write_text("model name\t:\n")
    assert cpu_name(tmp_path / "blank") == "CPU" + suffix
