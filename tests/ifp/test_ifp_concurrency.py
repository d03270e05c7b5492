"""Many clients at once, with the asyncio client: every action is reported
started and ended exactly once, to the client that started it."""

from __future__ import annotations

import asyncio
import random
import time

from aria.ifp import AsyncClient, IFPError, Limits

CLIENTS = 200
ACTIONS_EACH = 3
# (actor, group, action) spread over both actors and several groups, so
# actions end by running out and by being switched out by another client's.
TARGETS = [(actor, group, action) for actor in ("Giggio", "Valquiria")
           for group, action in (("Labial", "AI"), ("Labial", "E"), ("Olhos", "olhar_cima"),
                                 ("Cabeca", "inclinar"), ("All", "O"))]


async def _one_client(port: int, index: int) -> tuple[list[int], list[int], list[int]]:
    rng = random.Random(index)
    async with await AsyncClient.connect("127.0.0.1", port, timeout=20) as client:
        started, ids = [], []
        for _ in range(ACTIONS_EACH):
            actor, group, action = rng.choice(TARGETS)
            r = await client.call(f"ACTOR {actor} ExecuteAction {group} {action} TimeIn 0 "
                                  f"TimeDur {rng.uniform(0.02, 0.3):.3f} TimeOut 0.02")
            action_id = int(r.body[0].rsplit(" ", 1)[1])
            assert r.body == (f"Action {group} {action} ActionId: {action_id}", f"Action {action_id} started.")
            started.append(action_id)
            ids.append(action_id)
            await asyncio.sleep(rng.uniform(0, 0.05))
        assert await client.wait_ended(ids, timeout=20), (index, ids, client.ended)
        # Anything late or doubled would show up here.
        assert (await client.actors()) == ["Giggio", "Valquiria"]
        await asyncio.sleep(0.1)
        assert (await client.request("GET Actors")).code == 200
        ended = [n.ended for n in client.notices]
        return started, ended, [n.ended for n in client.notices if n.ended is None]


def test_200_clients_each_get_their_own_started_and_ended_exactly_once(stepper, make_server):
    server = make_server(limits=Limits(max_clients=256))

    async def main():
        return await asyncio.gather(*(_one_client(server.port, i) for i in range(CLIENTS)))

    results = asyncio.run(main())
    every_id = []
    for started, ended, other in results:
        assert sorted(ended) == sorted(started)          # own ids only, each once
        assert other == []
        every_id += started
    assert len(every_id) == len(set(every_id)) == CLIENTS * ACTIONS_EACH
    deadline = time.monotonic() + 5
    while server.server.client_count and time.monotonic() < deadline:
        time.sleep(0.01)
    assert server.server.client_count == 0 and not server.server._owners   # nothing left behind


def test_async_client_named_methods(stepper, make_server):
    server = make_server()

    async def main():
        async with await AsyncClient.connect("127.0.0.1", server.port) as c:
            await c.auth("anyone", "anything")                 # auth is off on loopback: 200
            assert "Emocoes" in await c.actions("Giggio")
            assert "feliz" in await c.expressions("Giggio")
            assert await c.animations("Valquiria") == ["Canta"]
            first = await c.execute("Giggio", "Labial", "AI", intensity=0.5, time_in=0, time_dur=60, time_out=0)
            random_id, name = await c.execute_random("Giggio", "Olhos")
            assert name in (await c.actions("Giggio"))["Olhos"]
            await c.set_transparency("Giggio", "Labial", 0.25)
            await c.set_mode("Giggio", "Labial", "add")
            await c.set_order("Giggio", ["Labial", "NaoIntencionais", "Emocoes", "Olhos", "Cabeca"])
            await c.execute_animation("Giggio", "Danca", time_scale=0.5)
            await asyncio.sleep(0.05)
            groups = {g.name: g for g in await c.groups("Giggio")}
            assert (groups["Labial"].transparency, groups["Labial"].mode, groups["Labial"].active_id) == (
                0.25, "add", first)
            await c.stop("Giggio", first)
            await c.stop_action("Giggio", "Olhos", name)
            assert await c.wait_ended([first, random_id], timeout=5)
            cabeca = await c.execute("Giggio", "Cabeca", "inclinar", time_in=0, time_dur=60, time_out=0)
            await c.stop_group("Giggio", "Cabeca")
            other = await c.execute("Valquiria", "Cabeca", "inclinar", time_in=0, time_dur=60, time_out=0)
            await c.stop_all("Valquiria")
            assert await c.wait_ended([cabeca, other], timeout=5)
            try:
                await c.execute("giggio", "Labial", "AI")
            except IFPError as exc:
                assert exc.code == 402
            else:
                raise AssertionError("402 expected")
            await c.quit()

    asyncio.run(main())


def test_embedding_the_server_in_an_asyncio_program(show, stepper):
    # IFPServer on the program's own loop (no ServerThread), with serve_forever.
    from aria.ifp import IFPServer

    async def main():
        server = IFPServer(show, port=0)
        task = asyncio.create_task(server.serve_forever())
        while server._server is None:
            await asyncio.sleep(0.01)
        async with await AsyncClient.connect("127.0.0.1", server.port) as c:
            action_id = await c.execute("Valquiria", "Labial", "O", time_in=0, time_dur=0.05, time_out=0)
            assert await c.wait_ended(action_id, timeout=5)
        task.cancel()
        try:
            await task
        except asyncio.CancelledError:
            pass
        assert server.client_count == 0

    asyncio.run(main())
