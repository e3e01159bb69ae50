"""End to end in headless Chromium: upload a mesh file in the Trial tab, the object joins the object list, and
a trial runs on it (`workbench serve --allow-upload` in a subprocess on a free 127.0.0.1 port)."""

from __future__ import annotations

import io
import re
import time
from pathlib import Path

import pytest
import trimesh

from workbench.web.measure import CHROMIUM, ServerProcess, choose, launch_chromium, text_input, wait_for_scene
from workbench.web.soak import settle

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"{CHROMIUM} is missing (apt-get install chromium)"),
]

#: A safety net only: every wait is for a state that stays once it has come.
TIMEOUT_MS = 300_000


def _box_stl(extents_mm=(40.0, 40.0, 40.0)) -> bytes:
    buf = io.BytesIO()
    trimesh.creation.box(extents=extents_mm).export(buf, file_type="stl")
    return buf.getvalue()


def _fill(page, label: str, text: str) -> None:
    """Type into a text field and let the page send it: viser's page sends field values through a 50 ms throttle
    (`settle`), but an upload at once, so an upload right after typing could reach the server first."""
    text_input(page, label).fill(text)
    settle(page)


def _upload(page, name: str, content: bytes) -> None:
    page.locator('input[type="file"]').first.set_input_files(
        files=[{"name": name, "mimeType": "model/stl", "buffer": content}])


def test_upload_a_mesh_then_run_a_trial_on_it(tmp_path):
    from playwright.sync_api import sync_playwright

    runs = tmp_path / "runs"
    with ServerProcess(args=["--runs-dir", str(runs), "--allow-upload", "--max-upload-mb", "1"]) as srv, \
            sync_playwright() as pw, launch_chromium(pw) as context:
        context.set_default_timeout(TIMEOUT_MS)
        page = context.new_page()
        wait_for_scene(page, srv.url, timeout_ms=TIMEOUT_MS)
        page.get_by_text("add an object from a mesh file").first.click()  # open the folder
        page.get_by_text("Mesh files up to 1 MB").first.wait_for()

        # refused: a key of the built-in set; the message of `workbench objects add` is shown
        _fill(page, "new object key", "tennis_ball")
        _upload(page, "cube.stl", _box_stl())
        page.get_by_text(re.compile("clashes with the built-in object 'tennis_ball'")).first.wait_for()

        # refused: over the size limit
        _fill(page, "new object key", "big_cube")
        _upload(page, "big.stl", b"\0" * 1_100_000)
        page.get_by_text(re.compile(r"accepts mesh files up to 1 MB")).first.wait_for()

        _fill(page, "new object key", "my_cube")
        _fill(page, "mass (g)", "60")
        uploaded = time.perf_counter()
        _upload(page, "cube.stl", _box_stl())
        page.get_by_text(re.compile(r"my_cube \(my cube\): 40.0 x 40.0 x 40.0 mm")).first.wait_for()
        assert srv.log(r"object 'my_cube' added from an upload \(cube.stl, \d+ bytes\)")
        assert (runs / "uploaded_objects" / "catalog.json").is_file()
        assert (runs / "uploaded_objects" / "uploads" / "my_cube.stl").is_file()

        # a second tab lists it too; the first runs a trial on it
        other = context.new_page()
        wait_for_scene(other, srv.url, timeout_ms=TIMEOUT_MS)
        other.get_by_label("object", exact=True).click()
        other.get_by_role("option", name="my_cube", exact=True).wait_for()
        other.close()

        choose(page, "condition", "benchmark")
        settle(page)
        choose(page, "speed", "as fast as simulated")
        settle(page)
        _fill(page, "seed", "4")
        page.get_by_role("button", name="Run trial").click()
        result = page.get_by_text(re.compile(r"Trial #\d+ my_cube, benchmark, seed 4 (completed|failed \(\w+\))"))
        result.first.wait_for()
        assert "error" not in result.first.inner_text()  # the worker found the new object
        print(f"\nupload to the end of its first trial: {time.perf_counter() - uploaded:.1f} s "
              f"(server: {srv.log(r'added from an upload')[0].strip()})")
        assert srv.log(r"trial #\d+ my_cube, benchmark, seed 4")
        page.close()
