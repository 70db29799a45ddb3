"""Fan-out of encoded messages to any number of subscribers, each with its own bounded queue.

The hub knows nothing of skeletons: it moves opaque messages (already encoded once, not once
per client). A subscriber's queue drops its *oldest droppable* message (a frame) when full,
so a slow or dead websocket client only ever loses frames itself, and never an event (a rep,
a status) while there is a frame to drop instead; events beyond :data:`MAX_EVENTS` waiting
for one client drop the oldest event (counted in ``lost_events``), so a dead client's queue
stays bounded too. :meth:`Hub.publish` never waits. All methods
run on the event loop's thread; other threads hand messages in with
``loop.call_soon_threadsafe(hub.publish, message)``.
"""

from __future__ import annotations

import asyncio
from collections import deque
from typing import Any

MAX_EVENTS = 256


class Subscription:
    """One subscriber's queue: ``await get()`` the next message; ``dropped`` counts frames
    lost, ``lost_events`` events lost."""

    def __init__(self, maxsize: int) -> None:
        self.maxsize = maxsize
        self._items: deque[tuple[Any, bool]] = deque()
        self._ready = asyncio.Event()
        self.dropped = self.lost_events = 0

    def put(self, message: Any, droppable: bool = True) -> None:
        self._items.append((message, droppable))
        if len(self._items) > self.maxsize:
            oldest = next((i for i, (_, d) in enumerate(self._items) if d), None)
            if oldest is not None:
                del self._items[oldest]
                self.dropped += 1
            elif len(self._items) > self.maxsize + MAX_EVENTS:
                self._items.popleft()
                self.lost_events += 1
        self._ready.set()

    async def get(self) -> Any:
        return (await self.get_item())[0]

    async def get_item(self) -> tuple[Any, bool]:
        """The next message and whether it is droppable (a frame)."""
        while not self._items:
            self._ready.clear()
            await self._ready.wait()
        return self._items.popleft()

    def __len__(self) -> int:
        return len(self._items)


class Hub:
    """Publish once, deliver to every subscriber's queue (drop-oldest)."""

    def __init__(self, maxsize: int = 4) -> None:
        self.maxsize = maxsize
        self._subscribers: set[Subscription] = set()

    def subscribe(self) -> Subscription:
        subscription = Subscription(self.maxsize)
        self._subscribers.add(subscription)
        return subscription

    def unsubscribe(self, subscription: Subscription) -> None:
        self._subscribers.discard(subscription)

    def publish(self, message: Any, droppable: bool = True) -> None:
        """``droppable``: a frame, which a full queue may drop; an event otherwise."""
        for subscription in self._subscribers:
            subscription.put(message, droppable)

    @property
    def clients(self) -> int:
        return len(self._subscribers)
