"""The page's WebSocket carries frames as they are: the server declines the
permessage-deflate every browser offers (deflating each 433 kB frame and inflating it in
the browser's network process cost about 11 ms of its way to the page on loopback:
`husp bench socket_floor`, docs/app.md "Timing"). The real server on loopback, a client
offering the extension as Chromium does."""

import json

import aiohttp

from tests.server_helpers import next_frame, running_server


async def test_the_page_socket_declines_permessage_deflate(tmp_path, tiny_library):
    async with running_server(tmp_path, cases=tiny_library) as (url, hub):
        async with aiohttp.ClientSession() as s:
            # compress=15: the client offers permessage-deflate with a 32 kB window
            async with s.ws_connect(url.replace("http", "ws") + "/ws", compress=15) as ws:
                assert ws.compress == 0, "the server accepted permessage-deflate"
                await ws.send_str(json.dumps({"type": "select_case", "id": "tiny"}))
                await ws.send_str(json.dumps({"type": "pad", "x_mm": 1.0, "y_mm": 0.0}))
                meta, img = await next_frame(ws)
    # the frame came whole, its pixels as rendered (raw: width x height bytes)
    assert meta["encoding"] == "raw" and img.shape == (meta["height"], meta["width"])


async def test_the_handshake_names_no_extension(tmp_path, tiny_library):
    """What the browser reads as WebSocket.extensions: the answer's header, absent."""
    async with running_server(tmp_path, cases=tiny_library) as (url, hub):
        async with aiohttp.ClientSession() as s:
            headers = {
                "Upgrade": "websocket",
                "Connection": "Upgrade",
                "Sec-WebSocket-Version": "13",
                "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
                "Sec-WebSocket-Extensions": "permessage-deflate; client_max_window_bits",
            }
            async with s.get(url + "/ws", headers=headers) as r:
                assert r.status == 101
                assert "Sec-WebSocket-Extensions" not in r.headers, dict(r.headers)
