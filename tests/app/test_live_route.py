"""``/ws/live`` flow control (app/api/routes/live.py): a client that acknowledges frames is
never sent more than the window ahead, events always get through, old clients are unchanged."""

import json
import time

from fastapi.testclient import TestClient

from app.api.routes.live import ACK_WINDOW, FlowControl
from app.server import create_app
from app.settings import Settings


def test_credit_is_the_window_minus_what_is_unacknowledged():
    flow = FlowControl(window=3)
    assert all(flow.may_send_frame() for _ in range(10))  # no ack yet: no limit
    flow.receive('{"ack": 10}')
    assert [flow.may_send_frame() for _ in range(5)] == [True, True, True, False, False]
    assert flow.skipped == 2
    flow.receive('{"ack": 12}')
    assert [flow.may_send_frame() for _ in range(3)] == [True, True, False]


def test_malformed_or_impossible_acks_are_ignored():
    flow = FlowControl(window=2)
    for text in ("not json", "[1]", '{"ack": "5"}', '{"ack": true}', '{"ack": -1}', '{"ack": 99}'):
        flow.receive(text)
    assert flow.acked is None
    flow.receive('{"ack": 0}')
    flow.receive('{"ack": 0}')
    assert flow.acked == 0


def _publish(client: TestClient, frames: int) -> None:
    hub = client.app.state.hub
    for i in range(frames):
        client.portal.call(hub.publish, json.dumps({"type": "frame", "i": i}))
        time.sleep(0.01)  # the sender keeps up: only flow control may hold frames back
    client.portal.call(lambda: hub.publish(json.dumps({"type": "rep", "count": 1}), False))


def _frames_before_the_rep(ws) -> int:
    frames = 0
    while (message := json.loads(ws.receive_text()))["type"] != "rep":
        frames += message["type"] == "frame"
    return frames


def _client(tmp_path) -> TestClient:
    settings = Settings(data_dir=tmp_path, avatar=False, worker=False, enroll_defaults=False)
    return TestClient(create_app(settings))


def test_an_acknowledging_client_gets_at_most_the_window_and_every_event(tmp_path):
    with _client(tmp_path) as client, client.websocket_connect("/ws/live") as ws:
        ws.send_text(json.dumps({"ack": 0}))
        time.sleep(0.05)
        _publish(client, 3 * ACK_WINDOW)
        assert _frames_before_the_rep(ws) == ACK_WINDOW
        ws.send_text(json.dumps({"ack": ACK_WINDOW}))
        time.sleep(0.05)
        _publish(client, 2)
        assert _frames_before_the_rep(ws) == 2


def test_a_client_that_never_acknowledges_gets_every_frame(tmp_path):
    with _client(tmp_path) as client, client.websocket_connect("/ws/live") as ws:
        time.sleep(0.05)
        _publish(client, 3 * ACK_WINDOW)
        assert _frames_before_the_rep(ws) == 3 * ACK_WINDOW
