"""``sim2real adapt``: from a rig's deploy log to a policy trained on that rig's servos.

The loop a rig owner runs after a first walk, in four stages, each writing into
``out`` (atomically) before the next starts:

1. **sysid**: the servo deviation and its uncertainty that replay the log best
   (sysid/) -> ``out/sysid/`` (servo_fit.toml, sysid.json, ...) and ``out/servo_fit.toml``;
2. **fine-tune**: anneal the policy's parameters from where they are (``--init``) with a
   cool schedule, at the policy's own control period, on the fitted servos, randomized
   around the fit when the task has a ``[randomize]`` table -> ``out/anneal/`` (a normal
   run folder, with its checkpoint) and ``out/policy.json``;
3. **export**: ``out/policy.onnx``, verified against the numpy controller;
4. **evaluate**: the old and the new policy on nominal and on fitted servos ->
   ``out/adapt.json`` (written last) and, when a plot function is given, ``out/adapt.png``.

A rerun of the same command continues: a finished sysid (its sysid.json) is reused and
an interrupted fine-tune resumes from its checkpoint, so a Ctrl-C loses at most the
iteration in flight (or the fit in flight: a stop during sysid abandons it; a stop
after the fine-tune abandons the export and evaluation, which the rerun does again). The run's
settings are kept in ``out/adapt_settings.json``; a rerun with other settings is refused
(``clear_run`` starts over).
"""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sim2real.anneal.interrupt import StopRequest
from sim2real.anneal.run import RunSummary, resume_anneal, run_anneal
from sim2real.anneal.settings import AnnealSettings
from sim2real.controllers.fdc import ADAPT_AMPLITUDE_LIMIT, DEFAULT_AMPLITUDE_LIMIT
from sim2real.errors import ConfigError
from sim2real.policy.onnx_export import export_policy
from sim2real.policy.policy_file import PolicyFile, atomic_write_text, load_policy

STAGES = ("sysid", "fine-tune", "export", "evaluate")
REPORT = "adapt.json"
SETTINGS = "adapt_settings.json"
#: what a run writes into its folder (``clear_run`` removes exactly these)
OUTPUTS = (
    "sysid",
    "anneal",
    "servo_fit.toml",
    "policy.json",
    "policy.onnx",
    "adapt.png",
    REPORT,
    SETTINGS,
)


class _Abandoned(Exception):
    """A stop request came during the fit or the evaluation: that stage is abandoned (the
    rerun does it again)."""


@dataclass(frozen=True)
class AdaptSettings:
    """One ``adapt`` run.

    Attributes:
        log: telemetry CSV of a ``deploy --log`` run on the rig.
        policy: the policy.json the fine-tune starts from (the one that ran, or a faster
            one: the fit reads only the log).
        rig: the rig file the log was taken on.
        out: the run's folder.
        iterations: fine-tune iterations (the schedule goes from ``t_initial`` to the
            task's t_final in exactly this many).
        sysid_iterations: the fit's iterations.
        t_initial: the fine-tune's start temperature (cool: refine, do not forget).
        randomize: fine-tune on copies spread around the fit (the task's ``[randomize]``).
        amplitude_limit: the fine-tune's FDC amplitude bound, as a fraction of each joint's
            range (``anneal --amplitude-limit``; None: the task's). Above the task's 0.5
            the sines may clip at the range, a squarer wave: on the laggy rig D2 a
            fine-tune at 1.0 walked 4.00 m where one at 0.5 stopped at 3.80 m.
        effort_penalty, effort_free: override the task's ``[fitness]`` values (None: keep).
        eval_trials, eval_seed: the evaluation's trials and seed (``sim2real evaluate``).
        command: the command line (recorded in the report and the policy).
    """

    log: Path
    policy: Path
    rig: Path
    out: Path
    iterations: int = 2000
    sysid_iterations: int = 200
    seed: int = 0
    t_initial: float = 0.2
    randomize: bool = True
    amplitude_limit: float | None = ADAPT_AMPLITUDE_LIMIT
    effort_penalty: float | None = None
    effort_free: float | None = None
    terrain: str = "flat"
    eval_trials: int = 10
    eval_seed: int = 1000
    threads: int = 0
    candidates: int = 2
    command: str = ""


