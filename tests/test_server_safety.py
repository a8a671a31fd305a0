"""The server's safety rules on a real loopback server: foreign origins refused, no path
out of the static and case folders, malformed messages rejected without harm."""

import json

import aiohttp
import pytest

# a hang fails the test after 30 s, not at the suite's 600 s
pytestmark = pytest.mark.timeout(30)


async def test_websocket_from_another_origin_is_refused(server):
    url, hub = server
    async with aiohttp.ClientSession() as s:
        ws_url = url.replace("http", "ws") + "/ws"
        try:
            await s.ws_connect(ws_url, headers={"Origin": "http://evil.example"})
        except aiohttp.WSServerHandshakeError as e:
            assert e.status == 403
        else:
            raise AssertionError("a foreign origin was accepted")
        # the page's own origin is accepted
        host = url.removeprefix("http://")
        async with s.ws_connect(ws_url, headers={"Origin": f"http://{host}"}) as ws:
            hello = json.loads((await ws.receive()).data)
            assert hello["type"] == "hello"
        assert not hub.clients or all(c.ws.closed for c in hub.clients)


async def test_request_paths_cannot_escape(server, tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("top secret")

    url, _ = server
    async with aiohttp.ClientSession() as s:
        for path in [
            "/../secret.txt",
            "/%2e%2e/secret.txt",
            "/..%2fsecret.txt",
            "/static/../../secret.txt",
            "/api/cases/x/files/../../secret.txt",
            "/%00",
        ]:
            async with s.get(url + path, allow_redirects=False) as r:
                body = await r.text()
                assert r.status in (400, 403, 404), (path, r.status)
                assert "top secret" not in body, path
        async with s.get(url + "/") as r:
            assert r.status == 200 and "HUSP" in await r.text()


async def test_malformed_messages_are_rejected_and_the_server_lives_on(server):
    bad = [
        "not json",
        "[1, 2, 3]",
        '{"no": "type"}',
        '{"type": "__class__"}',
        '{"type": "no_such_message"}',
        '{"type": "pad", "x_mm": "left"}',
        '{"type": "pad", "x_mm": NaN, "y_mm": 0}',
        '{"type": "pad", "x_mm": 1e308, "y_mm": 0}',
        '{"type": "orient", "roll_deg": true, "pitch_deg": 0, "yaw_deg": 0}',
        '{"type": "select_case", "id": "../../etc"}',
        '{"type": "set_source", "spec": "replay:/etc/passwd"}',
        '{"type": "set_source", "spec": "/dev/null"}',
        '{"type": "options", "encoding": "bmp"}',
        '{"type": "drawn", "seq": -5}',
        "[" * 30000 + "]" * 30000,
        "x" * 70000,
    ]

    url, hub = server
    async with aiohttp.ClientSession() as s:
        ws_url = url.replace("http", "ws") + "/ws"
        async with s.ws_connect(ws_url) as ws:
            for text in bad[:-1]:
                await ws.send_str(text)
            await ws.send_bytes(b"\x00\xff")
            errors = 0
            while errors < len(bad):
                msg = json.loads((await ws.receive(timeout=5)).data)
                errors += msg["type"] == "error"
            assert hub.source.kind == "none"  # the bad set_source changed nothing
            # still serving: a valid message works
            await ws.send_str(json.dumps({"type": "ping", "t_page_ms": 1.0}))
            while True:
                msg = json.loads((await ws.receive(timeout=5)).data)
                if msg["type"] == "pong":
                    break
        assert hub.rejected == len(bad)
        # an oversized message closes that connection only; the server goes on
        async with s.ws_connect(ws_url) as ws:
            await ws.send_str(bad[-1])
            while (await ws.receive(timeout=5)).type != aiohttp.WSMsgType.CLOSE:
                pass
        async with s.get(url + "/api/status") as r:
            assert r.status == 200


async def test_a_foreign_host_name_is_refused(server):
    """DNS rebinding: a page of another site whose name resolves to 127.0.0.1."""

    url, _ = server
    async with aiohttp.ClientSession() as s:
        async with s.get(url + "/api/status", headers={"Host": "evil.example:80"}) as r:
            assert r.status == 403
        port = url.rsplit(":", 1)[1]
        ws_url = url.replace("http", "ws") + "/ws"
        try:
            await s.ws_connect(
                ws_url,
                headers={
                    "Host": f"evil.example:{port}",
                    "Origin": f"http://evil.example:{port}",
                },
            )
        except aiohttp.WSServerHandshakeError as e:
            assert e.status == 403
        else:
            raise AssertionError("a rebound host name was accepted")
        async with s.get(url + "/api/status", headers={"Host": f"localhost:{port}"}) as r:
            assert r.status == 200
