"""Checks of SVG plots as a viewer shows them: renders with rsvg-convert (Debian
librsvg2-bin) and decodes the PNG here (zlib + numpy; no imaging library needed)."""
import os
import struct
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zlib

import numpy as np

NS = "{http://www.w3.org/2000/svg}"


def decode_png(path):
    """8-bit RGB/RGBA non-interlaced PNG -> (H, W, C) uint8 array."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat = 8, b""
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    assert depth == 8 and color in (2, 6) and interlace == 0, (depth, color, interlace)
    c = 4 if color == 6 else 3
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, 1 + w * c)
    out = np.zeros((h, w * c), dtype=np.uint8)
    prev = np.zeros(w * c, dtype=np.int64)
    for y in range(h):
        f, row = raw[y, 0], raw[y, 1:].astype(np.int64)
        if f == 0:
            cur = row
        elif f == 2:  # Up
            cur = (row + prev) % 256
        elif f == 1:  # Sub: a running sum per channel
            cur = np.cumsum(row.reshape(w, c), axis=0).reshape(-1) % 256
        else:  # Average, Paeth: sequential along the row (plain lists: faster than numpy scalars)
            r, up, cur_l = row.tolist(), prev.tolist(), [0] * (w * c)
            for i in range(w * c):
                a = cur_l[i - c] if i >= c else 0
                b = up[i]
                if f == 3:
                    cur_l[i] = (r[i] + (a + b) // 2) & 255
                else:
                    d = up[i - c] if i >= c else 0
                    p = a + b - d
                    pa, pb, pc = abs(p - a), abs(p - b), abs(p - d)
                    cur_l[i] = (r[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else d)) & 255
            cur = np.array(cur_l, dtype=np.int64)
        out[y], prev = cur, cur
    return out.reshape(h, w, c).astype(np.uint8)


ZOOM = 0.5  # half size: a quarter of the pixels to decode; a cut-off label still inks the edge


def render(svg_path):
    with tempfile.TemporaryDirectory() as d:
        png = os.path.join(d, "plot.png")
        subprocess.run(["rsvg-convert", "-z", str(ZOOM), "-b", "white", "-o", png, svg_path], check=True)
        return decode_png(png)


def check_nothing_clipped(svg_path, ring=2):
    """Every pixel within `ring` of the canvas edge is background: a label that runs past
    the canvas (and so is cut off) inks the edge columns or rows."""
    img = render(svg_path)[:, :, :3]
    root = ET.parse(svg_path).getroot()
    vb = [float(v) for v in root.get("viewBox").split()]
    assert abs(img.shape[1] - vb[2] * ZOOM) <= 1 and abs(img.shape[0] - vb[3] * ZOOM) <= 1, (img.shape, vb)
    edge = np.concatenate([img[:ring].reshape(-1, 3), img[-ring:].reshape(-1, 3),
                           img[:, :ring].reshape(-1, 3), img[:, -ring:].reshape(-1, 3)])
    inked = int((edge < 250).any(axis=1).sum())
    assert inked == 0, f"{svg_path}: {inked} non-background pixels at the canvas edge (a clipped label)"
    return img


def parse(svg_path):
    return ET.parse(svg_path).getroot()


def texts(root):
    return [t.text or "" for t in root.iter(NS + "text")]


def points(elem):
    return [tuple(map(float, p.split(","))) for p in elem.get("points").split()]
