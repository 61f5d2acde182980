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


def test_every_scenario_key_is_documented():
    doc = (ROOT / "docs" / "scenarios.md").read_text()
    documented = set(re.findall(r"`([a-z_]+)`", doc)) | set(re.findall(r"`\[+([a-z_.]+)\]+`", doc))
    documented |= {part for name in documented for part in name.split(".")}
    # The four-obstacle scenario has tags with centres, so every key of the schema occurs.
    all_keys = keys(json.loads(Scenario.builtin("paper-four-obstacles-tags").to_json()), set())
    missing = sorted(all_keys - documented)
    assert not missing, f"undocumented scenario keys: {missing}"


def test_the_architecture_docs_python_model_runs():
    # docs/architecture.md's worked example of a model written in Python, run as written.
    doc = (ROOT / "docs" / "architecture.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", doc, re.S)
    assert blocks, "docs/architecture.md has a Python example"
    for block in blocks:
        exec(compile(block, "docs/architecture.md", "exec"), {})
