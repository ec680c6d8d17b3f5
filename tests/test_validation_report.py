"""The report writer and the command lines of the validation suite."""

from validation import bouncing, report
from validation.outcome import CaseResult, Check


def test_report_table_and_verdicts(tmp_path):
    res = CaseResult("demo", "Demo case", summary="method text")
    res.checks = [
        Check.statistical("demo a", "Z", 2.0, 0.01, 2.02, 3.0),
        Check.statistical("demo b", "Z", 2.0, 0.01, 2.1, 3.0),
        Check.info("demo c", "x", 1.5, note="just reported"),
    ]
    assert [c.verdict for c in res.checks] == ["PASS", "FAIL", "info"]
    assert "-2.00σ" in res.checks[0].deviation
    text = report.write_report([res], tmp_path / "R.md", "small", 1.0, "cmd")
    assert "| demo b | Z | 2 ± 0.01 | 2.1 |" in text
    assert "**1 failing check(s).**" in text and "just reported" in text


def test_report_cli(tmp_path, capsys, monkeypatch):
    assert report.main(["--only", "nonsense"]) == 2
    out = tmp_path / "REPORT.md"
    rc = report.main(["--scale", "small", "--only", "bouncing", "--out", str(out),
                      "--figures", str(tmp_path), "--cache", str(tmp_path / "c"),
                      "--no-progress"])
    assert rc == 0 and "Bouncing disk" in out.read_text()
    assert (tmp_path / "c" / "bouncing.small.json").exists()
    # resume re-uses the cached case
    rc = report.main(["--scale", "small", "--only", "bouncing", "--out", str(out),
                      "--figures", str(tmp_path), "--cache", str(tmp_path / "c"),
                      "--resume", "--no-progress"])
    assert rc == 0 and "cached result re-used" in capsys.readouterr().out
    # the cache is keyed on the engine and case source: another source re-runs
    fp = report.code_fingerprint("bouncing")
    assert fp == report.code_fingerprint("bouncing") != report.code_fingerprint("eos")
    monkeypatch.setattr(report, "code_fingerprint", lambda case: "0" * 16)
    rc = report.main(["--scale", "small", "--only", "bouncing", "--out", str(out),
                      "--figures", str(tmp_path), "--cache", str(tmp_path / "c"),
                      "--resume", "--no-progress"])
    assert rc == 0 and "cached result re-used" not in capsys.readouterr().out


def test_case_cli_usage_error_and_run(tmp_path):
    assert bouncing.main(["--scale", "huge"]) == 2
    assert bouncing.main(["--figures", str(tmp_path), "--no-progress"]) == 0


def test_bad_scale_is_a_clear_error():
    import pytest

    with pytest.raises(ValueError, match="scale='huge' must be 'full' or 'small'"):
        bouncing.run(scale="huge")
