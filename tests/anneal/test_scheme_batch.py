"""`anneal --chains K --scheme batch`: one chain trying K candidates, recorded in the policy."""

from __future__ import annotations

import json
from pathlib import Path

from sim2real.cli import main

ARGS = ["--chains", "3", "--scheme", "batch", "--iterations", "4", "--episode-seconds", "0.2"]


def test_a_batch_run_records_its_scheme_and_counts_every_candidate(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["anneal", "spider", *ARGS, "--optimizer", "adaptive", "--step-floor", "1"]
    assert main([*args, "--quiet", "--out", str(out)]) == 0
    provenance = json.loads((out / "policy.json").read_text())["provenance"]
    assert provenance["chains"]["scheme"] == "batch"
    assert provenance["optimizer"] == "adaptive"
    assert provenance["evaluations"] == 3 * (4 + 1)  # the starts and 4 iterations of 3
    rows = (out / "anneal.csv").read_text().splitlines()
    assert len(rows) == 1 + 5  # header, the starts, 4 iterations


def test_the_batch_scheme_refuses_an_exchange_interval(tmp_path: Path, capsys) -> None:
    args = ["anneal", "spider", *ARGS, "--exchange-every", "5", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "--scheme" in err and "batch scheme shares one state every iteration" in err
