"""One registry of robots (mjvar.tasks.registry): the paper's five register like any other
robot, and nothing else in the package, its scripts or its tests types the list."""
import dataclasses
import pathlib
import re

import pytest

import mjvar.tasks as T
from mjvar.tasks import registry

REPO = pathlib.Path(__file__).resolve().parents[1]
# the one literal list of this test: what the registry must hold, in the paper's order
PAPER = ("hopper", "walker2d", "halfcheetah", "ant", "humanoid")


def test_the_paper_robots_are_registrations_in_the_papers_order():
    assert registry.names(registry.PAPER) == PAPER
    assert T.ROBOTS == PAPER and tuple(T.SPECS) == PAPER
    for name in PAPER:
        spec = registry.get(name)
        assert spec.name == name and T.get_spec(name) is spec
        assert getattr(__import__(f"mjvar.tasks.{name}", fromlist=["SPEC"]), "SPEC") is spec   # its module's
    assert sorted(registry.FIGURE_ORDER) == sorted(PAPER)


def _robot_lists(text: str):
    """Each bracketed group of the text that names all five robots as string literals (a
    dict's keys are facts of each robot, not a list of them: `{"hopper": 1.25, ...}`)."""
    for m in re.finditer(r"[\(\[\{][^\(\)\[\]\{\}]*[\)\]\}]", text):
        found = set(re.findall(r"[\"'](hopper|walker2d|halfcheetah|ant|humanoid)[\"'](?!\s*:)", m.group(0)))
        if found == set(PAPER):
            yield m.group(0)


def test_the_scan_sees_a_typed_list():
    planted = ('X = ("hopper", "walker2d", "halfcheetah", "ant", "humanoid")\nY = ["hopper", "ant"]\n'
               'Z = {"hopper": 1, "walker2d": 1, "halfcheetah": 1, "ant": 1, "humanoid": 2}\n'
               'IDS = {"a": "hopper", "b": "walker2d", "c": "halfcheetah", "d": "ant", "e": "humanoid"}\n')
    assert list(_robot_lists(planted)) == ['("hopper", "walker2d", "halfcheetah", "ant", "humanoid")',
                                           '{"a": "hopper", "b": "walker2d", "c": "halfcheetah", "d": "ant", '
                                           '"e": "humanoid"}']


def test_no_list_of_the_robots_is_typed_outside_the_registry():
    own = {REPO / "mjvar" / "tasks" / "registry.py", pathlib.Path(__file__).resolve()}
    found = []
    for folder in ("mjvar", "scripts", "tests"):
        for path in sorted((REPO / folder).rglob("*.py")):
            if path.resolve() in own:
                continue
            found += [f"{path.relative_to(REPO)}: {g[:60]}" for g in _robot_lists(path.read_text())]
    assert not found, "robot lists typed outside mjvar.tasks.registry: " + "; ".join(found)


def test_a_name_is_one_robot():
    hopper = registry.get("hopper")
    registry.add(hopper, registry.PAPER)          # the same spec again: nothing changes
    assert registry.get("hopper") is hopper
    with pytest.raises(ValueError, match=r"task='hopper' is already a robot of mjvar \(a built-in one"):
        registry.add(dataclasses.replace(hopper, upright_z=0.5))
    assert registry.get("hopper") is hopper


def test_an_unknown_name_says_what_is_allowed():
    with pytest.raises(ValueError) as e:
        T.get_spec("dog")
    msg = str(e.value)
    assert msg.startswith("unknown robot 'dog'; allowed: hopper, walker2d, halfcheetah, ant, humanoid")
    assert "dmc:<domain>-<task>" in msg and "--config-dir DIR task=NAME" in msg and "\n" not in msg
