"""Playback: MP4 offscreen, the viewer under Xvfb, the viewer's keys."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sim2real.cli import main
from sim2real.viz.playback import KEY_BACKSPACE, KEY_N, KEY_P, KEY_T, Playback

SHIPPED = Path("models/spider/policy.json")


def _python_under_xvfb(
    *args: str, timeout: float = 300, server_args: str = ""
) -> subprocess.CompletedProcess:
    """Run `python ARGS` in a virtual X display, with the viewer's own GL.

    Args:
        server_args: more Xvfb options, e.g. ``-fbdir DIR`` to read the screen back.
    """
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    screen = f"-screen 0 1280x720x24 {server_args}".strip()
    return subprocess.run(
        ["xvfb-run", "-a", "-s", screen, sys.executable, *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def _sim2real_under_xvfb(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run `python -m sim2real ARGS` in a virtual X display."""
    return _python_under_xvfb("-m", "sim2real", *args, timeout=timeout)


def test_record_writes_a_playable_mp4_of_the_walk(tmp_path: Path) -> None:
    import imageio.v2 as imageio

    out = tmp_path / "spider.mp4"
    small = ["--seconds", "1", "--size", "160", "128"]
    assert main(["play", str(SHIPPED), "--record", str(out), *small, "--fps", "50"]) == 0
    reader = imageio.get_reader(str(out))
    assert reader.get_meta_data()["fps"] == 50  # the spider's control rate: every step
    frames = [reader.get_data(i) for i in range(reader.count_frames())]
    assert len(frames) == 50 and frames[0].shape[:2] == (128, 160)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0  # it moves
    default = tmp_path / "default.mp4"
    assert main(["play", str(SHIPPED), "--record", str(default), *small]) == 0
    reader = imageio.get_reader(str(default))
    assert reader.get_meta_data()["fps"] == 25  # about 30: every second control step
    last = reader.get_data(reader.count_frames() - 1)
    assert reader.count_frames() == 25

    def off(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.abs(a.astype(int) - b.astype(int)).mean())

    # the same moment of the same walk, up to the video's coding: nearer the full-rate
    # video's last frame than its frame one control step before
    assert off(last, frames[-1]) < off(last, frames[-2])


def test_record_needs_an_mp4_name(tmp_path: Path) -> None:
    assert main(["play", str(SHIPPED), "--record", str(tmp_path / "x.gif")]) == 2


def test_viewer_without_a_display_is_a_usage_error(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["play", str(SHIPPED)]) == 2


