"""Free-running FCC: a mocap pose goes to the FCU from its Zenoh callback (issue 14 item 5).

Real parts: a Zenoh hub and publisher, the FCC's own subscriber callback
(:meth:`fcc.process.FccProcess._on_mocap`), a real MAVSDK executor and a pymavlink
autopilot that receives the VISION_POSITION_ESTIMATE. The FCC's loop never runs here, so a
pose reaches the autopilot only if the callback forwards it: back to polling, nothing
arrives. The poses come in pairs with no wall time between them (10 ms of capture time
apart): limited on the FCC's clock the second of each pair would wait for a later pass,
limited on capture time (``FccConfig.vision_by_capture``) every pose goes out.
"""

from __future__ import annotations

import os
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from fcc.mavsdk_executor import MavsdkExecutor  # noqa: E402
from fcc.process import FccProcess, parse_args  # noqa: E402
from learnfly import keys  # noqa: E402
from learnfly import messages as msg  # noqa: E402
from learnfly.transport import open_session  # noqa: E402
from tests.ports import free_port, zenoh_endpoint  # noqa: E402

PERIOD = 0.01  # s of capture time between poses (the arena's 100 Hz)
POSES = 60


@pytest.fixture
def autopilot():
    """A pymavlink autopilot heartbeating to a free port that MAVSDK listens on."""
    port = free_port()
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                                      source_component=1)
    conn.port_for_mavsdk = port
    stop = threading.Event()

    def beat() -> None:
        while not stop.is_set():
            conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR,
                                    mavutil.mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0)
            stop.wait(0.2)
    th = threading.Thread(target=beat, daemon=True)
    th.start()
    yield conn
    stop.set()
    th.join()
    conn.close()


@pytest.mark.timeout(60)
def test_pose_is_forwarded_from_the_zenoh_callback(autopilot):
    from mavsdk import ComponentType, Configuration, Mavsdk

    endpoint = zenoh_endpoint()
    hub = open_session(listen=[endpoint])
    proc = FccProcess(parse_args(["--vehicle", "antx", "--zenoh-connect", endpoint]))
    fcc = open_session(connect=[endpoint], role="fcc")
    sub = fcc.declare_subscriber(keys.mocap_key("antx"), proc._on_mocap)
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    ex = None
    try:
        mavsdk.add_any_connection(f"udpin://127.0.0.1:{autopilot.port_for_mavsdk}")
        system = mavsdk.first_autopilot(10.0)
        assert system is not None
        ex = proc._fcu = MavsdkExecutor(system)  # what run() sets once the FCU is connected
        pub = hub.declare_publisher(keys.mocap_key("antx"))
        k = 0

        def put() -> float:
            nonlocal k
            tc = round(10.0 + k * PERIOD, 6)
            pub.put(msg.encode_mocap(tc, [0.0, 0.0, -1.0 - 1e-4 * k], [1.0, 0.0, 0.0, 0.0]))
            k += 1
            return tc

        end = time.monotonic() + 10.0  # a bound only (the subscription reaching the hub)
        while not proc.clock.started and time.monotonic() < end:
            put()
            time.sleep(PERIOD)
        assert proc.clock.started, "the FCC's clock never started on the poses"
        queued = proc.inbox.qsize()  # before the clock started: left for the loop
        assert queued >= 1
        captures = []
        for i in range(POSES):
            captures.append(put())
            if i % 2:
                time.sleep(2 * PERIOD)  # pairs: the second right after the first
        seen: set[int] = set()
        end = time.monotonic() + 10.0  # a bound only: the stamps decide
        while time.monotonic() < end and round(captures[-1] * 1e6) not in seen:
            m = autopilot.recv_match(type="VISION_POSITION_ESTIMATE", blocking=True,
                                     timeout=0.2)
            if m is not None:
                seen.add(m.usec)
        forwarded = [tc for tc in captures if round(tc * 1e6) in seen]
        assert len(forwarded) == POSES, (
            f"{len(forwarded)} of {POSES} poses forwarded without the loop; the FCU saw "
            f"{sorted(seen)[:5]}...")
        assert proc.inbox.qsize() == queued  # none of them waited for the loop
        assert ex.failed == 0
    finally:
        if ex is not None:
            ex.close()
        sub.undeclare()
        fcc.close()
        hub.close()
        mavsdk.destroy()
