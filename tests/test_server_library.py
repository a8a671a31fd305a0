"""The case library through the real server on loopback: archives, unusable cases listed
with the loader's message while the others serve, a library folder watched for added,
changed and removed cases, symlinks not followed, and cases loaded off the event loop."""

import asyncio
import json
import shutil
import time
import zlib

import aiohttp
import pytest

from husp.cases import pack_case, save_case
from tests.cases_fixtures import tiny_case
from tests.server_helpers import running_server

# a hang fails the test after 60 s, not at the suite's 600 s
pytestmark = pytest.mark.timeout(60)


def bad_library(tmp_path):
    root = tmp_path / "cases"
    save_case(tiny_case(), root / "tiny")
    zipped = tiny_case()
    zipped.id, zipped.title = "zipped", "A zipped case"
    save_case(zipped, tmp_path / "zipped")
    pack_case(tmp_path / "zipped", root / "zipped.zip")
    for name, edit in [
        ("bad-targets", lambda m: m.update(targets=5)),
        ("bad-deep", None),
    ]:
        d = save_case(tiny_case(), root / name)
        if edit is None:
            (d / "case.json").write_text("[" * 100000)
        else:
            m = json.loads((d / "case.json").read_text())
            edit(m)
            (d / "case.json").write_text(json.dumps(m))
    (root / "broken.zip").write_bytes(b"PK\x03\x04 not really")
    return root


async def receive_type(ws, kind: str, timeout: float = 10.0) -> dict:
    end = time.monotonic() + timeout
    while True:
        msg = await ws.receive(timeout=max(0.1, end - time.monotonic()))
        if msg.type == aiohttp.WSMsgType.TEXT:
            m = json.loads(msg.data)
            if m["type"] == kind:
                return m
        elif msg.type != aiohttp.WSMsgType.BINARY:
            raise AssertionError(f"socket ended: {msg}")


async def test_bad_cases_are_listed_with_the_loaders_message_and_the_others_serve(tmp_path):
    async with running_server(tmp_path, cases=bad_library(tmp_path)) as (url, _):
        async with aiohttp.ClientSession() as s:
            async with s.get(url + "/api/cases") as r:
                cases = {c["id"]: c for c in (await r.json())["cases"]}
            assert set(cases) == {"tiny", "zipped", "bad-targets", "bad-deep", "broken.zip"}
            assert "error" not in cases["tiny"] and "error" not in cases["zipped"]
            assert cases["zipped"]["title"] == "A zipped case"
            assert cases["bad-targets"]["error"] == "case.json: targets: must be a list"
            assert cases["bad-targets"]["title"] == "bad-targets"
            assert "nested too deeply" in cases["bad-deep"]["error"]
            assert cases["broken.zip"]["error"].startswith("broken.zip: ")
            async with s.get(url + "/api/cases/zipped") as r:
                assert r.status == 200 and (await r.json())["title"] == "A zipped case"
            async with s.get(url + "/api/cases/bad-targets") as r:
                assert r.status == 404
            async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
                hello = await receive_type(ws, "hello")
                assert [c["id"] for c in hello["cases"]] == sorted(cases)
                await ws.send_str(json.dumps({"type": "select_case", "id": "bad-deep"}))
                assert "no case" in (await receive_type(ws, "error"))["message"]


async def test_a_case_that_fails_its_full_load_is_reported(tmp_path, tiny_library):
    root = tiny_library
    d = root / "tiny"
    (d / "volume.nrrd").write_bytes((d / "volume.nrrd").read_bytes()[:300])  # manifest fine

    async with running_server(tmp_path, cases=root) as (url, hub):
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
                await receive_type(ws, "hello")
                async with s.get(url + "/api/cases/tiny") as r:
                    assert r.status == 422
                    assert "volume.nrrd: cannot read NRRD" in await r.text()
                listed = await receive_type(ws, "cases")  # within a poll
                assert "volume.nrrd" in listed["cases"][0]["error"]
                assert hub.library.ids() == []


async def test_symlinked_teaching_text_is_not_served(tmp_path, tiny_library):
    secret = tmp_path / "passwd"
    secret.write_text("root:x:0:0:top secret")
    root = tiny_library
    d = root / "tiny"
    (d / "teaching" / "anatomy.md").unlink()
    (d / "teaching" / "anatomy.md").symlink_to(secret)

    async with running_server(tmp_path, cases=root) as (url, _):
        async with aiohttp.ClientSession() as s:
            async with s.get(url + "/api/cases") as r:
                (entry,) = (await r.json())["cases"]
            assert "is a symbolic link" in entry["error"]
            for path in ("/api/cases/tiny", "/api/cases/tiny/files/teaching/anatomy.md"):
                async with s.get(url + path) as r:
                    assert r.status in (403, 404, 422)
                    assert "top secret" not in await r.text()


