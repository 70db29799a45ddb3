"""``/ws/live``: the live stream — frames, rep and status events (schema in the README)."""

from __future__ import annotations

import asyncio
import json

from fastapi import APIRouter, WebSocket, WebSocketDisconnect

from app.wire import event_message

router = APIRouter(tags=["live"])

ACK_WINDOW = 8
"""Frames a client that acknowledges may have unacknowledged: about 0.27 s at 30 fps."""


class FlowControl:
    """Credit for one client's frames, so a slow client is never far behind.

    Without it a slow reader lags by whatever the OS socket buffers hold (tens of seconds of
    frames), since the server's own queue only drops what has not been written yet. A client
    that sends ``{"ack": n}`` (n = frames it has handled) opts in: frames beyond
    :data:`ACK_WINDOW` unacknowledged are skipped at the server, events never are. A client
    that never acknowledges gets every frame its socket takes, as before."""

    def __init__(self, window: int = ACK_WINDOW) -> None:
        self.window = window
        self.sent = 0
        self.acked: int | None = None
        self.skipped = 0

    def receive(self, text: str) -> None:
        """Take a client message; anything but a well-formed ack is ignored."""
        try:
            ack = json.loads(text).get("ack")
        except (ValueError, AttributeError):
            return
        if isinstance(ack, int) and not isinstance(ack, bool) and 0 <= ack <= self.sent:
            self.acked = max(ack, self.acked or 0)

    def may_send_frame(self) -> bool:
        if self.acked is not None and self.sent - self.acked >= self.window:
            self.skipped += 1
            return False
        self.sent += 1
        return True


@router.websocket("/ws/live")
async def live_stream(websocket: WebSocket) -> None:
    """Each client gets its own bounded queue (drop-oldest) and, if it acknowledges frames, a
    credit window: a slow one only loses frames, and never lags far behind."""
    await websocket.accept()
    hub, live = websocket.app.state.hub, websocket.app.state.live
    subscription = hub.subscribe()
    flow = FlowControl()
    try:
        if live is not None:
            await websocket.send_text(event_message({**live.status(), "type": "status"}))
            if live.last_rep is not None:  # marked, so a page does not announce it anew
                await websocket.send_text(event_message({**live.last_rep, "earlier": True}))
        receiver = asyncio.create_task(_receive(websocket, flow))
        while not receiver.done():
            getter = asyncio.create_task(subscription.get_item())
            done, _ = await asyncio.wait({getter, receiver}, return_when=asyncio.FIRST_COMPLETED)
            if getter not in done:
                getter.cancel()
                break
            message, is_frame = getter.result()
            if not is_frame or flow.may_send_frame():
                await websocket.send_text(message)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        hub.unsubscribe(subscription)


async def _receive(websocket: WebSocket, flow: FlowControl) -> None:
    """Read the client's acknowledgements; returning means the client went away."""
    try:
        while True:
            flow.receive(await websocket.receive_text())
    except (WebSocketDisconnect, RuntimeError):
        return
