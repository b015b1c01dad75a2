"""Tests of the ``mrafsc`` command line (src/mrafsc/cli.py): help texts, ``--debug``, exit codes.

The subcommands' own behaviour is tested beside their modules (tests/theory/test_cli_certify.py,
tests/viz, tests/sweep/test_command.py, tests/tune, tests/runtime); the corpus of bad inputs is
tests/test_bad_inputs.py. Everything here runs in-process and does no simulation.
"""

from __future__ import annotations

import argparse

import pytest

from mrafsc import cli
from mrafsc.cli import build_parser, main
from mrafsc.errors import InputError, InputTypeError
from mrafsc.interrupts import Terminated

SUBCOMMANDS = ("certify", "run", "cases", "reproduce", "sweep", "tune", "animate", "deploy", "serve")


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_subcommand_is_listed():
    assert tuple(_subparsers()) == SUBCOMMANDS


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_help_has_a_description(name, capsys):
    sub = _subparsers()[name]
    assert sub.description and len(sub.description.split()) >= 8, f"{name}: {sub.description!r}"
    with pytest.raises(SystemExit) as info:
        main([name, "--help"])
    assert info.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert " ".join(sub.description.split()[:6]) in out  # the description is printed, not only the usage
    assert "--debug" in out


def test_certify_help_states_its_exit_codes(capsys):
    with pytest.raises(SystemExit):
        main(["certify", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "0 when every verdict holds" in out and "1 when some verdict does not" in out and "2 for bad input" in out


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_before_or_after_the_subcommand_shows_the_traceback(where, tmp_path):
    argv = ["run", "CASE1", "--out", str(tmp_path / "o")]
    argv = ["--debug", *argv] if where == "before" else [*argv, "--debug"]
    with pytest.raises(InputError, match="did you mean 'case1'"):
        main(argv)
    assert not (tmp_path / "o").exists()  # refused before any work


def test_without_debug_the_flag_is_false():
    args = build_parser().parse_args(["cases"])
    assert args.debug is False
    assert build_parser().parse_args(["cases", "--debug"]).debug is True


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["run", "CASE1"], "Unknown case 'CASE1'; did you mean 'case1'?"),
        (["run", "case11"], "did you mean 'case1'?"),
        (["sweep", "--config", "exampel"], "did you mean 'example'?"),
        (["sweep", "--config", "QUICK"], "did you mean 'quick'?"),
        (["tune", "--config", "Case2"], "did you mean 'case2'?"),
    ],
)
def test_did_you_mean_for_names(argv, needle, tmp_path, capsys):
    code = main([*argv, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "o").exists()  # refused before the output folder is made


def test_did_you_mean_for_a_file_beside_the_one_named(tmp_path, capsys):
    (tmp_path / "my_arm.toml").write_text("[simulation]\n")
    code = main(["run", "--config", str(tmp_path / "my_amr.toml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert f"did you mean {str(tmp_path / 'my_arm.toml')!r}?" in err


def _raising(exc: BaseException):
    def func(args: argparse.Namespace) -> int:
        raise exc

    return func


def _dispatch(exc: BaseException, capsys: pytest.CaptureFixture[str], debug: bool = False) -> tuple[int, str]:
    args = argparse.Namespace(func=_raising(exc), command="run", debug=debug)
    code = cli._dispatch(args)
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    "exc",
    [
        InputError("[plant] The 'payload_mass' parameter must be >= 0. Got -1.0 instead."),
        InputTypeError("[simulation] The 'duration' parameter must be a real number. Got 'ten' (str) instead."),
        ValueError("The 'eta' parameter of MRAFSC must be > 0. Got -0.01 instead."),
        FileNotFoundError("Scenario file 'x.toml' does not exist or is not a file."),
        PermissionError("[Errno 13] Permission denied: '/proc/o'"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_bad_input_exits_2_with_its_line(exc, capsys):
    code, err = _dispatch(exc, capsys)
    assert code == 2
    assert err == f"mrafsc run: error: {exc}\n"


@pytest.mark.parametrize(
    "exc",
    [
        TypeError("unsupported operand type(s) for +: 'int' and 'NoneType'"),
        KeyError("rms_error_deg"),
        AttributeError("'NoneType' object has no attribute 'n_joints'"),
        IndexError("index 3 is out of bounds for axis 0 with size 3"),
        ZeroDivisionError("float division by zero"),
        RuntimeError("line one\nline two"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_any_other_exception_is_one_line_that_says_bug(exc, capsys):
    code, err = _dispatch(exc, capsys)
    assert code == 1
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("mrafsc run: internal error (a bug in mrafsc, please report it): ")
    assert type(exc).__name__ in err and "rerun with --debug for the traceback" in err
    assert "error: " + str(exc) not in err  # not dressed as bad input


def test_a_bug_under_debug_raises():
    args = argparse.Namespace(func=_raising(KeyError("k")), command="run", debug=True)
    with pytest.raises(KeyError):
        cli._dispatch(args)


def test_a_long_bug_message_stays_under_500_characters(capsys):
    code, err = _dispatch(RuntimeError("x" * 5000), capsys)
    assert code == 1 and len(err) < 500 and err.rstrip().endswith("rerun with --debug for the traceback")


def test_interrupt_and_divergence_codes_are_kept(capsys):
    assert _dispatch(KeyboardInterrupt(), capsys)[0] == 130
    assert _dispatch(Terminated(), capsys)[0] == 143
    code, err = _dispatch(FloatingPointError("joint 2 diverged at t = 1.2 s"), capsys)
    assert code == 1 and err.startswith("mrafsc run: diverged: ")
