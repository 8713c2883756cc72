"""The recorder's bad-input paths: each exits 2 with one line and writes nothing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def record(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "bag", "record", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env={
            "ROS_DOMAIN_ID": "231",
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "PATH": "/usr/bin:/bin",
            "HOME": str(Path.home()),
        },
    )


def test_an_existing_output_directory_is_not_overwritten(tmp_path: Path) -> None:
    (tmp_path / "keep.txt").write_text("mine")
    result = record("-o", str(tmp_path), "-a", "--duration", "1")
    assert result.returncode == 2 and f"{tmp_path} exists already; choose a new -o directory" in result.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_nothing_selected(tmp_path: Path) -> None:
    result = record("-o", str(tmp_path / "bag"))
    assert result.returncode == 2 and "name topics, or give -a (all) or -e REGEX" in result.stderr
    assert not (tmp_path / "bag").exists()


def test_a_malformed_custom_entry(tmp_path: Path) -> None:
    result = record("-o", str(tmp_path / "bag"), "-a", "--custom", "novalue")
    assert result.returncode == 2 and "expected KEY=VALUE" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_bad_split_duration(tmp_path: Path) -> None:
    result = record("-o", str(tmp_path / "bag"), "-a", "-d", "0")
    assert result.returncode == 2 and "duration 0 s is not allowed" in result.stderr


def test_an_unknown_storage(tmp_path: Path) -> None:
    result = record("-o", str(tmp_path / "bag"), "-a", "-s", "zip")
    assert result.returncode == 2 and "invalid choice: 'zip'" in result.stderr


def test_a_stop_quiet_outside_a_drain_period_and_the_stop_bound(tmp_path: Path) -> None:
    for bad, why in (
        ("0.001", "expected 0.01 <= S <= 3 s, got 0.001"),
        ("5", "expected 0.01 <= S <= 3 s, got 5"),
        ("soon", "expected seconds, got 'soon'"),
    ):
        result = record("-o", str(tmp_path / "bag"), "-a", "--stop-quiet", bad)
        assert result.returncode == 2 and why in result.stderr, (bad, result.stderr)
        assert not (tmp_path / "bag").exists()
