"""External vision over MAVLink: with ``--vision mavlink`` the vehicle flies only on
VISION_POSITION_ESTIMATE / ODOMETRY (VISION estimator type) built here from the world
truth on Zenoh, as the arena's mocap path does; when vision stops in flight the estimator
coasts for ``EKF2_NOAID_TOUT`` and the vehicle descends and lands (the failsafe choice of
``docs/fcu_sim.md``)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from fcu_sim.physics.rotation import quat_to_euler
from learnfly import keys
from learnfly.payloads import decode
from learnfly.transport import open_session
from tests.fcu_sim.mavlink.mav import (
    NAN,
    Client,
    Streamer,
    TimeTracker,
    sim_time_of_arrival,
    statustext,
    take_off,
)
from tests.ports import zenoh_endpoint

INSTANCE = 26
VISION_BIT = 1 << 7  # MAV_SYS_STATUS_SENSOR_VISION_POSITION


@pytest.mark.timeout(120)
def test_flies_on_mavlink_vision_and_descends_when_it_stops(fcu_sim):
    zenoh = zenoh_endpoint()
    session = open_session(listen=[zenoh])
    latest: dict = {}
    lock = threading.Lock()

    def on_truth(sample):
        _, f = decode(bytes(sample.payload))
        with lock:
            latest.update(f)

    sub = session.declare_subscriber(keys.truth_key(f"antx_{INSTANCE}"), on_truth)
    try:
        sim = fcu_sim(INSTANCE, "--speed", "2", "--seed", "4", "--vision", "mavlink",
                      "--zenoh-connect", zenoh)
        c = Client(INSTANCE, port=sim.ports.api)
        # no vision yet: no local position, arming refused
        st = c.latest("SYS_STATUS")
        assert not st.onboard_control_sensors_health & VISION_BIT
        assert c.command(400, 1).result == 1
        mode = {"odometry": False}

        def send_vision():
            with lock:
                if not latest:
                    return
                p, q = latest["position"], latest["quaternion"]
            if mode["odometry"]:
                c.mav.odometry_send(0, 1, 12, *p, q, NAN, NAN, NAN, NAN, NAN, NAN,
                                    [NAN] * 21, [NAN] * 21, 0, 2)  # estimator VISION
            else:
                roll, pitch, yaw = quat_to_euler(np.array(q))
                c.mav.vision_position_estimate_send(0, *p, roll, pitch, yaw)

        vision = Streamer(send_vision, rate_hz=60.0)  # 30 Hz of sim time at --speed 2
        assert c.wait(lambda m: m.onboard_control_sensors_health & VISION_BIT, 10.0,
                      "SYS_STATUS")
        take_off(c, 1.5)
        with lock:
            truth_z = latest["position"][2]
        assert abs(truth_z + 1.5) < 0.05
        mode["odometry"] = True  # ODOMETRY keeps the position valid as well
        time.sleep(1.5)
        with lock:
            truth_z = latest["position"][2]
        assert abs(truth_z + 1.5) < 0.05
        assert c.latest("SYS_STATUS").onboard_control_sensors_health & VISION_BIT

        tt = TimeTracker(c)
        vision.stop()
        send_vision()  # the last vision message ...
        t_stop = sim_time_of_arrival(c)  # ... and when it arrived
        m, t_fs = tt.until(lambda m: "no local position, descending" in statustext(m), 10.0)
        assert m is not None
        # antx EKF2_NOAID_TOUT = 1 s of coasting (t_fs: 10 ms resolution, may be earlier)
        assert 0.985 <= t_fs - t_stop < 1.05
        assert c.wait(lambda m: not m.base_mode & 128, 30.0)  # lands and disarms
        with lock:
            assert latest["flags"] & 1 and latest["position"][2] > -0.05  # on the floor
        c.close()
    finally:
        sub.undeclare()
        session.close()
