"""Tests of the ``mrafsc certify`` subcommand (src/mrafsc/theory/_cli.py), run in-process.

The parser is built the way ``mrafsc.cli`` does: a top-level parser with subparsers, to which
``add_parser`` adds "certify"; ``run`` (the subparser's ``func``) gives the exit code.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys

import pytest

from mrafsc.theory import _cli as certify_cli

KEYS = ("hurwitz", "spr", "P", "Q", "P11_range", "error_bound")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mrafsc")
    sub = parser.add_subparsers(dest="command")
    certify_cli.add_parser(sub)
    return parser


def _run(argv, capsys):
    args = _parser().parse_args(["certify", *argv])
    assert args.func is certify_cli.run
    rc = certify_cli.run(args)
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_paper_defaults(capsys):
    rc, out, err = _run(["--json"], capsys)
    assert rc == 0 and err == ""
    d = json.loads(out)  # exactly one JSON object
    for key in KEYS:
        assert key in d
    assert d["hurwitz"] is True and d["spr"] is True and d["spr_kyp"] is True
    assert d["P"] == [[400.0, 10.0], [10.0, 1.0]]  # Eq. (37)
    assert d["Q"] == [[8000.0, 400.0], [400.0, 60.0]]  # Eq. (37)
    lo, hi = d["P11_range"]
    assert lo == pytest.approx(800 - math.sqrt(480000), rel=1e-12)
    assert hi == pytest.approx(800 + math.sqrt(480000), rel=1e-12)
    assert d["paper_printed_P11_range"] == [107.2, 907.2]
    assert isinstance(d["error_bound"], float) and d["error_bound"] > 0
    assert d["error_bound_deg"] == pytest.approx(math.degrees(d["error_bound"]))
    assert d["parameters"]["eps"] == 0.1 and d["parameters"]["g_bound"] == 1.0


def test_json_options_are_passed_through(capsys):
    # eps = 0, mu = 0 -> phi = 0 and the bound is the layer part Phi/beta = 0.2 / 4 = 0.05 rad
    rc, out, _ = _run(["--json", "--eps", "0", "--mu", "0", "--Phi", "0.2", "--beta", "4", "--P11", "1000"], capsys)
    assert rc == 0
    d = json.loads(out)
    assert d["P11"] == 1000.0 and d["P"] == [[1000.0, 10.0], [10.0, 1.0]]
    assert d["Q"] == [[8000.0, -200.0], [-200.0, 60.0]]
    assert d["error_bound"] == pytest.approx(0.05)
    rc, out, _ = _run(["--json", "--rules", "8", "--theta-max", "1", "--g-bound", "2"], capsys)
    d = json.loads(out)
    assert d["parameters"]["m"] == 8 and d["parameters"]["theta_max"] == 1.0 and d["parameters"]["g_bound"] == 2.0


def test_text_report(capsys):
    rc, out, err = _run([], capsys)
    assert rc == 0 and err == ""
    expected = [
        "Hurwitz",
        "SPR (frequency",
        "SPR (KYP",
        "A = [[0, 1], [-400, -40]]",
        "Q = [[8000, 400], [400, 60]]",
        "107.18 < P11 < 1492.82",
        "907.2",
        "erratum",
        "rad",
        "deg",
    ]
    for word in expected:
        assert word in out


def test_non_spr_model_is_an_answer_with_exit_code_1(capsys):
    # (s - 1)/(s^2 + 3 s + 2): non-minimum phase, not SPR; P still positive definite at P11 = 400
    rc, out, err = _run(["--num", "1", "-1", "--den", "1", "3", "2", "--json"], capsys)
    assert rc == 1 and err == ""  # analysed, and some verdict does not hold
    d = json.loads(out)
    assert d["spr"] is False and d["spr_kyp"] is False
    assert d["Q_positive_definite"] is False and d["P11_range"] is None and d["error_bound"] is None
    assert d["P"] == [[400.0, -1.0], [-1.0, 1.0]]
    assert d["holds"] is False
    assert d["verdicts"] == {
        "hurwitz": True,  # poles -1 and -2
        "spr": False,
        "spr_kyp": False,
        "P_positive_definite": True,
        "Q_positive_definite": False,
    }  # no bandwidth rule: beta = c1/c2 = -1 is not positive
    rc, out, _ = _run(["--num", "1", "-1", "--den", "1", "3", "2"], capsys)
    assert rc == 1 and "indefinite" in out and "Verdict: NOT all hold (fails: spr, spr_kyp, Q_positive_definite)" in out


def test_paper_model_holds_with_exit_code_0(capsys):
    rc, out, _ = _run(["--json"], capsys)
    d = json.loads(out)
    assert rc == 0 and d["holds"] is True and all(d["verdicts"].values())
    assert set(d["verdicts"]) == {
        "hurwitz",
        "spr",
        "spr_kyp",
        "P_positive_definite",
        "Q_positive_definite",
        "bandwidth_sampling",
    }
    rc, out, _ = _run([], capsys)
    assert rc == 0 and "Verdict: all hold" in out


def test_non_hurwitz_denominator_exits_1(capsys):
    # D = l^2 - 3 l + 2 = (l - 1)(l - 2): poles at +1 and +2
    rc, out, err = _run(["--den", "1", "-3", "2", "--json"], capsys)
    d = json.loads(out)
    assert rc == 1 and err == ""
    assert d["verdicts"]["hurwitz"] is False and d["holds"] is False


def test_violated_bandwidth_rule_exits_1(capsys):
    # beta = 50 rad/s > f_s / 5 = 200 / 5 = 40 rad/s; the model itself is the paper's (every other verdict holds)
    rc, out, _ = _run(["--beta", "50", "--json"], capsys)
    d = json.loads(out)
    assert rc == 1
    assert [k for k, ok in d["verdicts"].items() if not ok] == ["bandwidth_sampling"]


def test_zero_leading_coefficient_exits_2_with_one_line(capsys):
    rc, out, err = _run(["--den", "0", "1", "2"], capsys)
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("mrafsc certify: error: The 'den' parameter")
    assert "nonzero leading coefficient" in lines[0] and "[0, 1, 2]" in lines[0] and "--den" in lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--num", "1", "2", "3"], "'num'"),  # degree 2 >= deg den
        (["--P11", "50"], "'P11'"),  # P = [[50, 10], [10, 1]] is not positive definite
        (["--den", "1", "6", "11", "6"], "'den'"),  # third order: certify is second order only
        (["--rules", "0"], "--rules"),
        (["--eps", "-1"], "'eps'"),
        (["--den", "1", "nan", "400"], "'den'"),
    ],
)
def test_malformed_input_exits_2(argv, needle, capsys):
    rc, out, err = _run(argv, capsys)
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err


def test_non_number_is_argparse_error_naming_the_option(capsys):
    with pytest.raises(SystemExit) as info:
        _parser().parse_args(["certify", "--den", "1", "x", "400"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "--den" in err and "invalid float value: 'x'" in err and "Traceback" not in err


def test_debug_flag_lets_the_exception_through():
    args = _parser().parse_args(["certify", "--den", "0", "1", "2"])
    args.debug = True
    with pytest.raises(ValueError, match="'den'"):
        certify_cli.run(args)


def test_subprocess_stderr_has_no_traceback():
    code = (
        "import argparse, sys\n"
        "from mrafsc.theory import _cli as c\n"
        "p = argparse.ArgumentParser(prog='mrafsc'); s = p.add_subparsers(dest='command'); c.add_parser(s)\n"
        "a = p.parse_args(sys.argv[1:]); sys.exit(c.run(a))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code, "certify", "--den", "0", "1", "2"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("mrafsc certify: error: The 'den' parameter")
