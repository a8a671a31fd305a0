"""The studio's HTTP side (husp/server/author.py) on the real server on loopback: off under
`husp serve`, the Origin check on its POSTs, bad uploads and bad edits answered with the
reason and nothing lost, the live probe pose as a target, save and export."""

import io
import zipfile

import aiohttp
import pytest

from husp.cases import load_case
from tests.conftest import require_shared
from tests.server_helpers import running_server

pytestmark = pytest.mark.timeout(60)


async def test_the_studio_is_off_under_husp_serve(tmp_path, tiny_library):
    async with running_server(tmp_path, tiny_library) as (base, _hub):
        async with aiohttp.ClientSession() as s:
            async with s.get(f"{base}/api/author") as r:
                assert r.status == 404
                assert "husp author" in await r.text()
            async with s.post(f"{base}/api/author/save") as r:
                assert r.status == 404


async def test_a_foreign_page_cannot_edit(tmp_path, tiny_library):
    async with running_server(tmp_path, tiny_library, authoring=True) as (base, _hub):
        async with aiohttp.ClientSession() as s:
            for path in ("open", "op", "save", "upload?name=x.mha"):
                r = await s.post(
                    f"{base}/api/author/{path}", json={}, headers={"Origin": "http://evil.test"}
                )
                assert r.status == 403, path


async def test_a_file_that_is_not_a_recording_is_refused_with_its_name(tmp_path, tiny_library):
    async with running_server(tmp_path, tiny_library, authoring=True) as (base, _hub):
        async with aiohttp.ClientSession() as s:
            r = await s.post(f"{base}/api/author/upload?name=scan.mha", data=b"not a sequence")
            up = await r.json()
            assert r.status == 200 and up["kind"] == "recording"
            r = await s.post(f"{base}/api/author/import", json={"upload": up["upload"]})
            assert r.status == 422
            assert "scan.mha" in (await r.json())["error"]
            r = await s.post(f"{base}/api/author/upload?name=../x.mha", data=b"x")
            assert r.status == 400
            r = await s.post(f"{base}/api/author/import", json={"upload": "nope"})
            assert r.status == 404
            assert (await (await s.get(f"{base}/api/author")).json())["session"] is None


async def test_edit_a_library_case_with_the_probe_then_save_and_export(tmp_path, tiny_library):
    async with running_server(tmp_path, tiny_library, authoring=True) as (base, hub):
        async with aiohttp.ClientSession() as s:
            r = await s.post(f"{base}/api/author/op", json={"op": "set"})
            assert r.status == 409  # nothing open yet
            st = await (await s.post(f"{base}/api/author/open", json={"id": "tiny"})).json()
            assert st["session"]["frames"]["count"] == 5 and st["session"]["problems"] == []
            # a bad edit: 400 with the reason, the case as it was
            r = await s.post(f"{base}/api/author/op", json={"op": "remove_target", "index": 3})
            assert r.status == 400 and "no index number 3" in (await r.json())["error"]
            r = await s.post(f"{base}/api/author/op", data=b"{not json")
            assert r.status == 400
            # the live pose becomes a target
            hub.slot.update("manual", x_mm=4.0, y_mm=-2.5, yaw_deg=30.0)
            op = {"op": "add_target", "from": "probe", "title": "Here"}
            st = await (await s.post(f"{base}/api/author/op", json=op)).json()
            t = st["session"]["doc"]["targets"][-1]
            assert t["title"] == "Here"
            assert (t["pose"]["x_mm"], t["pose"]["y_mm"], t["pose"]["yaw_deg"]) == (4, -2.5, 30)
            assert st["session"]["can_undo"] and st["session"]["dirty"]
            st = await (await s.post(f"{base}/api/author/save")).json()
            assert st["session"]["version"] == 1 and not st["session"]["dirty"]
            saved = load_case(tiny_library / "tiny")
            assert [x.title for x in saved.targets][-1] == "Here"
            assert (tiny_library / ".versions" / "tiny" / "v0").is_dir()  # the original kept
            r = await s.get(f"{base}/api/author/export")
            assert r.status == 200 and "tiny.zip" in r.headers["Content-Disposition"]
            out = tmp_path / "shared.zip"
            out.write_bytes(await r.read())
            assert zipfile.is_zipfile(io.BytesIO(out.read_bytes()))
            assert load_case(out).targets[-1].title == "Here"
            # the tiny case has a volume: resliced where the probe is, a new image elsewhere
            r = await s.get(f"{base}/api/author/reslice")
            w, h = int(r.headers["X-Width"]), int(r.headers["X-Height"])
            here = await r.read()
            assert (w, h) == (21, 17) and len(here) == w * h
            hub.slot.update("manual", x_mm=-3.0, y_mm=1.0, yaw_deg=0.0)
            there = await (await s.get(f"{base}/api/author/reslice")).read()
            assert there != here
            r = await s.get(f"{base}/api/author/frames/2")
            assert len(await r.read()) == 20 * 30
            assert (await s.get(f"{base}/api/author/frames/99")).status == 404


async def test_a_shared_case_file_is_imported_into_the_library_and_opened(tmp_path, tiny_library):
    from husp.cases.share import export_case

    shared = export_case(tiny_library / "tiny", tmp_path / "tiny.zip")
    other = tmp_path / "other-library"
    other.mkdir()
    async with running_server(tmp_path, other, authoring=True) as (base, _hub):
        async with aiohttp.ClientSession() as s:
            r = await s.post(f"{base}/api/author/upload?name=tiny.zip", data=shared.read_bytes())
            up = await r.json()
            assert up["kind"] == "case" and up["frames"] == []
            st = await (await s.post(f"{base}/api/author/import", json=up)).json()
            assert st["session"]["doc"]["id"] == "tiny" and st["session"]["saved"]
            assert load_case(other / "tiny").title == "Tiny test case"
            # the same file again: the library keeps its case, the page gets the reason
            up = await (
                await s.post(f"{base}/api/author/upload?name=tiny.zip", data=shared.read_bytes())
            ).json()
            r = await s.post(f"{base}/api/author/import", json=up)
            assert r.status == 422 and "in the library already" in (await r.json())["error"]


async def test_an_imported_recording_names_its_files_not_the_uploads_folder(tmp_path, tiny_library):
    """The case's provenance names the recording and the calibration the author gave, not
    the studio's temporary uploads (gone when it stops)."""
    plus = require_shared("data", "plus")
    files = {
        "rec": plus / "TestImages" / "BoneUltrasound_L14.igs.mha",
        "cfg": plus / "ConfigFiles" / "BoneUltrasound_L14_config.xml",
    }
    async with running_server(tmp_path, tiny_library, authoring=True) as (base, _hub):
        async with aiohttp.ClientSession() as s:
            up = {}
            for k, p in files.items():
                r = await s.post(f"{base}/api/author/upload?name={p.name}", data=p.read_bytes())
                up[k] = (await r.json())["upload"]
            r = await s.post(
                f"{base}/api/author/import", json={"upload": up["rec"], "config": up["cfg"]}
            )
            assert r.status == 200, await r.text()
            r = await s.post(f"{base}/api/author/save")
            assert r.status == 200, await r.text()
            saved = (await r.json())["session"]["saved"]
    prov = load_case(saved).provenance
    assert prov["source"] == "BoneUltrasound_L14.igs.mha"
    assert prov["config"] == "BoneUltrasound_L14_config.xml"
