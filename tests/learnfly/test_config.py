"""The shared YAML validator names file, field, value and rule."""

import pytest

from learnfly.config import ConfigError, Section, load_yaml


def test_number_range_error_names_file_field_value_and_rule():
    s = Section({"learning": {"t_ilc": -0.05}}, "missions/eight.yaml")
    rule = r"missions/eight.yaml: learning.t_ilc = -0.05, must be in \(0"
    with pytest.raises(ConfigError, match=rule):
        s.section("learning").number("t_ilc", min=0.0, min_exclusive=True)


def test_unknown_key_is_refused():
    s = Section({"mass": 1.0, "mas": 2.0}, "v.yaml")
    s.number("mass")
    with pytest.raises(ConfigError, match="v.yaml: mas is not a known field"):
        s.finish()


def test_wrong_type_and_missing():
    s = Section({"a": "x", "b": True}, "f.yaml")
    with pytest.raises(ConfigError, match="a = 'x', must be a number"):
        s.number("a")
    with pytest.raises(ConfigError, match="b = True, must be a number"):
        s.number("b")
    with pytest.raises(ConfigError, match="c is missing"):
        s.number("c")
    assert s.number("c", 3.0) == 3.0


def test_load_yaml_missing_and_broken(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_yaml(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_yaml(bad)
