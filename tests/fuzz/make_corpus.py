#!/usr/bin/env python3
"""Writes the fuzzers' seed corpora into tests/fuzz/corpus/<target>/ (committed; rerun after
changing this script). Standard library only; the same bytes on every run (gzip without a
timestamp). Seeds are small and valid, or exactly one step from valid where that step is a
known attack (issue 12): libFuzzer mutates from there. Other files in those directories
(regression-*: inputs the fuzzers found, committed with their fix) are left alone.

Usage: tests/fuzz/make_corpus.py [OUT_DIR]   (default: corpus/ beside this script)
"""
import gzip
import json
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def gz(data: bytes) -> bytes:
    return gzip.compress(data, compresslevel=9, mtime=0)


def labels(nx, ny, nz):
    """A small label map: background with two 'bones' (values 1 and 2)."""
    out = []
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                out.append(1 if i < nx // 2 and j > 0 else (2 if i == nx - 1 else 0))
    return out


# ---- NIfTI ---------------------------------------------------------------------------------

NIFTI_TYPES = {"u8": (2, 8, "B"), "i16": (4, 16, "h"), "f32": (16, 32, "f"),
               "u16": (512, 16, "H"), "f64": (64, 64, "d")}


def nifti1(dims, spacing, values, dtype="u8", sform=True, qform=True, endian="<",
           slope=0.0, inter=0.0, descrip=b"handkin fuzz seed"):
    """A single-file NIfTI-1 (n+1): 348-byte header, 4 extension bytes, the voxels."""
    code, bitpix, fmt = NIFTI_TYPES[dtype]
    e = endian
    h = bytearray(348)
    struct.pack_into(e + "i", h, 0, 348)
    dim = [3, *dims, 1, 1, 1, 1]
    struct.pack_into(e + "8h", h, 40, *dim)
    struct.pack_into(e + "hh", h, 70, code, bitpix)
    pixdim = [1.0 if qform else 0.0, *spacing, 0, 0, 0, 0]  # pixdim[0]: qfac
    struct.pack_into(e + "8f", h, 76, *pixdim)
    struct.pack_into(e + "f", h, 108, 352.0)  # vox_offset
    struct.pack_into(e + "ff", h, 112, slope, inter)
    h[123] = 2  # xyzt_units: mm
    h[148:148 + len(descrip)] = descrip
    struct.pack_into(e + "hh", h, 252, 1 if qform else 0, 1 if sform else 0)
    # qform: identity rotation (b = c = d = 0), offset; sform: a diagonal with an origin.
    struct.pack_into(e + "6f", h, 256, 0.0, 0.0, 0.0, -10.0, 5.0, 2.5)
    sx, sy, sz = spacing
    struct.pack_into(e + "4f", h, 280, sx, 0.0, 0.0, -10.0)
    struct.pack_into(e + "4f", h, 296, 0.0, sy, 0.0, 5.0)
    struct.pack_into(e + "4f", h, 312, 0.0, 0.0, sz, 2.5)
    h[344:348] = b"n+1\0"
    data = struct.pack(e + f"{len(values)}{fmt}", *values)
    return bytes(h) + b"\0\0\0\0" + data


def nifti2(dims, spacing, values, dtype="u8", endian="<"):
    """A single-file NIfTI-2 (n+2): 540-byte header, 4 extension bytes, the voxels."""
    code, bitpix, fmt = NIFTI_TYPES[dtype]
    e = endian
    h = bytearray(540)
    struct.pack_into(e + "i", h, 0, 540)
    h[4:12] = b"n+2\0\r\n\x1a\n"
    struct.pack_into(e + "hh", h, 12, code, bitpix)
    struct.pack_into(e + "8q", h, 16, 3, *dims, 1, 1, 1, 1)
    struct.pack_into(e + "8d", h, 104, 1.0, *spacing, 0, 0, 0, 0)
    struct.pack_into(e + "q", h, 168, 544)  # vox_offset
    struct.pack_into(e + "dd", h, 176, 0.0, 0.0)  # scl_slope, scl_inter
    h[240:240 + 17] = b"handkin fuzz seed"
    struct.pack_into(e + "ii", h, 344, 1, 1)  # qform_code, sform_code
    struct.pack_into(e + "6d", h, 352, 0.0, 0.0, 0.0, 3.0, -4.0, 1.0)
    sx, sy, sz = spacing
    struct.pack_into(e + "4d", h, 400, sx, 0.0, 0.0, 3.0)
    struct.pack_into(e + "4d", h, 432, 0.0, sy, 0.0, -4.0)
    struct.pack_into(e + "4d", h, 464, 0.0, 0.0, sz, 1.0)
    struct.pack_into(e + "iii", h, 496, 0, 2, 0)  # slice_code, xyzt_units (mm), intent_code
    data = struct.pack(e + f"{len(values)}{fmt}", *values)
    return bytes(h) + b"\0\0\0\0" + data


# ---- NRRD ----------------------------------------------------------------------------------

NRRD_TYPES = {"u8": ("unsigned char", "B"), "i16": ("short", "h"), "u16": ("unsigned short", "H"),
              "f32": ("float", "f")}


def nrrd_header(dims, dtype="u8", encoding="raw", space="left-posterior-superior",
                directions=None, layers=1, extra=(), data_file=None):
    tname, _ = NRRD_TYPES[dtype]
    lines = ["NRRD0004", "# Complete NRRD file format specification at:",
             "# http://teem.sourceforge.net/nrrd/format.html", f"type: {tname}"]
    sizes = ([layers] if layers > 1 else []) + list(dims)
    lines.append(f"dimension: {len(sizes)}")
    lines.append(f"space: {space}")
    lines.append("sizes: " + " ".join(str(s) for s in sizes))
    dirs = directions or ["(0.5,0,0)", "(0,0.5,0)", "(0,0,0.8)"]
    lines.append("space directions: " + ("none " if layers > 1 else "") + " ".join(dirs))
    lines.append("kinds: " + ("list " if layers > 1 else "") + "domain domain domain")
    lines.append("endian: little")
    lines.append(f"encoding: {encoding}")
    lines.append("space origin: (-12.5,8,30)")
    for k, v in extra:
        lines.append(f"{k}:={v}")
    if data_file is not None:
        lines.append(f"data file: {data_file}")
    # Surrogate escapes stand for raw bytes (a header is bytes, not necessarily UTF-8).
    return ("\n".join(lines) + "\n").encode("utf-8", "surrogateescape")


def nrrd(dims, values, dtype="u8", encoding="raw", **kw):
    _, fmt = NRRD_TYPES[dtype]
    raw = struct.pack(f"<{len(values)}{fmt}", *values)
    if encoding == "gzip":
        data = gz(raw)
    elif encoding == "ascii":
        data = (" ".join(str(v) for v in values) + "\n").encode()
    else:
        data = raw
    return nrrd_header(dims, dtype, encoding, **kw) + b"\n" + data


def slicer_segments(names, layers=None):
    kv = []
    for i, name in enumerate(names):
        layer = layers[i] if layers else 0
        p = f"Segment{i}_"
        kv += [(p + "Color", "0.9 0.85 0.7"), (p + "ColorAutoGenerated", "0"),
               (p + "Extent", "0 3 0 2 0 1"), (p + "ID", f"Segment_{i + 1}"),
               (p + "LabelValue", str(i + 1)), (p + "Layer", str(layer)), (p + "Name", name),
               (p + "NameAutoGenerated", "0"),
               (p + "Tags", "Segmentation.Status:inprogress|")]
    kv += [("Segmentation_ContainedRepresentationNames", "Binary labelmap|Closed surface|"),
           ("Segmentation_ConversionParameters", "Smoothing factor|0.5|&Decimation|0.0|"),
           ("Segmentation_MasterRepresentation", "Binary labelmap"),
           ("Segmentation_ReferenceImageExtentOffset", "0 0 0")]
    return kv


def volume_seeds():
    d = (4, 3, 2)
    v = labels(*d)
    grey = [float(i) * 0.5 for i in range(24)]
    seeds = {
        "nifti1_u8.nii": nifti1(d, (0.5, 0.5, 0.8), v),
        "nifti1_i16_qform_only.nii": nifti1(d, (0.4, 0.4, 1.0), v, "i16", sform=False),
        "nifti1_f32_scaled.nii.gz": gz(nifti1(d, (0.38, 0.38, 0.38), grey, "f32",
                                              slope=2.0, inter=-1.0)),
        "nifti1_u16_big_endian.nii": nifti1(d, (1.0, 1.0, 1.0), v, "u16", endian=">"),
        "nifti1_no_orientation.nii": nifti1(d, (1.0, 1.0, 1.0), v, sform=False, qform=False),
        "nifti2_u8.nii": nifti2(d, (0.5, 0.5, 0.5), v),
        "nifti2_f64.nii.gz": gz(nifti2(d, (0.38, 0.38, 0.5), grey, "f64")),
        "nrrd_raw.nrrd": nrrd(d, v),
        "nrrd_gzip_i16.nrrd": nrrd(d, v, "i16", "gzip"),
        "nrrd_ascii_ras.nrrd": nrrd(d, v, "u8", "ascii", space="right-anterior-superior"),
        "nrrd_oblique_f32.nrrd": nrrd(d, grey, "f32", "raw",
                                      directions=["(0.35,0.35,0)", "(-0.35,0.35,0)",
                                                  "(0,0,0.5)"]),
        "slicer.seg.nrrd": nrrd(d, v, "u8", "gzip", extra=slicer_segments(["MC1", "PP1"])),
        # Overlapping segments in two layers along a leading list axis (4-D).
        "slicer_layers.seg.nrrd": nrrd(d, [x % 2 for x in range(48)], "u8", "raw", layers=2,
                                       extra=slicer_segments(["MC2", "PP2"], layers=[0, 1])),
        # A segment name that is no UTF-8 (issue 12: type_error.316 in a worker).
        "slicer_name_not_utf8.seg.nrrd": nrrd(d, v, "u8", "raw",
                                              extra=[("Segment0_Name", "MC1\udcff\udcfe")]),
        # Detached data (issue 12: file disclosure): refused from the parsed header.
        "detached_data_file.nhdr": nrrd_header(d, data_file="p01_labels.raw"),
        "detached_data_file_caps.nhdr": nrrd_header(d).replace(
            b"encoding: raw\n", b"encoding: raw\nData File: ../handkin.db\nbyte skip: 8\n"),
        "detached_after_comments.nhdr": nrrd_header(d).replace(
            b"# Complete", b"#" + b" padding" * 1030 + b"\n# Complete") +
            b"data file: /etc/passwd\n",
        # A bzip2 encoding: unbounded output, refused for uploads.
        "nrrd_bzip2.nrrd": nrrd_header(d, encoding="bzip2") + b"\nBZh91AY&SY",
    }
    return seeds


# ---- multipart -----------------------------------------------------------------------------

def multipart_seeds():
    def part(b, name, value, filename=None, ctype=None):
        """One part; name and filename are bytes or str (str as UTF-8)."""
        enc = (lambda t: t if isinstance(t, bytes) else t.encode())
        head = b'Content-Disposition: form-data; name="' + enc(name) + b'"'
        if filename is not None:
            head += b'; filename="' + enc(filename) + b'"'
        head += b"\r\n" + (b"Content-Type: " + enc(ctype) + b"\r\n" if ctype else b"")
        return b"--" + b + b"\r\n" + head + b"\r\n" + value + b"\r\n"

    def body(b, parts, close=True):
        return b"".join(parts) + (b"--" + b + b"--\r\n" if close else b"")

    small = nifti1((2, 2, 2), (1.0, 1.0, 1.0), [0, 1, 1, 0, 2, 2, 0, 0])
    b = b"b0undary"
    w = b"----WebKitFormBoundary7MA4YWxkTrZu0gW"
    return {
        # The first line is the content type's boundary parameter; the rest the body.
        "field_and_file": b + b"\n" + body(b, [
            part(b, "posture", b"p07"),
            part(b, "labels", b"\x00\x01\r\n--not-the-boundary\r\n\xff", "p07_labels.nii",
                 "application/octet-stream")]),
        "labels_and_image": b'"' + w + b'"\n' + body(w, [
            part(w, "posture", b"p00"),
            part(w, "labels", small, "p00_labels.nii", "application/octet-stream"),
            part(w, "image", gz(small), "p00_image.nii.gz", "application/gzip")]),
        # Issue 12: a broken part after a file part left DATA/tmp/part-* behind.
        "broken_part_after_file": b + b"\n" + body(b, [
            part(b, "labels", small, "p00_labels.nii"),
            b"--" + b + b"\r\nContent-Disposition: form-data; name=\"image\"; filename=\"x\"\r\n"
            b"\r\nnever closed"], close=False),
        "field_not_utf8": b"xyz; charset=utf-8\n" + body(b"xyz", [
            part(b"xyz", "posture", b"p\xff\xfe"), part(b"xyz", b"\xff", b"1")]),
        "empty_parts": b + b"\n" + body(b, [part(b, "a", b""), part(b, "b", b"", "empty.bin")]),
    }


# ---- JSON request bodies -------------------------------------------------------------------

def json_seeds():
    deep = "[" * 70 + "]" * 70
    return {
        "empty_object.json": b"{}",
        "registration.json": b'{"reference_posture": "p00", "repeats": 100, "seed": 7}',
        "registration_repeats_2pow31.json": b'{"repeats": 2147483648}',
        "registration_bad_types.json": b'{"repeats": 1.5, "seed": -1, "reference_posture": 3}',
        "fit_preset.json": b'{"preset": "intermediate", "joint_types": {"MCP3": "2oia", '
                           b'"PIP2": "1a"}}',
        "fit_limits.json": b'{"rot_limit_deg": 5, "trans_limit_mm": 1.5}',
        "fit_preset_and_limits.json": b'{"preset": "complex", "rot_limit_deg": 5}',
        "fit_mocap_source.json": b'{"source": "mocap", "preset": "mocap"}',
        "fit_bootstrap.json": b'{"preset": "complex", "bootstrap_resamples": 50}',
        "fit_bootstrap_huge.json": b'{"bootstrap_resamples": 18446744073709551615}',
        "fit_outlier_test.json": b'{"preset": "simple", "outlier_test": false}',
        "fit_selection.json": b'{"selection": "loocv", "preset": "complex"}',
        "fit_selection_bad.json": b'{"selection": ["bic"]}',
        "fit_outlier_test_text.json": b'{"outlier_test": "off", "bootstrap_resamples": 0}',
        "fit_refine.json": b'{"preset": "complex", "refine": false}',
        "fit_refine_number.json": b'{"refine": 0, "selection": "bic"}',
        "fit_unknown_joint_not_utf8.json": b'{"joint_types": {"XYZ\xff": "2oia", '
                                           b'"MCP2": "\xc0\xaf"}}',
        "fit_joint_type_deep.json": b'{"joint_types": {"XYZ": ' + deep.encode() + b"}}",
        "too_deep.json": b'{"x": ' + deep.encode() + b"}",
        "not_an_object.json": b'[1, 2, {"a": null}]',
        "fit_unknown_joint.json": '{"joint_types": {"XYZ": "2oia", "MCP2": "\u00e9\U0001f590"}}'
                                  .encode(),
        "escapes.json": b'{"preset": "\\u0069ntermediate", "x": "\\ud83d\\udd90\\u0000", '
                        b'"z": -0.0, "repeats": 1.0e2}',
        # Beyond double: nlohmann's parser reports it as out_of_range.406, not a parse_error.
        "number_overflow.json": b'{"rot_limit_deg": 1e400, "trans_limit_mm": -1e400}',
        "lone_surrogate.json": b'{"preset": "\\ud800"}',
        "hand_with_mapping.json": b'{"name": "h1", "reference_posture": "p00", '
                                  b'"label_mapping": "MC2:104,PP2:105;other=25,26"}',
        "hand_mapping_background.json": b'{"name": "h", "label_mapping": "other=background"}',
        "label_mapping_null.json": b'{"label_mapping": null}',
        "label_mapping_bad.json": b'{"label_mapping": "MC2:0,MC2:70000;other=x"}',
        "label_mapping_not_string.json": b'{"label_mapping": ["MC2:4"], "name": 7}',
    }


# ---- query strings and path segments -------------------------------------------------------

def query_seeds():
    return {
        "labels_mapping.txt": b"labels=MC1%3A1%2CPP1%3A2&page_size=20&empty=&flag&a+b=c%20d",
        "page_size_bad.txt": b"page_size=%ff&page_size=-1&page_size=99999999999999999999",
        "format_not_utf8.txt": b"format=%ff&mocap=%ff%fe&labels=MC1:%ff",
        "mocap_params.txt": b"reference_frame=1e300&frames=2,3,%ff&markers=PP2%3Da%2Cb%2Cc"
                            b"&reference_time=0.25",
        "path_segment.txt": b"/v1/hands/%ff/postures/p%2B01+x/labels",
        "utf8_mixed.txt": "posture=p\u00e9%C3%A9%E2%82%AC%F0%9F%96%90%ED%A0%80%C0%AF".encode(),
        "integers.txt": b"repeats=100&seed=0&seed=2147483647&x=-9223372036854775808&y=007",
        "propagated.txt": b"propagated=1&propagated=true&p=0&q=false&r=maybe&s=TRUE&t=%31",
    }


# ---- marker files --------------------------------------------------------------------------

def marker_seeds():
    trc_tabs = (
        "PathFileType\t4\t(X/Y/Z)\thand.trc\n"
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
        "OrigNumFrames\n"
        "100.00\t100.00\t3\t2\tmm\t100.00\t1\t3\n"
        "Frame#\tTime\tPP2_1\t\t\tPP2_2\t\t\n"
        "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
        "\n"
        "1\t0.00\t1.0\t2.0\t3.0\t4.0\t5.0\t6.0\n"
        "2\t0.01\t1.5\t2.5\t3.5\t\t\t\n"
        "3\t0.02\t2.0\t3.0\t4.0\t7.0\t8.0\t9.0\t\n")
    trc_blanks = (
        "PathFileType 4 (X/Y/Z) hand.trc\r\n"
        "DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame "
        "OrigNumFrames\r\n"
        "60 60 2 1 m 60 10 2\r\n"
        "Frame# Time M1\r\n"
        "X1 Y1 Z1\r\n"
        "10 0.000 0.001 0.002 0.003\r\n"
        "11 0.0167 NaN NaN NaN\r\n")
    markers = ["PALM_1", "PALM_2", "PALM_3", "PP2_1", "PP2_2", "PP2_3"]
    head = "Frame#\tTime\t" + "".join(f"{m}\t\t\t" for m in markers).rstrip("\t")
    xyz = "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, len(markers) + 1))
    rows = []
    for f in range(1, 6):
        vals = [f"{10 * k + f + c * 0.25:.3f}" for k in range(len(markers)) for c in range(3)]
        rows.append(f"{f}\t{(f - 1) / 120:.5f}\t" + "\t".join(vals))
    trc_phantom = (
        "PathFileType\t4\t(X/Y/Z)\tmocap.trc\n"
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
        "OrigNumFrames\n"
        f"120.00\t120.00\t5\t{len(markers)}\tcm\t120.00\t1\t5\n" + head + "\n" + xyz + "\n\n" +
        "\n".join(rows) + "\n")
    csv_cm = "# units=cm\nFrame,Time,PP2_1_X,PP2_1_Y,PP2_1_Z\n1,0,1,2,3\n2,0.01,,,\n"
    csv_mm = ("Frame,Time,PALM_1_x,PALM_1_y,PALM_1_z,PP2_1_X,PP2_1_Y,PP2_1_Z\r\n"
              "1,0.0,1,2,3,4,5,6\r\n2,0.5,1.5,2.5,3.5,NaN,NaN,NaN\r\n"
              "3,1e300,-1,-2,-3,7,8,9\r\n")
    return {"opensim_tabs.trc": trc_tabs.encode(), "blanks_crlf_metres.trc": trc_blanks.encode(),
            "phantom_cm.trc": trc_phantom.encode(), "units_cm.csv": csv_cm.encode(),
            "mixed_case_crlf.csv": csv_mm.encode()}


def label_table_seeds():
    """Label tables as ITK-SNAP, 3D Slicer and FreeSurfer write them, and near misses."""
    itk = ("################################################\n"
           "# ITK-SnAP Label Description File\n"
           "# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL\n"
           "################################################\n"
           '    0     0    0    0        0  0  0    "Clear Label"\n'
           '    1   255    0    0        1  1  1    "Metacarpal 1"\n'
           '    2     0  255    0        1  1  1    "Proximal phalanx 1"\n'
           '    5     0  255  255        1  1  1    "index proximal phalanx"\n'
           '   25   205  133   63        1  1  1    "Scaphoid"\n')
    slicer = ("# Color table file hand.ctbl\n0 Background 0 0 0 0\n"
              "11 Right_Metacarpal_III 128 174 128 255\n12 Right_Prox_Phalanx_III 1 2 3 255\n"
              "13 Right_Middle_Phalanx_III 1 2 3 255\n30 Right_Capitate 216 101 79 255\n")
    fs = ("#No. Label Name:                R   G   B   A\n0 Unknown 0 0 0 0\n"
          "41 Left-Phalanx-proximalis-digiti-V 220 20 10 0\r\n"
          "42 Left-Phalanx-media-digiti-V 220 20 10 0\r\n45 Left-Sesamoid 1 1 1 0\r\n")
    return {"itk_snap.txt": itk.encode(), "slicer.ctbl": slicer.encode(),
            "freesurfer_crlf.txt": fs.encode(),
            "ambiguous.txt": b"1 Metacarpal\n2 middle phalanx\n",
            "twice.txt": b"1 PP2\n2 index proximal phalanx\n",
            "spec.txt": b"MC1:7,PP1:8;other=background",
            "unterminated.txt": b'1 "PP2\n'}


def slurm_seeds():
    """squeue and sacct lines as Slurm 22.05 prints them, and a task's result file (one pose of
    posture p01, as `handkin register --out` writes it) with near misses. The first byte picks
    the reader: 0 squeue, 1 sacct, 2 a result."""
    pose = {"bone": "MC3", "centroid_mm": [-22.0141169749723, 25.820938932309915, -1.1489199497767844], "chosen_cluster": 0, "clusters": [{"quaternion": [0.9986511744689001, -0.0031042129766529246, -0.03879078297128678, 0.034372529004378226], "sigma_r_deg": 1.2617162473190944, "sigma_t_mm": 0.2488803676573073, "size": 29, "spread_deg": 6.676374831071979, "translation_mm": [2.887959102003444, 1.3042517787950054, -1.1108375015602503]}, {"quaternion": [0.9907137428520045, -0.012519793493772385, 0.13491275183749027, 0.01131741519436498], "sigma_r_deg": 1.7979243356675598, "sigma_t_mm": 0.4491441771205364, "size": 10, "spread_deg": 5.39377300700268, "translation_mm": [2.8910378039388704, 1.1993095593298613, -1.1963267859554505]}], "flags": [], "notes": [], "path": "clusters", "posture": "p01", "quaternion": [0.9990507155028536, -0.009748538729714385, -0.029960497708802592, 0.030083258183121953], "refined": True, "refinement": {"converged": True, "initial_rms_mm": 0.2066964638667415, "iterations": 9, "moved_deg": 1.3591550621381039, "pairs": 2921, "rms_mm": 0.08208899478425205}, "repeats": 60, "review_priority": 0, "rotation": [[0.9963947323082568, -0.05952525908045857, -0.060450648960629995], [0.06069354336956169, 0.9979999271394463, 0.017675950410319365], [0.059277577730573336, -0.021281187961794377, 0.9980146691393522]], "sigma_r_deg": 1.2617162473190944, "sigma_t_mm": 0.2488803676573073, "status": "ok", "translation_mm": [2.677904706181394, 1.591057273357631, -1.1627580849530827]}
    return {"squeue.txt": b"\x00" + b"12|0|RUNNING\n12|1|PENDING\n12|[2-3]|PENDING\n13|4|FAILED\n",
            "squeue_error.txt": b"\x00slurm_load_jobs error: Invalid job id specified\n",
            "sacct.txt": b"\x01" + b"12_0|COMPLETED\n12_1|CANCELLED by 0\n12_2.batch|FAILED\n",
            "result.json": b"\x02" + json.dumps({"poses": [pose]}).encode(),
            "result_twice.json": b"\x02" + json.dumps({"poses": [pose, pose]}).encode(),
            "result_other_posture.json": b"\x02" + json.dumps(
                {"poses": [dict(pose, posture="p02")]}).encode(),
            "result_empty.json": b"\x02{\"poses\": []}",
            "result_deep.json": b"\x02" + b"[" * 100}


CORPORA = {
    "volume_header_fuzzer": volume_seeds,
    "multipart_fuzzer": multipart_seeds,
    "json_request_fuzzer": json_seeds,
    "query_path_fuzzer": query_seeds,
    "marker_file_fuzzer": marker_seeds,
    "label_table_fuzzer": label_table_seeds,
    "slurm_output_fuzzer": slurm_seeds,
}


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "corpus")
    for target, make in CORPORA.items():
        d = os.path.join(out, target)
        os.makedirs(d, exist_ok=True)
        for name, data in make().items():
            assert len(data) <= 12 * 1024, (target, name, len(data))
            with open(os.path.join(d, name), "wb") as f:
                f.write(data)
        print(f"{target}: {len(make())} seeds in {os.path.relpath(d)}")


if __name__ == "__main__":
    main()
