#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets, fuzz/corpus/<target>/ (docs/hardening.md).

Small valid inputs, one or a few of every form a parser accepts, written from the formats'
documentation (docs/formats.md, docs/scenes.md, synth/material.h, the NIfTI-1/-2, NRRD 4,
MetaImage and PNG specifications). Run from anywhere: python3 fuzz/make_seeds.py.
The corpora are committed; this script only regenerates them.
"""
import gzip
import json
import math
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
CORPUS = os.path.join(HERE, "corpus")


def put(target, name, data):
    d = os.path.join(CORPUS, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def js(obj, compact=False):
    return (json.dumps(obj, separators=(",", ":")) if compact else json.dumps(obj, indent=1)) + "\n"


# ------------------------------------------------------------------ m-reps
def spoke(u, r):
    return {"U": list(u), "r": r}


def quad_atoms(rows, cols):
    atoms = []
    for i in range(rows):
        for j in range(cols):
            a = {"row": i, "col": j, "x": [10.0 * i, 5.0 * j, 0.5 * i * j],
                 "spokes": [spoke((0, 0, -1), 3 + 0.1 * i), spoke((0, 0, 1), 3 + 0.1 * j)]}
            if i in (0, rows - 1) or j in (0, cols - 1):
                ox = -1 if i == 0 else (1 if i == rows - 1 else 0)
                oy = -1 if j == 0 else (1 if j == cols - 1 else 0)
                n = math.hypot(ox, oy)
                a["crest"] = spoke((ox / n, oy / n, 0), 2)
            atoms.append(a)
    return atoms


def elliptical_atoms(lines, steps):
    atoms = []
    for i in range(lines):
        phi = 2 * math.pi * i / lines
        for j in range(steps + 1):
            rad = 8.0 * j / steps
            a = {"row": i, "col": j, "x": [rad * math.cos(phi), 0.6 * rad * math.sin(phi), 0],
                 "spokes": [spoke((0, 0, -1), 4 - j), spoke((0, 0, 1), 4 - j)]}
            if j == steps:
                a["crest"] = spoke((math.cos(phi), math.sin(phi), 0), 1.5)
            atoms.append(a)
    return atoms


def mrep(topology, rows, cols, atoms, **extra):
    m = {"format": "anatex-mrep", "version": 1, "coordinateSystem": "LPS", "units": "mm", "name": "seed",
         "topology": topology, "rows": rows, "cols": cols, "atoms": atoms}
    m.update(extra)
    return m


put("mrep_json", "quad-2x2.mrep.json", js(mrep("quad", 2, 2, quad_atoms(2, 2))))
q = quad_atoms(3, 3)
q[8]["crest"]["base"] = [20.5, 10.5, 2]
put("mrep_json", "quad-3x3-regions.mrep.json",
    js(mrep("quad", 3, 3, q, regions={"axis": "tau", "thresholds": [0.5, 0.7]})))
put("mrep_json", "elliptical-6x2-ras.mrep.json",
    js(mrep("elliptical", 6, 3, elliptical_atoms(6, 2), coordinateSystem="RAS")))


def tagged(v, cs="LPS"):
    return {"CoordinateSystem": cs, "Value": list(v)}


def srep_spoke(base, direction, cs="LPS"):
    return {"SkeletalPoint": tagged(base, cs), "Direction": tagged(direction, cs)}


def srep_elliptical(lines, steps, cs):
    skel = []
    for i in range(lines):
        phi = 2 * math.pi * i / lines
        line = []
        for j in range(steps + 1):
            rad = 8.0 * j / steps
            x = (rad * math.cos(phi), 0.6 * rad * math.sin(phi), 0)
            r = 4 - j
            e = {"UpSpoke": srep_spoke(x, (0, 0, r), cs), "DownSpoke": srep_spoke(x, (0, 0, -r), cs)}
            if j == steps:
                base = (x[0] * 1.1, x[1] * 1.1, 0)
                e["CrestSpoke"] = srep_spoke(base, (1.5 * math.cos(phi), 1.5 * math.sin(phi), 0), cs)
            line.append(e)
        skel.append(line)
    return {"EllipticalSRep": {"CrestPoints": lines, "Steps": steps, "Skeleton": skel}, "Display": {"Visible": True}}


put("srep_json", "elliptical-6x2-lps.srep.json", js(srep_elliptical(6, 2, "LPS"), compact=True))
put("srep_json", "elliptical-4x3-ras.srep.json", js(srep_elliptical(4, 3, "RAS"), compact=True))
rect = []
for i in range(2):
    row = []
    for j in range(2):
        x = (10.0 * i, 5.0 * j, 0)
        e = {"UpSpoke": srep_spoke(x, (0, 0, 3)), "DownSpoke": srep_spoke(x, (0, 0, -3)),
             "CrestSpoke": srep_spoke(x, (2 * (2 * i - 1), 0, 0))}
        row.append(e)
    rect.append(row)
put("srep_json", "rectangular-2x2.srep.json", js({"RectangularGridSRep": {"Rows": 2, "Cols": 2, "Skeleton": rect}}, compact=True))


def m3d_spokes(rows, cols):
    out = ["model {", "  figureCount = 1;", "  name = seed;", "  figure[0] {",
           f"    numRows = {rows};", f"    numColumns = {cols};", "    type = QuadFigure;", "    name = slab;"]
    for i in range(rows):
        for j in range(cols):
            border = i in (0, rows - 1) or j in (0, cols - 1)
            out.append(f"    primitive[{i}][{j}] {{")
            out.append(f"      type = {'EndPrimitive' if border else 'StandardPrimitive'};")
            out.append(f"      x = {10.0 * i}; y = {5.0 * j}; z = 0;")
            out.append("      ux[0] = 0; uy[0] = 0; uz[0] = -1; r[0] = 3;")
            out.append("      ux[1] = 0; uy[1] = 0; uz[1] = 1; r[1] = 3.5;")
            if border:
                ox = -1 if i == 0 else (1 if i == rows - 1 else 0)
                oy = -1 if j == 0 else (1 if j == cols - 1 else 0)
                n = math.hypot(ox, oy)
                out.append(f"      ux[2] = {ox / n:.6f}; uy[2] = {oy / n:.6f}; uz[2] = 0; r[2] = 2;")
            out.append("    }")
    out += ["  }", "  // similarity transform", "  transformation {", "    scale = 1.5;",
            "    rotation { w = 1; x = 0; y = 0; z = 0; }", "    translation { x = 1; y = 2; z = 3; }", "  }", "}"]
    return "\n".join(out) + "\n"


def m3d_lie(rows, cols):
    out = ["# Pablo registry, Lie dialect", "model {", "  figure[0] {", f"    numRows = {rows};",
           f"    numColumns = {cols};"]
    for i in range(rows):
        for j in range(cols):
            out.append(f"    primitive[{i}][{j}] {{")
            out.append(f"      x = {0.1 * i}; y = {0.05 * j}; z = 0.5;")
            out.append("      qw = 0.7071068; qx = 0; qy = 0.7071068; qz = 0;")
            out.append("      r = 0.02; theta = 80;")
            out.append("      elongation = 1.2;")
            out.append("    }")
    out += ["  }", "}"]
    return "\n".join(out) + "\n"


put("m3d", "spokes-3x3.m3d", m3d_spokes(3, 3))
put("m3d", "lie-2x3.m3d", m3d_lie(2, 3))

# ------------------------------------------------------------------ scenes and materials
# The harness (harness.h) writes model.mrep.json, label.nii (values 0, 5), ct.nii and ex.png
# next to the scene and material files.
put("scene", "mrep-and-label.json", js({
    "comment": "an m-rep and a label structure over a CT",
    "ct": "ct.nii", "margin_mm": 4, "spacing_mm": 2, "seed": 3, "synth": {"exemplar_size": 32, "levels": 2},
    "structures": [
        {"name": "slab", "mrep": "model.mrep.json",
         "material": {"exemplar": "ex.png", "exemplar_across": "generated:blobs", "orient": "du",
                      "colour": [190, 80, 70], "period": 5, "colour_transfer": False, "across_weight": 0.5}},
        {"name": "box", "label": "label.nii", "value": 5, "spacing_mm": 1.5,
         "material": {"exemplar": "generated:stripes", "exemplar_sheet": "generated:ribbons",
                      "regions": {"axis": "tau", "thresholds": [0.5, 0.7], "transition_width": 0.2}}}],
    "render": {"cuts": ["along", "through"], "cut_pixel_mm": 0.5, "cut_margin_mm": 10, "size": [64, 48],
               "ct_window": {"width": 400, "level": 40},
               "cutaway": {"azimuth": 200, "elevation": 35, "zoom": 1.3, "wedge": True, "ct_face_opacity": 0.3,
                           "clip": [{"point": [5, 5, 0], "normal": [0, 0, 1]},
                                    {"structure": "slab", "kind": "along", "flip": True}]}}}))
put("scene", "region-exemplars.json", js({
    "structures": [
        {"name": "bone", "label": "label.nii", "value": 5,
         "material": {"regions": {"thresholds": [0.5],
                                  "exemplars": ["ex.png", {"exemplar": "generated:blobs", "colour": [236, 222, 196],
                                                           "period": 6}],
                                  "exemplars_across": ["generated:stripes", "ex.png"]},
                      "exemplar_across": "generated:blobs"}}],
    "render": {"cuts": ["through"], "cutaway": False}}))
put("scene", "minimal.json", js({"structures": [{"name": "m", "mrep": "model.mrep.json",
                                                 "material": {"exemplar": "generated:stripes"}}]}))

put("material", "two-regions.json", js({
    "regions": [{"name": "marrow", "exemplar": "ex.png", "exemplar_across": "generated:blobs"},
                {"name": "cortical", "exemplar": "generated:stripes", "colour": [236, 222, 196], "period": 5}],
    "transition_threshold": 0.9}))
put("material", "three-regions.json", js({
    "comment": "strings and objects",
    "regions": ["generated:blobs", {"exemplar": "generated:ribbons", "period": 4}, "ex.png"]}))

# ------------------------------------------------------------------ volumes
def nifti1(dims, datatype, bitpix, data, intent=0):
    hdr = bytearray(348)
    struct.pack_into("<i", hdr, 0, 348)
    d = [len(dims)] + list(dims) + [1] * (7 - len(dims))
    struct.pack_into("<8h", hdr, 40, *d)
    struct.pack_into("<h", hdr, 68, intent)
    struct.pack_into("<hh", hdr, 70, datatype, bitpix)
    struct.pack_into("<8f", hdr, 76, 1.0, 1.5, 1.5, 2.0, 1, 1, 1, 1)  # pixdim (qfac 1)
    struct.pack_into("<f", hdr, 108, 352.0)  # vox_offset
    struct.pack_into("<ff", hdr, 112, 1.0, 0.0)  # scl_slope, scl_inter
    hdr[123] = 10  # xyzt_units: mm, s
    struct.pack_into("<hh", hdr, 252, 1, 1)  # qform_code, sform_code
    struct.pack_into("<3f", hdr, 256, 0.0, 0.0, 0.0)  # quatern b, c, d
    struct.pack_into("<3f", hdr, 268, -10.0, 20.0, 5.0)  # qoffset
    struct.pack_into("<4f", hdr, 280, 1.5, 0, 0, -10.0)
    struct.pack_into("<4f", hdr, 296, 0, 1.5, 0, 20.0)
    struct.pack_into("<4f", hdr, 312, 0, 0, 2.0, 5.0)
    hdr[344:348] = b"n+1\0"
    return bytes(hdr) + b"\0\0\0\0" + data


def nifti2(dims, datatype, bitpix, data):
    hdr = bytearray(540)
    struct.pack_into("<i", hdr, 0, 540)
    hdr[4:12] = b"n+2\0\r\n\x1a\n"
    struct.pack_into("<hh", hdr, 12, datatype, bitpix)
    d = [len(dims)] + list(dims) + [1] * (7 - len(dims))
    struct.pack_into("<8q", hdr, 16, *d)
    struct.pack_into("<8d", hdr, 104, 1.0, 1, 1, 1, 1, 1, 1, 1)
    struct.pack_into("<q", hdr, 168, 544)  # vox_offset
    struct.pack_into("<dd", hdr, 176, 1.0, 0.0)
    struct.pack_into("<ii", hdr, 344, 0, 1)  # qform_code, sform_code
    struct.pack_into("<4d", hdr, 400, 1, 0, 0, 0)
    struct.pack_into("<4d", hdr, 432, 0, 1, 0, 0)
    struct.pack_into("<4d", hdr, 464, 0, 0, 1, 0)
    hdr[500] = 2  # xyzt_units: mm
    return bytes(hdr) + b"\0\0\0\0" + data


def ramp(n, fmt):
    return b"".join(struct.pack(fmt, k % 97 - 20) for k in range(n))


put("nifti", "int16-4x4x3.nii", nifti1((4, 4, 3), 4, 16, ramp(48, "<h")))
put("nifti", "float-3x2x2.nii", nifti1((3, 2, 2), 16, 32, ramp(12, "<f")))
put("nifti", "rgb-2x2x2.nii", nifti1((2, 2, 2), 128, 24, bytes(range(24))))
put("nifti", "vector-2x2x1.nii", nifti1((2, 2, 1, 1, 3), 16, 32, ramp(12, "<f"), intent=1007))
put("nifti", "nifti2-uint8-3x3x2.nii", nifti2((3, 3, 2), 2, 8, bytes(range(18))))

nrrd_head = ("NRRD0004\n# seed\ntype: short\ndimension: 3\nspace: left-posterior-superior\nsizes: 4 3 2\n"
             "space directions: (1.5,0,0) (0,1.5,0) (0,0,2)\nkinds: domain domain domain\nendian: little\n"
             "encoding: {enc}\nspace origin: (-10,20,5)\n\n")
put("nrrd", "short-raw.nrrd", nrrd_head.format(enc="raw").encode() + ramp(24, "<h"))
put("nrrd", "short-gzip.nrrd", nrrd_head.format(enc="gzip").encode() + gzip.compress(ramp(24, "<h"), mtime=0))
put("nrrd", "rgb-raw.nrrd", (
    "NRRD0004\ntype: unsigned char\ndimension: 4\nsizes: 3 2 2 1\n"
    "space directions: none (1,0,0) (0,1,0) (0,0,1)\nkinds: RGB-color domain domain domain\n"
    "encoding: raw\nspace: left-posterior-superior\nspace origin: (0,0,0)\n\n").encode() + bytes(range(12)))
put("nrrd", "float-ascii.nrrd", ("NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 1\nspacings: 1 1 1\n"
                                 "encoding: ascii\n\n1.5 2 -3 4e2\n").encode())

mha_head = ("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n{comp}"
            "TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = -10 20 5\nCenterOfRotation = 0 0 0\n"
            "AnatomicalOrientation = RAI\nElementSpacing = 1.5 1.5 2\nDimSize = 3 3 2\n{chan}"
            "ElementType = {type}\nElementDataFile = LOCAL\n")
put("mha", "float-raw.mha", mha_head.format(comp="CompressedData = False\n", chan="", type="MET_FLOAT").encode()
    + ramp(18, "<f"))
packed = zlib.compress(ramp(18, "<h"))
put("mha", "short-compressed.mha",
    mha_head.format(comp=f"CompressedData = True\nCompressedDataSize = {len(packed)}\n", chan="",
                    type="MET_SHORT").encode() + packed)
put("mha", "rgb-raw.mha", mha_head.format(comp="", chan="ElementNumberOfChannels = 3\n", type="MET_UCHAR").encode()
    + bytes(range(54)))


# ------------------------------------------------------------------ PNG
def png(width, height, colour_type, bit_depth, rows, interlace=0, extra=b""):
    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, interlace)
    raw = b"".join(b"\0" + r for r in rows)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + extra + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


put("png", "gray-8x8.png", png(8, 8, 0, 8, [bytes((x * 30 + y * 7) % 256 for x in range(8)) for y in range(8)]))
put("png", "rgb-6x4.png", png(6, 4, 2, 8, [bytes((x * 40 + c * 80 + y) % 256 for x in range(6) for c in range(3))
                                           for y in range(4)]))
put("png", "rgba-4x4.png", png(4, 4, 6, 8, [bytes((x * 60 + c * 50 + y * 9) % 256 for x in range(4) for c in range(4))
                                            for y in range(4)]))
put("png", "gray-alpha-16bit-3x3.png", png(3, 3, 4, 16, [bytes((x * 17 + y) % 256 for x in range(12))
                                                          for y in range(3)]))
plte = struct.pack(">I", 6) + b"PLTE" + bytes((255, 0, 0, 0, 0, 255))
plte += struct.pack(">I", zlib.crc32(b"PLTE" + bytes((255, 0, 0, 0, 0, 255))))
put("png", "palette-1bit-8x2.png", png(8, 2, 3, 1, [b"\xa5", b"\x5a"], extra=plte))
# ------------------------------------------------------------------ HTTP requests
for name, req in [
        ("get-index", "GET /viewer/index.html?x=1 HTTP/1.1\r\nHost: 127.0.0.1:8000\r\nAccept: */*\r\n\r\n"),
        ("get-folder", "GET /viewer/ HTTP/1.1\r\nHost: localhost\r\n\r\n"),
        ("head-escaped", "HEAD /a%20b.nii.gz HTTP/1.1\r\nHost: localhost\r\nConnection: keep-alive\r\n\r\n"),
        ("dotdot", "GET /viewer/../../secret.txt HTTP/1.1\r\n\r\n"),
        ("escaped-dotdot", "GET /%2e%2e/secret.txt#frag HTTP/1.0\r\n\r\n"),
        ("link", "GET /link.txt HTTP/1.1\r\n\r\n"),
        ("hidden", "GET /.hidden/x.txt HTTP/1.1\r\n\r\n"),
        ("post", "POST /viewer/index.html HTTP/1.1\r\nContent-Length: 2\r\n\r\nhi"),
        ("bad-escape", "GET /%zz HTTP/1.1\r\n\r\n")]:
    put("http", name + ".txt", req)
