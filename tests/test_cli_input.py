"""Bad command-line input gets one clear line naming the option (or file), never a traceback."""

import subprocess
import sys

import pytest


def ubnav(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ubnav", *args], capture_output=True, text=True, timeout=timeout)


def assert_clean_error(out: subprocess.CompletedProcess, *needles: str) -> None:
    assert out.returncode == 2, out
    assert "Traceback" not in out.stderr, out.stderr
    for needle in needles:
        assert needle in " ".join(out.stderr.split()), out.stderr


@pytest.mark.parametrize(
    "args, option, problem",
    [
        # Used to panic in Duration::from_secs_f64.
        (["run", "paper-five-obstacles", "--planning-time", "1e300"], "--planning-time", "at most 86400 (one day)"),
        (["benchmark", "tiger", "--planning-time", "1e300"], "--planning-time", "at most 86400 (one day)"),
        (["bench", "--seconds", "1e300"], "--seconds", "at most 86400 (one day)"),
        (["run", "paper-five-obstacles", "--planning-time", "-1"], "--planning-time", "positive"),
        # Used to end in an OverflowError traceback.
        (["run", "paper-five-obstacles", "--seed", "-1"], "--seed", "from 0 to 2**64 - 1"),
        (["run", "paper-five-obstacles", "--seed", "99999999999999999999999"], "--seed", "from 0 to 2**64 - 1"),
        (["eval", "paper-five-obstacles", "--simulations", "-5"], "--simulations", "from 1 to"),
        (["run", "paper-five-obstacles", "--threads", "-2"], "--threads", "from 1 to"),
        (["benchmark", "tiger", "--simulations", "10", "--threads", "100000"], "--threads", "from 1 to 256"),
        (["benchmark", "tiger", "--simulations", "10", "--max-steps", "-1"], "--max-steps", "from 1 to"),
        (["benchmark", "tiger", "--simulations", "10", "--max-steps", "0"], "--max-steps", "from 1 to"),
        (["eval", "paper-five-obstacles", "--runs", "0"], "--runs", "from 1 to"),
        (["benchmark", "tiger", "--simulations", "10", "--exploration", "-1"], "--exploration", "not a finite number at least 0"),
        (["benchmark", "tiger", "--simulations", "10", "--exploration", "inf"], "--exploration", "not a finite number at least 0"),
        (["run", "paper-five-obstacles", "--seed", "1.5"], "--seed", "'1.5' is not a whole number"),
    ],
)
def test_out_of_range_numbers_are_usage_errors_naming_the_option(args, option, problem):
    out = ubnav(*args)
    assert_clean_error(out, f"argument {option}:", problem)
    assert "usage: ubnav" in out.stderr


def test_outputs_that_cannot_be_written_name_the_path(tmp_path):
    # Each is an error naming the path, not a NotADirectoryError, PermissionError or IsADirectoryError traceback.
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    out = ubnav("eval", "paper-five-obstacles", "--runs", "1", "--simulations", "10", "--out", str(a_file))
    assert_clean_error(out, f"{a_file}/runs: cannot create the evaluation directory: Not a directory")
    out = ubnav("eval", "paper-five-obstacles", "--runs", "1", "--simulations", "10", "--out", "/sys/ubnav")
    assert_clean_error(out, "/sys/ubnav/runs: cannot create the evaluation directory")
    out = ubnav("identify", "paper-five-obstacles", "--out", str(tmp_path))
    assert_clean_error(out, f"{tmp_path}: cannot write the step-response tables: Is a directory")
    out = ubnav("identify", "paper-five-obstacles", "--out", "/sys/x.toml")
    assert_clean_error(out, "/sys/x.toml: cannot write the step-response tables")
    out = ubnav("identify", "paper-five-obstacles", "--log", str(tmp_path), "--loop", "velocity")
    assert_clean_error(out, f"{tmp_path}: cannot read the flight log: Is a directory")
    out = ubnav("identify", "paper-five-obstacles", "--log", str(tmp_path / "missing.csv"), "--loop", "velocity")
    assert_clean_error(out, "missing.csv: cannot read the flight log: No such file or directory")


def test_ctrl_c_is_one_line_and_exit_130(tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "ubnav", "eval", "paper-five-obstacles", "--runs", "5", "--planning-time", "0.05", "--no-report", "--out", str(tmp_path / "e")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    import signal
    import time

    time.sleep(4)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "interrupted" in err and "resumes" in err


def test_a_reader_that_goes_away_is_not_an_error():
    # `ubnav scenario check --json … | head -c 100` printed a BrokenPipeError traceback.
    proc = subprocess.Popen([sys.executable, "-m", "ubnav", "scenario", "check", "--json", "paper-five-obstacles"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert err == "", err
    assert proc.returncode == 141


@pytest.mark.parametrize(
    "args, message",
    [
        # These ran nothing, dropped the empty entry, ran a solver twice or fell back to the default.
        (["eval", "paper-five-obstacles", "--solvers", ""], "--solvers is empty"),
        (["eval", "paper-five-obstacles", "--solvers", "pomcp,,abt"], "--solvers 'pomcp,,abt' has an empty entry"),
        (["eval", "paper-five-obstacles", "--solvers", "pomcp,abt,pomcp"], "--solvers names pomcp twice"),
        (["eval", "paper-five-obstacles", "--solvers", "pomcp,dqn"], "--solvers: unknown solver(s) dqn"),
        (["eval", "paper-five-obstacles", "--targets", ""], "--targets is empty"),
        (["eval", "paper-five-obstacles", "--targets", "5,1,0.15;;1,6.5,0.15"], "has an empty entry"),
        (["eval", "paper-five-obstacles", "--targets", "5,1,0.15;5.0,1,0.15"], "--targets names (5, 1, 0.15) twice"),
        (["run", "paper-five-obstacles", "--target", ""], "target '' must be X,Y,Z"),
        (["run", "paper-five-obstacles", "--vehicle", ""], "vehicle connection ``"),
        # A target inside obstacle B-pillar, as target.locations in a file would be.
        (["run", "paper-five-obstacles", "--target", "3,2.4,0.5"], "target: [3.0, 2.4, 0.5] is inside obstacle `B-pillar`"),
        (["eval", "paper-five-obstacles", "--targets", "3,2.4,0.5"], "target: [3.0, 2.4, 0.5] is inside obstacle `B-pillar`"),
    ],
)
def test_empty_repeated_or_impossible_lists_are_refused(tmp_path, args, message):
    out = ubnav(*args, "--out", str(tmp_path / "out"))
    assert_clean_error(out, message)
    assert not (tmp_path / "out").exists(), "nothing is written before the input is checked"
