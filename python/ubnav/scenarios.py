"""Finding scenarios: a file path, or the name of a scenario shipped with ubnav."""

from __future__ import annotations

import sys
from pathlib import Path

from ubnav._core import Scenario, ScenarioError, builtin_scenarios

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - the tomli backport has the same interface
    import tomli as tomllib


def builtin_names() -> list[str]:
    """The names of the scenarios shipped with ubnav.

    >>> "paper-five-obstacles" in builtin_names()
    True
    """
    return [name for name, _ in builtin_scenarios()]


def load_scenario(spec: str | Path) -> Scenario:
    """Loads ``spec``: an existing file, or a built-in scenario name (with or without ``.toml``).

    Raises ``ScenarioError`` for an invalid file and when ``spec`` is neither a file nor a
    built-in name, as ``Scenario.load`` does for a missing file.

    >>> load_scenario("paper-five-obstacles").name
    'paper-five-obstacles'
    """
    path = Path(spec)
    if path.is_file():
        return Scenario.load(path)
    name = path.name.removesuffix(".toml")
    if len(path.parts) == 1 and name in builtin_names():
        return Scenario.builtin(name)
    raise ScenarioError(
        f"{spec}: no such scenario file, and not a built-in scenario "
        f"(built-in: {', '.join(builtin_names())})"
    )


def scenario_value(scenario: Scenario, key: str):
    """The value of a dotted ``key`` of ``scenario``, every default filled in.

    >>> scenario_value(load_scenario("paper-five-obstacles"), "rewards.discount")
    0.97
    """
    value = tomllib.loads(scenario.to_toml())
    for part in key.split("."):
        value = value[part]
    return value
