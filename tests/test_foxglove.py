"""A match file opens in Foxglove Studio (SPEC 7): Foxglove's own schemas, channels Foxglove can
read, and a layout (formats/foxglove-layout.json) showing the scene, the prints and the score.

Foxglove itself cannot run here; what it does with a file is restated in tests/foxglove_datatypes.py
(how it turns a channel's JSON schema into datatypes), and the vendored schemas are checked against
the pinned @foxglove/schemas package when tests/node is installed.
"""

from __future__ import annotations

import json
import subprocess
from importlib import resources
from pathlib import Path

import pytest
from mcap.reader import make_reader

import foxglove_datatypes as F
from robocon import examples
from robocon.engine.config import load_match, with_overrides
from robocon.engine.match import run_match
from robocon.formats import schema as S
from robocon.formats.reader import read_match
from robocon.formats.units import TEAM_NAMES, team_colour
from test_conformance import NODE_DIR, need_node

VENDORED = Path(resources.files("robocon.formats").joinpath("foxglove_schemas"))
LAYOUT = Path(resources.files("robocon.formats").joinpath("foxglove-layout.json"))
FOXGLOVE = {"Log": S.FOX_LOG, "FrameTransforms": S.FOX_TF, "SceneUpdate": S.FOX_SCENE}


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """Ten seconds of the demo, and its channels by topic with their decoded schemas."""
    match = with_overrides(load_match(examples.path("demo.toml")), duration=10)
    path = run_match(match, tmp_path_factory.mktemp("foxglove") / "demo.mcap").path
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: (c, summary.schemas[c.schema_id]) for c in summary.channels.values()}
        messages = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages()]
    return path, channels, messages


def vendored(name: str) -> dict:
    return json.loads((VENDORED / f"{name}.json").read_text())


def test_vendored_schemas_are_the_published_ones():
    need_node()
    done = subprocess.run(["node", str(NODE_DIR / "vendor_foxglove_schemas.mjs"), "--print"], capture_output=True,
                          text=True, timeout=60, check=True)
    published = json.loads(done.stdout)
    assert published["version"] == "2.1.0"  # the pin in tests/node/package.json and its lockfile
    for name in FOXGLOVE:
        assert vendored(name) == published["schemas"][name], name
        # the file as Foxglove's repository holds it: JSON.stringify(schema, null, 2)
        assert (VENDORED / f"{name}.json").read_text() == json.dumps(published["schemas"][name], indent=2) + "\n"


def test_vendored_schemas_carry_their_licence():
    licence = (VENDORED / "LICENSE").read_text()
    assert licence.startswith("MIT License") and "Copyright (c) Foxglove Technologies Inc" in licence
    assert "@foxglove/schemas` 2.1.0" in (VENDORED / "README.md").read_text()
    lock = json.loads((NODE_DIR / "package-lock.json").read_text())
    assert lock["packages"]["node_modules/@foxglove/schemas"]["version"] == "2.1.0"


def test_foxglove_channels_carry_foxglove_schemas(demo):
    _, channels, _ = demo
    for name, topic in FOXGLOVE.items():
        channel, schema = channels[topic]
        assert schema.name == f"foxglove.{name}" and schema.encoding == "jsonschema"
        assert channel.message_encoding == "json"
        assert json.loads(schema.data) == vendored(name)


def test_every_channel_is_one_foxglove_reads(demo):
    _, channels, _ = demo
    for topic, (channel, schema) in channels.items():
        if topic == S.POSES:  # robocon's binary poses: no JSON, Foxglove shows the topic only
            assert channel.message_encoding == S.POSES_ENCODING
            continue
        assert schema.encoding == "jsonschema"
        F.datatypes(json.loads(schema.data), schema.name)  # raises where Foxglove gives up


def test_the_datatype_rules_refuse_what_foxglove_refuses():
    def refused(props):
        with pytest.raises(ValueError):
            F.datatypes({"type": "object", "properties": props}, "t")

    refused({"scores": {"type": "object", "additionalProperties": {"type": "integer"}}})  # no properties
    refused({"zone": {"type": ["integer", "null"]}})
    refused({"status": {"enum": ["complete", "aborted"]}})  # no type
    refused({"position": {"type": "array"}})  # no items
    refused({"grid": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}}})
    refused({"level": {"oneOf": [{"const": "a"}, {"const": "b"}]}})
    types = F.datatypes({"type": "object", "properties": {
        "scores": {"type": "object", "properties": {"0": {"type": "integer"}}},
        "names": {"type": "array", "items": {"type": "string"}}},
        "patternProperties": {"^zone$": {"anyOf": [{"type": "integer"}, {"type": "null"}]}}}, "t")
    assert F.resolve(types, "t", "scores.0") == ("integer", False)
    assert F.resolve(types, "t", "names") == ("string", True)
    with pytest.raises(ValueError):
        F.resolve(types, "t", "zone")


# -- the layout ---------------------------------------------------------------------------------


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def test_layout_shows_the_scene_the_prints_and_the_score(demo):
    path, channels, messages = demo
    layout = json.loads(LAYOUT.read_text())
    panels = _leaves(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])
    assert sorted(p.split("!")[0] for p in panels) == ["3D", "Plot", "RosOut"]
    config = {p.split("!")[0]: layout["configById"][p] for p in panels}

    # 3D: the /scene entities, in the arena frame that /tf places every body in
    three = config["3D"]
    assert [t for t, v in three["topics"].items() if v.get("visible")] == [S.FOX_SCENE]
    tf = [json.loads(data) for topic, _, data in messages if topic == S.FOX_TF]
    assert {x["parent_frame_id"] for m in tf for x in m["transforms"]} == {three["followTf"]} == {S.ARENA_FRAME}

    # the log panel: the robots' prints
    assert config["RosOut"]["topicToRender"] == S.FOX_LOG and channels[S.FOX_LOG][1].name == "foxglove.Log"

    # the plot: each team's score, in its colour, from fields Foxglove knows the score messages have
    log = read_match(path)
    series = config["Plot"]["paths"]
    assert len(series) == 4
    for team, line in enumerate(series):
        topic, _, field_path = line["value"].partition(".")
        channel, schema = channels[topic]
        types = F.datatypes(json.loads(schema.data), schema.name)
        assert F.resolve(types, schema.name, field_path) == ("integer", False)
        values = []
        for t, data in ((t, data) for tp, t, data in messages if tp == topic):
            obj = json.loads(data)
            for key in field_path.split("."):
                obj = obj[key]
            values.append(obj)
        assert values == [sample.scores[team] for sample in log.scores]
        assert line["label"] == f"{team} {TEAM_NAMES[team]}"
        assert line["color"] == "#%02x%02x%02x" % tuple(round(c * 255) for c in team_colour(team))
        assert line["timestampMethod"] == "receiveTime" and line["enabled"]
