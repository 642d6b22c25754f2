"""``POST /environments`` takes an SVG drawing and a ROS map_server map (issue 10), and refuses bad ones by name."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest

from planlab.client import ApiError

IMPORTS = Path(__file__).resolve().parents[2] / "environments" / "imports"
SVG = '''<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 50">
  <rect id="block" x="40" y="10" width="20" height="30"/>
</svg>'''


def test_the_shipped_svg_and_ros_map_upload_and_plan(client):
    floor = client.upload_environment(IMPORTS / "floorplan.svg", scale=0.01, units="m",
                                      robot={"kind": "point", "margin": 0.1})
    assert floor["revision"] == 1 and floor["environment"]["units"] == "m"
    assert len(floor["environment"]["obstacles"]) == 16
    warehouse = client.upload_environment(IMPORTS / "warehouse.yaml")
    env = warehouse["environment"]
    assert env["name"] == "warehouse" and env["robot"]["kind"] == "point" and len(env["obstacles"]) > 10
    assert env["start"] and env["goal"]  # chosen in free space
    job = client.submit(planners=["astar"], environment_id=warehouse["id"], grid={"resolution": 0.05})
    assert client.wait(job["id"], timeout=240)["status"] == "succeeded"  # a fresh clone compiles the grid kernels first
    (entry,) = client.result(job["id"])["results"]
    assert entry["found"] and entry["verified"] is True


def test_an_svg_gets_its_obstacle_ids_scale_and_flipped_axis(server):
    with httpx.Client(base_url=server.url, timeout=60) as http:
        answer = http.post("/environments", files={"file": ("d.svg", SVG.encode(), "image/svg+xml")},
                           data={"scale": "0.1", "name": "drawn"})
    assert answer.status_code == 201, answer.text
    env = answer.json()["environment"]
    assert env["name"] == "drawn" and env["bounds"] == [0, 0, 10, 5]
    (block,) = env["obstacles"]
    xs, ys = zip(*block["polygon"])
    assert block["id"] == "block" and (min(xs), max(xs)) == pytest.approx((4, 6))
    assert (min(ys), max(ys)) == pytest.approx((1, 4))  # y flipped: 50 - (10 + 30) = 10 -> 1.0 at scale 0.1


@pytest.mark.parametrize("files, data, field, words", [
    ({"file": ("d.svg", b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 9 9"><path id="w" d="M 0 0 X 1"/></svg>',
               "image/svg+xml")}, {}, 'svg: <path id="w"> (line 1)', "unsupported command 'X'"),
    ({"file": ("m.yaml", b"image: m.pgm\norigin: [0, 0, 0]\n", "application/yaml")}, {}, "image", "second file part"),
    ({"file": ("m.yaml", b"image: m.pgm\norigin: [0, 0, 0]\n", "application/yaml"),
      "image": ("m.pgm", b"P5\n2 2\n255\n\x00\x00\x00\x00", "application/octet-stream")}, {}, "resolution", "missing"),
    ({"file": ("d.svg", SVG.encode(), "image/svg+xml")}, {"scale": "-1"}, "scale", "positive"),
    ({"file": ("d.svg", SVG.encode(), "image/svg+xml")}, {"robot": "{"}, "robot", ""),
    ({"file": ("m.txt", b"x", "text/plain")}, {}, "file", ".svg"),
])
def test_bad_imports_are_refused_naming_the_part(server, files, data, field, words):
    with httpx.Client(base_url=server.url, timeout=60) as http:
        answer = http.post("/environments", files=files, data=data)
    assert answer.status_code == 422, answer.text
    error = answer.json()["error"]
    assert field in (error["field"] or "") + error["message"] and words in error["message"], error


def test_the_client_reports_an_import_error(client, tmp_path):
    bad = tmp_path / "bad.svg"
    bad.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 9 9"><text>hi</text></svg>')
    with pytest.raises(ApiError) as raised:
        client.upload_environment(bad)
    assert raised.value.status == 422 and "text" in raised.value.message
