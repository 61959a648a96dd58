#!/usr/bin/env python3
"""Writes the fuzz targets' seed inputs: python3 fuzz/seeds.py TESTDATA OUT [WORLD]

TESTDATA is the repository's testdata/; WORLD, if given, is a folder with calib.json files and a
corners.csv made by the orthocal binary (tools/fuzz makes it when build/orthocal exists). Seeds
are written afresh into OUT/<target>/; everything is made here, nothing is checked in."""
import json
import os
import struct
import sys
import zlib


def write(out, target, name, data):
    folder = os.path.join(out, target)
    os.makedirs(folder, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data)


def png(width, height, depth, colour_type, channels):
    """A small valid PNG: a horizontal ramp."""
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    step = depth // 8
    rows = b""
    for y in range(height):
        row = b"\0"
        for x in range(width):
            v = (x * 255 // max(width - 1, 1)) << (8 if depth == 16 else 0)
            row += (v.to_bytes(step, "big")) * channels
        rows += row
    ihdr = struct.pack(">IIBBBBB", width, height, depth, colour_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(rows)) +
            chunk(b"IEND", b""))


def main():
    testdata, out = sys.argv[1], sys.argv[2]
    world = sys.argv[3] if len(sys.argv) > 3 else None

    manifest = open(os.path.join(testdata, "demo", "manifest.json")).read()
    write(out, "fuzz_manifest", "demo.json", manifest)
    parsed = json.loads(manifest)
    write(out, "fuzz_manifest", "poses.json", json.dumps({
        "target": parsed["target"], "poses": "multi",
        "captures": [{"image": "a.png", "level": 1, "pose": "p1"}, {"image": "b.png", "pose": "p2"}],
        "flats": [{"image": "f.png", "level": 1}], "dark": "d.png"}))

    specs = [parsed["target"],
             {"type": "chessboard", "cols": 9, "rows": 6, "square": 0.025, "units": "m"},
             {"type": "aprilgrid", "family": "tag16h5", "rows": 4, "cols": 5, "tag_size": 0.02,
              "tag_spacing": 0.25, "border_bits": 1, "first_id": 3, "units": "mm"}]
    for i, spec in enumerate(specs):
        write(out, "fuzz_target_spec", "spec%d.json" % i, json.dumps(spec))
    write(out, "fuzz_target_spec", "kalibr.yaml",
          "target_type: 'aprilgrid'\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n")
    write(out, "fuzz_target_spec", "kalibr_snake.yaml",
          "target_type: aprilgrid # a comment\ntag_cols: 7\ntag_rows: 5\ntagSize: 0.03\ntagSpacing: 0.3\n")

    scenes = os.path.join(testdata, "scenes")
    for name in sorted(os.listdir(scenes)):
        write(out, "fuzz_scene", name, open(os.path.join(scenes, name)).read())
    write(out, "fuzz_scene", "demo.json", open(os.path.join(testdata, "demo", "scene.json")).read())

    write(out, "fuzz_csv", "points.csv", "board_x,board_y,level\n0.1,0.2,1\n-0.05,3e-2,0.5\n")
    write(out, "fuzz_csv", "pixels.csv", "pixel_x, pixel_y, intensity\n\"12.5\", 300, 128\n")
    write(out, "fuzz_csv", "vnl.txt", "# filename x y level\n# comment\na.png 1.5 2.5 1\nb.png - - -\n")

    write(out, "fuzz_corner_files", "vnl", b"\x02" + b"# filename x y level\n" +
          b"".join(b"a.png %d %d 1\n" % (10 + 20 * (i % 8), 10 + 20 * (i // 8)) for i in range(54)))
    write(out, "fuzz_corner_files", "csv", b"\x01" +
          b"view,tag,corner,pixel_x,pixel_y,board_x,board_y,level\n0,0,0,10.5,20.5,0,0,1\n0,0,1,30,20,0.088,0,1\n")

    # An EXIF block (little-endian TIFF: IFD0 -> Exif IFD with ExposureTime 1/25 and ISO 400), bare
    # and in a JPEG's APP1 segment.
    tiff = (b"II*\0" + struct.pack("<I", 8) + struct.pack("<H", 1) + struct.pack("<HHII", 0x8769, 4, 1, 26) +
            struct.pack("<I", 0) + struct.pack("<H", 2) + struct.pack("<HHII", 0x829A, 5, 1, 56) +
            struct.pack("<HHIHH", 0x8827, 3, 1, 400, 0) + struct.pack("<I", 0) + struct.pack("<II", 1, 25))
    write(out, "fuzz_exif", "tiff", tiff)
    app1 = b"Exif\0\0" + tiff
    write(out, "fuzz_exif", "jpeg", b"\xff\xd8\xff\xe1" + struct.pack(">H", len(app1) + 2) + app1 + b"\xff\xd9")
    write(out, "fuzz_image", "gray8.png", png(16, 8, 8, 0, 1))
    write(out, "fuzz_image", "gray16.png", png(8, 8, 16, 0, 1))
    write(out, "fuzz_image", "rgb8.png", png(8, 4, 8, 2, 3))
    write(out, "fuzz_image", "rgba8.png", png(4, 4, 8, 6, 4))
    write(out, "fuzz_image", "gray.pgm", b"P5\n8 4\n255\n" + bytes(range(0, 256, 8)))
    bmp_pixels = bytes(3 * 4 * 4)
    write(out, "fuzz_image", "rgb.bmp", b"BM" + struct.pack("<IHHI", 54 + len(bmp_pixels), 0, 0, 54) +
          struct.pack("<IiiHHIIiiII", 40, 4, 4, 1, 24, 0, len(bmp_pixels), 2835, 2835, 0, 0) + bmp_pixels)

    if world:
        for name in ("plane.json", "camera.json"):
            path = os.path.join(world, name)
            if os.path.exists(path):
                write(out, "fuzz_calibration", name, open(path).read())
        corners = os.path.join(world, "sim", "corners.csv")
        if os.path.exists(corners):
            head = "".join(open(corners).readlines()[:40])
            write(out, "fuzz_csv", "corners.csv", head)
            write(out, "fuzz_corner_files", "corners", b"\x01" + head.encode())
    # Without the binary's calibrations, a minimal start for the calib.json reader.
    write(out, "fuzz_calibration", "minimal.json", '{"version": 1, "levels": [1]}')


if __name__ == "__main__":
    main()
