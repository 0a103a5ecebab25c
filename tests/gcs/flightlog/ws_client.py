"""An independent Foxglove WebSocket client (the ``websockets`` package and the protocol
spec, nothing of foxglove-sdk): connects, subscribes to the advertised channels (all, or
those named), records
each binary message (channel, log time, payload, wall time of arrival), the Time broadcasts
and the answer to one ``getParameters`` request.

Protocol (foxglove/ws-protocol, spec v1): JSON text frames ``serverInfo``, ``advertise``
(``channels: [{id, topic, encoding, schemaName, schema, schemaEncoding}]``),
``parameterValues``, ``status``; the client sends ``subscribe``
(``subscriptions: [{id, channelId}]``) and ``getParameters``. Binary frames: opcode 1 =
message data (u32 subscription id, u64 log time ns, payload, little-endian), opcode 2 =
time (u64 ns).
"""

from __future__ import annotations

import asyncio
import base64
import json
import re
import struct
import threading
import time
from dataclasses import dataclass, field

import websockets

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
_UNKNOWN = re.compile(r"Unknown channel ID: (\d+)")


@dataclass
class Received:
    server_info: dict | None = None
    subprotocol: str | None = None
    channels: dict[int, dict] = field(default_factory=dict)  # channel id -> advertisement
    messages: dict[str, list[tuple[int, bytes, float]]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)
    parameters: list[dict] | None = None
    error: str | None = None
    other: list[dict] = field(default_factory=list)  # every other JSON message (status ...)
    retries: int = 0  # subscriptions sent again after "Unknown channel ID"

    def topic_channel(self, topic: str) -> dict:
        return next(c for c in self.channels.values() if c["topic"] == topic)


class LiveClient:
    """``start()`` a thread that connects to ``ws://127.0.0.1:port`` (retrying until
    ``connect_timeout`` wall seconds) and records until the server closes or ``stop()``."""

    def __init__(self, port: int, connect_timeout: float = 60.0, params: list[str] = (),
                 topics: set[str] | None = None):
        self.port, self.connect_timeout = port, connect_timeout
        self.topics = topics  # subscribe to these (None: to every channel)
        self.param_names = list(params)
        self.got = Received()
        self.connected = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)

    def start(self) -> LiveClient:
        self._thread.start()
        return self

    def stop(self, timeout: float = 10.0) -> Received:
        self._stop.set()
        self._thread.join(timeout)
        return self.got

    async def _connect(self):
        end = time.monotonic() + self.connect_timeout
        while True:
            try:
                return await websockets.connect(f"ws://127.0.0.1:{self.port}",
                                                subprotocols=SUBPROTOCOLS, max_size=None,
                                                open_timeout=5)
            except OSError:
                if time.monotonic() > end or self._stop.is_set():
                    raise
                await asyncio.sleep(0.02)

    async def _main(self) -> None:
        got = self.got
        try:
            ws = await self._connect()
        except Exception as exc:  # noqa: BLE001 - recorded for the test to report
            got.error = f"connect: {exc!r}"
            return
        got.subprotocol = ws.subprotocol
        self.connected.set()
        subs: dict[int, str] = {}  # subscription id -> topic
        try:
            while not self._stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                if isinstance(frame, bytes):
                    op = frame[0]
                    if op == 1:
                        sub, log_time = struct.unpack_from("<IQ", frame, 1)
                        got.messages.setdefault(subs[sub], []).append(
                            (log_time, frame[13:], time.monotonic()))
                    elif op == 2:
                        got.times.append(struct.unpack_from("<Q", frame, 1)[0])
                    continue
                msg = json.loads(frame)
                if msg["op"] == "serverInfo":
                    got.server_info = msg
                elif msg["op"] == "advertise":
                    new = []
                    for ch in msg["channels"]:
                        got.channels[ch["id"]] = ch
                        if ch["topic"] == "/provenance":  # the run has begun
                            await ws.send(json.dumps({"op": "getParameters", "id": "p1",
                                                      "parameterNames": self.param_names}))
                        if self.topics is not None and ch["topic"] not in self.topics:
                            continue
                        sid = len(subs) + 1
                        subs[sid] = ch["topic"]
                        new.append({"id": sid, "channelId": ch["id"]})
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                elif msg["op"] == "parameterValues" and msg.get("id") == "p1":
                    got.parameters = msg["parameters"]
                else:
                    got.other.append(msg)
                    bad = _UNKNOWN.fullmatch(msg.get("message", ""))
                    if bad and int(bad[1]) in got.channels and got.retries < 50:
                        # foxglove-sdk sends an advertisement before it registers the
                        # channel for the client: a quick subscribe can lose that race
                        got.retries += 1
                        cid = int(bad[1])
                        sid = next(k for k, v in subs.items()
                                   if v == got.channels[cid]["topic"])
                        await asyncio.sleep(0.01)
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": sid, "channelId": cid}]}))
        except websockets.ConnectionClosed:
            pass
        finally:
            await ws.close()


def protobuf_class(channel: dict):
    """The message class of a protobuf channel, built from its advertised schema (a
    base64 ``FileDescriptorSet``)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for fd in fds.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))
