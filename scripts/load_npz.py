#!/usr/bin/env python3
"""Loads a semmap voxel export (`semmap export --format npz`, or
`semmap map export --npz`) and prints a summary.

With NumPy installed this is `numpy.load`; without it the same arrays are
read with the standard library alone (zipfile + struct), which is also what
the test suite checks when NumPy is missing. See docs/map.md.

    python3 scripts/load_npz.py map.npz [--json]
"""
import ast
import json
import struct
import sys
import zipfile

_FORMATS = {"<f4": "f", "<f8": "d", "<u2": "H", "|u1": "B"}


def _read_npy(raw):
    """(descr, shape, flat list) of one .npy 1.0/2.0 array, stdlib only."""
    if raw[:6] != b"\x93NUMPY":
        raise ValueError("not an .npy array")
    major = raw[6]
    if major == 1:
        (hlen,), start = struct.unpack("<H", raw[8:10]), 10
    else:
        (hlen,), start = struct.unpack("<I", raw[8:12]), 12
    header = ast.literal_eval(raw[start:start + hlen].decode("latin1"))
    if header["fortran_order"]:
        raise ValueError("Fortran order is not supported")
    descr, shape = header["descr"], tuple(header["shape"])
    data = raw[start + hlen:]
    count = 1
    for n in shape:
        count *= n
    if descr.startswith("<U"):
        width = int(descr[2:])
        values = [data[i * 4 * width:(i + 1) * 4 * width].decode("utf-32-le").rstrip("\0")
                  for i in range(count)]
    else:
        values = list(struct.unpack("<%d%s" % (count, _FORMATS[descr]), data))
    return descr, shape, values


def load(path):
    """A dict name -> array: NumPy arrays when NumPy is importable, else
    (shape, flat list) pairs."""
    try:
        import numpy as np  # noqa: F401
    except ImportError:
        np = None
    if np is not None:
        with np.load(path) as z:
            return {name: z[name] for name in z.files}
    arrays = {}
    with zipfile.ZipFile(path) as z:  # checks every entry's CRC-32
        for name in z.namelist():
            _, shape, values = _read_npy(z.read(name))
            arrays[name[:-4]] = (shape, values)
    return arrays


def summary(arrays):
    """Plain numbers, computed the same way from either representation."""
    def shape(a):
        return tuple(a.shape) if hasattr(a, "shape") else a[0]

    def flat(a):
        return [x.item() if hasattr(x, "item") else x for x in a.reshape(-1)] \
            if hasattr(a, "reshape") else a[1]

    n, c = shape(arrays["probabilities"])
    probs = flat(arrays["probabilities"])
    labels = flat(arrays["label"])
    row_sums = [sum(probs[i * c:(i + 1) * c]) for i in range(n)]
    argmax_ok = all(max(range(c), key=lambda k: (probs[i * c + k], -k)) == labels[i]
                    for i in range(n))
    return {
        "voxels": n,
        "classes": c,
        "class_names": [str(x) for x in flat(arrays["class_names"])],
        "voxel_size_m": float(flat(arrays["voxel_size_m"])[0]),
        "max_row_sum_error": max([abs(s - 1.0) for s in row_sums] or [0.0]),
        "labels_are_argmax": argmax_ok,
        "label_counts": [labels.count(k) for k in range(c)],
        "center_shape": list(shape(arrays["center_W"])),
    }


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    result = summary(load(sys.argv[1]))
    if "--json" in sys.argv[2:]:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print("%s: %s" % (key, value))
