"""Validate a log's JSON messages: with ``jsonschema`` when it is installed, and always with
:mod:`gcs.flightlog.validate` (the two must agree)."""

from __future__ import annotations

import json
from typing import Any

from gcs.flightlog import schemas as sch
from gcs.flightlog.validate import check_log, errors

try:
    import jsonschema
except ImportError:  # not a dependency of the project
    jsonschema = None


def assert_log_fits(log: Any) -> int:
    """Every JSON channel carries its schemas.py schema and every message fits; returns
    the number of messages checked."""
    n = 0
    for topic, td in log.topics.items():
        if td.encoding != "json":
            continue
        stored = json.loads(td.schema_data)
        assert stored == sch.BY_TITLE[td.schema_name], topic
        n += len(td)
        if jsonschema is not None:
            v = jsonschema.Draft202012Validator(stored)
            for m in td.messages:
                assert not list(v.iter_errors(m)) and not errors(stored, m), (topic, m)
    assert check_log(log) == {}
    return n
