"""``wrap-onnx``: an ONNX MLP made with onnx.helper, wrapped, then evaluated and deployed
like an exported policy; wrong sizes and names refused with the names listed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import sim2real.envs as envs
from sim2real.cli import main
from sim2real.policy.onnx_policy import METADATA_KEYS, OnnxPolicy

SPIDER_OBS = 32  # qpos and qvel of 16 joints


def _wrap(src: Path, out: Path, *extra: str) -> int:
    return main(["wrap-onnx", str(src), "--character", "spider", "-o", str(out), *extra])


def test_the_wrapped_policy_maps_actions_as_the_env_does(mlp_onnx, tmp_path, capsys) -> None:
    import onnxruntime as ort

    src = mlp_onnx(SPIDER_OBS, 16)
    out = tmp_path / "policy.onnx"
    assert _wrap(src, out) == 0
    assert "wrote" in capsys.readouterr().out
    policy = OnnxPolicy(out)
    assert set(METADATA_KEYS) <= set(policy.metadata)
    env = envs.make("spider")
    assert policy.joint_names == env.joint_names
    assert policy.observation_names == env.observation_names
    assert policy.control_dt == env.control_dt and not policy.time_input
    raw = ort.InferenceSession(str(src), providers=["CPUExecutionProvider"])
    obs = np.random.default_rng(1).uniform(-1, 1, SPIDER_OBS)
    action = raw.run(None, {"obs": obs[None].astype(np.float32)})[0][0]
    expected = env.episodes.targets(action[None].astype(np.float64))[0]
    assert policy.targets(0.0, obs) == pytest.approx(expected, abs=1e-12)


def test_wrong_counts_and_names_are_refused_with_the_names(mlp_onnx, tmp_path, capsys) -> None:
    out = tmp_path / "x.onnx"
    assert _wrap(mlp_onnx(SPIDER_OBS - 2, 16), out) == 2
    err = capsys.readouterr().err
    assert "takes 30 observations" in err and "32 names" in err and "qvel:R4_pitch" in err
    assert _wrap(mlp_onnx(SPIDER_OBS, 12), out) == 2
    err = capsys.readouterr().err
    assert "gives 12 actions" in err and "16 joints" in err and "R4_pitch" in err
    assert _wrap(mlp_onnx(2, 16), out, "--observations", "qpos:L1_yaw,lean") == 2
    err = capsys.readouterr().err
    assert "unknown observation(s) lean" in err and "L1_yaw" in err
    assert not out.exists()


def test_evaluate_runs_wrapped_and_exported_onnx(mlp_onnx, tmp_path, capsys) -> None:
    """A subset of the observations (deployable joint angles); and the shipped FDC policy,
    exported, scores as its policy.json does."""
    names = "qpos:L1_yaw,qpos:L1_pitch,qvel:L1_yaw"
    wrapped = tmp_path / "wrapped.onnx"
    assert _wrap(mlp_onnx(3, 16), wrapped, "--observations", names) == 0
    base = ["--trials", "1", "--seconds", "1", "--json"]
    capsys.readouterr()
    assert main(["evaluate", str(wrapped), *base]) == 0
    assert json.loads(capsys.readouterr().out)["diverged"] == 0
    exported = tmp_path / "spider.onnx"
    assert main(["export", "models/spider/policy.json", "-o", str(exported)]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(exported), *base]) == 0
    from_onnx = json.loads(capsys.readouterr().out)
    assert main(["evaluate", "models/spider/policy.json", *base]) == 0
    from_json = json.loads(capsys.readouterr().out)
    assert from_onnx["fitness_mean"] == pytest.approx(from_json["fitness_mean"], abs=1e-6)


def test_a_cyclist_policy_reading_task_features_evaluates(mlp_onnx, tmp_path, capsys) -> None:
    out = tmp_path / "cyclist.onnx"
    src = mlp_onnx(7, 2)
    args = ["wrap-onnx", str(src), "--character", "cyclist", "-o", str(out)]
    assert main(args) == 0
    assert "cannot build lean, lean_rate, speed" in capsys.readouterr().err
    assert main(["evaluate", str(out), "--trials", "1", "--seconds", "1"]) == 0


ISOLATED = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        for blocked in ("mujoco", "gymnasium", "sim2real.sim", "sim2real.envs"):
            if name == blocked or name.startswith(blocked + "."):
                raise ImportError(f"{name} is blocked in this test")
sys.meta_path.insert(0, Block())
from sim2real.cli import main
code = main(["deploy", "--policy", sys.argv[1], "--mock", "--seconds", "0.2", "--json"])
assert code == 0, code
print("isolated")
"""


