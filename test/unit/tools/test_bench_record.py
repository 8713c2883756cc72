"""A benchmark's output file (sap_leg.tools.bench.record) and the benchmarks page generated from such files
(sap_leg.tools.docs.benchmark_results): what was printed, kept line for line, with the phase beside it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sap_leg.tools.bench.record import FIELDS, read_result, run_saved
from sap_leg.tools.docs import benchmark_results, results_dir


def _fake(argv: list[str]) -> int:
    print("figure one:", " ".join(argv))
    print("median 0.034 s")
    return 3


def test_the_output_file_keeps_what_was_printed_and_the_phase(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_saved("simulate", ["--runs", "2"], tmp_path, _fake) == 3
    assert capsys.readouterr().out == "figure one: --runs 2\nmedian 0.034 s\n"  # still printed
    data = read_result(tmp_path / "simulate.json")
    assert set(FIELDS) <= set(data)
    assert data["output"] == ["figure one: --runs 2", "median 0.034 s"]
    assert data["command"] == "sapleg bench simulate --runs 2" and data["exit_code"] == 3
    assert data["phase"]["python_loop_10M_s"] > 0 and data["phase"]["cores"] >= 1


def test_a_usage_error_writes_no_file(tmp_path: Path) -> None:
    def bad(argv: list[str]) -> int:
        raise SystemExit(2)

    with pytest.raises(SystemExit):
        run_saved("simulate", ["--nope"], tmp_path, bad)
    assert not (tmp_path / "simulate.json").exists()


def test_the_page_has_a_section_per_file_in_the_benchmarks_order(tmp_path: Path) -> None:
    run_saved("floor", [], tmp_path, _fake)
    run_saved("simulate", [], tmp_path, _fake)
    page = benchmark_results(tmp_path)
    assert page.index("### simulate") < page.index("### floor")
    data = json.loads((tmp_path / "floor.json").read_text())
    assert f"a 10M-iteration Python loop in {data['phase']['python_loop_10M_s']:g} s" in page
    assert "```text\nfigure one: \nmedian 0.034 s\n```" in page
    assert "Not recorded here yet" in page and "graph" in page.rsplit("Not recorded", 1)[1]


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("simulate", "{not json", "not a benchmark's output file"),
        ("simulate", '{"benchmark": "simulate"}', "no command, started_utc"),
        ("speed", json.dumps(dict.fromkeys(FIELDS, "")), "speed.json: no such benchmark"),
    ],
)
def test_a_file_that_is_no_benchmarks_output_fails_the_page(tmp_path: Path, name: str, text: str, message: str) -> None:
    (tmp_path / f"{name}.json").write_text(text)
    with pytest.raises(ValueError, match=message):
        benchmark_results(tmp_path)


def test_every_file_of_record_is_a_benchmarks_output() -> None:
    files = sorted(results_dir().glob("*.json"))
    assert files, "docs/bench-results/ holds the page's figures"
    for path in files:
        assert read_result(path)["exit_code"] == 0, path
