"""The quick start as library code: anneal a spider, evaluate it, export it, dry-run it.

``run_demo`` runs the whole pipeline on the embedded defaults (the bundled spider, the bundled
rig file, a virtual servo chain moving a MuJoCo spider) and hands each stage's result to
``on_stage`` as it finishes, so a caller can print progress; ``sim2real demo`` is that caller.
"""

from __future__ import annotations

import shlex
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

DRY_RUN_SECONDS = 10.0
"""Length of the dry-run on the virtual chain [s]."""
EPISODE_SECONDS = 4.0
"""Episode length of the demo's anneal [s]."""
EVALUATION_TRIALS = 3


@dataclass
class DemoResult:
    """What the demo measured: the run, both distances, the ONNX file and the dry-run."""

    run: Any
    """The anneal's ``RunSummary``."""
    simulated: dict[str, Any]
    """``evaluate`` summary of the demo policy in simulation."""
    onnx_path: Path
    export_error_rad: float
    dry_run: dict[str, Any]
    """The deploy loop's summary on the virtual chain (with ``distance_m``)."""
    shipped: dict[str, Any] | None
    """``evaluate`` summary of the shipped full-schedule policy, where it ships."""

    @property
    def ok(self) -> bool:
        """Whether the dry-run ended without a fault."""
        return bool(self.dry_run["ok"])


def demo_command(out: Path, iterations: int, seed: int) -> list[str]:
    """The ``sim2real anneal`` command the demo's anneal is equal to (recorded in its policy).

    The schedule is compressed so that T still falls from 1.0 to 0.001 in ``iterations``.
    """
    rate = demo_rate(iterations)
    return [
        "sim2real",
        "anneal",
        "spider",
        "--iterations",
        str(iterations),
        "--seed",
        str(seed),
        "--rate",
        repr(rate),
        "--episode-seconds",
        f"{EPISODE_SECONDS:g}",
        "--out",
        str(out),
    ]


def demo_rate(iterations: int) -> float:
    """The cooling rate that takes T from 1.0 to 0.001 in ``iterations``."""
    return 0.001 ** (1.0 / iterations)


def run_demo(
    out: Path,
    iterations: int,
    seed: int,
    candidates: int,
    progress: bool = True,
    on_stage: Callable[[str, Any], None] = lambda stage, data: None,
    dry_run_seconds: float = DRY_RUN_SECONDS,
) -> DemoResult:
    """Run the quick start into ``out`` (an old demo there is replaced).

    ``on_stage(name, data)`` is called with ``("command", argv)``, ``("annealed",
    RunSummary)``, ``("simulated", summary)``, ``("exported", (path, error_rad))``,
    ``("dry-run", None)`` before the dry-run starts, and ``("dry-run-done", summary)``.
    """
    from sim2real.anneal.run import run_anneal
    from sim2real.anneal.settings import AnnealSettings, prepare_out_dir
    from sim2real.characters import character_dir
    from sim2real.policy.onnx_export import export_policy
    from sim2real.sim.evaluate import evaluate_policy
    from sim2real.viz.run_observers import build_observers

    is_old_demo = (out / "anneal.csv").is_file() or not out.exists()
    prepare_out_dir(out, force=is_old_demo)
    command = demo_command(out, iterations, seed)
    on_stage("command", command)
    settings = AnnealSettings(
        character="spider",
        out=out,
        seed=seed,
        iterations=iterations,
        episode_seconds=EPISODE_SECONDS,
        rate=demo_rate(iterations),
        candidates=candidates,
        command=shlex.join(command),
    )
    run = run_anneal(settings, progress, observers=build_observers(settings))
    on_stage("annealed", run)
    simulated = evaluate_policy(out / "policy.json", trials=EVALUATION_TRIALS).summary()
    on_stage("simulated", simulated)
    onnx_path, error = export_policy(out / "policy.json", out / "policy.onnx", force=True)
    on_stage("exported", (onnx_path, error))
    on_stage("dry-run", None)
    dry = dry_run(onnx_path, out / "dry_run.csv", dry_run_seconds)
    on_stage("dry-run-done", dry)
    shipped_path = character_dir("spider") / "policy.json"
    shipped = None
    if shipped_path.is_file():
        shipped = evaluate_policy(shipped_path, trials=EVALUATION_TRIALS).summary()
    return DemoResult(run, simulated, onnx_path, error, dry, shipped)


def dry_run(onnx_path: Path, log: Path, seconds: float = DRY_RUN_SECONDS) -> dict[str, Any]:
    """``sim2real deploy --emulator --physics`` on ``onnx_path`` for ``seconds``; its summary.

    The virtual chain runs the bundled rig file in a child process; ``distance_m`` is how far
    its MuJoCo spider walked.
    """
    from sim2real.connect import EmulatorOptions, open_bus
    from sim2real.deploy.loop import DeployLoop
    from sim2real.deploy.telemetry import TelemetryWriter
    from sim2real.policy.onnx_policy import OnnxPolicy
    from sim2real.rig import default_rig_path, load_rig

    rig = load_rig(default_rig_path())
    policy = OnnxPolicy(onnx_path)
    chain = EmulatorOptions(physics=True)
    with open_bus(rig, emulator=chain) as bus:
        telemetry = TelemetryWriter(log, policy.joint_names)
        report = DeployLoop(bus, policy, rig, seconds=seconds, telemetry=telemetry).run()
    report.extra["distance_m"] = chain.summary.get("distance_m", float("nan"))
    return report.summary()