@dataclass(frozen=True)
class AdaptResult:
    """What ``adapt`` did: the report (adapt.json's content) and, if stopped, by what."""

    report: dict[str, Any]
    stopped_by: str | None = None


def adapt(
    settings: AdaptSettings,
    *,
    progress: bool = True,
    stop: StopRequest | None = None,
    on_stage: Callable[[str], None] | None = None,
    plot: Callable[[dict[str, Any], Path], Path | None] | None = None,
) -> AdaptResult:
    """Run the four stages into ``settings.out`` (see the module docstring).

    Args:
        progress: show the stages' own progress bars (sysid, anneal) on stderr.
        stop: asked by the fine-tune after every iteration; a stop there saves the
            checkpoint and returns early (``stopped_by`` set, no adapt.json).
        on_stage: called with each stage's name as it starts.
        plot: draws the report into a PNG (viz/adapt_plot.py); None: no plot.
    """
    out = Path(settings.out)
    check_settings(settings)  # a bad input fails before the fit, not minutes after it
    _keep_settings(out, settings)
    timings: dict[str, float] = {}
    started = time.monotonic()

    def stage(name: str) -> float:
        if on_stage is not None:
            on_stage(name)
        return time.monotonic()

    t0 = stage("sysid")
    try:
        sysid_report = _sysid_stage(settings, out / "sysid", progress, stop)
    except _Abandoned:
        assert stop is not None
        return AdaptResult({"stopped": stop.signal_name}, stopped_by=stop.signal_name)
    fit_file = out / "servo_fit.toml"
    shutil.copyfile(out / "sysid" / "servo_fit.toml", fit_file)
    timings["sysid"] = time.monotonic() - t0

    t0 = stage("fine-tune")
    summary = _fine_tune_stage(settings, fit_file, out / "anneal", progress, stop)
    timings["fine-tune"] = time.monotonic() - t0
    if summary.stopped_by is not None:
        return AdaptResult({"stopped": summary.stopped_by}, stopped_by=summary.stopped_by)
    policy_file = out / "policy.json"
    shutil.copyfile(out / "anneal" / "policy.json", policy_file)

    t0 = stage("export")
    if stop is not None and stop.requested:  # a stop after the fine-tune's last iteration
        return AdaptResult({"stopped": stop.signal_name}, stopped_by=stop.signal_name)
    onnx_file, export_error = export_policy(policy_file, out / "policy.onnx", force=True)
    timings["export"] = time.monotonic() - t0

    t0 = stage("evaluate")
    try:
        distances = _evaluate_stage(settings, policy_file, fit_file, stop)
    except _Abandoned:  # the rerun evaluates again (the fit and the fine-tune are kept)
        assert stop is not None
        return AdaptResult({"stopped": stop.signal_name}, stopped_by=stop.signal_name)
    timings["evaluate"] = time.monotonic() - t0
    report = {
        "log": str(settings.log),
        "rig": str(settings.rig),
        "policy_in": str(settings.policy),
        "servo_fit": {
            "fitted": sysid_report["fitted"],
            "uncertainty": sysid_report.get("uncertainty"),
            "rmse_before_deg": sysid_report["rmse_before_deg"],
            "rmse_after_deg": sysid_report["rmse_after_deg"],
        },
        "fine_tune": {
            "iterations": summary.result.iterations,
            "t_initial": settings.t_initial,
            "randomize": settings.randomize,
            "amplitude_limit": load_policy(policy_file).provenance.get("amplitude_limit"),
            "effort_penalty": settings.effort_penalty,
            "effort_free": settings.effort_free,
            "initial_fitness": summary.initial_fitness,
            "best_fitness": summary.result.fbest,
        },
        "evaluation": {"trials": settings.eval_trials, "seed": settings.eval_seed},
        "distance_m": distances,
        "kept_on_fitted": {
            "original": _ratio(distances["original"]["fitted"], distances["original"]["nominal"]),
            "adapted": _ratio(distances["adapted"]["fitted"], distances["original"]["nominal"]),
        },
        "export_max_error_rad": export_error,
        "stage_seconds": {k: round(v, 1) for k, v in timings.items()},
        "wall_seconds": round(time.monotonic() - started, 1),
        "files": [str(p) for p in (fit_file, policy_file, onnx_file, out / REPORT)],
        "command": settings.command,
    }
    if plot is not None:
        png = plot(report, out / "adapt.png")
        if png is not None:
            report["files"].append(str(png))
    atomic_write_text(out / REPORT, json.dumps(report, indent=2) + "\n")
    return AdaptResult(report)


