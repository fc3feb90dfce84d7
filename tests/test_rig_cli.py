"""`hea-opt run`, `hea-opt rig-emulator` and `hea-opt rig selftest` across real processes.

Sockets on 127.0.0.1 with port 0 only; every subprocess is killed in a finally.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hea_opt.cli.main import main
from hea_opt.rig.log import COLUMNS, read_run_log
from hea_opt.rig.protocol import Command, pack_command, unpack_state
from hea_opt.rig.testing import start_emulator_process
from hea_opt.trajectory import Trajectory

ENV = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
CLI = [sys.executable, "-m", "hea_opt.cli.main"]


@pytest.fixture
def ref(tmp_path: Path) -> Path:
    t = np.linspace(0.0, 2.0, 21)
    path = tmp_path / "ref.csv"
    Trajectory(t, np.radians(20 * np.sin(2 * t)), np.full(21, 0.25)).to_csv(path)
    return path


@pytest.fixture
def emulator() -> Iterator[tuple[subprocess.Popen[str], int]]:
    proc, port = start_emulator_process()
    try:
        yield proc, port
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)


def _wait_rows(path: Path, n: int, proc: subprocess.Popen[str], limit: float = 30.0) -> None:
    end = time.monotonic() + limit  # a guard against hanging, not a timing assertion
    while time.monotonic() < end and proc.poll() is None:
        if path.exists() and path.read_text().count("\n") > n:
            return
        time.sleep(0.02)
    raise AssertionError(f"the log never reached {n} rows")


def test_run_sim_json_and_log(
    ref: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log, png = tmp_path / "run.csv", tmp_path / "run.png"
    rc = main(
        [
            "run",
            "--reference",
            str(ref),
            "--controller",
            "feedforward",
            "--driver",
            "sim",
            "--rate",
            "50",
            "--log",
            str(log),
            "--plot",
            str(png),
            "--json",
        ]
    )
    assert rc == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in (
        "angle_rms_deg",
        "angle_max_deg",
        "stiffness_rms",
        "solve_ms_median",
        "solve_ms_p99",
        "overruns",
        "fallbacks",
        "faults",
    ):
        assert key in s
    assert s["faults"] == 0 and s["cycles"] == 100  # 2 s at 50 Hz
    rows = read_run_log(log)
    assert len(rows["t_s"]) == 100 and list(rows) == list(COLUMNS)
    assert png.stat().st_size > 0


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--rate", "abc"], "rate"),
        (["--horizon", "2.5"], "horizon"),
        (["--duration", "-1"], "duration"),
        (["--driver", "tcp://x:1"], "driver"),
        (["--driver", "udp://127.0.0.1:9", "--plant-params", "x.toml"], "plant-params"),
        (["--timeout-ms", "0"], "timeout-ms"),
        (["--controller", "feedforward", "--params", "nope"], "params"),
    ],
)
def test_run_bad_input_exit_2(
    ref: Path, args: list[str], field: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rc = main(["run", "--reference", str(ref), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and field in err[0]


@pytest.mark.network
def test_emulator_prints_port_and_stops_on_sigterm(emulator) -> None:  # type: ignore[no-untyped-def]
    proc, port = emulator
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(5.0)
        s.sendto(pack_command(Command(2, 1, 100, 0.0, 0.0, 0.0, 0)), ("127.0.0.1", port))
        st = unpack_state(s.recv(2048))
        assert st.seq_echo == 1 and st.flags == 0
        for bad in (b"HEAC", pack_command(Command(1, 2, 100, 0.0, 1.0, 1.0, 0))[:-1] + b"\0"):
            s.sendto(bad, ("127.0.0.1", port))
        # datagrams are served in order: the next reply answers this valid one, so the two
        # invalid ones before it were processed and got no reply
        s.sendto(pack_command(Command(2, 2, 100, 0.0, 0.0, 0.0, 0)), ("127.0.0.1", port))
        st = unpack_state(s.recv(2048))
        assert st.seq_echo == 2 and st.state_seq == 2
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0
    counters = json.loads(out.split("stopped: ", 1)[1])
    assert counters["dropped"] == 2 and counters["accepted"] == 2
    assert counters["dropped_by_reason"] == {"size": 1, "crc": 1}


@pytest.mark.network
def test_run_over_udp_then_rig_vanishes_exit_4(emulator, ref: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    proc, port = emulator
    log = tmp_path / "run.csv"
    run = subprocess.Popen(
        [
            *CLI,
            "run",
            "--reference",
            str(ref),
            "--driver",
            f"udp://127.0.0.1:{port}",
            "--duration",
            "60",
            "--safe-state",
            "hold",
            "--log",
            str(log),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    try:
        _wait_rows(log, 20, run)
        proc.kill()  # the rig stops answering
        out, err = run.communicate(timeout=30)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == 4
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "timeout" in lines[0] and "50 ms" in lines[0]
    rows = read_run_log(log)
    assert len(rows["t_s"]) >= 20
    assert log.read_text().endswith("\n")  # closed whole, no partial line


@pytest.mark.network
def test_log_survives_sigkill_of_the_run(emulator, ref: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    _, port = emulator
    log = tmp_path / "run.csv"
    run = subprocess.Popen(
        [
            *CLI,
            "run",
            "--reference",
            str(ref),
            "--driver",
            f"udp://127.0.0.1:{port}",
            "--duration",
            "60",
            "--log",
            str(log),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    try:
        _wait_rows(log, 30, run)
        run.kill()
        run.wait(timeout=10)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    rows = read_run_log(log)  # header intact; only a partial last line may be missing
    t = np.array([float(x) for x in rows["t_s"]])
    assert t.size >= 30
    k = np.round(t * 100).astype(int)
    assert np.all(np.diff(k) >= 1) and k[0] == 0
    assert all(s == "optimal" for s in rows["status"])


@pytest.mark.network
def test_selftest_against_emulator(emulator, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    _, port = emulator
    rc = main(["rig", "selftest", "--driver", f"udp://127.0.0.1:{port}", "--json"])
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    names = [c["name"] for c in report["checks"]]
    assert names == ["link", "sensors", "pressure", "watchdog", "reset", "vent"]
    assert rc == 0 and report["passed"], report


@pytest.mark.network
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_and_sigterm_safe_stop_and_close_log(
    emulator,
    ref: Path,
    tmp_path: Path,  # type: ignore[no-untyped-def]
    sig: signal.Signals,
) -> None:
    _, port = emulator
    log = tmp_path / "run.csv"
    run = subprocess.Popen(
        [
            *CLI,
            "run",
            "--reference",
            str(ref),
            "--driver",
            f"udp://127.0.0.1:{port}",
            "--duration",
            "60",
            "--safe-state",
            "vent",
            "--log",
            str(log),
            "--json",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    try:
        _wait_rows(log, 20, run)
        run.send_signal(sig)
        out, err = run.communicate(timeout=30)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == 130
    assert err.strip().splitlines() == ["hea-opt run: interrupted"]
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["outcome"] == "interrupted"
    text = log.read_text()
    assert text.endswith("\n")
    assert len(read_run_log(log)["t_s"]) == summary["cycles"]  # closed whole: every cycle
    # a new session sees the rig vented
    from hea_opt.model.params import PRESETS
    from hea_opt.rig.udp_driver import UdpDriver

    with UdpDriver("127.0.0.1", port, PRESETS["paper"]) as d:
        clk = d.clock
        clk.sleep_until(clk.now() + 0.3)
        st = d.read()
    assert max(st.p1, st.p2) < 10e3


def test_run_sim_with_plant_params_file(
    ref: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hea_opt.model.params import PRESETS
    from hea_opt.sim import PlantConfig, plant_toml

    path = tmp_path / "plant.toml"
    # model mismatch: the plant's actuators are 10 % stiffer than the controller's model
    p = PRESETS["paper"]
    path.write_text(plant_toml(p.with_(k1=1.1 * p.k1, k2=1.1 * p.k2), PlantConfig()))
    rc = main(
        [
            "run",
            "--reference",
            str(ref),
            "--driver",
            "sim",
            "--plant-params",
            str(path),
            "--hysteresis",
            "on",
            "--rate",
            "50",
            "--json",
        ]
    )
    assert rc == 0
    s = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert s["cycles"] == 100 and s["faults"] == 0
