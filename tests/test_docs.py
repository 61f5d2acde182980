"""docs/scenarios.md documents every field of the scenario format."""

import json
import re

from ubnav import Scenario

from conftest import ROOT


def keys(value, out):
    if isinstance(value, dict):
        for k, v in value.items():
            out.add(k)
            keys(v, out)
    elif isinstance(value, list):
        for v in value:
            keys(v, out)
    return out


# Every optional key of the schema, which a scenario leaves out by default, set: the
# four-obstacle scenario's tags have centres, and this adds the rest.
OPTIONAL_KEYS = """
[planner]
max_depth = 40
[sensors]
position_sd = 0.1
[mavlink]
origin = [0.0, 0.0, 0.0]
gps_origin = [47.4, 8.5, 400.0]
[[changes]]
time = 2.0
kind = "add_obstacle"
name = "wall"
min = [0.2, 0.2, 0.0]
max = [0.4, 0.4, 1.0]
"""


def test_every_scenario_key_is_documented():
    doc = (ROOT / "docs" / "scenarios.md").read_text()
    documented = set(re.findall(r"`([a-z_]+)`", doc)) | set(re.findall(r"`\[+([a-z_.]+)\]+`", doc))
    documented |= {part for name in documented for part in name.split(".")}
    text = (ROOT / "scenarios" / "paper-four-obstacles-tags.toml").read_text() + OPTIONAL_KEYS
    scenario = json.loads(Scenario.from_toml(text, "every-key.toml").to_json())
    assert scenario["sensors"]["position_sd"] == 0.1 and scenario["changes"], "the optional keys are set"
    all_keys = keys(scenario, set())
    missing = sorted(all_keys - documented)
    assert not missing, f"undocumented scenario keys: {missing}"


def python_snippets(doc: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", doc, flags=re.S)


def test_the_python_tutorial_runs(tmp_path, monkeypatch):
    """docs/python.md: every snippet, in order, as one session (they build on each other)."""
    snippets = python_snippets((ROOT / "docs" / "python.md").read_text())
    assert len(snippets) >= 6
    monkeypatch.chdir(tmp_path)
    session: dict = {}
    for i, code in enumerate(snippets):
        exec(compile(code, f"docs/python.md snippet {i + 1}", "exec"), session)
    assert (tmp_path / "beacon-belief.png").stat().st_size > 1000


def test_the_readme_python_snippet_runs():
    for code in python_snippets((ROOT / "README.md").read_text()):
        exec(compile(code, "README.md", "exec"), {})


def test_every_public_function_has_a_docstring_with_an_example():
    import doctest
    import inspect

    import ubnav
    from ubnav import campaigns, missions, planning, scenarios

    for module in (planning, scenarios, missions, campaigns):
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__ or name in VEHICLE_ONLY:
                continue
            members = [obj] + ([m for n, m in vars(obj).items() if not n.startswith("_") and (inspect.isfunction(m) or isinstance(m, property))] if inspect.isclass(obj) else [])
            for m in members:
                doc = (m.fget if isinstance(m, property) else m).__doc__ or ""
                assert ">>>" in doc, f"{module.__name__}.{name}: no example in the docstring of {m}"
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for module in (planning, scenarios, missions, campaigns):
        for test in finder.find(module, extraglobs={"ubnav": ubnav}):
            runner.run(test)
    assert runner.failures == 0


# They fly a MAVLink vehicle (tests/test_vehicles.py flies them against a fake PX4).
VEHICLE_ONLY = {"fly_mission", "fly_logged"}


def test_the_stubs_name_everything_the_core_has():
    import ubnav._core as core

    stubs = (ROOT / "python" / "ubnav" / "_core.pyi").read_text()
    names = [n for n in dir(core) if not n.startswith("_")]
    missing = [n for n in names if not re.search(rf"^(class |def )?{n}\b", stubs, flags=re.M)]
    assert not missing, f"python/ubnav/_core.pyi lacks {missing}"


def test_the_cores_classes_and_functions_have_examples_that_run():
    import doctest

    import ubnav
    import ubnav._core as core

    public = [getattr(core, n) for n in dir(core) if not n.startswith("_") and (isinstance(getattr(core, n), type) or callable(getattr(core, n)))]
    # Exceptions and the opaque benchmark values document themselves by their name.
    documented = [o for o in public if not (isinstance(o, type) and issubclass(o, BaseException))]
    lacking = [o.__name__ for o in documented if ">>>" not in (o.__doc__ or "") and o.__name__ not in NO_EXAMPLE]
    assert not lacking, f"no example in the docstring of {lacking}"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for obj in documented:
        for test in doctest.DocTestFinder(recurse=False).find(obj, obj.__name__, globs={"ubnav": ubnav}):
            runner.run(test)
    assert runner.failures == 0


# Internal helpers of the CLI and of the flight tools, documented in the stubs.
NO_EXAMPLE = {"check_connection", "seconds_problem", "measure_search", "measure_model_steps", "measure_preferred_actions", "simulate_mission", "fly_vehicle", "identify_vehicle", "identify_simulated", "response_from_log", "SimVehicle", "MissionAbort"}


def test_the_architecture_docs_python_model_runs():
    # docs/architecture.md's worked example of a model written in Python, run as written.
    doc = (ROOT / "docs" / "architecture.md").read_text()
    blocks = python_snippets(doc)
    assert blocks, "docs/architecture.md has a Python example"
    for block in blocks:
        exec(compile(block, "docs/architecture.md", "exec"), {})