def test_keys_reset_pause_and_change_terrain() -> None:
    playback = Playback(SHIPPED)
    for _ in range(20):
        playback.control_step()
    moved = playback.data.qpos[:2].copy()
    playback.handle_key(KEY_BACKSPACE)
    playback.apply_request()
    assert playback.policy_time == 0.0 and not np.allclose(playback.data.qpos[:2], moved)
    playback.handle_key(KEY_P)
    assert playback.paused
    playback.handle_key(KEY_T)
    playback.apply_request()
    assert playback.terrain == "rough" and playback.model.ngeom > 100
    playback.handle_key(KEY_N)
    playback.apply_request()
    assert playback.seed == 1


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (Debian's xvfb)")
def test_the_viewer_opens_under_xvfb() -> None:
    result = _sim2real_under_xvfb("play", str(SHIPPED), "--seconds", "2", timeout=120)
    assert result.returncode == 0, result.stderr


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (Debian's xvfb)")
def test_a_push_through_the_viewer_moves_the_spider_and_the_gait_goes_on(tmp_path: Path) -> None:
    """The viewer's perturbation (double-click + Ctrl + right-drag, set through its API)
    pulls the walking spider 0.4 m to its left for 1 s; then it is let go."""
    import json

    import imageio.v2 as imageio

    fbdir = tmp_path / "fb"
    fbdir.mkdir()
    screenshot = tmp_path / "push_in_viewer.png"
    result = _python_under_xvfb(
        str(Path(__file__).with_name("push_in_viewer.py")),
        str(screenshot),
        str(fbdir),
        server_args=f"-fbdir {fbdir}",
    )
    assert result.returncode == 0, result.stderr
    log = json.loads(result.stdout.strip().splitlines()[-1])
    start, end, final = (np.array(log[k]) for k in ("start_xyz", "end_xyz", "final_xyz"))
    assert log["max_force_n"] > 1.0  # the drag became a force on the torso
    assert end[1] - start[1] > 0.2  # pulled toward the held mouse, 0.4 m to the left
    assert log["ctrl_changes_after_push"] > 50  # the controller kept acting every step
    assert final[0] - end[0] > 0.2  # and, let go, the spider walks on
    image = imageio.imread(screenshot)
    assert image.shape[2] == 3 and image.std() > 10  # a real frame, not a blank screen
    print(f"screenshot of the viewer during the push: {screenshot}")


def test_live_annealing_refreshes_the_plot_and_a_clip(tmp_path: Path) -> None:
    import imageio.v2 as imageio

    live = tmp_path / "live"
    assert (
        main(
            [
                "anneal",
                "spider",
                "--iterations",
                "10",
                "--episode-seconds",
                "0.5",
                "--live",
                str(live),
                "--live-every",
                "10",
                "--out",
                str(tmp_path / "run"),
                "--quiet",
            ]
        )
        == 0
    )
    assert (live / "anneal.png").stat().st_size > 1000
    reader = imageio.get_reader(str(live / "best.mp4"))
    assert reader.count_frames() == 50  # 2 s at 25 fps: every second 50 Hz control step
    assert not list(live.glob(".*partial*"))


def test_web_page_serves_status_plot_and_clip_on_loopback_only(tmp_path: Path) -> None:
    import json
    import urllib.request

    from sim2real.viz.web import LivePage

    live = tmp_path / "live"
    live.mkdir()
    (live / "anneal.png").write_bytes(b"\x89PNG fake")
    page = LivePage(live, "spider", port=0).start()
    try:
        assert page.server.server_address[0] == "127.0.0.1"
        page.update(iteration=7, total=10, temperature=0.5, fitness=0.1, best_fitness=0.2)
        status = json.loads(urllib.request.urlopen(page.url + "status.json").read())
        assert status["iteration"] == 7 and status["best_fitness"] == 0.2
        html = urllib.request.urlopen(page.url).read().decode()
        assert "annealing spider" in html and "best.mp4" in html
        assert urllib.request.urlopen(page.url + "anneal.png").read() == b"\x89PNG fake"
    finally:
        page.close()


def test_visual_web_annealing_writes_what_the_page_shows(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert (
        main(
            [
                "anneal",
                "spider",
                "--iterations",
                "10",
                "--episode-seconds",
                "0.5",
                "--visual",
                "web",
                "--port",
                "0",
                "--live-every",
                "10",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    assert (out / "live" / "anneal.png").is_file() and (out / "live" / "best.mp4").is_file()


def _wait_for_url(process: subprocess.Popen, timeout: float = 60.0) -> str:
    """The page's URL, from the run's 'visual annealing at URL' line on stderr."""
    import time

    deadline = time.monotonic() + timeout
    assert process.stderr is not None
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        if "visual annealing at " in line:
            return line.split("visual annealing at ", 1)[1].strip()
        if not line and process.poll() is not None:
            break
    raise AssertionError("the run never printed its page's URL")


def test_the_web_page_updates_while_the_run_goes_on(tmp_path: Path) -> None:
    """A client polls the live page of a running `anneal --visual web` and sees it move;
    with Chromium installed it also screenshots the page (headless)."""
    import json
    import time
    import urllib.request

    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sim2real",
            "anneal",
            "spider",
            "--iterations",
            "3000",
            "--episode-seconds",
            "1",
            "--visual",
            "web",
            "--port",
            "0",
            "--live-every",
            "50",
            "--out",
            str(tmp_path / "run"),
        ],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    try:
        url = _wait_for_url(process)
        assert url.startswith("http://127.0.0.1:")
        html = urllib.request.urlopen(url, timeout=10).read().decode()
        assert "annealing spider" in html and "status.json" in html

        def status() -> dict:
            return json.loads(urllib.request.urlopen(url + "status.json", timeout=10).read())

        seen = [status()]
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (
            len({s["iteration"] for s in seen}) < 3 or seen[-1]["plot_stamp"] == 0
        ):
            time.sleep(0.5)
            seen.append(status())
        iterations = [s["iteration"] for s in seen]
        assert iterations == sorted(iterations) and len(set(iterations)) >= 3  # it moves on
        assert seen[-1]["plot_stamp"] > 0 and seen[-1]["total"] == 3000
        plot = urllib.request.urlopen(url + "anneal.png", timeout=10).read()
        assert plot[:8] == b"\x89PNG\r\n\x1a\n"
        browser = shutil.which("chromium") or shutil.which("chromium-browser")
        if browser:
            shot = tmp_path / "live_page.png"
            subprocess.run(
                [
                    browser,
                    "--headless",
                    "--no-sandbox",
                    "--disable-gpu",
                    "--hide-scrollbars",
                    "--window-size=1280,640",
                    "--virtual-time-budget=4000",
                    f"--screenshot={shot}",
                    url,
                ],
                capture_output=True,
                timeout=120,
            )
            assert shot.stat().st_size > 10_000
            print(f"headless Chromium screenshot of the live page: {shot}")
    finally:
        process.terminate()
        process.wait(timeout=30)


def test_visual_window_needs_a_display(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["anneal", "spider", "--visual", "--out", str(tmp_path / "r")]) == 2


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (Debian's xvfb)")
def test_visual_annealing_in_the_viewer_under_xvfb(tmp_path: Path) -> None:
    result = _sim2real_under_xvfb(
        "anneal",
        "spider",
        "--iterations",
        "150",
        "--episode-seconds",
        "1",
        "--visual",
        "--out",
        str(tmp_path / "run"),
        "--quiet",
    )
    assert result.returncode == 0, result.stderr
    assert "the viewer animated" in result.stdout