def check_settings(settings: AdaptSettings) -> None:
    """Refuse what the stages would refuse, before anything is fitted or written: a
    ``--log`` of joints the rig's character lacks, a ``--policy`` of another character
    than the rig's or that does not fit its model, a ``--t-initial`` not above the task's
    t_final."""
    from sim2real.errors import PolicyMismatchError
    from sim2real.rig import load_rig
    from sim2real.sim.character import load_character, load_policy_character, policy_params
    from sim2real.sysid import Replay, load_telemetry

    rig = load_rig(settings.rig)
    played = load_character(rig.character, settings.terrain)
    Replay(played, load_telemetry(settings.log), 1, 1)  # checks the log's joints
    policy = load_policy(settings.policy)
    try:  # e.g. a control period the task cannot run: name the file it came from
        character = load_policy_character(policy, source=settings.policy)
    except ConfigError as exc:
        raise ConfigError(f"--policy {settings.policy}: {exc}") from exc
    if character.name != played.name:
        raise ConfigError(
            f"--policy {settings.policy}: is for character {character.name!r}, but the rig "
            f"{settings.rig} plays {played.name!r}; pass the rig the log was taken on (--rig)"
        )
    try:
        policy_params(character, policy, settings.policy)
    except PolicyMismatchError as exc:
        raise ConfigError(f"--policy {exc}") from exc
    t_final = character.config.anneal.t_final
    if not settings.t_initial > t_final:
        raise ConfigError(
            f"--t-initial {settings.t_initial}: must be above the task's t_final {t_final}"
        )


def _ratio(value: float, reference: float) -> float:
    return value / reference if reference > 0 else math.nan


def clear_run(out: Path) -> None:
    """Remove what an adapt run wrote into ``out`` (only ``OUTPUTS``: other files stay)."""
    for name in OUTPUTS:
        path = Path(out) / name
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()


def _keep_settings(out: Path, settings: AdaptSettings) -> None:
    """Record the run's settings in ``out``; refuse a folder holding another run's."""
    mine = {k: v for k, v in settings_summary(settings).items() if k != "command"}
    path = out / SETTINGS
    if path.is_file():
        theirs = json.loads(path.read_text(encoding="utf-8"))
        theirs.pop("command", None)
        if theirs != mine:
            changed = sorted(k for k in mine if theirs.get(k) != mine[k])
            raise ConfigError(
                f"--out {out}: holds an adapt run with other settings ({', '.join(changed)}); "
                "choose another --out, or pass --force to start over there"
            )
    elif any((out / name).exists() for name in OUTPUTS):
        raise ConfigError(
            f"--out {out}: holds files of another run; choose another --out, or pass --force"
        )
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(settings_summary(settings), indent=2) + "\n")


