"""Bad input raises ValueError with the binary's one-line message; a panic inside Rust
raises RuntimeError on one line."""

from __future__ import annotations

from pathlib import Path

import pytest

import trajred
from trajred import Scenario

BAD = {
    "unknown_key.toml": 'name = "bad"\nduraton_s = 0.6\n',
    "bad_value.toml": 'name = "bad"\nduration_s = -1.0\n',
    "bad_radius.toml": 'name = "bad"\n[[obstacles]]\nshape = "ball"\ncenter_m = [0.4, 2.4]\nradius_m = -0.05\n',
    "not_toml.toml": "name = \n",
}


@pytest.mark.parametrize("file", sorted(BAD))
def test_bad_file_message_equals_cli(cli, tmp_path: Path, file: str) -> None:
    path = tmp_path / file
    path.write_text(BAD[file])
    message = cli.error(["run", str(path), "--out", str(tmp_path / "out")])
    with pytest.raises(ValueError) as e:
        Scenario.from_file(path)
    assert str(e.value) == message
    assert str(path) in message


def test_missing_and_non_utf8_files(cli, tmp_path: Path) -> None:
    missing = tmp_path / "missing.toml"
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"name = \"\xff\xfe\"\n")
    for path in (missing, binary):
        message = cli.error(["run", str(path), "--out", str(tmp_path / "out")])
        with pytest.raises(ValueError) as e:
            Scenario.from_file(str(path))
        assert str(e.value) == message


def test_from_toml_names_the_file_string() -> None:
    with pytest.raises(ValueError) as e:
        Scenario.from_toml(BAD["unknown_key.toml"])
    assert str(e.value).startswith("<string>: ")
    assert "\n" not in str(e.value)


def test_unknown_builtin() -> None:
    with pytest.raises(ValueError, match="no built-in scenario `nope`"):
        Scenario.builtin("nope")


def test_bad_stress(cli, tmp_path: Path) -> None:
    path = tmp_path / "free.toml"
    path.write_text(Scenario.builtin("free").to_toml())
    message = cli.error(["run", str(path), "--mass-scale", "-1", "--out", str(tmp_path / "out")])
    with pytest.raises(ValueError) as e:
        trajred.run(Scenario.from_file(path), mass_scale=-1)
    # The library names the setting (the keyword), the binary its flag, and adds a
    # pointer to its help after the same words.
    assert "mass_scale: " in str(e.value)
    flagged = str(e.value).replace("mass_scale: ", "--mass-scale: ", 1)
    assert message == f"{flagged} (see `trajred help`)"
    with pytest.raises(TypeError, match="unknown stress keyword `mass`"):
        trajred.run(Scenario.builtin("free"), mass=2.0)


def test_bad_fuzz_settings(cli, tmp_path: Path) -> None:
    message = cli.error(["fuzz", "--count", "0", "--out", str(tmp_path)])
    with pytest.raises(ValueError) as e:
        trajred.fuzz(0, 1)
    assert "count: " in str(e.value)
    flagged = str(e.value).replace("count: ", "--count: ", 1)
    assert message == f"{flagged} (see `trajred help`)"


def test_panic_is_runtime_error() -> None:
    with pytest.raises(RuntimeError) as e:
        trajred._trajred._panic("boom\nsecond line")
    assert str(e.value) == "trajred panicked: boom second line"
