"""Fixtures of the deploy tests: the shipped spider policy as ONNX."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim2real.policy.onnx_export import export_policy


@pytest.fixture(scope="session")
def onnx_path(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("onnx") / "spider.onnx"
    export_policy(Path("models/spider/policy.json"), out)
    return out