async def test_the_library_folder_is_watched(tmp_path):
    root = tmp_path / "cases"
    root.mkdir()

    async with running_server(tmp_path, cases=root) as (url, _):
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
                assert (await receive_type(ws, "hello"))["cases"] == []
                # added: a folder and an archive
                await asyncio.to_thread(save_case, tiny_case(), root / "tiny")
                listed = await receive_type(ws, "cases")
                assert [c["id"] for c in listed["cases"]] == ["tiny"]
                other = tiny_case()
                other.id = "other"
                await asyncio.to_thread(save_case, other, tmp_path / "other")
                await asyncio.to_thread(pack_case, tmp_path / "other", root / "other.zip")
                listed = await receive_type(ws, "cases")
                assert [c["id"] for c in listed["cases"]] == ["other", "tiny"]
                # the page shows tiny; tiny changes: listed anew, and it keeps serving
                await ws.send_str(json.dumps({"type": "select_case", "id": "tiny"}))
                assert (await receive_type(ws, "case"))["id"] == "tiny"
                m = json.loads((root / "tiny" / "case.json").read_text())
                m["title"] = "Tiny, revised"
                (root / "tiny" / "case.json").write_text(json.dumps(m))
                listed = await receive_type(ws, "cases")
                assert listed["cases"][1]["title"] == "Tiny, revised"
                async with s.get(url + "/api/cases/tiny") as r:
                    assert (await r.json())["title"] == "Tiny, revised"
                # removed: the page is deselected and the list no longer has it
                await asyncio.to_thread(shutil.rmtree, root / "tiny")
                assert (await receive_type(ws, "case"))["id"] is None
                listed = await receive_type(ws, "cases")
                assert [c["id"] for c in listed["cases"]] == ["other"]


def big_volume_case(tmp_path):
    """A case whose volume (96 MB of voxels) takes a good fraction of a second to load."""
    root = tmp_path / "cases"
    d = save_case(tiny_case(), root / "tiny")
    n = (400, 400, 600)
    comp = zlib.compressobj(1, zlib.DEFLATED, 31)
    row = bytes(range(256)) * (n[0] * n[1] // 256)
    data = b"".join(comp.compress(row) for _ in range(n[2])) + comp.flush()
    header = (
        "NRRD0004\ntype: uint8\ndimension: 3\nspace: left-posterior-superior\n"
        f"sizes: {n[0]} {n[1]} {n[2]}\nspace directions: (0.05,0,0) (0,0.05,0) (0,0,0.05)\n"
        "encoding: gzip\nspace origin: (-10,-10,0)\n\n"
    )
    (d / "volume.nrrd").write_bytes(header.encode() + data)
    return root


async def test_the_event_loop_keeps_answering_while_a_case_loads(tmp_path):
    """Loading on the event loop stalls every page for the whole load; off it, pings keep
    coming back. Generous bound: a gap of half the load time (the load takes ~1 s)."""
    root = big_volume_case(tmp_path)

    async with running_server(tmp_path, cases=root) as (url, _):
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(url.replace("http", "ws") + "/ws") as ws:
                await receive_type(ws, "hello")
                pongs: list[float] = []
                done = asyncio.Event()

                async def pinger():
                    while not done.is_set():
                        await ws.send_str(json.dumps({"type": "ping", "t_page_ms": 0}))
                        await receive_type(ws, "pong")
                        pongs.append(time.monotonic())
                        await asyncio.sleep(0.01)

                task = asyncio.create_task(pinger())
                await asyncio.sleep(0.2)
                t0 = time.monotonic()
                async with s.get(url + "/api/cases/tiny") as r:
                    assert r.status == 200
                t1 = time.monotonic()
                done.set()
                await task
    during = [t for t in pongs if t0 <= t <= t1]
    gaps = [b - a for a, b in zip([t0, *during], [*during, t1], strict=True)]
    assert t1 - t0 > 0.3, f"the load took {t1 - t0:.2f} s: too short to tell"
    assert max(gaps) < 0.5 * (t1 - t0), (max(gaps), t1 - t0, len(during))