def test_deploy_of_a_wrapped_policy_needs_neither_gymnasium_nor_mujoco(mlp_onnx, tmp_path) -> None:
    out = tmp_path / "policy.onnx"
    assert _wrap(mlp_onnx(SPIDER_OBS, 16), out) == 0
    result = subprocess.run(
        [sys.executable, "-c", ISOLATED, str(out)], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("isolated")


@pytest.mark.slow
def test_wrapped_policy_dry_runs_on_the_virtual_chain_with_physics(mlp_onnx, tmp_path) -> None:
    """wrap-onnx -> deploy --emulator --physics --seconds 5: exit 0, torque off read back.
    deploy runs in a child process (its busy-polling SDK beside the physics thread), as in
    tests/deploy/test_deploy_cli.py; it paces itself on the real clock, so it takes ~8 s."""
    out = tmp_path / "policy.onnx"
    assert _wrap(mlp_onnx(SPIDER_OBS, 16), out) == 0
    command = [sys.executable, "-m", "sim2real", "deploy", "--policy", str(out)]
    flags = ["--emulator", "--physics", "--seconds", "5", "--json"]
    result = subprocess.run([*command, *flags], capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["ok"] and summary["torque_off_verified"] and not summary["faults"]
    assert summary["cycles"] + summary["skipped_cycles"] == 250  # 5 s at 50 Hz


WITHOUT_GYMNASIUM = """
import importlib.machinery, sys
found = importlib.machinery.PathFinder.find_spec
def hidden(name, path=None, target=None):
    return None if name.split(".")[0] == "gymnasium" else found(name, path, target)
importlib.machinery.PathFinder.find_spec = staticmethod(hidden)
from sim2real.cli import main
assert main(["wrap-onnx", sys.argv[1], "--character", "spider", "-o", sys.argv[2]]) == 0
assert "gymnasium" not in sys.modules
print("wrapped")
"""


def test_wrap_onnx_needs_no_gymnasium(mlp_onnx, tmp_path) -> None:
    """Gymnasium is the envs extra: wrapping a policy trained elsewhere does without it."""
    src, out = mlp_onnx(SPIDER_OBS, 16), tmp_path / "policy.onnx"
    result = subprocess.run(
        [sys.executable, "-c", WITHOUT_GYMNASIUM, str(src), str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("wrapped") and out.is_file()


def test_a_model_with_external_weights_is_wrapped(mlp_onnx, tmp_path, capsys) -> None:
    """torch's large exports keep weights in X.onnx.data beside X.onnx: they are read."""
    import onnx

    src = mlp_onnx(SPIDER_OBS, 16)
    split = tmp_path / "split" / "mlp.onnx"
    split.parent.mkdir()
    model = onnx.load(str(src))
    onnx.save_model(
        model, str(split), save_as_external_data=True, size_threshold=0, location="mlp.onnx.data"
    )
    assert (split.parent / "mlp.onnx.data").is_file()
    out = tmp_path / "policy.onnx"
    assert _wrap(split, out) == 0
    obs = np.zeros(SPIDER_OBS)
    assert OnnxPolicy(out).targets(0.0, obs) == pytest.approx(
        OnnxPolicy(_wrapped(src, tmp_path)).targets(0.0, obs), abs=1e-12
    )
    (split.parent / "mlp.onnx.data").unlink()
    assert _wrap(split, tmp_path / "never.onnx") == 2
    assert "external data" in capsys.readouterr().err


def _wrapped(src: Path, folder: Path) -> Path:
    out = folder / "whole.onnx"
    assert _wrap(src, out) == 0
    return out
