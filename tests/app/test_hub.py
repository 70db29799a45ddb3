"""Hub backpressure: drop-oldest per subscriber; a slow one never holds up the others."""

import asyncio

from app.hub import MAX_EVENTS, Hub


def test_a_full_queue_drops_its_oldest_message():
    async def scenario():
        hub = Hub(maxsize=3)
        slow = hub.subscribe()
        for i in range(10):
            hub.publish(i)
        assert slow.dropped == 7
        return [await slow.get() for _ in range(len(slow))]

    assert asyncio.run(scenario()) == [7, 8, 9]


def test_events_outlive_frames_and_a_dead_clients_events_stay_bounded():
    """Frames go first; with none left to drop, events beyond ``MAX_EVENTS`` over the
    queue's size drop the oldest, counted."""

    async def scenario():
        hub = Hub(maxsize=2)
        dead = hub.subscribe()
        hub.publish("frame")
        for i in range(MAX_EVENTS + 10):
            hub.publish(i, droppable=False)
        return [await dead.get() for _ in range(len(dead))], dead.dropped, dead.lost_events

    kept, dropped, lost = asyncio.run(scenario())
    assert dropped == 1 and lost == 8
    assert kept == list(range(8, MAX_EVENTS + 10))  # the newest, in order


def test_a_slow_subscriber_does_not_hold_up_a_fast_one():
    async def scenario():
        hub = Hub(maxsize=2)
        fast, slow = hub.subscribe(), hub.subscribe()  # slow never reads
        received = []

        async def reader():
            while len(received) < 100:
                received.append(await fast.get())

        task = asyncio.create_task(reader())
        for i in range(100):
            hub.publish(i)
            await asyncio.sleep(0)  # the fast reader keeps up
        await asyncio.wait_for(task, 2)
        return received, len(slow), slow.dropped

    received, backlog, dropped = asyncio.run(scenario())
    assert received == list(range(100))
    assert backlog == 2 and dropped == 98


def test_unsubscribed_clients_get_nothing_and_waiters_wake_on_publish():
    async def scenario():
        hub = Hub(maxsize=4)
        gone, waiting = hub.subscribe(), hub.subscribe()
        hub.unsubscribe(gone)
        getter = asyncio.create_task(waiting.get())
        await asyncio.sleep(0)
        hub.publish("hello")
        return await asyncio.wait_for(getter, 1), len(gone), hub.clients

    assert asyncio.run(scenario()) == ("hello", 0, 1)
