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
        (["benchmark", "tiger", "--simulations", "10", "--max-steps", "-1"], "--max-steps", "from 1 to"),
        (["benchmark", "tiger", "--simulations", "10", "--max-steps", "0"], "--max-steps", "from 1 to"),
        (["eval", "paper-five-obstacles", "--runs", "0"], "--runs", "from 1 to"),
        (["run", "paper-five-obstacles", "--seed", "1.5"], "--seed", "'1.5' is not a whole number"),
    ],
)
def test_out_of_range_numbers_are_usage_errors_naming_the_option(args, option, problem):
    out = ubnav(*args)
    assert_clean_error(out, f"argument {option}:", problem)
    assert "usage: ubnav" in out.stderr

