"""sapleg conform's bad input: each exits 2 with one line naming what is wrong, before a graph starts."""

from __future__ import annotations

from pathlib import Path

import pytest

from sap_leg.tools.conform import main

PYTHON = ["--", "python3", "-c", "pass"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--node", "plant", *PYTHON], "--node plant: expected one of controller, valve_loop, coordinator"),
        (["--node", "planner", *PYTHON], "--node planner: expected one of"),
        (["--node", "controller"], "no command: give your node's command after --"),
        (["--node", "controller", "--"], "no command: give your node's command after --"),
        (["--node", "controller", "--", "/no/such/node"], "/no/such/node: not an executable file nor a command"),
        (["--node", "controller", "--duration", "0", *PYTHON], "--duration 0: expected a graph time in [0.1, 600] s"),
        (["--node", "controller", "--duration", "1e9", *PYTHON], "--duration 1e+09: expected a graph time"),
        (["--node", "controller", "--scenario", "nosuch", *PYTHON], "nosuch"),
        (["--node", "controller", "--scenario", "stage12_valve_stall", *PYTHON], "conform runs nominal scenarios"),
        (
            ["--node", "controller", "--params-file", "/no/such.yaml", *PYTHON],
            "--params-file /no/such.yaml: file not found",
        ),
    ],
)
def test_bad_input_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    assert main(["--out", str(tmp_path / "report"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "report" / "bag").exists()


def test_a_report_directory_that_holds_something_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "old.txt").write_text("a report of its own")
    assert main(["--node", "controller", "--out", str(tmp_path), *PYTHON]) == 2
    assert "exists and is not empty" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["old.txt"]


def test_an_unknown_mode_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--node", "controller", "--mode", "fast", *PYTHON])
    assert exit_.value.code == 2 and "invalid choice: 'fast'" in capsys.readouterr().err
