"""Draw the sample maps of ``environments/imports/`` and time their import.

* ``warehouse.pgm`` + ``warehouse.yaml``: a ROS ``map_server`` map, 200 x 150 cells at
  0.05 m, drawn procedurally as a laser-built map looks: unknown space around the
  building, walls 3 cells thick with a door, an office with a diagonal wall, rows of
  shelves, pillars, pallets, a thin diagonal handrail and sensor speckles, a few unseen
  patches behind shelves.
* ``floorplan.svg``: rooms with doors, drawn as an architect's plan: exterior walls as
  one path with a hole, interior walls as rectangles in a translated group, a curved
  wall (arc), a kitchen counter (polygon), a rounded table, pillars.

``--measure`` imports the warehouse and a 1000 x 1000 random-clutter map with
:func:`planlab.core.mapimport.from_ros_map` and prints the median time of ``--repeats``
runs (after one warm-up run that compiles the kernels) and the polygon counts.

    .venv/bin/python benchmarks/make_sample_maps.py            # rewrite the samples
    .venv/bin/python benchmarks/make_sample_maps.py --measure  # and time the imports
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from planlab.core.mapimport import from_ros_map, occupancy_polygons, read_ros_map

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "environments" / "imports"

#: map_server's gray levels: occupied, free and unknown as saved by map_saver.
OCCUPIED, FREE, UNKNOWN = 0, 254, 205
RESOLUTION = 0.05
#: The seed of every random choice, so that the samples are the same on every machine.
SEED = 10


def _disc(image: np.ndarray, row: float, col: float, radius: float, value: int) -> None:
    rows, cols = np.ogrid[:image.shape[0], :image.shape[1]]
    image[(rows - row) ** 2 + (cols - col) ** 2 <= radius ** 2] = value


def warehouse(rng: np.random.Generator) -> np.ndarray:
    """The warehouse image: rows top to bottom, as map_server reads a PGM."""
    height, width = 150, 200
    image = np.full((height, width), UNKNOWN, dtype=np.uint8)
    top, left, bottom, right = 4, 5, height - 5, width - 4  # the building's outer wall faces
    image[top:bottom, left:right] = OCCUPIED
    image[top + 3:bottom - 3, left + 3:right - 3] = FREE
    image[bottom - 3:bottom, 90:106] = FREE  # the loading door
    # the office in the top-left corner: a wall with a door and a diagonal wall cutting its corner
    image[top:top + 45, 60:63] = OCCUPIED
    image[top + 42:top + 45, left:63] = OCCUPIED
    image[top + 42:top + 45, 25:37] = FREE  # its door
    for k in range(16):  # it closes off a triangle of the corner, a hole of the wall's component
        image[top + 3 + k, left + 18 - k:left + 21 - k] = OCCUPIED
    # shelves: three rows of racks, each rack 40 x 8 cells
    for row in (62, 84, 106):
        for col in (40, 88, 136):
            image[row:row + 8, col:col + 40] = OCCUPIED
    image[63:69, 42:50] = UNKNOWN  # behind a pallet on the shelf: never seen
    image[107:113, 150:160] = UNKNOWN
    # pillars
    for row, col in ((56, 80), (56, 130), (128, 80), (128, 130)):
        image[row:row + 4, col:col + 4] = OCCUPIED
    # pallets and bins: irregular blobs in the free space
    for row, col, radius in ((20, 90, 4.5), (30, 150, 6), (25, 175, 3.5), (132, 30, 5), (135, 175, 4)):
        _disc(image, row, col, radius, OCCUPIED)
        _disc(image, row + rng.uniform(-2, 2), col + rng.uniform(-2, 2), radius * 0.7, OCCUPIED)
    # a handrail at 45°, one cell thick: its cells meet only at their corners, as a laser draws a thin rail
    for k in range(18):
        image[138 - k, 105 + k] = OCCUPIED
    # sensor speckles in free space
    free = np.argwhere(image == FREE)
    for row, col in free[rng.choice(len(free), 12, replace=False)]:
        image[row, col] = OCCUPIED
    return image


def clutter(size: int, rng: np.random.Generator, blobs: int = 400) -> np.ndarray:
    """A size x size map of random round and rectangular clutter inside a wall."""
    image = np.full((size, size), FREE, dtype=np.uint8)
    image[:3], image[-3:], image[:, :3], image[:, -3:] = OCCUPIED, OCCUPIED, OCCUPIED, OCCUPIED
    for _ in range(blobs):
        row, col = rng.uniform(0, size, 2)
        if rng.random() < 0.5:
            _disc(image, row, col, rng.uniform(2, 15), OCCUPIED)
        else:
            h, w = rng.integers(2, 30, 2)
            image[int(row):int(row) + h, int(col):int(col) + w] = OCCUPIED
    return image


def pgm(image: np.ndarray) -> bytes:
    height, width = image.shape
    return b"P5\n# CREATOR: planlab benchmarks/make_sample_maps.py\n%d %d\n255\n" % (width, height) + image.tobytes()


def map_yaml(image_name: str, origin: tuple[float, float]) -> str:
    return (f"image: {image_name}\nresolution: {RESOLUTION:.6f}\norigin: [{origin[0]:.6f}, {origin[1]:.6f}, 0.000000]\n"
            "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")


FLOORPLAN = """<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="12m" height="8m" viewBox="0 0 1200 800">
  <title>floorplan</title>
  <desc>A flat in centimetres: living room, kitchen, two bedrooms, bath and hall, doors 90 cm wide.</desc>
  <rect x="0" y="0" width="1200" height="800" fill="none" stroke="#ccc"/>
  <path id="exterior" fill-rule="evenodd" fill="#333"
        d="M 20 20 H 1180 V 780 H 20 Z M 40 40 V 760 H 1160 V 40 Z"/>
  <g id="interior-walls" transform="translate(40 40)" fill="#555">
    <rect id="wall-hall-west" x="380" y="0" width="12" height="260"/>
    <rect id="wall-hall-west-2" x="380" y="350" width="12" height="370"/>
    <rect id="wall-kitchen" x="0" y="420" width="290" height="12"/>
    <rect id="wall-bedrooms" x="392" y="330" width="300" height="12"/>
    <rect id="wall-bedrooms-2" x="782" y="330" width="338" height="12"/>
    <rect id="wall-bedroom-split" x="740" y="0" width="12" height="240"/>
    <rect id="wall-bath" x="900" y="342" width="12" height="200"/>
    <rect id="wall-bath-2" x="900" y="632" width="12" height="88"/>
  </g>
  <path id="curved-wall" fill="#555" d="M 600 760 v -120 a 140 140 0 0 1 140 -140 h 10 v 12 h -10 a 128 128 0 0 0 -128 128 v 120 z"/>
  <polygon id="counter" points="60,600 250,600 250,640 100,640 100,740 60,740" fill="#999"/>
  <rect id="table" x="150" y="180" width="160" height="90" rx="20" fill="#999"/>
  <circle id="pillar" cx="560" cy="200" r="18" fill="#333"/>
  <ellipse id="bath-tub" cx="1060" cy="560" rx="60" ry="32" fill="#999"/>
  <g transform="matrix(1 0 0 1 950 80) scale(2)">
    <polyline id="wardrobe" points="0,0 80,0 80,25 0,25" fill="#999"/>
  </g>
