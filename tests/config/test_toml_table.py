"""The TOML-table validator: typed keys, named errors, leftovers refused, copies unread."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim2real.config import TomlTable, read_toml
from sim2real.errors import ConfigError

PATH = Path("task.toml")


def test_keys_are_read_once_and_leftovers_are_refused() -> None:
    table = TomlTable(PATH, "anneal", {"rate": 0.5, "moves": 3, "typo": 1})
    assert table.number("rate", 0.9, low=0.0, high=1.0) == 0.5
    assert table.integer("moves", 1, low=1) == 3
    assert table.string("name", "home") == "home"  # a default, the key absent
    with pytest.raises(ConfigError) as info:
        table.finish()
    assert str(info.value) == "task.toml: [anneal] has unknown key(s): typo"


def test_errors_name_the_file_table_and_key() -> None:
    table = TomlTable(PATH, "control", {"dt": -1.0, "flag": 1, "range": [2, 1]})
    with pytest.raises(ConfigError, match=r"^task.toml: \[control\] dt: -1.0 is out of range"):
        table.number("dt", positive=True)
    with pytest.raises(ConfigError, match=r"^task.toml: \[control\] flag: expected true or false"):
        table.boolean("flag", False)
    with pytest.raises(ConfigError, match=r"\[control\] range: expected \[low, high\]"):
        table.pair("range")
    with pytest.raises(ConfigError, match=r"^task.toml: \[control\] missing: missing key$"):
        table.string("missing")


def test_a_copy_reads_apart_from_its_original() -> None:
    table = TomlTable(PATH, "controller", {"type": "fdc", "harmonics": 2})
    copy = table.copy()
    assert copy.string("type") == "fdc" and copy.integer("harmonics") == 2
    copy.finish()
    assert table.data == {"type": "fdc", "harmonics": 2}
    assert (copy.path, copy.name) == (table.path, table.name)


def test_sub_tables_and_malformed_files(tmp_path: Path) -> None:
    root = TomlTable(PATH, "", {"anneal": {"step": {"phase": 0.1}}})
    step = root.table("anneal").table("step")
    assert step.name == "anneal.step" and step.number("phase") == 0.1
    with pytest.raises(ConfigError, match=r"missing table \[evaluate\]"):
        root.table("evaluate")
    assert root.table("evaluate", required=False).data == {}
    bad = tmp_path / "bad.toml"
    bad.write_text("rate = = 1\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: malformed TOML: .*line 1"):
        read_toml(bad)
    with pytest.raises(ConfigError, match=r"nowhere\.toml: file not found"):
        read_toml(tmp_path / "nowhere.toml")