def _sysid_stage(
    settings: AdaptSettings, folder: Path, progress: bool, stop: StopRequest | None
) -> dict[str, Any]:
    """The fit of the log into ``folder``; a finished one for the same log is reused."""
    from tqdm import tqdm

    from sim2real.rig import load_rig
    from sim2real.sim.character import load_character
    from sim2real.sysid import Replay, fit, load_telemetry, write_fit, write_report

    report_file = folder / "sysid.json"
    if report_file.is_file():
        previous = json.loads(report_file.read_text(encoding="utf-8"))
        if previous.get("log") == str(settings.log) and (folder / "servo_fit.toml").is_file():
            return previous
    rig = load_rig(settings.rig)
    telemetry = load_telemetry(settings.log)
    character = load_character(rig.character, settings.terrain)
    replay = Replay(character, telemetry, 8, settings.threads)
    folder.mkdir(parents=True, exist_ok=True)
    with tqdm(
        total=settings.sysid_iterations, desc="sysid", unit="it", disable=not progress, leave=False
    ) as bar:

        def advance(iteration: int, best_rmse: float) -> None:
            bar.update(iteration - bar.n)
            if stop is not None and stop.requested:
                raise _Abandoned

        def begin(name: str) -> None:
            bar.set_description(f"sysid: {name}")
            if stop is not None and stop.requested:
                raise _Abandoned

        result = fit(
            replay,
            iterations=settings.sysid_iterations,
            seed=settings.seed,
            on_iteration=advance,
            on_stage=begin,
        )
    report = write_fit(folder, result, replay, rig, command=settings.command)
    write_report(folder, report)
    return report


def _fine_tune_stage(
    settings: AdaptSettings,
    fit_file: Path,
    folder: Path,
    progress: bool,
    stop: StopRequest | None,
) -> RunSummary:
    """Anneal from ``settings.policy`` on the fitted servos into ``folder`` (or resume)."""
    if (folder / "checkpoint.json").is_file():
        return resume_anneal(folder, progress, stop=stop)
    from sim2real.sim.character import load_character

    policy = load_policy(settings.policy)
    character = policy.character
    config = load_character(character).config  # t_initial > its t_final: check_settings
    rate = (config.anneal.t_final / settings.t_initial) ** (1.0 / settings.iterations)
    folder.mkdir(parents=True, exist_ok=True)
    anneal = AnnealSettings(
        character=character,
        out=folder,
        seed=settings.seed,
        iterations=settings.iterations,
        terrain=settings.terrain,
        t_initial=settings.t_initial,
        rate=rate,
        candidates=settings.candidates,
        threads=settings.threads,
        randomize=settings.randomize and config.randomize is not None,
        servo_params=str(fit_file),
        init_policy=str(settings.policy),
        # the policy's own period: one trained at another rate than the task's (anneal
        # --control-dt) is fine-tuned, and deployed again, at the rate it runs at
        control_dt=None if policy.control_dt == config.control_dt else policy.control_dt,
        amplitude_limit=_amplitude_limit(settings.amplitude_limit, policy),
        effort_penalty=settings.effort_penalty,
        effort_free=settings.effort_free,
        command=settings.command,
    )
    return run_anneal(anneal, progress, stop=stop)


def _amplitude_limit(setting: float | None, policy: PolicyFile) -> float | None:
    """The fine-tune's amplitude limit: ``setting`` (``--amplitude-limit``), for an FDC
    ``policy``, never below the policy's own (its amplitudes must fit); None for other
    controllers."""
    if policy.controller_type != "fdc" or setting is None:
        return None
    own = float(policy.hyperparameters.get("amplitude_limit", DEFAULT_AMPLITUDE_LIMIT))
    return max(setting, own)


def _evaluate_stage(
    settings: AdaptSettings, adapted: Path, fit_file: Path, stop: StopRequest | None = None
) -> dict[str, dict[str, float]]:
    """Mean distance [m] of the original and adapted policies on nominal and fitted servos;
    a stop request between two evaluations raises ``_Abandoned``."""
    from sim2real.sim.evaluate import evaluate_policy

    distances: dict[str, dict[str, float]] = {}
    for label, policy in (("original", settings.policy), ("adapted", adapted)):
        distances[label] = {}
        for servos, params in (("nominal", None), ("fitted", fit_file)):
            if stop is not None and stop.requested:
                raise _Abandoned
            evaluation = evaluate_policy(
                policy,
                settings.terrain,
                settings.eval_trials,
                settings.eval_seed,
                threads=settings.threads,
                servo_params=params,
            )
            distances[label][servos] = float(evaluation.summary()["distance_mean_m"])
    return distances


def settings_summary(settings: AdaptSettings) -> dict[str, Any]:
    """``settings`` as JSON values."""
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(settings).items()}
