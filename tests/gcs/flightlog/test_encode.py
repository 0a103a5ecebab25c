"""The writer's direct twist formatting gives exactly ``dumps``'s text."""

from __future__ import annotations

import json
import random

from gcs.flightlog.encode import dumps, twist_json

ODD = [0.0, -0.0, 1e-300, -5e-324, 1e16, -1.7976931348623157e308, 0.1, 1 / 3, 2.0 ** 60]


def _floats(rng: random.Random, n: int) -> list[float]:
    return [rng.choice(ODD) if rng.random() < 0.2 else rng.uniform(-1, 1) * 10 **
            rng.randint(-12, 12) for _ in range(n)]


def test_twist_json_is_dumps_of_the_twist() -> None:
    rng = random.Random(7)
    for k in range(3000):
        t, v, r, q = _floats(rng, 1)[0], _floats(rng, 3), _floats(rng, 3), _floats(rng, 4)
        flags = None if k % 5 == 0 else rng.randint(0, 255)
        twist = {"t": t, "velocity": v, "rates": r, "quaternion": q}
        if flags is not None:
            twist["on_ground"] = bool(flags & 1)
            twist["armed"] = bool(flags & 2)
        text = twist_json(t, v, r, q, flags)
        assert text == dumps(twist)
        assert json.loads(text) == twist
