"""`sim2real deploy` end to end: mock servos, and the virtual chain driven by a subprocess."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from sim2real.cli import main
from sim2real.emulator.server import Emulator, Faults


def _deploy(onnx_path: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "sim2real", "deploy", "--policy", str(onnx_path), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_deploy_on_mock_servos(onnx_path: Path, capsys) -> None:
    assert main(["deploy", "--policy", str(onnx_path), "--mock", "--seconds", "0.5", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["ok"] and summary["torque_off_verified"] and summary["cycles"] >= 1
    # 0.5 s at 50 Hz: each of the 25 cycles ran or, after a pause of the host, was skipped
    assert summary["cycles"] + summary["skipped_cycles"] == 25


def test_physics_needs_the_emulator(onnx_path: Path, capsys) -> None:
    assert main(["deploy", "--policy", str(onnx_path), "--mock", "--physics"]) == 2


def test_overload_on_the_virtual_chain(rig, onnx_path: Path, tmp_path: Path) -> None:
    log = tmp_path / "run.csv"
    overload_at = 5.0  # emulator time: after start-up (~1 s) and the ramp (~1.8 s)
    with Emulator(rig, faults=Faults(overload_at={7: overload_at})) as emu:
        tripped = emu._start + overload_at  # the same monotonic clock as the deploy process
        flags = ["--port", emu.path, "--uncalibrated", "--seconds", "20", "--json"]
        proc = _deploy(onnx_path, *flags, "--log", str(log))
        out, err = proc.communicate(timeout=60)
        torque = {i: d.regs["torque_enable"] for i, d in emu.chain.devices.items()}
    assert proc.returncode != 0
    assert "servo id 7 (L4_yaw)" in err and "overload" in err
    summary = json.loads(out)
    assert summary["faults"][0]["joint"] == "L4_yaw" and summary["faults"][0]["servo_id"] == 7
    assert summary["torque_off_verified"] and not any(torque.values())
    rows = list(csv.DictReader(log.open()))
    started = summary["loop_started_monotonic_s"]
    after = [r for r in rows if started + float(r["t_s"]) > tripped]
    assert rows and len(after) <= 1  # it stopped within 2 cycles of the overload


def test_after_kill_9_the_watchdog_stops_the_servos(rig, onnx_path: Path, tmp_path) -> None:
    log = tmp_path / "run.csv"
    with Emulator(rig) as emu:
        proc = _deploy(
            onnx_path, "--port", emu.path, "--uncalibrated", "--seconds", "30", "--log", str(log)
        )
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:  # wait for the policy to run (after the ramp)
            if log.exists() and len(log.read_text().splitlines()) > 30:
                break
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        time.sleep(0.4)  # > the 100 ms bus watchdog
        devices = list(emu.chain.devices.values())
        expired = [d.regs["bus_watchdog"] for d in devices]
        speeds = [abs(d.regs["present_velocity"]) for d in devices]
    assert expired == [-1] * 16  # every servo's watchdog fired ...
    assert max(speeds) <= 2  # ... and they stand still (counts of 0.229 rpm)
    with log.open() as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], rows[1:]
    assert len(body) >= 30
    assert all(len(r) == len(header) for r in body[:-1])  # at most the last row is cut


def test_deploy_servo_params_need_the_emulator_physics(onnx_path: Path, tmp_path, capsys) -> None:
    params = tmp_path / "hidden.toml"
    params.write_text("[servo]\nkp_scale = 0.7\n")
    args = ["deploy", "--policy", str(onnx_path), "--mock", "--servo-params", str(params)]
    assert main(args) == 2
    assert "--emulator --physics" in capsys.readouterr().err
    args = ["deploy", "--policy", str(onnx_path), "--emulator", "--physics"]
    assert main([*args, "--servo-params", str(tmp_path / "none.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_rig_too_slow_for_the_policy_is_refused(onnx_path: Path, tmp_path: Path, capsys) -> None:
    # servos left at the factory 57600 bit/s: 16 of them carry about 10 cycles/s, the
    # spider's policy runs at 50 Hz; refused before the bus is opened, naming the fix
    slow = tmp_path / "slow_rig.toml"
    text = Path("hardware/spider_rig.toml").read_text()
    slow.write_text(text.replace("baud = 1000000", "baud = 57600"))
    assert main(["deploy", "--policy", str(onnx_path), "--rig", str(slow), "--mock"]) == 2
    err = capsys.readouterr().err
    assert f"{slow}: baud = 57600" in err and "cycles/s of its 16 servos" in err
    assert "50 Hz" in err and "hw set-baud" in err
