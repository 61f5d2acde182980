"""Reading and writing the files the commands take and make, with an error naming the path and
the reason (``… : Is a directory``) instead of an ``OSError`` traceback. Each caller passes its
own error class (a ``ValueError``, which the CLI prints as one line)."""

from __future__ import annotations

import json
from pathlib import Path


def _reason(e: OSError) -> str:
    return e.strerror or str(e)


def make_dir(path: Path, what: str, error: type[Exception] = ValueError) -> Path:
    """Creates the directory ``path`` (the ``what``, e.g. "report directory") with its parents."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise error(f"{path}: cannot create the {what}: {_reason(e)}") from None
    return path


def read_text(path: Path, what: str, error: type[Exception] = ValueError) -> str:
    try:
        return path.read_text()
    except OSError as e:
        raise error(f"{path}: cannot read the {what}: {_reason(e)}") from None
    except UnicodeDecodeError:
        raise error(f"{path}: the {what} is not text (UTF-8)") from None


def write_text(path: Path, text: str, what: str, error: type[Exception] = ValueError) -> Path:
    try:
        path.write_text(text)
    except OSError as e:
        raise error(f"{path}: cannot write the {what}: {_reason(e)}") from None
    return path


def read_json(path: Path, what: str, error: type[Exception] = ValueError):
    text = read_text(path, what, error)
    if not text.strip():
        raise error(f"{path}: the {what} is empty")
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise error(f"{path}: the {what} is not valid JSON ({e.msg} at line {e.lineno}, column {e.colno})") from None