</svg>
"""


def write_samples() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(SEED)
    (OUT / "warehouse.pgm").write_bytes(pgm(warehouse(rng)))
    (OUT / "warehouse.yaml").write_text(map_yaml("warehouse.pgm", (-1.0, -2.0)))
    (OUT / "floorplan.svg").write_text(FLOORPLAN)
    print(f"wrote {OUT / 'warehouse.pgm'}, {OUT / 'warehouse.yaml'} and {OUT / 'floorplan.svg'}")


def measure(repeats: int) -> None:
    rng = np.random.default_rng(SEED)
    maps = {
        "warehouse (200 x 150)": ((OUT / "warehouse.yaml").read_text(), (OUT / "warehouse.pgm").read_bytes()),
        "clutter (1000 x 1000)": (map_yaml("clutter.pgm", (0.0, 0.0)), pgm(clutter(1000, rng))),
    }
    for label, (yaml_text, image) in maps.items():
        from_ros_map(yaml_text, image, max_vertices=10**7)  # compiles the kernels (cached on disk after)
        times = []
        for _ in range(repeats):
            began = time.perf_counter()
            env = from_ros_map(yaml_text, image, max_vertices=10**7)
            times.append(time.perf_counter() - began)
        ros = read_ros_map(yaml_text, image)
        _, stats = occupancy_polygons(ros.occupied | ros.unknown)
        print(f"{label}: from_ros_map median {statistics.median(times) * 1000:.0f} ms "
              f"(min {min(times) * 1000:.0f}, {repeats} runs); {stats.components} traced polygons "
              f"({stats.holes} holes, {stats.traced_vertices} vertices) -> {len(env['obstacles'])} obstacles "
              f"({stats.vertices} vertices), {stats.merged} merged, {stats.exact_rings} outlines kept exact")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--measure", action="store_true", help="also time from_ros_map on the warehouse and a clutter map")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per map (default 5)")
    args = parser.parse_args(argv)
    write_samples()
    if args.measure:
        measure(args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
